import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from textop.generator.train import Trainer, TrainError


def _losses_one_by_one(trainer):
    out = []
    while trainer.stage != "done":
        r = trainer.run(stop_after=1, progress=False)
        out.append((r.stage, r.step, r.last_losses["loss"]))
    return out


def test_resume_reproduces_the_next_loss(tiny_config, labelled_clips, tmp_path):
    a = Trainer(tiny_config, None, tmp_path / "a", motions=labelled_clips)
    full = _losses_one_by_one(a)
    assert [s for s, _, _ in full].count("vae") == 4
    b = Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips)
    b.run(stop_after=7, progress=False)  # 4 VAE + 3 LDM steps, then "killed"
    del b
    with pytest.raises(TrainError, match="--resume"):
        Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips)
    resumed = _losses_one_by_one(Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips, resume=True))
    assert resumed[0][:2] == ("ldm", 4)
    assert resumed == full[-len(resumed) :]  # bit-identical continuation
    assert (tmp_path / "b" / "model.pt").is_file()
    rows = [json.loads(line) for line in (tmp_path / "a" / "metrics.jsonl").read_text().splitlines()]
    assert any("val_rec" in r for r in rows) and any(r["stage"] == "ldm" for r in rows)


def test_vae_learns_real_motion(tiny_config, labelled_clips, tmp_path):
    c = tiny_config
    c.train.vae.steps, c.train.vae.teacher_steps, c.train.vae.lr = 80, 80, 2e-3
    c.train.batch_size = 16
    t = Trainer(c, None, tmp_path / "v", motions=labelled_clips)
    t.val_b, t.val_ds = t.train_b, t.train_ds  # fit: reconstruction of the training windows
    before = t.validate()["val_rec"]
    t.run(stop_after=80, progress=False)
    after = t.validate()["val_rec"]
    assert after < 0.6 * before, (before, after)


def test_geometric_loss_is_zero_on_identity():
    from textop.generator.config import LossWeights
    from textop.generator.losses import GeometricLoss

    geo = GeometricLoss(LossWeights())
    x = torch.zeros(2, 10, 69)
    x[..., 10] = 0.75
    x[..., 5:7] = 1.0
    terms = geo(x, x.clone(), 2)
    assert all(float(v) == 0.0 for v in terms.values())
    y = x.clone()
    y[:, 2:, 11] += 0.3  # bend a hip in the future frames
    terms = geo(y, x, 2)
    assert terms["dof"] > 0 and terms["body_trans"] > 0 and terms["contact"] > 0


def test_ddp_two_processes(tmp_path):
    """torchrun, gloo on CPU, 2 processes: trains, checkpoints and resumes (on small constructed clips: the DDP
    mechanics, not what is learnt)."""
    from helpers import synthetic_motion

    from textop.motion.motion import save_motion

    data = tmp_path / "data"
    for i in range(3):
        m = synthetic_motion(900, seed=i, turn=0.3, labels=[(0, 500, "walk"), (500, 800, "stand")])
        save_motion(m, data / f"walk_slice_{i}.npz")
    sets = ["train.batch_size=4", "data.stride=64", "vae.net.d_model=32", "vae.net.ff_dim=64", "vae.net.layers=3",
            "vae.latent_dim=8", "denoiser.net.d_model=32", "denoiser.net.ff_dim=64", "denoiser.net.layers=2",
            "train.vae.steps=2", "train.ldm.steps=2", "train.checkpoint_every=1"]  # fmt: skip
    with socket.socket() as sock:  # a free port: a fixed one is still held for a while after the last run
        sock.bind(("127.0.0.1", 0))
        port = str(sock.getsockname()[1])
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", port,
           "-m", "textop.cli.main", "gen", "train", "--data", str(data), "--out", str(tmp_path / "run"),
           "--threads", "1", "--steps", "3"] + [a for s in sets for a in ("--set", s)]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=env, cwd=Path(__file__).parents[2])
    assert r.returncode == 0, r.stderr[-3000:]
    ck = torch.load(tmp_path / "run" / "checkpoints" / "last.pt", weights_only=False)
    assert ck["stage"] == "ldm" and ck["step"] == 1 and len(ck["rng"]) == 2
    assert not torch.equal(ck["rng"][0]["gen"], ck["rng"][1]["gen"])  # ranks draw different samples
    r = subprocess.run(cmd[:-len(sets) * 2 - 2] + ["--resume"], capture_output=True, text=True, timeout=240,
                       env=env, cwd=Path(__file__).parents[2])  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    assert torch.load(tmp_path / "run" / "checkpoints" / "last.pt", weights_only=False)["stage"] == "done"


