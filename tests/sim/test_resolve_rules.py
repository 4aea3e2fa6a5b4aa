"""The configuration's resolution rule piece by piece (sim/resolve.py), word for word:
labels, the conflicts it reports, where each override came from, --set's parsing and
broadcasting, and a config built in code described against its preset."""

import pytest

from afp_drake import PROJECT_ROOT
from afp_drake.errors import AfpInputError
from afp_drake.sim import resolve as rs
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.presets import preset


def test_labels_name_the_preset():
    assert rs.preset_label("II", 2, "pid") == "Scenario II Test 2 (1 N perturbation), pid"
    assert rs.preset_label("II", 3, "pid-nn") == "Scenario II Test 3 (5 N perturbation), pid-nn"
    assert rs.preset_label("I", 1, "pid") == "Scenario I (T1–T6, no perturbation), pid"
    assert rs.preset_label("part", 1, "pid-nn") == (
        "Part (its own courses, no perturbation), pid-nn"
    )
    r = rs.resolve_config(scenario="II", test=1, controller="pid")
    assert r.label == "Scenario II Test 1 (0 N perturbation), pid"


def test_the_file_names_the_preset_unless_a_flag_does(write):
    f = write("f.yaml", "scenario: {name: II, test: 2}\ncontroller: {type: pid}\n")
    r = rs.resolve_config(config_file=f)
    assert (r.scenario, r.test, r.controller) == ("II", 2, "pid")
    assert r.conflicts == [] and r.overrides == []
    r = rs.resolve_config(controller="pid-tuned", config_file=f)
    assert r.controller == "pid-tuned" and r.config.controller.type == "pid-tuned"
    assert r.conflicts == [f"--controller pid-tuned overrides {f}'s controller.type: pid"]
    same = rs.resolve_config(controller="pid", test=2, scenario="II", config_file=f)
    assert same.conflicts == []  # the flags say what the file says


def test_a_scenario_flag_replaces_the_files_test_and_says_so(write):
    f = write("f.yaml", "scenario: {name: II, test: 2}\n")
    r = rs.resolve_config(scenario="I", config_file=f)
    assert (r.scenario, r.test) == ("I", 1)
    assert r.conflicts == [
        f"--scenario I overrides {f}'s scenario.name: II",
        f"--scenario I also replaces {f}'s scenario.test: 2",
    ]
    untested = write("g.yaml", "scenario: {name: I}\n")
    r = rs.resolve_config(scenario="II", config_file=untested)
    assert (r.scenario, r.test) == ("II", 3)  # Scenario II's default test, not I's 1
    assert r.conflicts == [f"--scenario II overrides {untested}'s scenario.name: I"]
    kept = rs.resolve_config(scenario="II", config_file=f)  # the same scenario: its test
    assert kept.test == 2 and kept.conflicts == []


@pytest.mark.parametrize(
    "kwargs, file, message",
    [
        (
            {"scenario": "I", "test": 2},
            None,
            "--test 2: Scenario I has one test (1: T1–T6, "
            "no perturbation); the tests 1/2/3 (0/1/5 N) are Scenario II's",
        ),
        (
            {"scenario": "part", "test": 3},
            None,
            "--test 3: a part's run has one test (1: no "
            "perturbation); the tests 1/2/3 (0/1/5 N) are Scenario II's",
        ),
        ({}, "scenario: {name: I, test: 3}\n", "{path}: scenario.test 3: Scenario I has one test"),
    ],
)
def test_only_scenario_ii_has_tests(write, kwargs, file, message):
    path = write("t.yaml", file) if file else None
    with pytest.raises(AfpInputError) as e:
        rs.resolve_config(config_file=path, **kwargs)
    assert str(e.value).startswith(message.format(path=path))


def test_each_override_names_its_source(write):
    f = write("f.yaml", "controller: {f_d: 11.0}\nscenario: {duration: 3.0}\n")
    stl = str(PROJECT_ROOT / "data" / "blade_section.stl")
    r = rs.resolve_config(
        config_file=f,
        flags={"scenario.duration": 2.0, "cell.part.stl": stl, "scenario.hold_at_start": 0.25},
        flag_names={"cell.part.stl": "--part"},
        sets=["controller.pid.ki=[1, 1, 1, 1, 1, 1]"],
    )
    assert r.overrides == [  # in the configuration's field order
        "scenario.duration = 2.0 (--duration)",
        "scenario.hold_at_start = 0.25 (--hold-at-start)",
        f"controller.f_d = 11.0 ({f})",
        "controller.pid.ki = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] (--set)",
        f"cell.part.stl = {stl} (--part)",
    ]
    real = rs.resolve_config(cell="real", sets=["cell.payload.mass=0.2"])
    sources = {o.rsplit(" (", 1)[-1] for o in real.overrides}
    assert sources == {"--cell real)", "--set)"}
    assert "cell.payload.mass = 0.2 (--set)" in real.overrides


