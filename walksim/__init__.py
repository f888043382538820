"""walksim: closed-loop walking simulation with the linear MPC of Dimitrov, Paolillo and Wieber."""

from .errors import ConfigError, ScenarioError, WalksimError
from .lipm import Lipm

__version__ = "0.1.0"

__all__ = ["ConfigError", "Lipm", "ScenarioError", "WalksimError", "__version__"]
