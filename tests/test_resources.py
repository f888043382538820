"""Shipped models and scenarios found through the package, and a user's own robot folder."""

import shutil
import subprocess
import sys

import pytest

from walksim.errors import ScenarioError
from walksim.resources import check_model, model_folder, models_dir, scenario_path, scenarios_dir, shipped_scenarios
from walksim import simulate
from walksim.scenario import load_scenario


def _own_robot(tmp_path, name="my_robot", edit=lambda text: text):
    """A copy of nao_scale as a user's folder ``name/`` (robot file renamed after the folder),
    with ``edit`` applied to the robot file."""
    folder = tmp_path / name
    folder.mkdir()
    robot = (models_dir() / "nao_scale" / "nao_scale.xml").read_text()
    (folder / f"{name}.xml").write_text(edit(robot))
    scene = (models_dir() / "nao_scale" / "scene.xml").read_text().replace('file="nao_scale.xml"', f'file="{name}.xml"')
    (folder / "scene.xml").write_text(scene)
    return folder


def _scenario_with_model(tmp_path, model: str):
    text = (scenarios_dir() / "push_lateral.toml").read_text()
    path = tmp_path / "mine.toml"
    path.write_text(f'model = "{model}"\n' + text)
    return path


def test_the_shipped_model_follows_the_contract():
    assert check_model(model_folder("nao_scale")) == []


def test_a_shipped_scenario_is_found_by_name_and_a_path_stays_a_path(tmp_path):
    assert scenario_path("push_lateral") == scenarios_dir() / "push_lateral.toml"
    own = tmp_path / "push_lateral.toml"
    assert scenario_path(own) == own  # a path, even to a file that does not exist (the loader says so)
    with pytest.raises(ScenarioError, match="push_lateral"):
        scenario_path("no_such_scenario")


def test_walksim_list_without_a_folder_lists_every_shipped_scenario(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "walksim", "list"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    listed = [line.split()[0] for line in proc.stdout.splitlines()]
    assert listed == [p.stem for p in shipped_scenarios()] and "push_lateral" in listed


def test_a_users_robot_folder_walks_like_the_shipped_model(tmp_path):
    """A folder that follows the contract (here a renamed copy of nao_scale, given relative to
    the scenario file) is simulated exactly like the shipped model (2.5 s: through the push)."""
    _own_robot(tmp_path)
    own = load_scenario(_scenario_with_model(tmp_path, "my_robot"), ["duration=2.5"])
    shipped = load_scenario(scenarios_dir() / "push_lateral.toml", ["duration=2.5"])
    assert own.model == str((tmp_path / "my_robot").resolve())
    a, b = simulate(own, "l1"), simulate(shipped, "l1")
    assert a.outcome == b.outcome and a.zmp_margin_min == b.zmp_margin_min


@pytest.mark.parametrize("edit, missing", [
    (lambda t: "\n".join(line for line in t.splitlines() if "imu" not in line), "site 'imu'"),  # and its sensors
    (lambda t: t.replace('<key name="home"', '<key name="other"'), "keyframe 'home'"),
    (lambda t: t.replace('<position name="l_knee"', '<position name="knee_motor"'), "actuator 'knee_motor' named after its joint 'l_knee'"),
    (lambda t: t.replace('<site name="l_sole"', '<site name="left_sole"'), "site 'l_sole'"),
])
def test_a_folder_missing_part_of_the_contract_gets_one_line_naming_it(tmp_path, edit, missing):
    _own_robot(tmp_path, edit=edit)
    path = _scenario_with_model(tmp_path, "my_robot")
    proc = subprocess.run([sys.executable, "-m", "walksim", "run", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert f"{path}: model:" in lines[0] and missing in lines[0], lines[0]


def test_a_model_that_is_no_folder_names_the_valid_ones(tmp_path):
    with pytest.raises(ScenarioError, match=r"model: .*nao_scale"):
        load_scenario(_scenario_with_model(tmp_path, "no_such_robot"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ScenarioError, match=r"lacks file empty.xml; file scene.xml"):
        load_scenario(_scenario_with_model(tmp_path, "empty"))
    shutil.rmtree(tmp_path / "empty")
