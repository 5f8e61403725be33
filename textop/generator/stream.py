"""Streaming sampler: 2 history frames + the current text -> the next 8 frames, forever.

State between steps: the last 2 generated feature frames (the next history) and the absolute root
pose (xy, yaw) of the next frame to generate, so global position integrates across primitives and
the text can change at any step without touching the history. Joint angles of the decoded motion
are clamped to the G1's hard limits (a safety net: the features themselves are left as generated).

Features are in the model's representation (``model.representation``, ours by default). For a
window-relative one (beyondmimic) the history is rebased to its own first frame, the future comes out
in that frame too, so the state is instead the world pose of the history's first frame and each
primitive is decoded together with its history; its joint angles come from IK, warm-started at the
previous primitive's last frame.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np
import torch

from textop.generator.compose import compositions
from textop.generator.diffusion import sample
from textop.generator.heading import course_correction, course_rates, heading_bias, in_place_texts
from textop.generator.model import MotionGenerator
from textop.generator.symmetry import feature_mirror, latent_mirror
from textop.geometry import quat_to_euler, rotate_z
from textop.motion.features import (
    CONTACTS,
    DDOF,
    DOF,
    DPOS,
    DYAW,
    HEIGHT,
    ROLL_PITCH,
    decode,
    mirror_features,
    motion_to_features,
)
from textop.motion.mirror import canonical_side, mirror_text
from textop.motion.motion import Motion, MotionError
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, joint_limits

_OURS = "ours"


@dataclass
class Primitive:
    features: np.ndarray  # (8, D) raw (denormalised) features of the model's representation: the next history
    motion: Motion  # the 8 frames, world frame
    ms: float  # wall time of this step (text lookup + sampling + decode)


def default_pose_motion(frames: int = 3, height: float | None = None) -> Motion:
    """The knees-bent standing pose held still, at the origin facing +x."""
    h = DEFAULT_ROOT_HEIGHT if height is None else height
    return Motion(
        fps=50.0,
        root_pos=np.tile([0.0, 0.0, h], (frames, 1)),
        root_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        dof_pos=np.tile(DEFAULT_DOF_POS, (frames, 1)),
        contacts=np.ones((frames, 2)),
        source="default_pose",
    )


class PrimitiveSampler:
    """What every streaming generator shares: the model, its text encoder, the guidance scale, seeded
    noise and the normalised model call (torch, or an ONNX session once a subclass opens one)."""

    def __init__(self, model: MotionGenerator, seed: int = 0, cfg_scale: float | None = None, text_encoder=None):
        self.model = model.eval()
        self.rep = model.representation
        cfg = model.config
        self.history_len, self.future_len = cfg.data.history, cfg.data.future
        self.cfg_scale = cfg.diffusion.cfg_scale if cfg_scale is None else float(cfg_scale)
        self.seed = seed
        if text_encoder is None:
            from textop.text import get_encoder

            text_encoder = get_encoder(cfg.text_encoder)
        if text_encoder.dim != cfg.denoiser.text_dim:
            raise ValueError(f"text encoder gives {text_encoder.dim}-d, model expects {cfg.denoiser.text_dim}-d")
        self.text_encoder = text_encoder
        self._sched = model.schedule
        self._noise_shape = (1, cfg.vae.latent_tokens, cfg.vae.latent_dim)
        self._session = None
        self.gen = torch.Generator().manual_seed(seed)

    @functools.cached_property
    def vocabulary(self):
        """The model's training texts, embedded once (textop.text.understand.Vocabulary); None if it lists none."""
        return model_vocabulary(self.model, self.text_encoder)

    def noises(self) -> torch.Tensor:
        return torch.randn((self._sched.steps, *self._noise_shape), generator=self.gen)

    @torch.inference_mode()
    def sample_features(self, history_raw: np.ndarray, text_emb: np.ndarray, noises: torch.Tensor,
                        mirror: float = 0.0, weights: np.ndarray | None = None,
                        scale: float | None = None) -> np.ndarray:  # fmt: skip
        """Normalised model call: raw history (H, D) + embedding (E,) -> raw future (F, D); ``mirror`` 1: averaged
        with its mirror image (see ``sample_future``); ``weights`` (m,): ``text_emb`` (m, E) is a composition;
        ``scale``: the guidance scale of this call (default ``cfg_scale``)."""
        m = self.model
        scale = self.cfg_scale if scale is None else float(scale)
        hist = m.normalize(torch.from_numpy(history_raw)[None])
        text = text_emb if weights is not None else text_emb[None]
        if self._session is not None:
            fut = self._session.run(hist.numpy(), text, noises.numpy(), scale, mirror, weights)
            return m.denormalize(torch.from_numpy(fut))[0].numpy()
        w = None if weights is None else torch.from_numpy(np.asarray(weights, dtype=np.float32))
        fut = sample_future(m, hist, torch.from_numpy(text), noises, scale, mirror, w)
        return m.denormalize(fut)[0].numpy()