def test_resume_with_overrides(tiny_config, labelled_clips, tmp_path):
    Trainer(tiny_config, None, tmp_path / "r", motions=labelled_clips).run(stop_after=2, progress=False)
    t = Trainer(None, None, tmp_path / "r", motions=labelled_clips, resume=True, overrides=["train.ldm.steps=9"])
    assert t.config.train.ldm.steps == 9 and t.step == 2
    with pytest.raises(TrainError, match="not the model"):
        Trainer(None, None, tmp_path / "r", motions=labelled_clips, resume=True, overrides=["vae.latent_dim=4"])
    with pytest.raises(ValueError, match="unknown config key"):
        Trainer(None, None, tmp_path / "r", motions=labelled_clips, resume=True, overrides=["train.nope=1"])


def test_finished_run_can_train_longer(tiny_config, labelled_clips, tmp_path):
    Trainer(tiny_config, None, tmp_path / "f", motions=labelled_clips).run(progress=False)
    done = Trainer(None, None, tmp_path / "f", motions=labelled_clips, resume=True)
    assert done.stage == "done"
    more = Trainer(None, None, tmp_path / "f", motions=labelled_clips, resume=True, overrides=["train.ldm.steps=8"])
    assert (more.stage, more.step) == ("ldm", 6)
    r = more.run(progress=False)
    assert r.stage == "done" and (tmp_path / "f" / "model.pt").is_file()


def test_text_balance_weights_even_out_label_frequencies():
    """alpha 0 keeps uniform sampling; alpha 1 gives every text the same total weight; in between,
    a rare text gains share without removing the common one."""
    from textop.generator.batches import text_balance_weights

    idx = np.array([[1, 1]] * 90 + [[2, 2]] * 10)  # 90 windows of text 1, 10 of text 2
    share = lambda w: float(w[90:].sum())  # noqa: E731
    np.testing.assert_allclose(text_balance_weights(idx, 0.0), np.full(100, 0.01))
    assert share(text_balance_weights(idx, 1.0)) == pytest.approx(0.5)
    assert share(text_balance_weights(idx, 0.5)) == pytest.approx(0.25)  # between 0.1 (uniform) and 0.5
    mixed = text_balance_weights(np.array([[1, 2], [1, 1]]), 1.0)
    assert mixed[0] > mixed[1]  # a window that contains the rarer text is drawn more often


def test_canonical_side_left_side_primitives_get_no_loss(tiny_config, labelled_clips, tmp_path):
    """data.canonical_side: every window stays, a primitive with a kept left-side text gets its own
    prediction as target (no loss, no gradient); sideless and dropped (null) texts are learnt."""
    import dataclasses

    clips = [dataclasses.replace(m, labels=[(0, 500, "wave left hand"), (500, 800, "stand")]) for m in labelled_clips]
    tiny_config.data.canonical_side = True
    t = Trainer(tiny_config, None, tmp_path / "c", motions=clips)
    assert {"wave left hand", "wave right hand", "stand"} <= set(t.table.texts)
    t.run(stop_after=5, progress=False)  # the VAE stage and one LDM step
    assert t.stage == "ldm"
    torch.manual_seed(0)
    t.gen.manual_seed(3)
    windows, text, k, noise, rollout, learn = t._draw()[0]
    left = t.table.emb[t.table.index["wave left hand"]]
    is_left = (text == left).all(-1)
    assert is_left.any() and (~learn == is_left).all()
    t.objective.train()
    t.model.vae.eval()
    t.model.zero_grad(set_to_none=True)  # the training step's gradients
    loss, _ = t.objective(windows, text, k, noise, rollout, torch.zeros_like(learn))
    loss.backward()
    assert loss.item() == 0.0
    assert all(p.grad is None or not p.grad.any() for p in t.model.denoiser.parameters())
    loss, _ = t.objective(windows, text, k, noise, rollout, learn)
    assert loss.item() > 0.0


def test_ema_weights_are_saved_and_survive_a_resume(tiny_config, labelled_clips, tmp_path):
    """train.ema_decay: model.pt holds the averaged denoiser (not the last weights), and a run killed
    mid-stage and resumed saves the same average as one that was not."""
    tiny_config.train.ema_decay = 0.5
    Trainer(tiny_config, None, tmp_path / "a", motions=labelled_clips).run(progress=False)
    b = Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips)
    b.run(stop_after=7, progress=False)
    del b
    Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips, resume=True).run(progress=False)

    def denoiser(path):
        return {
            k: v for k, v in torch.load(path, weights_only=False)["state_dict"].items() if k.startswith("denoiser.")
        }

    saved, raw = (
        denoiser(tmp_path / "a" / "model.pt"),
        torch.load(tmp_path / "a" / "checkpoints" / "last.pt", weights_only=False)["model"],
    )
    assert any(not torch.equal(v, raw[k]) for k, v in saved.items())  # the average, not the last step
    resumed = denoiser(tmp_path / "b" / "model.pt")
    assert all(torch.equal(v, resumed[k]) for k, v in saved.items())
    from textop.generator.train import model_from_checkpoint  # `textop gen bundle --checkpoint`

    restored = model_from_checkpoint(tmp_path / "a" / "checkpoints" / "last.pt")
    assert all(torch.equal(v, restored.state_dict()[k]) for k, v in saved.items())  # the EMA, as model.pt
    assert restored.meta["stage"] == "done" and restored.meta["texts"]


