"""Scenario loading: defaults, overrides, every kind of bad input, and random documents."""

import tomllib

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from walksim.errors import ScenarioError
from walksim.resources import scenarios_dir
from walksim.scenario import SCHEMA, load_scenario, scenario_from_dict, schema_markdown

SCENARIOS = scenarios_dir()  # the shipped ones: the tests also run against the installed wheel


def test_every_shipped_scenario_loads_and_expects_all_four_formulations():
    files = sorted(SCENARIOS.glob("*.toml"))
    assert len(files) >= 12
    for f in files:
        sc = load_scenario(f)
        assert sc.description
        assert set(sc.expect) == {"fixed", "l2", "l1", "linf"}, f.name


def test_defaults_and_overrides():
    sc = scenario_from_dict({})
    assert sc.lipm.T == 0.1 and sc.gait.step_width == 0.10 and sc.plant == "mujoco"
    path = SCENARIOS / "paper.toml"
    sc = load_scenario(path, ["gait.step_length=0.05", "pushes.0.force=[0, 1, 0]", "mpc.safety_zone=false"])
    assert sc.gait.step_length == 0.05 and sc.pushes[0].force_in_world[1] == 1.0 and sc.mpc.safety_zone is None


@pytest.mark.parametrize(
    "doc,key",
    [
        ({"duration": -1.0}, "duration"),
        ({"duraton": 1.0}, "did you mean 'duration'"),
        ({"gait": {"step_lenght": 0.1}}, "did you mean 'gait.step_length'"),
        ({"gait": {"n_steps": 2.5}}, "gait.n_steps"),
        ({"gait": "fast"}, "gait"),
        ({"plant": "real"}, "plant"),
        ({"expect": {"l1": "maybe"}}, "expect.l1"),
        ({"mpc": {"zmp_box_left": [0.1, 0.0, -0.01, 0.01]}}, "zmp_box_left"),
        ({"pushes": [{"force": [0, 1, 0], "duration": 0.1}]}, "pushes.0.time"),
        ({"pushes": [{"force": [0, 1], "time": 1.0}]}, "pushes.0.force"),
        ({"pushes": [{"force": [0, 1, 0], "step": 999}]}, "pushes.0.step"),
        ({"pushes": [{"force": [0, 1, 0], "time": 1.0, "body": "tail"}]}, "pushes.0.body"),
        ({"formulations": {"l1": {"directions": [[1, 0], [0, 1], [-1, 0]]}}}, "formulations"),
        ({"formulations": {"linf": {"directions": [[1, 0]]}}}, "formulations.linf.directions"),
        ({"formulations": {"linf": {"directions": [[1, 0], [-1, 0]]}}}, "formulations"),
        ({"mpc": {"double_support": "exact"}}, "mpc.double_support"),
        ({"sim": {"replan_rate": 30.0}}, "sim.replan_rate"),
        ({"sim": {"control_rate": 25.0}}, "sim.control_rate"),
    ],
)
def test_bad_values_name_the_file_and_key(doc, key):
    """Each bad value raises the project's error, one line naming the file, the key and what is valid."""
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc, "x.toml", body_names=["torso", "head"])
    message = str(err.value)
    assert message.startswith("x.toml: ") and key in message and "\n" not in message


def test_missing_file_and_syntax_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = = 3\n")
    with pytest.raises(ScenarioError, match="TOML syntax error"):
        load_scenario(bad)


def test_schema_is_documented():
    """scenarios/README.md documents every key (its table is generated from the schema)."""
    readme = (SCENARIOS / "README.md").read_text()
    assert schema_markdown() in readme


_values = st.recursive(
    st.none() | st.booleans() | st.integers(-1000, 1000) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
_keys = st.sampled_from(sorted(SCHEMA) + ["pushes", "bogus"])


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_keys, _values, max_size=5))
@example({"expect": {"\n": None}})  # found by this test: a key with a newline broke the one-line message
def test_random_documents_load_or_raise_the_project_error(doc):
    """A random document either loads or raises ScenarioError: never another exception."""
    try:
        scenario_from_dict(doc, "random.toml")
    except ScenarioError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.text(max_size=60))
def test_random_toml_text(text):
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return
    try:
        scenario_from_dict(doc, "random.toml")
    except ScenarioError:
        pass
