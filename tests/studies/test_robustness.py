"""`afp-drake robustness` end to end on a short study (two cases, two controllers, 1.5 s
each, the roller in contact from 0.2 s), and its inputs and tables."""

import csv
import math
from types import SimpleNamespace

import pytest

from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.studies import robustness as rb

SHORT_SETS = (
    "trajectory.touchdown_standoff=0",
    "scenario.initial_offset=[0,0,0.001]",
)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    argv = ["robustness", "--controllers", "pid,pid-nn", "--cases", "ft_bias", "--duration"]
    argv += ["1.5", "--out", str(out), "--workers", "2"]
    for item in SHORT_SETS:
        argv += ["--set", item]
    assert main(argv) == 0
    return out


def test_short_study_writes_its_table_figure_and_ratios(study):
    rows = list(csv.DictReader(open(study / "robustness.csv")))
    assert [(r["case"], r["controller"]) for r in rows] == [
        ("nominal", "pid"),
        ("ft_bias", "pid"),
        ("nominal", "pid-nn"),
        ("ft_bias", "pid-nn"),
    ]
    assert all(not r["error"] for r in rows)
    for r in rows:
        assert float(r["rmse_xyz_m"]) > 0 and math.isfinite(float(r["force_rmse_pct"]))
        ratio = float(r["force_rmse_pct_ratio"])
        nominal = next(
            n for n in rows if n["case"] == "nominal" and n["controller"] == r["controller"]
        )
        assert ratio == pytest.approx(float(r["force_rmse_pct"]) / float(nominal["force_rmse_pct"]))
    # The 0.2 N bias along the tool axis (drifting 0.005 N/s): the part feels 0.2 N more
    # than the sensor reads (PID+NN is in contact from 0.2 s; PID lands later).
    gap = {
        r["case"]: float(r["force_mean_n"]) - float(r["sensor_force_mean_n"])
        for r in rows
        if r["controller"] == "pid-nn"
    }
    assert gap["nominal"] == pytest.approx(0.0, abs=0.01)
    assert gap["ft_bias"] == pytest.approx(0.2 + 0.005 * 0.85, abs=0.02)
    md = (study / "robustness.md").read_text()
    assert "| ft_bias | pid-nn |" in md and "Bar (pid-nn)" in md
    assert (study / "robustness.png").stat().st_size > 10_000


def test_a_second_study_resumes_every_run(study, capsys):
    argv = ["robustness", "--controllers", "pid,pid-nn", "--cases", "ft_bias", "--duration"]
    argv += ["1.5", "--out", str(study), "--workers", "1"]
    for item in SHORT_SETS:
        argv += ["--set", item]
    assert main(argv) == 0
    assert "(0 run now" in capsys.readouterr().out


def test_bad_input_is_named(tmp_path, capsys):
    for argv, message in (
        (["--controllers", "pid,nope"], "'nope' is not a controller"),
        (["--controllers", "pid,pid"], "names a controller twice"),
        (["--cases", "wind"], "'wind' is not a case"),
        (["--set", "cell.payload.mass=-1"], "cell.payload.mass"),
        (["--workers", "0"], "--workers 0"),
        (["--duration", "-1"], "--duration"),
    ):
        assert main(["robustness", "--out", str(tmp_path), *argv]) == 2
        assert message in capsys.readouterr().err


def test_every_case_is_a_valid_disturbance_of_every_controller():
    points = rb.make_points("II", 3, list(rb.DEFAULT_CONTROLLERS), list(rb.CASES))
    assert len(points) == len(rb.CASES) * len(rb.DEFAULT_CONTROLLERS)
    assert len({p.run_id for p in points}) == len(points)  # every run is its own
    nominal = {p.values["controller"]: p.config for p in points if p.values["case"] == "nominal"}
    for p in points:  # each case changes the preset, the nominal case does not
        differs = p.config != nominal[p.values["controller"]]
        assert differs == (p.values["case"] != "nominal"), p.values


def test_bar_lines_name_what_breaks():
    rows = [
        {"case": "nominal", "controller": "pid-nn", "error": ""},
        {
            "case": "a",
            "controller": "pid-nn",
            "error": "",
            "rmse_xyz_m_ratio": 1.2,
            "force_rmse_pct_ratio": 1.4,
            "contact_losses": 0,
            "nn_diverged": False,
        },
        {
            "case": "b",
            "controller": "pid-nn",
            "error": "",
            "rmse_xyz_m_ratio": 3.0,
            "force_rmse_pct_ratio": 1.0,
            "contact_losses": 2,
            "nn_diverged": True,
        },
        {"case": "b", "controller": "pid", "error": "", "rmse_xyz_m_ratio": 9.0},
    ]
    assert rb.bar_lines(rows) == [
        "- a: holds",
        "- b: **breaks**: path RMSE 3× nominal, 2 contact losses, NN diverged",
    ]


def test_parse_cases_keeps_the_nominal_run():
    assert rb.parse_cases("tow_tension") == ["nominal", "tow_tension"]
    assert rb.parse_cases("payload+commission") == [
        "nominal",
        "nominal+commission",
        "payload+commission",
    ]
    with pytest.raises(AfpInputError):
        rb.parse_controllers("")


def test_commissioned_cases_are_compared_with_the_commissioned_nominal():
    """A commissioned case's ratios are to nominal+commission's run when the study has it
    (the disturbance, not commissioning's own errors), nominal+commission's to nominal's,
    and every other case's to nominal's."""
    force = {"nominal": 0.2, "nominal+commission": 0.25, "payload+commission": 0.3, "ft_bias": 0.4}
    points = [
        SimpleNamespace(values={"case": c, "controller": "pid-nn"}, run_id=f"r{k}")
        for k, c in enumerate(force)
    ]
    summaries = {p.run_id: {"force_rmse_pct": force[p.values["case"]]} for p in points}
    rows = {r["case"]: r for r in rb.table_rows(points, summaries)}
    expected = {
        "nominal": ("nominal", 1.0),
        "nominal+commission": ("nominal", 1.25),
        "payload+commission": ("nominal+commission", 1.2),
        "ft_bias": ("nominal", 2.0),
    }
    for case, (ref, ratio) in expected.items():
        assert rows[case]["ratio_to"] == ref
        assert rows[case]["force_rmse_pct_ratio"] == pytest.approx(ratio)
    # without nominal+commission in the study, nominal is the reference
    rows = rb.table_rows([points[0], points[2]], summaries)
    assert rows[1]["ratio_to"] == "nominal"
    assert rows[1]["force_rmse_pct_ratio"] == pytest.approx(1.5)
    rows[1]["rmse_xyz_m_ratio"] = 1.0
    rows[1]["force_rmse_pct_ratio"] = 1.6
    assert rb.bar_lines(rows) == ["- payload+commission: **breaks**: force RMSE 1.6× nominal"]