def test_paraphrases_are_embedded_and_swapped_in(tiny_config, labelled_clips, tmp_path):
    """train.paraphrase: 'walk forward' gets an embedding and is drawn in place of 'walk'; texts without
    paraphrases never change; a resumed run whose checkpoint lacks them embeds them then."""
    from textop.text.paraphrase import paraphrases

    t = Trainer(tiny_config, None, tmp_path / "p", motions=labelled_clips)
    table = t.table
    assert set(paraphrases("walk")) <= set(table.texts)
    assert "walk" in t.labels and not set(paraphrases("walk")) & set(t.labels)  # the model's texts: its labels
    walk, gap = table.index["walk"], table.index[""]
    tidx = torch.tensor([[walk, gap]] * 5000)  # every one of the ~150 paraphrases is drawn
    g = torch.Generator().manual_seed(0)
    assert torch.equal(table.paraphrase(tidx, 0.0, g), tidx)
    out = table.paraphrase(tidx, 1.0, g)
    assert (out[:, 1] == gap).all()
    assert {table.texts[i] for i in out[:, 0].tolist()} == set(paraphrases("walk"))
    half = table.paraphrase(tidx, 0.5, g)[:, 0]
    assert 0.35 < (half != walk).float().mean() < 0.65

    from textop.generator.batches import TextTable

    bare = TextTable(["", "walk", "stand"], table.emb[[0, walk, table.index["stand"]]].numpy())
    grown = bare.extended(TextTable.wanted([t.train_ds], True), tiny_config.text_encoder)
    assert grown.texts[:3] == ["", "walk", "stand"] and "walk forward" in grown.index
    np.testing.assert_allclose(
        grown.emb[grown.index["walk forward"]], table.emb[table.index["walk forward"]], atol=1e-6
    )
    assert "walk forward" not in TextTable.wanted([t.train_ds], False)  # untrained texts are not listed


def test_styled_labels_are_also_trained_as_their_content_label(tiny_config, labelled_clips, tmp_path):
    """train.style_drop: 'bow sadly' is drawn as 'bow' (a known label then, though no clip is labelled so), but
    'walk sadly' stays itself where 'walk' has at least as much data of its own; unstyled texts never change."""
    import copy

    clips = copy.deepcopy(labelled_clips)
    clips[0].labels = [(0, 250, "walk sadly"), (250, 500, "walk"), (500, 800, "stand")]
    for m in clips[1:]:
        m.labels = [(0, 500, "walk"), (500, 800, "bow sadly")]
    tiny_config.train.style_drop = 0.5
    tiny_config.data.val_fraction = 0.0  # every clip's windows count
    t = Trainer(tiny_config, None, tmp_path / "s", motions=clips)
    table = t.table
    assert {"walk", "bow", "bow sadly", "stand"} <= set(t.labels)
    idx = table.index
    tidx = torch.tensor([[idx["bow sadly"], idx["walk sadly"], idx["stand"]]] * 2000)
    g = torch.Generator().manual_seed(0)
    assert torch.equal(table.drop_style(tidx, 0.0, g), tidx)
    out = table.drop_style(tidx, 1.0, g)
    assert (out[:, 0] == idx["bow"]).all() and torch.equal(out[:, 1:], tidx[:, 1:])
    assert 0.4 < (table.drop_style(tidx, 0.5, g)[:, 0] != idx["bow sadly"]).float().mean() < 0.6
    t.run(progress=False)  # and it trains


def test_init_continues_a_trained_model_in_its_ldm_stage(tiny_config, labelled_clips, tmp_path):
    """`textop gen train --init MODEL.pt`: a new run starting from the model's weights, at the LDM stage."""
    a = Trainer(tiny_config, None, tmp_path / "a", motions=labelled_clips)
    a.run(progress=False)
    b = Trainer(tiny_config, None, tmp_path / "b", motions=labelled_clips, init=tmp_path / "a" / "model.pt")
    assert b.stage == "ldm" and b.step == 0
    start = torch.load(tmp_path / "a" / "model.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(v, b.model.state_dict()[k]) for k, v in start.items())
    r = b.run(stop_after=2, progress=False)
    assert r.stage == "ldm" and r.step == 2
    c = Trainer(tiny_config, None, tmp_path / "c", motions=labelled_clips, init=tmp_path / "a" / "model.pt",
                init_stage="vae")  # fmt: skip
    assert c.stage == "vae" and c.step == 0  # the VAE is fine-tuned first, from the init weights
    assert all(torch.equal(v, c.model.state_dict()[k]) for k, v in start.items())
