"""A controller of the user's own, through the public loop (scripts/custom_controller.py, shown in the README)."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "custom_controller.py"


def test_the_readme_controller_runs_in_the_loop():
    """The README's example controller (hold the first measured posture) runs on the MuJoCo plant
    through ``walksim.simulate`` and stands for 1 s (without the scenario's push, at 1.9 s: a push
    after the end of a run is refused)."""
    if not SCRIPT.is_file():
        pytest.skip("the repository's scripts/ are not here (the tests run against an installed package)")
    proc = subprocess.run([sys.executable, str(SCRIPT), "--duration", "1.0", "--no-push"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "formulation stand_still" in lines[0]
    assert lines[1].startswith("WALKED 1.00 s without a fall"), lines[1]
