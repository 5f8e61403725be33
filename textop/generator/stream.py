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

The stream's parts live by role: sampler (the model call), hold (the stationary hold), steering (guidance
onset, gesture temperature, course keeping, in-place pinning), seams, rest (the rest pose); their names stay
importable here.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from textop.generator.compose import compositions
from textop.generator.heading import course_rates, heading_bias, in_place_texts, straight_courses
from textop.generator.hold import HOLD_AFTER_S, STATIONARY_TEXTS, StationaryHold, crouches_or_stoops
from textop.generator.model import MotionGenerator
from textop.generator.rest import rest_history  # noqa: F401 (re-exported)
from textop.generator.sampler import Primitive, PrimitiveSampler, model_vocabulary, sample_future  # noqa: F401
from textop.generator.seams import blend_seam
from textop.generator.steering import GESTURE_TEMPERATURE, ONSET_BOOST, ONSET_S, Steering, pinned_in_place  # noqa: F401
from textop.generator.symmetry import latent_mirror
from textop.geometry import quat_to_euler, rotate_z
from textop.motion.default_pose import default_pose_motion  # noqa: F401 (re-exported: tests, notes)
from textop.motion.features import DPOS, DYAW, decode, mirror_features, motion_to_features
from textop.motion.mirror import canonical_side, mirror_text
from textop.motion.motion import Motion, MotionError
from textop.robot import DEFAULT_DOF_POS, joint_limits

_OURS = "ours"


class StreamingGenerator(StationaryHold, Steering, PrimitiveSampler):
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
        self.heading_bias, self.course_rates = straight_courses(self.heading_bias, self.course_rates)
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

    def acted_text(self, text: str) -> str:
        """The text the model is given for ``text``: the training text it was understood as (when it was, and
        ``understand`` is on), else ``text`` itself."""
        return (self.understood_as(text) if self.understand else None) or text

    def step(self, text: str) -> Primitive:
        t0 = time.perf_counter()
        holding = False
        stationary = bool(self.hold_after_s) and self.rep.name == _OURS and self.is_stationary(text)
        if stationary:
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
            if stationary and crouches_or_stoops(fut):
                # The model's stand crouches or stoops (after a backward or sideways walk, its pelvis went to 0.5-0.6 m
                # for 2 s, which the corpus's stand spans never do): hold from here instead.
                fut, holding, pinned = self._hold_features(), True, False
                self._still_frames = int(self.hold_after_s * 50.0)
                self._course = self._onset = None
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
