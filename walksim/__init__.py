"""walksim: closed-loop walking simulation with the linear MPC of Dimitrov, Paolillo and Wieber.

The flat API: load a scenario and ``simulate`` it (with the default controller of its plant, or
your own), observe its ticks, or use the pieces (pattern generator, robot, IK) alone. MuJoCo,
Pinocchio and rerun are imported only by the modules that need them.
"""

from . import _kernel_cache

_kernel_cache.configure()  # before any module defines a kernel

from .errors import ConfigError, ScenarioError, WalksimError
from .planning.footsteps import Footstep, Gait
from .planning.lipm import Lipm
from .planning.mpc.params import FORMULATIONS, Gains, MpcParams
from .planning.pattern_generator import PatternGenerator, Plan
from .plants.base import Command, Measurement, PlanSummary
from .result import RunResult
from .scenario import Scenario, load_scenario
from .simulate import Observer, TickRecord, simulate

from ._version import __version__  # noqa: E402

__all__ = [
    "FORMULATIONS",
    "Command",
    "Measurement",
    "Observer",
    "PlanSummary",
    "TickRecord",
    "ConfigError",
    "Footstep",
    "Gait",
    "Gains",
    "Lipm",
    "MpcParams",
    "PatternGenerator",
    "Plan",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "WalksimError",
    "__version__",
    "load_scenario",
    "simulate",
]
