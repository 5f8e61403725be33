"""How the stream steers what the model samples for a held command: the guidance onset of a new gesture, the
gesture's noise temperature, the course a held command keeps, and the in-place texts' pinned path."""

from __future__ import annotations

import numpy as np

from textop.generator.heading import course_correction
from textop.geometry import rotate_z
from textop.motion.features import DPOS, DYAW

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


class Steering:
    """The StreamingGenerator's guidance onset and course keeping (a mixin: it reads the stream's command state)."""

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
