"""`afp-drake reproduce` end to end on short runs: its table, its figures, and a figure
that stays readable when no run reaches contact."""

import csv

import matplotlib.image
import numpy as np
import pytest

from afp_drake import PROJECT_ROOT
from afp_drake.studies import reproduce as reproduce_module
from afp_drake.studies.paper_figures import rmse_bars


@pytest.fixture(scope="module")
def short_reproduce(tmp_path_factory, monkeypatch_module):
    out = tmp_path_factory.mktemp("reproduce")
    # Scenario II only, 4.3 s each: the approach, the landing and 0.6 s on the course (the
    # full set is make reproduce).
    monkeypatch_module.setattr(
        reproduce_module, "RUNS", tuple(("II", t, c) for t in (1, 3) for c in ("pid", "pid-nn"))
    )
    return out, reproduce_module.reproduce(out, jobs=2, duration=4.3)


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_reproduce_writes_the_table_and_the_figures(short_reproduce):
    out, rows = short_reproduce
    assert len(rows) == 4 and all(r.get("completed") for r in rows)
    with open(out / "table.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["run"] for r in table] == [
        "Scenario II test 1 pid",
        "Scenario II test 1 pid-nn",
        "Scenario II test 3 pid",
        "Scenario II test 3 pid-nn",
    ]
    for name in ("rmse_bars.png", "compare_test1.png", "compare_test3.png"):
        image = matplotlib.image.imread(out / name)
        assert image.shape[0] > 200 and np.ptp(image) > 0.5, name  # drawn, not blank


@pytest.mark.parametrize("values", [[float("nan")] * 6, [6.4e-3, 7.9e-5] * 3])
def test_rmse_bars_axis_is_never_inverted(tmp_path, monkeypatch, values):
    """With no run in contact (e.g. reproduce --duration 1) the figure says so on a
    linear axis; with values, a log axis from below the smallest bar, bottom < top."""
    import afp_drake.studies.paper_figures as figures

    saved = {}
    real_save = figures.save_figure

    def capture(fig, path):
        saved["ax"] = fig.axes[0]
        saved["scale"], saved["ylim"] = fig.axes[0].get_yscale(), fig.axes[0].get_ylim()
        real_save(fig, path)

    monkeypatch.setattr(figures, "save_figure", capture)
    rows = [
        {"scenario": "II", "test": k, "controller": c, "rmse_xyz_m": v}
        for (k, c), v in zip(
            [(k, c) for k in (1, 2, 3) for c in ("pid", "pid-nn")], values, strict=True
        )
    ]
    rmse_bars(rows, tmp_path / "bars.png")
    bottom, top = saved["ylim"]
    assert bottom < top
    if np.isnan(values).all():
        assert saved["scale"] == "linear"
        assert any("no run reached contact" in t.get_text() for t in saved["ax"].texts)
    else:
        assert saved["scale"] == "log" and bottom <= 7.9e-2 < 6.4 <= top


def test_claims_are_read_from_the_runs_summaries(short_reproduce):
    """claims.md / claims.csv come from the summaries: every 'ours' is a summary's figure,
    and changing a summary changes the row."""
    from afp_drake.studies.claims import claims

    out, rows = short_reproduce
    with open(out / "claims.csv") as f:
        table = {r["id"]: r for r in csv.DictReader(f)}
    assert (out / "claims.md").read_text().count("\n| ") >= len(table)
    by = {(r["test"], r["controller"]): r for r in rows}
    nn1 = by[(1, "pid-nn")]
    assert np.isfinite(nn1["rmse_xyz_m"]), "the short runs reach the course"
    assert float(table["II.nn.t1"]["ours_value"]) == pytest.approx(nn1["rmse_xyz_m"] * 1e3)
    cut = 100 * (1 - by[(3, "pid-nn")]["rmse_xyz_m"] / by[(3, "pid")]["rmse_xyz_m"])
    assert float(table["II.nn.t3"]["ours_value"]) == pytest.approx(cut, nan_ok=True)  # PID: later
    assert table["II.nn.t3"]["verdict"] == ("met" if cut >= 96.0 else "not met")
    # The same rows from edited summaries: the verdict follows the number.
    edited = [dict(r) for r in rows]
    for r in edited:
        if (r["test"], r["controller"]) == (1, "pid-nn"):
            r["rmse_xyz_m"] = 1e-3  # 1 mm: above the paper's 0.2573 mm
    again = {c["id"]: c for c in claims(edited)}
    assert again["II.nn.t1"]["ours_value"] == pytest.approx(1.0)
    assert again["II.nn.t1"]["verdict"] == "not met"
    for r in edited:
        if (r["test"], r["controller"]) == (1, "pid-nn"):
            r["rmse_xyz_m"] = 1e-4
    assert {c["id"]: c for c in claims(edited)}["II.nn.t1"]["verdict"] == "met"
    # Runs that are not there are said to be missing, not invented.
    assert table["II.literal"]["verdict"] == "not comparable"
    assert "no paper-literal run" in table["II.literal"]["why"]


def test_results_claims_table_is_generated_from_the_committed_summaries():
    import json

    from afp_drake.studies.claims import claims
    from afp_drake.studies.claims_table import claims_markdown, doc_block

    root = PROJECT_ROOT
    rows = json.loads((root / "docs" / "reproduce_summaries.json").read_text())
    assert doc_block(root / "docs" / "results.md") == claims_markdown(claims(rows))


@pytest.mark.parametrize(
    "text, message",
    [
        ("{not json", "summaries.json: not JSON"),
        ('{"a": 1}', "expected a list of run summaries"),
        (
            '[{"scenario": "II", "test": 1, "controller": "pid-nn", "rmse_xyz_m": 1e-4}]',
            "lacks a field",
        ),
    ],
)
def test_claims_from_a_bad_summaries_file_is_one_clear_error(tmp_path, text, message):
    import argparse

    from afp_drake.cli.claims import _run_cli
    from afp_drake.errors import AfpInputError

    (tmp_path / "summaries.json").write_text(text)
    with pytest.raises(AfpInputError, match=message):
        _run_cli(argparse.Namespace(source=str(tmp_path), doc="", keep_summaries=""))
    with pytest.raises(AfpInputError, match="run afp-drake reproduce"):
        _run_cli(argparse.Namespace(source=str(tmp_path / "none"), doc="", keep_summaries=""))
