"""The robot model, loaded once from one MJCF file for MuJoCo and for Pinocchio.

MuJoCo simulates the file and Pinocchio reads the same file for kinematics, so the two cannot
drift apart. ``Robot.mujoco_to_pinocchio`` is the one place where MuJoCo's state becomes
Pinocchio's: the free joint's quaternion (w, x, y, z) becomes (x, y, z, w), and its linear
velocity, which MuJoCo gives in the world frame, is rotated into the base frame where Pinocchio
expects it (the angular velocity is in the base frame in both).
"""

from __future__ import annotations

import copy
import os
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..resources import model_folder, robot_file

SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}  # side -> the sole's site and geom


# Robot.load's compiled models, by _model_stamp: MuJoCo's compiler and Pinocchio's MJCF parser
# took about 2 ms of every run's set-up; a copy of each takes a tenth of that.
_COMPILED: dict[tuple, tuple[mujoco.MjModel, pin.Model, list[str]]] = {}
_COMPILED_MAX = 16
# In an MJCF file: a file* attribute and a *dir one (2: the value; each pattern starts with its
# literal, which re finds fast), and the name of the element an attribute is in (1).
_FILE = re.compile(r"""file\w*\s*=\s*(["'])(.*?)\1""", re.DOTALL)
_DIR = re.compile(r"""dir\s*=\s*(["'])(.*?)\1""", re.DOTALL)
_ELEMENT = re.compile(r"<\s*([\w:-]+)")
_ASSET_DIRS = ("mesh", "texture", "asset")  # <compiler>'s meshdir, texturedir, assetdir


def _folder_stamp(folder: Path) -> tuple:
    """The model folder's path and, per file below it, its path, size and modification time [ns]:
    an edited file (the MJCF, an included one, a mesh) makes it another folder for ``Robot.load``."""
    folder = folder.resolve()
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    return (str(folder), *((str(p.relative_to(folder)), st.st_size, st.st_mtime_ns) for p in files for st in [p.stat()]))


def _outside_stamp(folder: Path) -> tuple:
    """The files outside the model folder that its MJCF files can name, stamped as
    ``_folder_stamp`` stamps the folder's (path, size, modification time [ns]; None for a name
    with no file). The MJCF files read are ``scene.xml``, the robot file and, transitively, the
    files their ``include`` and ``model`` elements name; a named file is any ``file*`` attribute's
    (an include, a mesh, a texture's faces, a height field, a skin), resolved against every folder
    MuJoCo or Pinocchio could take it from (the model folder's, the naming file's, each with or
    without a ``<compiler>`` asset folder): more files than are read, never fewer. (Found by
    patterns, not an XML parser, which took longer than the copy of a compiled model: a name in
    a comment only adds a file.)"""
    join, norm = os.path.join, os.path.normpath
    top = str(folder.resolve())
    todo, read, names, dirs = [join(top, "scene.xml"), join(top, robot_file(folder).name)], set(), set(), {""}
    while todo:
        path = norm(todo.pop())
        if path in read or not os.path.isfile(path):
            continue
        read.add(path)
        with open(path, errors="replace") as f:
            text = f.read()
        dirs.update(m[2] for m in _DIR.finditer(text) if text.endswith(_ASSET_DIRS, 0, m.start()))
        for m in _FILE.finditer(text):
            names.add(m[2])
            element = _ELEMENT.match(text, text.rfind("<", 0, m.start()))
            if element is not None and element[1] in ("include", "model"):
                todo.extend(join(base, m[2]) for base in (top, os.path.dirname(path)))
    bases = {top, *(os.path.dirname(p) for p in read)}
    candidates = {norm(join(base, d, name)) for name in names for base in bases for d in dirs} | read
    stamp = []
    for path in sorted(c for c in candidates if os.path.commonpath((c, top)) != top):
        st = os.stat(path) if os.path.isfile(path) else None
        stamp.append((path, None if st is None else (st.st_size, st.st_mtime_ns)))
    return tuple(stamp)


def _model_stamp(folder: Path) -> tuple:
    """What ``Robot.load`` compiles a model folder from: its files (``_folder_stamp``) and those
    outside it that its MJCF files name (``_outside_stamp``)."""
    return _folder_stamp(folder) + _outside_stamp(folder)


def model_dir(name: str) -> Path:
    """Folder of a model: a shipped model's name or a model folder's path (``resources``)."""
    return model_folder(name)


