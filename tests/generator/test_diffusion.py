import math

import pytest
import torch

from textop.generator.config import DiffusionConfig
from textop.generator.diffusion import Schedule, guided, q_sample, sample, step, step_eps_form

torch.set_num_threads(1)


def closed_form_alpha_bar(t, s=0.008):
    f = lambda u: math.cos((u + s) / (1 + s) * math.pi / 2) ** 2  # noqa: E731
    return f(t) / f(0)


def test_cosine_betas_match_closed_form():
    sch = Schedule.from_config(DiffusionConfig(steps=5))
    assert sch.steps == 5
    for k in range(1, 5):  # the last one is clipped
        expect = 1 - closed_form_alpha_bar(k / 5) / closed_form_alpha_bar((k - 1) / 5)
        assert sch.betas[k - 1].item() == pytest.approx(expect, rel=1e-9)
    assert sch.betas[-1].item() == pytest.approx(0.999)
    assert torch.all(sch.betas[1:] > sch.betas[:-1])
    # sigma^2 = beta (paper), no noise on the last step
    assert sch.sigmas[0].item() == 0.0
    torch.testing.assert_close(sch.sigmas[1:] ** 2, sch.betas[1:])
    post = Schedule.from_config(DiffusionConfig(steps=5, variance="posterior"))
    abar = post.alpha_bars
    expect = post.betas[2] * (1 - abar[1]) / (1 - abar[2])
    assert post.sigmas[2].item() ** 2 == pytest.approx(expect.item())


def test_q_sample_closed_form_and_statistics():
    sch = Schedule.from_config(DiffusionConfig(steps=5))
    z0 = torch.full((20000, 4), 0.7, dtype=torch.float64)
    k = torch.full((20000,), 2)
    noise = torch.randn(20000, 4, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    zk = q_sample(sch, z0, k, noise)
    abar = closed_form_alpha_bar(2 / 5)
    torch.testing.assert_close(zk, math.sqrt(abar) * z0 + math.sqrt(1 - abar) * noise)
    assert zk.mean().item() == pytest.approx(math.sqrt(abar) * 0.7, abs=0.01)
    assert zk.var().item() == pytest.approx(1 - abar, rel=0.03)
    with pytest.raises(ValueError):
        q_sample(sch, z0[:1], torch.tensor([0]), noise[:1])


def test_step_equals_paper_eps_form():
    sch = Schedule.from_config(DiffusionConfig(steps=5))
    g = torch.Generator().manual_seed(1)
    zk, z0, noise = (torch.randn(8, 16, generator=g, dtype=torch.float64) for _ in range(3))
    c = sch.coefficients(torch.float64)
    for k in range(1, 5):  # k=5 has alpha ~ 1e-3: the eps form is ill-conditioned there
        torch.testing.assert_close(step(sch, zk, k, z0, noise, c), step_eps_form(sch, zk, k, z0, noise))


def test_perfect_predictor_recovers_z0():
    sch = Schedule.from_config(DiffusionConfig(steps=5, variance="beta"))
    z0 = torch.randn(3, 1, 8, generator=torch.Generator().manual_seed(2))
    out = sample(sch, lambda z, k, t: z0.repeat(z.shape[0] // 3, 1, 1), (3, 1, 8), torch.zeros(3, 4), torch.zeros(3, 4),
                 scale=5.0, generator=torch.Generator().manual_seed(3))  # fmt: skip
    torch.testing.assert_close(out, z0, atol=1e-5, rtol=0)


def _counting_pred(calls: list):
    """A denoiser stand-in, z / 2 + the text's first value, that records each call's batch size."""

    def pred(z, k, text):
        calls.append(z.shape[0])
        return z * 0.5 + text[:, :1]

    return pred


def test_cfg_formula_and_seeding():
    calls = []
    pred = _counting_pred(calls)
    z = torch.randn(2, 3)
    cond, null = torch.ones(2, 4) * 2, torch.zeros(2, 4)
    out = guided(pred, z, 3, cond, null, 5.0)
    torch.testing.assert_close(out, (z * 0.5) + 5.0 * 2)
    assert calls == [4]  # cond and null in ONE batch
    torch.testing.assert_close(guided(pred, z, 3, cond, null, 1.0), z * 0.5 + 2)
    sch = Schedule.from_config(DiffusionConfig())
    a = sample(sch, pred, (2, 3), cond, null, generator=torch.Generator().manual_seed(7))
    b = sample(sch, pred, (2, 3), cond, null, generator=torch.Generator().manual_seed(7))
    c = sample(sch, pred, (2, 3), cond, null, generator=torch.Generator().manual_seed(8))
    torch.testing.assert_close(a, b)
    assert not torch.allclose(a, c)


def test_composed_guidance_sums_the_parts_directions_in_one_call():
    calls = []
    z = torch.randn(1, 3)
    cond, null = torch.tensor([[2.0] * 4, [6.0] * 4]), torch.zeros(1, 4)
    out = guided(_counting_pred(calls), z, 3, cond, null, 5.0, torch.tensor([0.75, 0.25]))
    torch.testing.assert_close(out, z * 0.5 + 5.0 * (0.75 * 2 + 0.25 * 6))
    assert calls == [3]  # both parts and the null condition in ONE batch


def test_bad_schedule():
    with pytest.raises(ValueError):
        Schedule.from_config(DiffusionConfig(schedule="quadratic"))
    with pytest.raises(ValueError):
        Schedule.from_config(DiffusionConfig(steps=0))
