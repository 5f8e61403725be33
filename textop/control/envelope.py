"""A controller's measured walking speeds by direction: part of its contract (recorded in its export's metadata),
read by the runtime's speed governor (textop.runtime.governor) to pace the reference to what the robot can walk."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedEnvelope:
    """Measured top speeds (m/s) a controller walks at, by direction relative to its heading."""

    forward: float
    backward: float
    sideways: float

    def __post_init__(self):
        if not min(self.forward, self.backward, self.sideways) > 0:
            raise ValueError(f"envelope speeds must be > 0 m/s, got {self}")

    def limit(self, direction: float) -> float:
        """Top speed along ``direction`` (rad from the heading, + = left): the ellipse through the three."""
        c, s = np.cos(direction), np.sin(direction)
        ahead = self.forward if c >= 0 else self.backward
        return float(1.0 / np.hypot(c / ahead, s / self.sideways))

    def csv(self) -> str:
        return f"{self.forward:g},{self.backward:g},{self.sideways:g}"

    @classmethod
    def from_csv(cls, text: str) -> SpeedEnvelope:
        return cls(*(float(v) for v in text.split(",")))
