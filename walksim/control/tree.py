"""A Pinocchio model's kinematic tree as arrays, for the compiled IK (``tree_kernels``).

Read once from the model: per joint its parent, type, index in q and v, placement in its parent
and body inertia's mass and CoM lever; per task frame its parent joint and placement. Only the
joints walksim's robots have are supported: a free-flyer root (joint 1, parent the universe) and
revolute joints about the x, y or z axis of their frame (Pinocchio's RX, RY, RZ). Any other joint
is refused with a ValueError naming it; ``WholeBodyIK(kinematics="pinocchio")`` runs such models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .tree_kernels import FREE_FLYER, REVOLUTE

_REVOLUTE_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _placement(M: pin.SE3) -> np.ndarray:
    """(3, 4) [R | p] of an SE3 (filled: np.hstack costs a few microseconds, a tree a thousand)."""
    out = np.empty((3, 4))
    out[:, :3] = M.rotation
    out[:, 3] = M.translation
    return out


@dataclass(frozen=True)
class KinematicTree:
    """The arrays of ``tree_kernels`` (joint 0 is the universe; n joints including it).

    Attributes:
        joints: (n, 5) int64 per joint: parent, type (``FREE_FLYER`` or ``REVOLUTE``), axis (0, 1,
            2: x, y, z of the joint frame; -1 for the free flyer), idx_q, idx_v.
        placements: (n, 3, 4) the joint's placement [R | p] in its parent joint's frame [m].
        inertias: (n, 4) the body's mass [kg] and CoM lever (3,) in the joint frame [m].
        frame_joints: (n_frames,) int64 parent joint of each task frame.
        frame_placements: (n_frames, 3, 4) the frame's placement [R | p] in its joint's frame [m].
    """

    joints: np.ndarray
    placements: np.ndarray
    inertias: np.ndarray
    frame_joints: np.ndarray
    frame_placements: np.ndarray

    @classmethod
    def from_model(cls, model: pin.Model, frame_ids: list[int]) -> "KinematicTree":
        """The tree of ``model`` and its frames ``frame_ids``; ValueError on an unsupported joint."""
        joints = np.zeros((model.njoints, 5), dtype=np.int64)
        joints[0] = (0, REVOLUTE, -1, -1, -1)  # the universe: never read
        for i in range(1, model.njoints):
            joint, name, kind = model.joints[i], model.names[i], model.joints[i].shortname()
            if i == 1:
                if kind != "JointModelFreeFlyer" or model.parents[1] != 0 or joint.idx_q != 0 or joint.idx_v != 0:
                    raise ValueError(f"the compiled IK needs a free-flyer root as joint 1; joint 1 {name!r} is "
                                     f"{kind}. Use kinematics='pinocchio'.")
                joints[i] = (0, FREE_FLYER, -1, 0, 0)
                continue
            if kind not in _REVOLUTE_AXES:
                raise ValueError(f"the compiled IK supports a free-flyer root and revolute joints about x, y or z "
                                 f"(RX, RY, RZ); joint {name!r} is {kind}. Use kinematics='pinocchio'.")
            joints[i] = (model.parents[i], REVOLUTE, _REVOLUTE_AXES[kind], joint.idx_q, joint.idx_v)
        if model.nq != model.nv + 1:
            raise ValueError(f"unexpected model sizes nq {model.nq}, nv {model.nv} for a free flyer and revolute joints")
        placements = np.array([_placement(M) for M in model.jointPlacements])
        inertias = np.array([[I.mass, *I.lever] for I in model.inertias])
        frames = [model.frames[f] for f in frame_ids]
        frame_joints = np.array([f.parentJoint for f in frames], dtype=np.int64)
        frame_placements = np.array([_placement(f.placement) for f in frames])
        return cls(joints, placements, inertias, frame_joints, frame_placements)

    def first_frames(self, n: int) -> "KinematicTree":
        """This tree with its first n task frames only (a tree of the same model and those frames,
        as ``from_model`` reads it, without reading the model again)."""
        return KinematicTree(self.joints, self.placements, self.inertias, self.frame_joints[:n].copy(),
                             self.frame_placements[:n].copy())
