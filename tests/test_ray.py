"""The Ray backend on a real Ray: an instance started by the test (``ray.init(num_cpus=2)``) and a
two-node cluster on the loopback address (a head and a worker started with ``ray start``).
Skipped without the extra ``walksim[ray]``."""

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from walksim.resources import scenarios_dir
from walksim.app.check import run_check  # noqa: E402
from walksim.app.envelope import EnvelopeGait, run_envelope  # noqa: E402
from walksim.app.sweep import run_sweep  # noqa: E402

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel
PAPER = str(SCENARIOS / "paper.toml")
ROOT = Path(__file__).resolve().parents[1]


def _cells(cells):
    return [(c.formulation, c.direction_deg, c.phase, c.tried, c.impulse_max, c.impulse_survived_max, c.runs, c.status)
            for c in cells]


@pytest.mark.slow
def test_ray_gives_the_cells_rows_and_runs_of_the_local_backend():
    """On a Ray instance of 2 CPUs: every sweep cell tries the same impulses with the same
    outcomes and numbers as on the local backend (the ideal plant: runs of a few ms); check's
    rows and the envelope's cells are the same; a run past its limit is a 'timeout' cell."""
    sweep_args = (PAPER, ["fixed", "l1"], 3, [0.5], 0.1, 0.1)
    local = run_sweep(*sweep_args, jobs=2, progress=None)
    local_rows = run_check([PAPER], jobs=2)
    grid = [EnvelopeGait(0.04, 0.0, 0.2, 4), EnvelopeGait(0.08, 0.0, 0.0, 4)]
    envelope_args = (grid, ["fixed", "l1"])
    envelope_kw = dict(overrides=["plant='lipm'", "mpc.safety_zone=[-0.06, 0.06, -0.02, 0.06]"], n_steps=4, progress=None)
    local_envelope = run_envelope(*envelope_args, jobs=2, **envelope_kw)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_sweep(*sweep_args, progress=None, backend="ray")
        assert _cells(remote) == _cells(local)
        rows = run_check([PAPER], backend="ray")
        assert [(r.formulation, r.got, r.fall_time, r.detail) for r in rows] == \
               [(r.formulation, r.got, r.fall_time, r.detail) for r in local_rows]
        cells = run_envelope(*envelope_args, backend="ray", **envelope_kw)
        assert [(c.outcome, c.detail, c.touchdown_error_max) for c in cells] == \
               [(c.outcome, c.detail, c.touchdown_error_max) for c in local_envelope]
        late = run_sweep(PAPER, ["fixed"], 1, [0.5], 0.1, 0.1, progress=None, backend="ray", timeout=1e-3)
        local_late = run_sweep(PAPER, ["fixed"], 1, [0.5], 0.1, 0.1, progress=None, timeout=1e-3)
        assert late[0].status.startswith("timeout") and late[0].status == local_late[0].status
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_a_ray_instance_started_by_walksim_runs_its_workers_at_the_callers_priority():
    """Ray's own default is nice 15: its workers would then yield to every other process of a
    shared machine, which local workers (forked, at the caller's priority) do not."""
    from walksim.app.backend import opened, run_all

    with opened("ray", 1) as backend:
        assert run_all(backend, lambda _: os.nice(0), [0, 1]) == [os.nice(0)] * 2  # (a lambda travels by value)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_sweep_on_a_two_node_cluster_on_loopback_gives_the_local_cells(tmp_path):
    """`ray start --head` and `ray start --address` (one CPU each, both on 127.0.0.1), then
    `walksim sweep --backend ray --address HOST:PORT`: the same journal cells as a local sweep,
    (two CPUs, one per node, the cluster reports before the sweep)."""
    env = os.environ | {"PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
                        "RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S": "0"}  # stop at once when the test ends
    env.pop("RAY_ADDRESS", None)
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths must fit 107 characters
    port = _free_port()
    ray_bin = str(Path(sys.executable).parent / "ray")
    common = ["--block", "--num-cpus", "1", "--disable-usage-stats"]
    head = subprocess.Popen([ray_bin, "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
                             "--temp-dir", temp, "--include-dashboard=false", *common],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    nodes = [head]
    try:
        address = f"127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while subprocess.run([ray_bin, "status", "--address", address], env=env, capture_output=True).returncode:
            assert time.monotonic() < deadline and head.poll() is None, "the head did not start"
            time.sleep(1)
        nodes.append(subprocess.Popen([ray_bin, "start", "--address", address, "--node-ip-address", "127.0.0.1",
                                       *common], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        while "/2.0 CPU" not in subprocess.run([ray_bin, "status", "--address", address], env=env,
                                                  capture_output=True, text=True).stdout:
            assert time.monotonic() < deadline and nodes[1].poll() is None, "the worker node did not join"
            time.sleep(1)
        argv = [sys.executable, "-m", "walksim", "sweep", PAPER, "--formulations", "fixed,l1", "--directions", "2"]
        local = subprocess.run(argv + ["--jobs", "2", "--out", str(tmp_path / "local")], env=env, capture_output=True,
                               text=True)
        assert local.returncode == 0, local.stderr
        remote = subprocess.run(argv + ["--backend", "ray", "--address", address, "--out", str(tmp_path / "ray")],
                                env=env, capture_output=True, text=True)
        assert remote.returncode == 0, remote.stderr

        def cells(stem):
            rows = [json.loads(line) for line in Path(f"{tmp_path / stem}.cells.jsonl").read_text().splitlines()[1:]]
            return sorted(json.dumps(r, sort_keys=True) for r in rows)

        assert len(cells("ray")) == 4 and cells("ray") == cells("local")
    finally:
        for node in reversed(nodes):  # --block: stopping the command stops the node's processes
            node.terminate()
        for node in reversed(nodes):
            try:
                node.wait(timeout=60)
            except subprocess.TimeoutExpired:  # its own session: the group is this node's processes
                os.killpg(node.pid, signal.SIGKILL)
                node.wait()
