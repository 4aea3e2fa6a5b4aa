"""The run configuration's own checks (sim/config.py), each refusal word for word and each
limit on both sides: the scenario, its courses, the perturbation, the ply's band and
tolerances, the log's size."""

import math

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim import config as sc
from afp_drake.sim.presets import preset


def _set(config, key, value):
    *path, last = key.split(".")
    obj = config
    for part in path:
        obj = getattr(obj, part)
    setattr(obj, last, value)
    return config


def _refused(key, value, message, base=None):
    config = _set(base or preset(), key, value)
    with pytest.raises(AfpInputError) as e:
        sc.validate_config(config)
    assert str(e.value).startswith(message), str(e.value)


NAN = float("nan")


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("scenario.name", "III", "scenario.name = 'III'; use one of I, II, part"),
        ("scenario.test", 4, "scenario.test = 4; use 1, 2 or 3"),
        ("scenario.test", 0, "scenario.test = 0; use 1, 2 or 3"),
        ("scenario.approach", "fast", "scenario.approach = 'fast'; use 'paper' or 'planned'"),
        (
            "scenario.course_end_margin",
            0.1,
            "scenario.course_end_margin = 0.1 must be in [0, 0.1) m",
        ),
        ("scenario.course_end_margin", -1e-9, "scenario.course_end_margin = -1e-09 must be in"),
        ("scenario.course_end_margin", NAN, "scenario.course_end_margin = nan must be in"),
        (
            "scenario.duration",
            -0.1,
            "scenario.duration = -0.1 must be a finite number of seconds ≥ 0 (0: the approach",
        ),
        ("scenario.duration", NAN, "scenario.duration = nan must be a finite number"),
        (
            "scenario.duration",
            600.5,
            "scenario.duration = 600.5 s is above the 600 s this tool plans",
        ),
        (
            "scenario.perturbation.form",
            "cos",
            "scenario.perturbation.form = 'cos'; use 'one_minus_sin' or 'sin'",
        ),
        (
            "scenario.perturbation.site",
            "roller",
            "scenario.perturbation.site = 'roller'; use one of arm, head",
        ),
        (
            "scenario.perturbation.amplitude",
            -0.5,
            "scenario.perturbation.amplitude = -0.5 must be ≥ 0 N",
        ),
        ("scenario.perturbation.amplitude", NAN, "scenario.perturbation.amplitude = nan must be"),
        (
            "scenario.perturbation.omega",
            math.inf,
            "scenario.perturbation.omega = inf must be finite (rad/s)",
        ),
        ("scenario.perturbation.t_on", -0.01, "scenario.perturbation.t_on = -0.01 must be ≥ 0 s"),
        ("scenario.perturbation.t_on", NAN, "scenario.perturbation.t_on = nan must be ≥ 0 s"),
        ("scenario.perturbation.direction_W", [1.0, 0.0], "scenario.perturbation.direction_W"),
        ("scenario.initial_offset", [0.0, 0.0], "scenario.initial_offset"),
        ("scenario.initial_position", [0.4, 0.1], "scenario.initial_position"),
        (
            "cell.part.stl",
            "",
            "cell.part.stl is empty; give the part's STL file (afp-drake simulate --part "
            "PART.stl, or --set cell.part.stl=PART.stl)",
        ),
        ("cell.part.stl", "no/such.stl", "cell.part.stl: no/such.stl: file not found"),
        ("log_period", 0.0, "log_period = 0.0 must be > 0 s"),
        ("log_period", NAN, "log_period = nan must be > 0 s"),
        (
            "scenario.tow_tension.tension",
            -1.0,
            "scenario.tow_tension.tension = -1.0 must be in [0, 100] N",
        ),
    ],
)
def test_a_bad_field_is_named_with_what_is_valid(key, value, message):
    _refused(key, value, message)


def test_the_limits_themselves_are_valid():
    for key, value in (
        ("scenario.course_end_margin", 0.0),
        ("scenario.course_end_margin", 0.0999),
        ("scenario.duration", 0.0),
        ("scenario.duration", 600.0),
        ("scenario.perturbation.amplitude", 0.0),
        ("scenario.perturbation.t_on", 0.0),
        ("scenario.perturbation.omega", -3.0),
        ("scenario.perturbation.form", "sin"),
        ("scenario.perturbation.site", "head"),
        ("scenario.approach", "planned"),
        ("scenario.initial_position", [0.4, 0.1, 0.45]),
    ):
        sc.validate_config(_set(preset(), key, value))
    long = _set(_set(preset(), "scenario.duration", 600.0), "log_period", 6e-4)
    sc.validate_config(long)  # 600 s in 1e6 samples: the most