def model_vocabulary(model, text_encoder=None, threshold: float | None = None):
    """The model's training texts and their known phrasings (textop.text.paraphrase) as a
    textop.text.understand.Vocabulary (what a command is understood as); None for a model that lists no texts
    (untrained, or saved before models kept their texts)."""
    from textop.text import get_encoder
    from textop.text.paraphrase import UNSUPPORTED, paraphrases
    from textop.text.understand import DEFAULT_THRESHOLD, Vocabulary

    texts = model.meta.get("texts") or []
    if not texts:
        return None
    encoder = text_encoder or get_encoder(model.config.text_encoder)
    aliases = {p: t for t in texts for p in paraphrases(t)}
    return Vocabulary(encoder, texts, DEFAULT_THRESHOLD if threshold is None else threshold, aliases, UNSUPPORTED)


HOLD_AFTER_S = 2.0  # a stationary command samples the model this long, then holds (see StreamingGenerator)
# A new gesture (a command done in place other than a stand, textop.generator.heading.in_place_texts: "bow", "wave
# right hand") is sampled at ONSET_BOOST times the guidance scale, easing back to it over ONSET_S. The data of a
# gesture stand before and after it, so from a standing history the model is slow to begin it at the plain scale.
# Measured in the generator card ("Guidance onset"): bows leaning 30 deg within 4 s, seeds 100-117, 7 -> 16 of 18.
ONSET_BOOST, ONSET_S = 3.0, 2.0
# A gesture's noise is drawn at this temperature (its diffusion noises scaled by it). A gesture text has a clip or
# two of data, and at full temperature a sample drifts into its neighbours' motions (a plain bow into the shallow
# styled ones); a cooler draw stays near the text's own. Card, "Gesture temperature": bows, seeds 136-199, 56 -> 63
# of 64.
GESTURE_TEMPERATURE = 0.6
STATIONARY_TEXTS = frozenset({"stand", "stand still", "stand there", "stay still", "stop", "idle", "stay put",
                              "hold still", "don't move", "do not move", "freeze", "wait", "halt"})  # fmt: skip


