"""The QP that every solver of walksim takes: a dense problem with bounds and general constraints,
and the maps from its variables back to the paper's quantities (filled by whoever builds it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class QP:
    """A QP and the maps from its variables to Z and dF (``walksim.planning.mpc.qp`` describes the maps)."""

    name: str
    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    Z_map: np.ndarray
    Z_offset: np.ndarray
    dF_map: np.ndarray
    cost_scale: float
    eps_abs: float = 1e-12  # dual tolerance that means ~1e-8 m of ZMP at this cost scale
    precondition: bool = False  # proxsuite's Ruiz equilibration: only the dense jerk rows need it
    factor: np.ndarray | None = None  # J^T with J J^T = H^-1 for the active-set solver, if known
    inverse: np.ndarray | None = None  # H^-1 for the box solver, if known (``fixed`` without a free theta)

    @property
    def n(self) -> int:
        return len(self.g)
