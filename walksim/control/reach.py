"""How far sideways the swing leg can put its sole down flat: the reach of the whole-body IK.

With the torso upright and both soles flat, the swing sole's sideways distance from the stance
sole is bounded by the ankle roll's range (the leg's abduction at the hip must be undone at the
ankle), and the swing hip is where the IK's CoM target puts the pelvis: the reach grows with the
CoM's offset from the stance ankle towards the swing side. ``LateralReach`` measures that bound
once per model with the controller's own IK, as a table over the CoM offset, so that the
footstep QP never plans a landing point that the leg cannot realise.

Frames: the stance sole's frame (x forward, y towards the swing side); metres.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from .ik import IkTargets, WholeBodyIK

# CoM offsets [m] from the stance ankle towards the swing side at which the reach is measured
# (a single support keeps the CoM within about 0.05 m of the stance ankle; outside the table the
# end values hold, which is conservative towards the swing side).
OFFSETS = np.linspace(-0.02, 0.08, 11)
_CACHE: dict[tuple, "LateralReach"] = {}
RESIDUAL = 1e-3  # [m]: an IK solution this close to its targets (and with flat soles) is reached
ORIENTATION = 0.02  # [rad]


@dataclass(frozen=True)
class LateralReach:
    """The largest sideways distance [m] between a flat swing sole on the floor and the flat
    stance sole, as a function of the CoM's offset [m] from the stance ankle towards the swing side
    (``OFFSETS``), both in the stance sole's frame, at the CoM height and forward CoM offset of
    the standing posture.

    Attributes:
        offsets: (n,) CoM offsets [m].
        separation: (n,) largest sideways distance between the soles [m] at each offset.
    """

    offsets: np.ndarray
    separation: np.ndarray

    def __call__(self, offset: float) -> float:
        """The largest sole separation [m] at this CoM offset [m] (clamped to the table)."""
        # np.interp's arithmetic on Python floats (its scalar call costs 2 us): the end values
        # outside the table, else slope (x - x_j) + f_j on the interval x_j <= x < x_j+1
        x = float(offset)
        xp, fp = self._table
        if x != x:
            return float(np.interp(x, self.offsets, self.separation))
        if x >= xp[-1]:
            return fp[-1]
        if x < xp[0]:
            return fp[0]
        j = bisect_right(xp, x) - 1
        value = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) * (x - xp[j]) + fp[j]
        if value != value:  # (numpy's own fallbacks from a NaN)
            return float(np.interp(x, self.offsets, self.separation))
        return value

    @cached_property
    def _table(self) -> tuple[list[float], list[float]]:
        """The offsets and separations as Python floats (ascending offsets)."""
        return self.offsets.tolist(), self.separation.tolist()

    @classmethod
    def measure(cls, model: pin.Model, q_reference: np.ndarray, com_height: float, start: float = 0.08,
                coarse: float = 0.004, fine: float = 0.001, stop: float = 0.30) -> "LateralReach":
        """Measure the table with a fresh IK of ``model`` (free-flyer root, soles ``l_sole`` and
        ``r_sole``, torso ``torso``) from ``q_reference`` (nq,): the right sole stands at the
        origin, the left one moves out from ``start`` [m] in steps of ``coarse`` [m] (each solve
        warm started from the last one reached) until the IK no longer meets its targets, then the
        last step is bisected to ``fine`` [m]."""
        data = model.createData()
        pin.framesForwardKinematics(model, data, q_reference)
        right = data.oMf[model.getFrameId("r_sole")].translation
        com_x = float(pin.centerOfMass(model, data, q_reference)[0] - right[0])  # forward CoM offset of the posture
        ik = WholeBodyIK(model, ["l_sole", "r_sole"], "torso", q_reference)
        flat = np.eye(3)

        def reach(q, offset, y):
            """The IK's solution from q if it meets flat soles at separation y, else None."""
            targets = IkTargets(np.array([com_x, offset, com_height]),
                                {"r_sole": pin.SE3(flat, np.zeros(3)), "l_sole": pin.SE3(flat, np.array([0.0, y, 0.0]))},
                                flat)
            for _ in range(5):  # the IK runs a few iterations per call: continue it to convergence
                result = ik.solve(q, targets)
                if result.converged:
                    break
                q = result.q
            ok = result.residual <= RESIDUAL and result.foot_orientation_error <= ORIENTATION
            return result.q if ok else None

        separation = []
        for offset in OFFSETS:
            q, lo = q_reference.copy(), None
            for y in np.arange(start, stop, coarse):
                q_next = reach(q, offset, y)
                if q_next is None:
                    break
                q, lo = q_next, y
            if lo is None:  # not even the start: the table says so
                separation.append(0.0)
                continue
            hi = lo + coarse
            while hi - lo > fine:
                mid = (lo + hi) / 2
                q_mid = reach(q, offset, mid)
                if q_mid is None:
                    hi = mid
                else:
                    q, lo = q_mid, mid
            separation.append(lo)
        return cls(OFFSETS.copy(), np.array(separation))


def lateral_reach(name: str, model: pin.Model, q_reference: np.ndarray, com_height: float) -> LateralReach:
    """``LateralReach.measure`` once per process for a model (by ``name``), posture and CoM height."""
    key = (name, round(float(com_height), 9), np.asarray(q_reference, dtype=float).tobytes())
    if key not in _CACHE:
        _CACHE[key] = LateralReach.measure(model, np.asarray(q_reference, dtype=float), com_height)
    return _CACHE[key]