class StreamingGenerator(PrimitiveSampler):
    """``reset(motion or None)`` then ``step(text) -> Primitive``; ``backend`` 'torch' or 'onnx'."""

    def __init__(self, model: MotionGenerator, seed: int = 0, cfg_scale: float | None = None,
                 backend: str = "torch", text_encoder=None, onnx_path=None, threads: int | None = None,
                 seam_frames: int = 4, start: str = "default", hold_after_s: float | None = HOLD_AFTER_S,
                 understand: bool = True, symmetric: bool = False, heading_calibration: bool = True,
                 onset_boost: float | None = None, gesture_temperature: float | None = None):  # fmt: skip
        """``hold_after_s``: once a stationary command ("stand", "stop", "stay still"...) has run this long, the
        stream eases into the model's still standing pose and holds it instead of sampling (None: never).
        ``understand``: generate each text as the training text it was understood as (textop.text.understand),
        when it was understood; False: embed the text as typed. ``symmetric``: sample a text that names no side
        mirror-symmetrically (textop.generator.symmetry; the model needs a latent mirror). ``heading_calibration``:
        take the model's fitted per-text heading offsets off what it samples, steer a held command back onto its
        course, and hold the texts its data do in place where they began (textop.generator.heading), if it has
        them. ``onset_boost``: the guidance a new gesture starts at, as a multiple of ``cfg_scale`` (1: none; None:
        ``ONSET_BOOST``). ``gesture_temperature``: the scale of a gesture's diffusion noise (1: none; None:
        ``GESTURE_TEMPERATURE``)."""
        super().__init__(model, seed, cfg_scale, text_encoder)
        onset_boost = ONSET_BOOST if onset_boost is None else onset_boost
        if not np.isfinite(onset_boost) or onset_boost < 1.0:
            raise ValueError(f"onset_boost must be a finite number >= 1, got {onset_boost}")
        self.onset_boost = float(onset_boost)
        temperature = GESTURE_TEMPERATURE if gesture_temperature is None else gesture_temperature
        if not np.isfinite(temperature) or temperature <= 0.0:
            raise ValueError(f"gesture_temperature must be a finite number > 0, got {temperature}")
        self.gesture_temperature = float(temperature)
        if symmetric and latent_mirror(model) is None:
            raise ValueError("symmetric sampling needs a model with a latent mirror (textop gen bundle fits one)")
        self.hold_after_s = hold_after_s
        self.understand = understand
        self.symmetric = symmetric
        calibrated = heading_calibration and model.representation.name == _OURS
        self.heading_bias = heading_bias(model, self.cfg_scale) if calibrated else {}
        in_place = in_place_texts(model) if model.representation.name == _OURS else frozenset()
        self.in_place = in_place if calibrated else frozenset()
        self.course_rates = course_rates(model) if calibrated else {}
        self.compositions = compositions(model) if model.representation.name == _OURS else {}
        self.gestures = in_place - STATIONARY_TEXTS
        self._known: dict[str, str | None] = {}
        self._still_frames = self._hold_k = 0
        if start not in ("default", "rest"):
            raise ValueError(f"start must be 'default' or 'rest', got {start!r}")
        self.backend = backend
        self.seam_frames = seam_frames
        self.start = start
        self._limits = joint_limits()
        if backend == "onnx":
            from textop.generator.export import OnnxSampler

            self._session = OnnxSampler(model, onnx_path, threads=threads, mirror=self.symmetric)
            for parts in {len(p) for p in self.compositions.values()}:  # opened now, not mid-stream
                self._session.composed(parts)
        elif backend != "torch":
            raise ValueError(f"backend must be 'torch' or 'onnx', got {backend!r}")
        self.reset()

    # ---------------------------------------------------------------- state
    def reset(self, initial: Motion | None = None, seed: int | None = None) -> None:
        """Start from the last frames of ``initial`` (>= history + 1 frames) or, without one, from the G1
        default pose, where the runtime starts the robot; with ``start="rest"`` from the model's rest pose
        instead (a real standing moment of its training data, if it has one). Measured on an earlier
        candidate: its rest pose, a still moment of a LAFAN1 take, sets a slow style (3 s of "walk" 0.7 m
        against 1.5 m from the default pose)."""
        self.frame = 0
        self._still_frames = self._hold_k = 0
        self._course = None  # (canonical text, mirrored) whose course is held, from the heading it began at
        self._course_start, self._course_frames = 0.0, 0
        self._onset, self._onset_frames = None, 0  # the command the guidance onset counts from, and its frames
        self.gen = torch.Generator().manual_seed(self.seed if seed is None else seed)
        rest = self.model.meta.get("rest_history") if initial is None and self.start == "rest" else None
        self.dof_guess = DEFAULT_DOF_POS.copy()  # IK warm start (representations without joint angles)
        h = self.history_len
        if rest is not None:
            self.history = np.asarray(rest, dtype=np.float32)[-h:]
            if self.rep.name == _OURS:
                self.next_pos = np.array([0.0, 0.0, float(self.history[-1, 10])])
            else:
                self.history = self.rep.rebase(self.history).astype(np.float32)
                self.next_pos = np.array([0.0, 0.0, float(self.rep.root_height(self.history)[-1])])
            self.next_yaw = 0.0
            return
        m = default_pose_motion(h + 1) if initial is None else initial
        if m.num_frames < h + 1:
            raise MotionError(f"initial motion needs >= {h + 1} frames, got {m.num_frames}")
        if abs(m.fps - 50.0) > 1e-6:
            raise MotionError(f"initial motion must be 50 Hz, got {m.fps}")
        tail = m.slice(m.num_frames - h - 1, m.num_frames)
        if self.rep.name == _OURS:
            feats, _ = motion_to_features(tail)
        else:
            feats = self.rep.rebase(self.rep.encode(tail))
        self.history = feats[-h:].astype(np.float32)
        self.next_pos = m.root_pos[-1].copy()
        self.next_yaw = float(quat_to_euler(m.root_quat[-1])[2])
        self.dof_guess = m.dof_pos[-1].copy()
        if self.rep.window_relative:  # the state is the pose of the history's first frame
            self.next_pos = m.root_pos[-h - 1].copy()
            self.next_yaw = float(quat_to_euler(m.root_quat[-h - 1])[2])

    def understood_as(self, text: str) -> str | None:
        """The training text ``text`` was understood as, or None (not understood, or no vocabulary)."""
        if text not in self._known:
            u = self.vocabulary.understand(text) if self.vocabulary is not None and text.strip() else None
            self._known[text] = u.known if u is not None and u.understood else None
        return self._known[text]

    def is_stationary(self, text: str) -> bool:
        """Whether ``text`` asks the robot to stay where it is (its nearest training text is a stand)."""
        return text.strip().lower() in STATIONARY_TEXTS or self.understood_as(text) in STATIONARY_TEXTS

    def acted_text(self, text: str) -> str:
        """The text the model is given for ``text``: the training text it was understood as (when it was, and
        ``understand`` is on), else ``text`` itself."""
        return (self.understood_as(text) if self.understand else None) or text

    def step(self, text: str) -> Primitive:
        t0 = time.perf_counter()
        holding = False
        if self.hold_after_s and self.rep.name == _OURS and self.is_stationary(text):
            holding = self._still_frames >= self.hold_after_s * 50.0
            self._still_frames += self.future_len
        else:
            self._still_frames = 0
        pinned = False
        if holding:
            fut = self._hold_features()
            self._course = self._onset = None
        else:
            self._hold_k = 0
            model_text, flip = self.acted_text(text), False
            if self.model.config.data.canonical_side and self.rep.name == _OURS:
                model_text, flip = canonical_side(model_text)  # a left-side text: sample its mirror, mirror back
            parts = self.compositions.get(model_text)
            if parts:
                emb, weights = self.text_encoder.encode([p for p, _ in parts]), np.array([w for _, w in parts])
            else:
                emb, weights = self.text_encoder.encode([model_text])[0], None
            hist = mirror_features(self.history) if flip else self.history
            sideless = self.symmetric and mirror_text(model_text) == model_text
            canon, mirrored = canonical_side(model_text)
            gesture = canon in self.gestures
            scale = self._guidance((model_text, flip), boosted=gesture)
            noises = self.noises() * (self.gesture_temperature if gesture else 1.0)
            fut = self.sample_features(hist, emb, noises, float(sideless), weights, scale).astype(np.float64)
            if not sideless:  # (symmetric sampling already turns a sideless text both ways alike)
                fut[:, DYAW] -= self.heading_bias.get(model_text, 0.0)
            if flip:
                fut = mirror_features(fut)
            if self.course_rates:
                fut[:, DYAW] -= self._course_correction(canon, mirrored != flip)
            pinned = canon in self.in_place
        if self.rep.name == _OURS:
            if not holding:
                fut = blend_seam(self.history, fut, self.seam_frames)
            path = pinned_in_place(fut, self.next_yaw) if pinned else fut  # the model's history keeps its steps
            pos, quat, dof, contacts = decode(path, self.next_pos, np.asarray(self.next_yaw))
            dof = np.clip(dof, self._limits[:, 0], self._limits[:, 1])
            last_yaw = self.next_yaw + float(path[:-1, DYAW].sum())
            self.next_pos = pos[-1] + rotate_z(np.asarray(last_yaw), path[-1, DPOS])
            self.next_pos[2] = pos[-1, 2]
            self.next_yaw = last_yaw + float(path[-1, DYAW][0])
            self.history = fut[-self.history_len :].astype(np.float32)
        else:
            pos, quat, dof, contacts = self._decode_other(fut)
        labels = [(0, len(pos), text.strip())] if text.strip() else []
        contacts = None if contacts is None else (contacts > 0.5).astype(np.float64)
        motion = Motion(50.0, pos, quat, dof, contacts, labels=labels, source="textop.generator")
        self.frame += len(pos)
        return Primitive(fut, motion, (time.perf_counter() - t0) * 1e3)

    def _guidance(self, command: tuple[str, bool], boosted: bool) -> float:
        """The guidance scale of the next primitive of ``command`` (model text, mirrored): if ``boosted``,
        ``onset_boost`` times ``cfg_scale`` when it begins, easing linearly back to ``cfg_scale`` over ``ONSET_S``."""
        if command != self._onset:
            self._onset, self._onset_frames = command, 0
        ease = max(0.0, 1.0 - self._onset_frames / (ONSET_S * 50.0)) if boosted else 0.0
        self._onset_frames += self.future_len
        return self.cfg_scale * (1.0 + (self.onset_boost - 1.0) * ease)

    def _course_correction(self, canon: str, mirrored: bool) -> float:
        """Per-frame yaw to take off the next primitive so that a held command keeps its course: the heading it
        began at, turning at its data's rate (that of ``canon``, mirrored for a left-side text); 0 for a text
        without a rate."""
        if canon not in self.course_rates:
            self._course = None
            return 0.0
        if self._course != (canon, mirrored):
            self._course, self._course_start, self._course_frames = (canon, mirrored), self.next_yaw, 0
        rate = self.course_rates[canon] * (-1.0 if mirrored else 1.0)
        target = self._course_start + rate * self._course_frames
        self._course_frames += self.future_len
        return course_correction(self.next_yaw - target)

    def _hold_features(self) -> np.ndarray:
        """The next frames of a hold: from the last frame, ease (smoothstep over 1 s) into the standing pose of
        ``_hold_target``, with no root motion at all."""
        last = self.history[-1].astype(np.float64)
        target = self._hold_target(last)
        n = self.future_len
        if self._hold_k == 0:
            self._hold_from = last.copy()
        start = self._hold_from
        s = np.clip((self._hold_k + np.arange(1, n + 2)) / 50.0, 0.0, 1.0)  # 1 s of easing
        w = s * s * (3 - 2 * s)
        self._hold_k += n
        out = np.repeat(start[None], n + 1, axis=0)
        for sl in (ROLL_PITCH, HEIGHT, DOF):
            out[:, sl] = (1 - w[:, None]) * start[sl] + w[:, None] * target[sl]
        out[:, DYAW], out[:, DPOS], out[:, CONTACTS] = 0.0, 0.0, 1.0
        out[:-1, DDOF] = np.diff(out[:, DOF], axis=0)
        return out[:-1]

    @staticmethod
    def _hold_target(last: np.ndarray) -> np.ndarray:
        """The feature frame a hold eases into: the G1 default pose, where the runtime starts the robot. Measured
        (bundled model, seed 0, "stand:5, walk:3"): a walk after a hold in the default pose covers 1.66 m, after a
        hold in the model's rest pose (a still moment of its data) 0.32 m."""
        feats, _ = motion_to_features(default_pose_motion(2))
        return feats[-1].astype(np.float64)

    def _decode_other(self, fut):
        """Decode a primitive of a baseline representation and advance the state (see the module doc)."""
        rep, h = self.rep, self.history_len
        if rep.window_relative:
            full = np.concatenate([self.history.astype(np.float64), fut])
            d = rep.decode_arrays(full, self.next_pos, np.asarray(self.next_yaw), dof_guess=self.dof_guess)
            pos, quat, dof = d.root_pos[h:], d.root_quat[h:], d.dof_pos[h:]
            contacts = None if d.contacts is None else d.contacts[h:]
            self.next_pos = pos[-h].copy()
            self.next_yaw = float(quat_to_euler(quat[-h])[2])
            self.history = rep.rebase(fut[-h:]).astype(np.float32)
        else:
            d = rep.decode_arrays(fut, self.next_pos, np.asarray(self.next_yaw), dof_guess=self.dof_guess)
            pos, quat, dof, contacts = d.root_pos, d.root_quat, d.dof_pos, d.contacts
            self.next_pos, self.next_yaw = rep.next_pose(fut, d, self.next_yaw)
            self.history = fut[-h:].astype(np.float32)
        dof = np.clip(dof, self._limits[:, 0], self._limits[:, 1])
        self.dof_guess = dof[-1].copy()
        return pos, quat, dof, None if contacts is None else np.asarray(contacts)