def test_the_log_must_fit_in_memory():
    assert sc.log_size_message(100.0, 0.5e-4) == (
        "log_period = 5e-05 s over a 100 s run is 2,000,000 log samples, above 1,000,000; "
        "raise log_period (e.g. 0.001 s) or shorten the run"
    )
    at_limit = _set(_set(preset(), "scenario.duration", 100.0), "log_period", 1e-4)
    sc.validate_config(at_limit)  # 1e6 samples: the most a run may hold
    over = _set(_set(preset(), "scenario.duration", 100.0), "log_period", 0.99e-4)
    with pytest.raises(AfpInputError) as e:
        sc.validate_config(over)
    assert str(e.value) == sc.log_size_message(100.0, 0.99e-4)


@pytest.mark.parametrize("name, which", [("I", "Scenario I has"), ("part", "a part's run has")])
def test_only_scenario_ii_has_tests_2_and_3(name, which):
    config = preset("I") if name == "I" else preset("part")
    _refused(
        "scenario.test",
        2,
        f"scenario.test = 2: {which} one test (1); tests 2 and 3 are Scenario II's",
        base=config,
    )
    sc.validate_config(_set(preset("II"), "scenario.test", 1))


def test_a_searched_placement_is_for_a_parts_run():
    _refused(
        "cell.part.placement.auto",
        True,
        "cell.part.placement.auto = true: the paper's scenarios keep the bundled blade's placement",
    )
    part = _set(preset("part"), "cell.part.stl", sc.BLADE_STL_REL)
    sc.validate_config(_set(part, "cell.part.placement.auto", True))


def test_a_parts_tool_paths_are_checked_with_their_key():
    _refused("scenario.toolpaths.spacing", -0.01, "scenario.toolpaths.spacing", base=preset("part"))
    _refused(
        "scenario.toolpaths.skin",
        "+x",
        "scenario.toolpaths.skin = '+x'; use +z or -z",
        base=preset("part"),
    )
    paper = _set(preset("II"), "scenario.toolpaths.spacing", -0.01)
    sc.validate_config(paper)  # the paper's scenarios do not plan: ignored


def test_toolpath_params_are_the_planners():
    t = sc.ToolpathConfig(spacing=0.012, n_max=50, method="vertices", max_tilt_deg=45, skin="-z")
    p = t.params()
    assert (p.spacing, p.n_max, p.method, p.max_tilt_deg) == (0.012, 50, "vertices", 45.0)
    assert type(p.spacing) is float and type(p.n_max) is int and type(p.max_tilt_deg) is float
    np.testing.assert_array_equal(p.approach, sc.SKINS["-z"])
    np.testing.assert_array_equal(sc.ToolpathConfig().params().approach, sc.SKINS["+z"])


COURSES = [
    (["T1", "T1"], "scenario.courses = ['T1', 'T1'] names a course twice"),
    (
        [],
        "scenario.courses is empty; give at least one course (T1-T6, or a course name of the "
        "bundled blade's plan, T01-T41)",
    ),
    (["all"], "scenario.courses = ['all'] is for a part's run; the paper's scenarios lay T1-T6"),
    (["T1", "all"], "scenario.courses = ['T1', 'all']: 'all' stands alone (every course)"),
    (["X1"], "scenario.courses: 'X1' is not a course name; courses are named T01, T02, …"),
    (["T1a"], "scenario.courses: 'T1a' is not a course name"),
    (
        ["T42"],
        "scenario.courses: 'T42' is not a course of the bundled blade; its courses are T01-T41 "
        "(T1 = T36, ",
    ),
    (["T00"], "scenario.courses: 'T00' is not a course of the bundled blade"),
    (["T7"], "scenario.courses: 'T7' is not a course of the bundled blade"),
    (["T041"], "scenario.courses: 'T041' is not a course of the bundled blade"),
]


@pytest.mark.parametrize("courses, message", COURSES)
def test_course_names(courses, message):
    _refused("scenario.courses", courses, message)


def test_course_names_that_are_valid():
    for courses in (["T01"], ["T41"], ["T1", "T6", "T20"], ["T24", "T3"]):
        sc.validate_course_names(sc.ScenarioConfig(courses=courses))
    part = sc.ScenarioConfig(name="part", courses=[])
    sc.validate_course_names(part)  # a part's run: [] for the middle courses
    for courses in (["all"], ["T99"], ["T7"]):
        sc.validate_course_names(sc.ScenarioConfig(name="part", courses=courses))
    other = sc.ScenarioConfig(courses=["T99"])
    sc.validate_course_names(other, bundled_blade=False)  # checked when planned
    with pytest.raises(AfpInputError, match="'all' stands alone"):
        sc.validate_course_names(sc.ScenarioConfig(name="part", courses=["all", "T1"]))
    with pytest.raises(AfpInputError, match="not a course name"):
        sc.validate_course_names(sc.ScenarioConfig(name="part", courses=["t1"]))


