"""The robot models and scenarios that ship with walksim, and a user's own robot folder.

Installed from a wheel, they are package data (``walksim/models``, ``walksim/scenarios``, found with
``importlib.resources``); in the source tree (a checkout on ``PYTHONPATH`` or an editable install)
they are the repository's top-level ``models/`` and ``scenarios/``, which the wheel is built from.

A robot model is a folder ``NAME/`` that follows this contract (``models/README.md``):

- ``NAME.xml``: the robot alone (no floor), an MJCF file that MuJoCo compiles and Pinocchio reads;
  its root body ``torso`` carries a free joint;
- ``scene.xml``: includes ``NAME.xml`` and adds the floor, a geom named ``floor``;
- sites ``l_sole`` and ``r_sole`` (the points the footsteps are planned for, axes as the feet's)
  and box geoms of the same names (the soles, whose contacts carry the robot);
- a site ``imu`` in the torso;
- a keyframe ``home`` (the standing pose the walk starts from);
- one ``position`` actuator per actuated joint, named after its joint.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .errors import ScenarioError

_SOURCE_TREE = Path(__file__).resolve().parents[1]


def _shipped(kind: str) -> Path:
    """Folder of the shipped ``kind`` ("models" or "scenarios"): the package data of an installed
    wheel, else the source tree's top-level folder."""
    packaged = files("walksim") / kind
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return _SOURCE_TREE / kind


def models_dir() -> Path:
    """Folder holding the shipped model folders."""
    return _shipped("models")


def scenarios_dir() -> Path:
    """Folder holding the shipped scenario files (``*.toml``)."""
    return _shipped("scenarios")


def shipped_models() -> list[str]:
    """Names of the shipped models, sorted."""
    root = models_dir()
    return sorted(p.name for p in root.iterdir() if (p / "scene.xml").is_file()) if root.is_dir() else []


def shipped_scenarios() -> list[Path]:
    """The shipped scenario files, sorted by name."""
    root = scenarios_dir()
    return sorted(root.glob("*.toml")) if root.is_dir() else []


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file: ``name_or_path`` itself when it names a file (or looks like a path: it has
    a folder or a ``.toml`` suffix), else the shipped scenario of that name (``push_lateral``).
    A missing file is reported by the loader."""
    path = Path(name_or_path)
    if path.is_file() or len(path.parts) > 1 or path.suffix:
        return path
    shipped = scenarios_dir() / f"{path}.toml"
    if shipped.is_file():
        return shipped
    names = ", ".join(p.stem for p in shipped_scenarios())
    raise ScenarioError(f"{name_or_path}: no such file, nor a shipped scenario (valid: a path, or one of {names})")


def model_folder(model: str, relative_to: Path | None = None) -> Path:
    """The folder of a model: a shipped model's name (``nao_scale``), or a path to a folder (absolute,
    or relative to ``relative_to``, the scenario's folder). Not checked against the contract
    (``check_model``); raises ``ScenarioError`` naming the valid models if there is no such folder."""
    if "/" not in model and "\\" not in model and (models_dir() / model / "scene.xml").is_file():
        return models_dir() / model
    path = Path(model).expanduser()
    if not path.is_absolute() and relative_to is not None:
        path = relative_to / path
    if path.is_dir():
        return path
    raise ScenarioError(f"model {model!r}: no such model folder (valid: {', '.join(shipped_models())}, "
                        f"or the path of a folder as in models/README.md)")


def robot_file(folder: Path) -> Path:
    """The robot-only MJCF of a model folder: ``NAME.xml`` for the folder ``NAME``."""
    return folder / f"{folder.name}.xml"


def check_model(folder: Path) -> list[str]:
    """What the model folder lacks of the contract (module docstring), as short phrases; empty
    when it follows it. Compiles both MJCF files with MuJoCo (about 10 ms)."""
    import mujoco

    robot, scene = robot_file(folder), folder / "scene.xml"
    missing = [f"file {p.name}" for p in (robot, scene) if not p.is_file()]
    if missing:
        return missing
    try:
        robot_model = mujoco.MjModel.from_xml_path(str(robot))
        m = mujoco.MjModel.from_xml_path(str(scene))
    except ValueError as exc:
        return [f"an MJCF that MuJoCo compiles ({str(exc).splitlines()[0]})"]

    def has(obj: int, name: str, model=m) -> bool:
        return mujoco.mj_name2id(model, obj, name) >= 0

    obj = mujoco.mjtObj
    if any(robot_model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in range(robot_model.ngeom)):
        missing.append(f"a floor-free {robot.name} (it has a plane geom; the floor belongs in scene.xml)")
    if not has(obj.mjOBJ_GEOM, "floor"):
        missing.append("geom 'floor' in scene.xml")
    if not has(obj.mjOBJ_BODY, "torso"):
        missing.append("body 'torso'")
    elif m.jnt_type[m.body_jntadr[m.body("torso").id]] != mujoco.mjtJoint.mjJNT_FREE or m.body_jntnum[m.body("torso").id] < 1:
        missing.append("a free joint on body 'torso'")
    for name in ("l_sole", "r_sole", "imu"):
        if not has(obj.mjOBJ_SITE, name):
            missing.append(f"site '{name}'")
    for name in ("l_sole", "r_sole"):
        if not has(obj.mjOBJ_GEOM, name) or m.geom(name).type[0] != mujoco.mjtGeom.mjGEOM_BOX:
            missing.append(f"box geom '{name}'")
    if not has(obj.mjOBJ_KEY, "home"):
        missing.append("keyframe 'home'")
    if m.nu == 0:
        missing.append("position actuators")
    for a in range(m.nu):
        name = m.actuator(a).name
        kp = m.actuator_gainprm[a, 0]
        position = (m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                    and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                    and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                    and kp > 0 and m.actuator_biasprm[a, 1] == -kp)
        if not position:
            missing.append(f"actuator '{name}' a position actuator on a joint")
        elif name != m.joint(m.actuator_trnid[a, 0]).name:
            missing.append(f"actuator '{name}' named after its joint '{m.joint(m.actuator_trnid[a, 0]).name}'")
    return missing
