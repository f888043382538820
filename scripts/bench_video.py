"""What a video costs: CPU and wall time per simulated second of the simulation alone, and of
rendering and encoding a video of it (medians of alternated runs).

    PYTHONPATH=. python scripts/bench_video.py [SCENARIO] [--duration 2.0] [--size 640x480] [--repeats 3]

CPU time is this process's (llvmpipe's render threads included) plus ffmpeg's (a child).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from statistics import median

from walksim.app.video import Canvas, VideoRecorder, parse_size, write_video
from walksim.scenario import load_scenario
from walksim.simulate import simulate


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("scenario", nargs="?", default="scenarios/push_lateral.toml")
    p.add_argument("--formulation", default="l1")
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--size", default="640x480")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    size = parse_size(args.size)
    scenario = load_scenario(args.scenario, [f"duration={args.duration}"])
    simulate(scenario, args.formulation)  # warm-up: kernels loaded
    t0, c0 = time.perf_counter(), _cpu()
    canvas = Canvas(*size)
    rows = {"simulation": [], "simulation with recorder": [], "render + encode": []}
    first_frame = None
    out = os.path.join(tempfile.mkdtemp(), "bench.mp4")
    for _ in range(args.repeats):
        t, c = time.perf_counter(), _cpu()
        result = simulate(scenario, args.formulation)
        rows["simulation"].append((time.perf_counter() - t, _cpu() - c))
        recorder = VideoRecorder(None, size, args.fps)
        t, c = time.perf_counter(), _cpu()
        simulate(scenario, args.formulation, observers=[recorder])
        rows["simulation with recorder"].append((time.perf_counter() - t, _cpu() - c))
        t, c = time.perf_counter(), _cpu()
        frames = write_video(out, [recorder], size, args.fps, 1.0, canvas)
        rows["render + encode"].append((time.perf_counter() - t, _cpu() - c))
        if first_frame is None:
            first_frame = (time.perf_counter() - t0, _cpu() - c0)
    sim_s = result.sim_time
    print(f"{scenario.name} | {args.formulation} | {sim_s:.2f} s simulated | {frames} frames of {size[0]}x{size[1]} "
          f"at {args.fps:g} fps | {canvas.backend} | load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"first video, GL context and shader set-up included: wall {first_frame[0]:.1f} s, CPU {first_frame[1]:.1f} s")
    print(f"{'median of ' + str(args.repeats):<28}{'wall [s]':>10}{'CPU [s]':>10}{'wall/sim s':>12}{'CPU/sim s':>11}")
    for name, values in rows.items():
        wall, cpu = median(v[0] for v in values), median(v[1] for v in values)
        print(f"{name:<28}{wall:>10.2f}{cpu:>10.2f}{wall / sim_s:>12.2f}{cpu / sim_s:>11.2f}")
    per_frame = median(v[1] for v in rows["render + encode"]) / frames
    print(f"render + encode per frame: CPU {per_frame * 1e3:.0f} ms")
    canvas.close()


if __name__ == "__main__":
    main()
