"""Scripted pushes: a force in the world frame on a body, for a duration, from a start time.

The schedule belongs to the plant (the physics); the controller never sees it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Push:
    """A constant force applied to a body.

    Attributes:
        force_in_world: (3,) force [N] in the world frame.
        start: time the push begins [s].
        duration: how long it acts [s].
        body: name of the body it acts on (the CoM on the LIPM plant).
    """

    force_in_world: np.ndarray
    start: float
    duration: float
    body: str = "torso"

    @property
    def end(self) -> float:
        """Time the push ends [s]."""
        return self.start + self.duration

    @property
    def impulse(self) -> float:
        """Norm of the impulse [N s]."""
        return float(np.linalg.norm(self.force_in_world) * self.duration)

    def to_dict(self) -> dict:
        """JSON form: force [N], start [s], duration [s], body."""
        return {"force": self.force_in_world.tolist(), "start": self.start, "duration": self.duration, "body": self.body}

    def active(self, t: float) -> bool:
        """Whether the push acts at time t [s]."""
        return self.start <= t < self.end
