"""Runs drawn scenarios for the property test (tests/test_robustness.py), one JSON line each.

Reads a JSON list of jobs {"doc", "formulation", "limit_s"} on stdin; for each prints
{"status": "refused" | "ran" | "timeout" | "crash" | "nonfinite", ...}. A run is guarded by
``walksim.app.timeout.limit``; the test's subprocess timeout guards against a hang in C code.
"""

import json
import math
import sys
import traceback
from dataclasses import asdict


def _non_finite(obj, path=""):
    if isinstance(obj, float):
        return [path] if not math.isfinite(obj) else []
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in _non_finite(v, f"{path}.{k}")]
    if isinstance(obj, (list, tuple)):
        return [p for i, v in enumerate(obj) for p in _non_finite(v, f"{path}[{i}]")]
    return []


def main() -> None:
    from walksim.app.timeout import RunTimeout, limit
    from walksim.errors import ScenarioError
    from walksim.scenario import scenario_from_dict
    from walksim.simulate import simulate

    for i, job in enumerate(json.load(sys.stdin)):
        print(json.dumps({"start": i}), flush=True)
        out = {"job": i}
        try:
            scenario = scenario_from_dict(job["doc"], "<drawn>")
        except ScenarioError as exc:
            out |= {"status": "refused", "message": str(exc)}
        except Exception:
            out |= {"status": "crash", "where": "load", "traceback": traceback.format_exc()}
        else:
            try:
                with limit(job["limit_s"]):
                    result = simulate(scenario, job["formulation"])
                bad = _non_finite(asdict(result))
                out |= {"status": "nonfinite" if bad else "ran", "fields": bad[:5], "outcome": result.outcome,
                        "failures": result.mpc.failures, "wall_s": result.wall_time}
            except RunTimeout as exc:
                out |= {"status": "timeout", "message": str(exc)}
            except Exception:
                out |= {"status": "crash", "where": "run", "traceback": traceback.format_exc()}
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