def pinned_in_place(fut: np.ndarray, yaw0: float) -> np.ndarray:
    """``fut`` with its planar steps evened out so that the primitive ends where it starts (world frame, starting at
    heading ``yaw0``) and its heading held: the path of an in-place text, which keeps the sway within the primitive
    but not its drift. (The model's own stand turned 5-10 deg in its first second, and a walking controller took
    steps to follow that.)"""
    world = rotate_z(np.full(len(fut), yaw0), fut[:, DPOS])
    world[:, :2] -= world[:, :2].mean(axis=0)
    out = fut.copy()
    out[:, DPOS] = rotate_z(np.full(len(fut), -yaw0), world)
    out[:, DYAW] = 0.0
    return out


def blend_seam(history: np.ndarray, fut: np.ndarray, frames: int) -> np.ndarray:
    """Joint angles of a new primitive, shifted so that its first frame is where the history's last frame
    and joint velocity put it (q + dq), the shift fading out linearly over ``frames`` frames; dq is kept
    consistent. The decoder's small offset at every primitive start is otherwise a jerk spike every
    8 frames."""
    if frames <= 0:
        return fut
    offset = history[-1, DOF] + history[-1, DDOF] - fut[0, DOF]
    w = np.clip(1.0 - np.arange(len(fut) + 1) / frames, 0.0, 1.0)
    out = fut.copy()
    out[:, DOF] += w[:-1, None] * offset
    out[:, DDOF] += (w[1:] - w[:-1])[:, None] * offset
    return out