def test_the_bundled_blade_is_recognised_by_either_path(tmp_path):
    from afp_drake import PROJECT_ROOT

    absolute = _set(preset(), "cell.part.stl", str(PROJECT_ROOT / sc.BLADE_STL_REL))
    _refused(
        "scenario.courses",
        ["T99"],
        "scenario.courses: 'T99' is not a course of the bundled blade",
        base=absolute,
    )
    copy = tmp_path / "blade.stl"
    copy.write_bytes((PROJECT_ROOT / sc.BLADE_STL_REL).read_bytes())
    other = _set(_set(preset(), "cell.part.stl", str(copy)), "scenario.courses", ["T99"])
    sc.validate_config(other)  # another part: its courses are checked when planned


def test_the_band_is_the_spacing_unless_tows_are_given():
    assert sc.PlyConfig().band_width(0.01) == pytest.approx(0.01)
    assert sc.PlyConfig(tows_per_band=4).band_width(0.012) == pytest.approx(0.012)
    assert sc.PlyConfig(tow_width=0.003, tows_per_band=4).band_width(0.01) == pytest.approx(0.012)
    assert sc.PlyConfig(tow_width=0.0064).band_width(0.01) == pytest.approx(0.0064)


PLY = [
    ("tow_width", -1e-6, "ply.tow_width = -1e-06 must be in [0, 0.1] m (0: the planner's spacing)"),
    ("tow_width", 0.1001, "ply.tow_width = 0.1001 must be in [0, 0.1] m"),
    ("tow_width", NAN, "ply.tow_width = nan must be"),
    ("tows_per_band", 0, "ply.tows_per_band = 0 must be an integer in [1, 64]"),
    ("tows_per_band", 65, "ply.tows_per_band = 65 must be an integer in [1, 64]"),
    ("tows_per_band", 2.0, "ply.tows_per_band = 2.0 must be an integer in [1, 64]"),
    ("profile_bins", 1, "ply.profile_bins = 1 must be an integer in [2, 200]"),
    ("profile_bins", 201, "ply.profile_bins = 201 must be an integer in [2, 200]"),
    ("profile_bins", 20.0, "ply.profile_bins = 20.0 must be an integer"),
    ("gap_tolerance", -1e-6, "ply.gap_tolerance = -1e-06 must be in [0, 0.05] m"),
    ("overlap_tolerance", 0.0501, "ply.overlap_tolerance = 0.0501 must be in [0, 0.05] m"),
    ("start_end_tolerance", NAN, "ply.start_end_tolerance = nan must be in [0, 0.05] m"),
    ("pressure_fraction", 1.01, "ply.pressure_fraction = 1.01 must be in [0, 1]"),
    ("pressure_fraction", -0.01, "ply.pressure_fraction = -0.01 must be in [0, 1]"),
    ("pressure_fraction", NAN, "ply.pressure_fraction = nan must be in [0, 1]"),
    ("min_pressure", -1.0, "ply.min_pressure = -1.0 must be ≥ 0 Pa"),
    ("min_pressure", NAN, "ply.min_pressure = nan must be ≥ 0 Pa"),
    ("band_pct", 100.5, "ply.band_pct = 100.5 must be in [0, 100] %"),
    ("length_pct", -0.5, "ply.length_pct = -0.5 must be in [0, 100] %"),
    ("length_pct", NAN, "ply.length_pct = nan must be in [0, 100] %"),
]


@pytest.mark.parametrize("name, value, message", PLY)
def test_ply_fields(name, value, message):
    p = sc.PlyConfig()
    setattr(p, name, value)
    with pytest.raises(AfpInputError) as e:
        sc.validate_ply(p)
    assert str(e.value).startswith(message), str(e.value)
    with pytest.raises(AfpInputError, match=rf"^x\.{name} = "):
        sc.validate_ply(p, "x")


def test_ply_limits_are_valid():
    for name, value in (
        ("tow_width", 0.0),
        ("tow_width", 0.1),
        ("tows_per_band", 1),
        ("tows_per_band", 64),
        ("profile_bins", 2),
        ("profile_bins", 200),
        ("gap_tolerance", 0.0),
        ("gap_tolerance", 0.05),
        ("pressure_fraction", 0.0),
        ("pressure_fraction", 1.0),
        ("min_pressure", 0.0),
        ("band_pct", 0.0),
        ("band_pct", 100.0),
        ("length_pct", 100.0),
    ):
        p = sc.PlyConfig()
        setattr(p, name, value)
        sc.validate_ply(p)
