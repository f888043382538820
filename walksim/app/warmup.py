"""Compile the kernels once in the parent process before a pool of workers starts."""

from __future__ import annotations

from dataclasses import replace

from .._kernel_cache import compiles_so_far
from ..scenario import load_scenario
from ..simulate import simulate


def warm_up(jobs: list[tuple[str, str]], overrides: list[str] = ()) -> None:
    """Compile in this process the kernels that the (scenario file, formulation) runs ``jobs``
    use, so that the workers of a process pool load them from the cache instead of each compiling
    them again: a short run (1 s simulated, unpushed, ``overrides`` applied) of the first scenario of each (plant,
    formulation). When the first such run compiled nothing, the cache is warm and the others are skipped. The
    scenario is loaded at its own duration and shortened after (a ``duration=1.0`` override made the loader refuse
    a push timed after 1 s, e.g. ``sweep --steps 3,5 --jobs 2`` on push_lateral)."""
    done = set()
    for path, formulation in jobs:
        scenario = load_scenario(path, list(overrides))
        scenario = replace(scenario, duration=min(1.0, scenario.duration))
        if (scenario.plant, formulation) in done:
            continue
        before = compiles_so_far()
        simulate(scenario, formulation, push=False)
        if not done and compiles_so_far() == before:
            return
        done.add((scenario.plant, formulation))