def sample_future(model: MotionGenerator, hist_n, text, noises, cfg_scale: float, mirror=None, weights=None):
    """Torch path: K-step CFG sampling of z0 then VAE decode; all tensors normalised, batch 1. ``mirror``, a
    weight of 0 or 1 (a tensor in the ONNX graph), averages the denoiser's and the decoder's predictions with
    their mirror images (textop.generator.symmetry); it needs the model's latent mirror and is ignored without.
    ``weights`` (m,): ``text`` (m, T) is a composition of m texts (textop.generator.compose)."""
    den, vae = model.denoiser, model.vae
    text = text.to(hist_n.dtype)
    null = torch.zeros_like(text if weights is None else text[:1])  # a composition has one null row
    b = hist_n.shape[0]
    lm = None if mirror is None or (isinstance(mirror, (int, float)) and mirror == 0) else latent_mirror(model)
    if lm is None:

        def pred(z, k, txt):
            n = z.shape[0]
            h = hist_n if n == b else hist_n.expand(n, -1, -1)
            return den(z, torch.full((n,), k, dtype=torch.long), h, txt)

        z0 = sample(model.schedule, pred, noises.shape[1:], text, null, cfg_scale, noises=noises, weights=weights)
        return vae.decode(hist_n, z0 * vae.latent_std)

    fa, fb = feature_mirror(model)
    hist_m = hist_n @ fa + fb
    mat = torch.from_numpy(lm.matrix).float()
    center = torch.from_numpy(lm.center).float()
    sqrt_abar = model.schedule.alpha_bars.sqrt().float()
    w = torch.as_tensor(mirror, dtype=hist_n.dtype) * 0.5

    def reflect(z, scale):  # z_k = s z0 + noise: the centre scales with z0, the noise maps to noise
        flat = z.reshape(z.shape[0], -1)
        return ((flat - scale * center) @ mat + scale * center).reshape(z.shape)

    def pred(z, k, txt):
        n = z.shape[0]
        h = torch.cat([hist_n.expand(n, -1, -1), hist_m.expand(n, -1, -1)])
        out = den(torch.cat([z, reflect(z, sqrt_abar[k - 1])]), torch.full((2 * n,), k, dtype=torch.long), h,
                  torch.cat([txt, txt]))  # fmt: skip
        own, other = out[:n], reflect(out[n:], 1.0)
        return own + w * (other - own)

    z0 = sample(model.schedule, pred, noises.shape[1:], text, null, cfg_scale, noises=noises, weights=weights)
    own = vae.decode(hist_n, z0 * vae.latent_std)
    other = vae.decode(hist_m, reflect(z0, 1.0) * vae.latent_std) @ fa + fb
    return own + w * (other - own)