def test_a_validation_error_names_where_the_field_was_set(write):
    f = write("f.yaml", "controller: {f_d: -1.0}\n")
    with pytest.raises(AfpInputError, match=rf"^{f}: controller\.f_d"):
        rs.resolve_config(config_file=f)
    with pytest.raises(AfpInputError, match=r"^--duration: scenario\.duration"):
        rs.resolve_config(flags={"scenario.duration": -2.0})
    with pytest.raises(AfpInputError, match=r"^--set: controller\.f_d"):
        rs.resolve_config(sets=["controller.f_d=-3"])


def test_a_perturbation_other_than_the_tests_is_a_conflict():
    r = rs.resolve_config(test=2, sets=["scenario.perturbation.amplitude=1.5"])
    assert r.conflicts == ["the perturbation is 1.5 N, not Test 2's 1 N"]
    assert rs.resolve_config(test=2).conflicts == []
    part = rs.resolve_config(scenario="I", sets=["scenario.perturbation.amplitude=1.5"])
    assert part.conflicts == []  # only Scenario II's tests name a perturbation


def test_blade_course_names_like_a_paper_label_get_a_note():
    config = SimulationConfig()
    config.scenario.courses = ["T03", "T3", "T24", "Tx", "T003"]
    notes = rs.alias_lookalikes(config)
    assert notes == [
        "scenario.courses: T03 is the bundled blade's course T03, not the paper's T3 (which "
        "is T24); write T3 for the paper's",
        "scenario.courses: T003 is the bundled blade's course T003, not the paper's T3 "
        "(which is T24); write T3 for the paper's",
    ]
    config.scenario.courses = ["T07"]  # T7 is not a paper label
    assert rs.alias_lookalikes(config) == []
    config.scenario.courses = ["T03"]
    config.scenario.name = "part"
    assert rs.alias_lookalikes(config) == []
    r = rs.resolve_config(sets=["scenario.courses=[T05]"])
    assert r.conflicts and "T05 is the bundled blade's course T05" in r.conflicts[-1]


@pytest.mark.parametrize(
    "item, message",
    [
        ("=3", "--set '=3': write dotted.key=VALUE, e.g. controller.f_d=12"),
        (" =3", "--set ' =3': write dotted.key=VALUE"),
        ("controller.f_d=[1,", "--set 'controller.f_d=[1,': '[1,' is not a YAML value"),
        ("nope=1", "--set nope: 'nope' is not a field of the top level; valid: scenario"),
        ("controller.f_d.x=1", "--set controller.f_d.x: controller.f_d has no fields"),
    ],
)
def test_set_items_are_parsed_or_refused_in_one_line(item, message):
    with pytest.raises(AfpInputError) as e:
        rs.parse_set(item)
    assert str(e.value).startswith(message)


def test_set_values_are_yaml():
    assert rs.parse_set("controller.f_d=12") == ("controller.f_d", 12)
    assert rs.parse_set(" controller.f_d = 1.5e-3") == ("controller.f_d", 1.5e-3)
    # YAML 1.1 reads 1e-3 as text; the typed load makes it the number
    assert rs.resolve_config(sets=["controller.f_d=1e1"]).config.controller.f_d == 10.0
    assert rs.parse_set("controller.type=") == ("controller.type", "")
    assert rs.parse_set("controller.type=  ") == ("controller.type", "")
    assert rs.parse_set("scenario.courses=[T1, T2]") == ("scenario.courses", ["T1", "T2"])
    assert rs.parse_set("a.b=c=d".replace("a.b", "controller.type")) == (
        "controller.type",
        "c=d",
    )