@dataclass
class Robot:
    """MuJoCo model of the scene and Pinocchio model of the robot, with name-to-index maps.

    Attributes:
        name: model folder name (a shipped model's, or the last part of a model folder's path).
        mj_model: MuJoCo model of ``scene.xml`` (robot, floor, light).
        pin_model: Pinocchio model of the robot file (free-flyer root).
        joint_names: actuated joint names, in actuator order.
    """

    name: str
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    joint_names: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, name: str = "nao_scale") -> "Robot":
        """The shipped model ``name``, or the model folder at the path ``name``: its own copies of
        the two models, compiled once per process while the files they are compiled from are
        unchanged (the folder's and those outside it that its MJCF files name: ``_model_stamp``)."""
        folder = model_dir(name)
        key = _model_stamp(folder)
        compiled_models = _COMPILED.get(key)
        if compiled_models is None:
            mj_model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))
            pin_model = pin.buildModelFromMJCF(str(robot_file(folder)))
            joints = [mj_model.joint(mj_model.actuator_trnid[a, 0]).name for a in range(mj_model.nu)]
            if len(_COMPILED) >= _COMPILED_MAX:
                _COMPILED.clear()
            compiled_models = _COMPILED[key] = (mj_model, pin_model, joints)  # (never handed out: copied)
        mj_model, pin_model, joints = compiled_models
        return cls(folder.name, copy.copy(mj_model), pin.Model(pin_model), list(joints))

    # Index maps: MuJoCo qpos / qvel addresses and Pinocchio q / v indices of each actuated joint.
    @cached_property
    def mj_qpos_index(self) -> np.ndarray:
        """(nu,) qpos address of each actuated joint, in actuator order."""
        return np.array([self.mj_model.joint(n).qposadr[0] for n in self.joint_names])

    @cached_property
    def mj_qvel_index(self) -> np.ndarray:
        """(nu,) qvel address of each actuated joint, in actuator order."""
        return np.array([self.mj_model.joint(n).dofadr[0] for n in self.joint_names])

    @cached_property
    def pin_q_index(self) -> np.ndarray:
        """(nu,) index in Pinocchio's q of each actuated joint, in actuator order."""
        return np.array([self.pin_model.joints[self.pin_model.getJointId(n)].idx_q for n in self.joint_names])

    @cached_property
    def pin_v_index(self) -> np.ndarray:
        """(nu,) index in Pinocchio's v of each actuated joint, in actuator order."""
        return np.array([self.pin_model.joints[self.pin_model.getJointId(n)].idx_v for n in self.joint_names])

    @cached_property
    def home_qpos(self) -> np.ndarray:
        """MuJoCo qpos of the ``home`` keyframe, (nq,)."""
        return self.mj_model.key("home").qpos.copy()

    @cached_property
    def joint_lower(self) -> np.ndarray:
        """(nu,) lower joint limits [rad], in actuator order."""
        return np.array([self.mj_model.joint(n).range[0] for n in self.joint_names])

    @cached_property
    def joint_upper(self) -> np.ndarray:
        """(nu,) upper joint limits [rad], in actuator order."""
        return np.array([self.mj_model.joint(n).range[1] for n in self.joint_names])

    @property
    def mass(self) -> float:
        """Total mass [kg] (MuJoCo)."""
        return float(self.mj_model.body_subtreemass[1])

    def mujoco_to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo (qpos (nq,), qvel (nv,)) to Pinocchio (q (nq,), v (nv,)).

        MuJoCo's free joint: position in the world, quaternion (w, x, y, z), linear velocity in
        the world frame, angular velocity in the base frame. Pinocchio's: quaternion (x, y, z, w),
        both velocities in the base frame.
        """
        return self.pinocchio_state(qpos[:3], qpos[3:7], qvel[:3], qvel[3:6], qpos[self.mj_qpos_index],
                                    qvel[self.mj_qvel_index])

    def pinocchio_state(self, base_position_in_world: np.ndarray, base_quaternion_in_world: np.ndarray,
                        base_linear_velocity_in_world: np.ndarray, base_angular_velocity_in_base: np.ndarray,
                        joint_positions: np.ndarray, joint_velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio (q (nq,), v (nv,)) of a measured state: the base's position (3,) [m] and
        quaternion (4,) w, x, y, z in the world, its linear velocity (3,) [m/s] in the world and
        angular velocity (3,) [rad/s] in the base frame, the joints (nu,) in actuator order."""
        q = np.empty(self.pin_model.nq)
        v = np.empty(self.pin_model.nv)
        q[:3] = base_position_in_world
        q[3:6] = base_quaternion_in_world[1:4]
        q[6] = base_quaternion_in_world[0]
        rotation_base_to_world = pin.Quaternion(q[3:7]).normalized().toRotationMatrix()  # from (x, y, z, w)
        v[:3] = rotation_base_to_world.T.dot(base_linear_velocity_in_world)  # (@'s BLAS call, at less cost)
        v[3:6] = base_angular_velocity_in_base
        q[self.pin_q_index] = joint_positions
        v[self.pin_v_index] = joint_velocities
        return q, v
