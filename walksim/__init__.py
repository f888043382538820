"""walksim: closed-loop walking simulation with the linear MPC of Dimitrov, Paolillo and Wieber.

The flat API: load a scenario, run it, or use the pieces (pattern generator, robot, IK) alone.
MuJoCo, Pinocchio and rerun are imported only by the modules that need them.
"""

from . import _kernel_cache

_kernel_cache.configure()  # before any module defines a kernel

from .errors import ConfigError, ScenarioError, WalksimError
from .planning.footsteps import Footstep, Gait
from .planning.lipm import Lipm
from .planning.mpc.params import FORMULATIONS, Gains, MpcParams
from .planning.pattern_generator import PatternGenerator, Plan
from .result import RunResult
from .run import run_scenario
from .scenario import Scenario, load_scenario

__version__ = "0.1.0"

__all__ = [
    "FORMULATIONS",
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
    "run_scenario",
]