def test_a_number_for_a_list_sets_every_entry_but_not_a_bool_or_a_list():
    config = preset()
    assert rs._broadcast(config, "controller.pid.kp", 5) == [5.0] * 6
    assert rs._broadcast(config, "controller.pid.kp", 2.5) == [2.5] * 6
    assert rs._broadcast(config, "controller.pid.kp", True) is True
    assert rs._broadcast(config, "controller.pid.kp", [1.0]) == [1.0]
    assert rs._broadcast(config, "controller.f_d", 5) == 5  # a number field: as it is
    assert rs._broadcast(config, "scenario.courses", 5) == 5  # a list of names: as it is
    empty = preset()
    empty.cell.joint_friction.coulomb = []
    assert rs._broadcast(empty, "cell.joint_friction.coulomb", 2) == [2.0]  # at least one
    assert rs.with_values(preset(), {"controller.pid.kd": 7}).controller.pid.kd == [7.0] * 6


def test_with_values_names_its_source():
    with pytest.raises(AfpInputError, match=r"^--cell real controller\.f_d"):
        rs.with_values(preset(), {"controller.f_d": "ten"}, "--cell real")
    with pytest.raises(AfpInputError, match=r"^--set controller\.f_d"):
        rs.with_values(preset(), {"controller.f_d": "ten"})


def test_field_types():
    assert rs.field_type("controller.f_d") is float
    assert rs.field_type("scenario.courses") == list[str]
    with pytest.raises(AfpInputError, match=r"'x' is not a field of controller.pid; valid: kp"):
        rs.field_type("controller.pid.x")


def test_dotted_keys_nesting_and_differences():
    assert rs._nest("a.b.c", 1) == {"a": {"b": {"c": 1}}}
    assert rs._nest("a", [1]) == {"a": [1]}
    assert rs._dotted_keys({"a": {"b": 1, "c": {"d": 2}}, "e": 3}) == ["a.b", "a.c.d", "e"]
    assert rs._dotted_keys({"a": {"b": 1}}, "x.") == ["x.a.b"]
    a, b = preset(), preset()
    b.controller.f_d = 12.0
    b.cell.roller.radius = 0.03
    assert rs.diff_configs(a, b) == [("controller.f_d", 12.0), ("cell.roller.radius", 0.03)]
    assert rs.diff_configs(a, a) == []
    flat = rs._flatten(a)
    assert flat["controller.f_d"] == 10.0 and "controller" not in flat
    assert flat["log_period"] == a.log_period and flat["cell.roller.radius"] == 0.025


def test_the_source_of_a_key_is_its_own_or_its_nearest_parents():
    sources = {"controller": "f.yaml", "controller.pid": "--set", "scenario.duration": "--d"}
    assert rs._source_of("scenario.duration", sources) == "--d"
    assert rs._source_of("controller.pid.kp", sources) == "--set"
    assert rs._source_of("controller.f_d", sources) == "f.yaml"
    assert rs._source_of("controllers.x", sources) == ""  # a prefix is not a parent
    assert rs._source_of("cell.x", sources) == ""
    assert rs._with_source("controller.f_d = -1 bad", sources) == "f.yaml: controller.f_d = -1 bad"
    assert rs._with_source("controller.pid.kp: bad", sources) == "--set: controller.pid.kp: bad"
    assert rs._with_source("f.yaml: controller.x bad", {"f.yaml:": "f.yaml"}) == (
        "f.yaml: controller.x bad"
    )
    assert rs._with_source("other bad", sources) == "other bad"


def test_a_config_built_in_code_is_described_against_its_preset():
    config = preset("II", 2, "pid")
    config.controller.f_d = 12.0
    d = rs.describe_config(config)
    assert (d.scenario, d.test, d.controller) == ("II", 2, "pid")
    assert d.overrides == ["controller.f_d = 12.0"]
    one = preset("I", 1, "pid-nn")
    one.scenario.test = 3  # Scenario I has test 1 only: described as test 1
    d = rs.describe_config(one)
    assert d.test == 1 and d.label.startswith("Scenario I ")
    assert "scenario.test = 3" in d.overrides


def test_the_saved_yaml_is_headed_by_its_preset_and_overrides(tmp_path):
    r = rs.resolve_config(scenario="I", controller="pid", sets=["controller.f_d=9"])
    text = rs.dump_with_provenance(r)
    lines = text.splitlines()
    assert lines[:2] == [
        "# preset: Scenario I (T1–T6, no perturbation), pid",
        "# override: controller.f_d = 9.0 (--set)",
    ]
    assert not lines[2].startswith("#")
    plain = rs.dump_with_provenance(rs.resolve_config())
    assert plain.splitlines()[1] == "# no overrides"
    (tmp_path / "c.yaml").write_text(text)
    assert rs.load_config(tmp_path / "c.yaml") == r.config
