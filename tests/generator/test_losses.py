"""The swing term (beyond the paper): it sees a foot that is too low while the data's foot swings."""

from __future__ import annotations

import numpy as np
import torch

from textop.generator.config import get_preset
from textop.generator.losses import GeometricLoss
from textop.motion.features import encode
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT


def _gliding(speed: float, frames: int = 12) -> torch.Tensor:
    """Features of the default pose moving forward at ``speed`` m/s (every foot moves that fast)."""
    t = np.arange(frames + 1) / 50.0
    pos = np.stack([speed * t, 0 * t, np.full_like(t, DEFAULT_ROOT_HEIGHT)], axis=-1)
    quat = np.tile([1.0, 0, 0, 0], (frames + 1, 1))
    f = encode(pos, quat, np.tile(DEFAULT_DOF_POS, (frames + 1, 1)), np.ones((frames + 1, 2)))
    return torch.from_numpy(f).float()[None]


def _shifted(speed: float, dz: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(prediction, data): the gliding data at ``speed`` and the same with the whole body, feet included, ``dz``
    m higher."""
    gt = _gliding(speed)
    moved = gt.clone()
    moved[..., 10] += dz
    return moved, gt


def test_the_swing_term_sees_a_low_foot_only_where_the_data_swings():
    cfg = get_preset("cpu").loss
    assert cfg.swing == 0.0 and "swing" not in GeometricLoss(cfg)(_gliding(1.0), _gliding(1.0), 2)  # the paper
    cfg.swing = 100.0
    geo = GeometricLoss(cfg)
    for speed, swings in ((0.1, False), (1.0, True)):
        low, gt = _shifted(speed, -0.03)
        assert float(geo(gt, gt, 2)["swing"]) == 0.0
        assert (float(geo(low, gt, 2)["swing"]) > 1e-4) is swings
    terms = geo(low, gt, 2)
    assert float(geo.total(terms)) > float(geo.total({**terms, "swing": torch.tensor(0.0)}))


def test_the_stance_term_sees_a_hovering_or_skating_foot_only_where_the_data_stands():
    cfg = get_preset("cpu").loss
    assert cfg.stance == 0.0 and "stance" not in GeometricLoss(cfg)(_gliding(0.1), _gliding(0.1), 2)  # the paper
    cfg.stance = 10.0
    geo = GeometricLoss(cfg)
    for speed, stands in ((0.1, True), (1.0, False)):
        hover, gt = _shifted(speed, 0.01)
        assert float(geo(gt, gt, 2)["stance"]) == 0.0
        assert (float(geo(hover, gt, 2)["stance"]) > 0.005) is stands  # L1: a 1-cm hover costs ~1 cm
    skate = _gliding(0.4)  # the feet slide 0.3 m/s faster than the standing data's
    assert float(geo(skate, _gliding(0.1), 2)["stance"]) > 0.005
