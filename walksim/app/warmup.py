"""Compile the kernels once in the parent process before a pool of workers starts."""

from __future__ import annotations

from .._kernel_cache import compiles_so_far
from ..scenario import load_scenario
from ..simulate import simulate


def warm_up(jobs: list[tuple[str, str]], overrides: list[str] = ()) -> None:
    """Compile in this process the kernels that the (scenario file, formulation) runs ``jobs``
    use, so that the workers of a process pool load them from the cache instead of each compiling
    them again: a short run (1 s simulated, ``overrides`` applied) of the first scenario of each (plant, formulation).
    When the first such run compiled nothing, the cache is warm and the others are skipped."""
    done = set()
    for path, formulation in jobs:
        scenario = load_scenario(path, [*overrides, "duration=1.0"], pushes=False)  # a push past 1 s is refused
        if (scenario.plant, formulation) in done:
            continue
        before = compiles_so_far()
        simulate(scenario, formulation, push=False)
        if not done and compiles_so_far() == before:
            return
        done.add((scenario.plant, formulation))
