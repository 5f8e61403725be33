"""The one config mechanism: strict from_dict for every component, preset registries with clear errors."""

import pytest

from textop.config import ConfigError, from_dict
from textop.generator.config import GeneratorConfig, get_preset
from textop.runtime.hybrid import HybridConfig
from textop.tracker.config import TrackerConfig, config_from_dict, preset


@pytest.mark.parametrize("make", [lambda: get_preset("cpu"), lambda: preset("cpu"), HybridConfig])
def test_round_trip_and_unknown_keys_are_named(make):
    cfg = make()
    cls = type(cfg)
    d = cfg.to_dict() if hasattr(cfg, "to_dict") else __import__("dataclasses").asdict(cfg)
    assert from_dict(cls, d) == cfg  # tuples come back as tuples, nested dataclasses as dataclasses
    nested = next((k for k, v in d.items() if isinstance(v, dict)), None)
    if nested:
        d[nested]["no_such_field"] = 1
        with pytest.raises(ConfigError, match=rf"{nested}\.no_such_field"):
            from_dict(cls, d)
    with pytest.raises(ConfigError, match="typo"):
        from_dict(cls, {"typo": 1})


def test_the_tracker_no_longer_drops_unknown_keys():
    d = preset("cpu").to_dict()
    d["env"]["rewards"]["pelvis_pos_weigth"] = 2.0  # a typo used to vanish silently
    with pytest.raises(ConfigError, match="env.rewards.pelvis_pos_weigth"):
        config_from_dict(d)
    assert isinstance(config_from_dict(preset("paper").to_dict()), TrackerConfig)


def test_presets_name_their_component_and_choices():
    with pytest.raises(ConfigError, match="unknown tracker preset 'gpu'; choose from paper, cpu, filter"):
        preset("gpu")
    with pytest.raises(ConfigError, match="unknown generator preset"):
        get_preset("gpu")
    assert GeneratorConfig.from_dict(get_preset("paper").to_dict()) == get_preset("paper")
