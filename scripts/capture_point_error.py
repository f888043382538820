"""How far the measured capture point is from the plan's, unpushed, over a gait of the envelope.

    python scripts/capture_point_error.py --step-length 0.08 [--step-lateral 0] [--yaw 0] [--ss-samples 4]
                                          [--formulation l1] [--steps 20] [--set KEY=VALUE ...]

The swing corrections (``sim.swing_trunk_correction``, ``sim.swing_leg_correction``) fade out while
this distance is between ``sim.swing_correction_gate`` and twice that: this prints what unpushed
walking gives, to set the gate above it. After each control tick it reads the controller's
measured CoM and velocity (world) and its plan's state at that tick, and prints the median, 90th,
99th percentile and largest distance [mm] after the first second (the start from rest), and the
largest in each two seconds.
"""

from __future__ import annotations

import argparse

import numpy as np

from walksim.app.envelope import EnvelopeGait, cell_scenario
from walksim.simulate import Observer, simulate


class CapturePointError(Observer):
    """Distances (m) between the measured and the planned capture point, with their times [s]."""

    def start(self, scenario, plant, controller) -> None:
        self.controller, self.times, self.errors = controller, [], []

    def tick(self, record) -> None:
        planned = self.controller.predicted_state(record.start)  # the estimate and the plan the tick started from
        if planned is None:
            return
        self.times.append(record.start)
        self.errors.append(self.controller.capture_point_error(planned))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--step-length", type=float, default=0.04)
    p.add_argument("--step-lateral", type=float, default=0.0)
    p.add_argument("--yaw", type=float, default=0.0, help="yaw per step [rad]")
    p.add_argument("--ss-samples", type=int, default=4)
    p.add_argument("--formulation", default="l1")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--set", action="append", default=[])
    a = p.parse_args()
    gait = EnvelopeGait(a.step_length, a.step_lateral, a.yaw, a.ss_samples)
    probe = CapturePointError()
    result = simulate(cell_scenario(gait, None, a.set, a.steps), a.formulation, observers=[probe], push=False)
    t, e = np.array(probe.times), np.array(probe.errors) * 1e3
    p50, p90, p99, top = np.percentile(e[t > 1.0], [50, 90, 99, 100])
    print(f"{gait.label} {a.formulation}: {result.outcome}; capture point off the plan's after 1 s: "
          f"median {p50:.1f} mm, 90 % {p90:.1f}, 99 % {p99:.1f}, largest {top:.1f}")
    for t0 in np.arange(0.0, t[-1], 2.0):
        window = (t >= t0) & (t < t0 + 2.0)
        print(f"  {t0:4.1f}-{t0 + 2.0:4.1f} s: largest {e[window].max():6.1f} mm")


if __name__ == "__main__":
    main()