def rest_history(dataset, text: str = "stand", history: int = 2, context: int = 25) -> list | None:
    """Raw feature frames of the stillest moment of the ``text`` spans of a PrimitiveDataset (None if none);
    rebased to their first frame for window-relative representations.

    Stillest = least feature change (per-dimension std units) over +-``context`` frames, so the stream
    starts from someone standing, not from a pause inside a walk; spans that open a clip are used only if
    there are no others (the calibration T-pose at the start of mocap takes is still too, with arms out)."""
    rep = getattr(dataset, "representation", None)
    feats_all = [f for f, labels in zip(dataset.clip_features, dataset.clip_labels, strict=True) if labels]
    scale = np.concatenate(feats_all).std(0) + 1e-6 if feats_all else None
    best: dict[bool, tuple[float, np.ndarray]] = {}
    for feats, labels in zip(dataset.clip_features, dataset.clip_labels, strict=True):
        for s, e, t in labels:
            if t != text or e - s <= history + 2:
                continue
            c = max(1, min(context, (e - s - history) // 2))
            change = np.abs(np.diff(feats[s:e], axis=0) / scale).mean(1)
            energy = np.convolve(change, np.ones(2 * c) / (2 * c), mode="valid")
            i = int(np.argmin(energy))
            at_start = s == 0
            if at_start not in best or energy[i] < best[at_start][0]:
                mid = min(s + i + c, e - history)
                best[at_start] = (float(energy[i]), feats[mid : mid + history])
    if not best:
        return None
    frames = best.get(False, best.get(True))[1]
    if rep is not None and rep.window_relative:
        frames = rep.rebase(frames)
    return frames.tolist()
