"""A short ply on the bundled blade: two neighbouring courses trimmed to 0.1 m, laid, judged
and resumed; a course out of reach reported, not run; serial and Dask plies alike."""

import dataclasses
import filecmp
import json
import shutil

import numpy as np
import pytest
from pydrake.geometry import Meshcat

from afp_drake import DATA_DIR
from afp_drake.cell.compaction import band_centre
from afp_drake.sim.log_signals import DIAGNOSTICS_EVERY
from afp_drake.sim.resolve import resolve_config
from afp_drake.studies.ply import course_config, lay_ply, plan_ply
from afp_drake.studies.ply_quality import Band
from afp_drake.studies.ply_report import part_in_world
from afp_drake.studies.ply_scene import ply_scene

SHORT = {
    "cell.part.stl": str(DATA_DIR / "blade_section.stl"),
    "cell.part.placement.auto": True,
    "scenario.course_end_margin": 0.09,  # 0.1 m of each 0.28 m course
    "trajectory.feed_rate": 0.02,
}


def short_ply_base(**extra):
    return resolve_config("part", 1, "pid-nn", None, {**SHORT, **extra}).config


@pytest.fixture(scope="module")
def ply(tmp_path_factory):
    out = tmp_path_factory.mktemp("ply")
    return lay_ply(
        out, short_ply_base(), "T20-T21", executor="serial", progress=False, keep_logs=True
    )


def test_a_short_ply_is_laid_and_judged(ply):
    out = ply.out_dir
    for name in ("ply.md", "ply.csv", "ply_pairs.csv", "ply_map.png", "compaction.png", "ply.html"):
        assert (out / name).stat().st_size > 0, name
    meshcat = Meshcat()  # the scene ply.html is the page of
    assert ply_scene(meshcat, ply, *part_in_world(ply.plan.config)) == 2
    for path in ("/part", "/as_laid/T20", "/as_laid/T21", "/planned/T20"):
        assert meshcat.HasPath(path), path
    v = ply.verdict
    assert (v["courses_laid"], v["courses_failed"], v["pairs"]) == (2, 0, 1)
    # planned edge to edge; laid within 0.5 mm of the plan (the bar) everywhere
    pair = ply.pairs[0]
    assert pair["pair"] == "T20-T21"
    assert pair["planned_max_gap_mm"] < 0.01 and pair["planned_max_overlap_mm"] < 0.01
    assert 0.0 < pair["laid_minus_planned_max_mm"] < 0.5
    assert pair["laid_side_by_side_m"] == pytest.approx(0.1, abs=0.01)
    for row in ply.courses:
        assert row["status"] == "laid"
        assert row["length_m"] == pytest.approx(row["planned_length_m"], abs=2e-3)
        assert row["start_end_pass"], row
        # 10 N under a 30 mm roller: the 10 mm band pressed evenly all along
        assert row["compacted_length_pct"] >= 95.0
        assert row["pressure_cv_median"] < 0.05
        assert 5e4 < row["pressure_mean_pa"] < 2e5
        # the pressure over the faces that carry force against ContactResults' force
        # (median along the course; measured 0.13-0.14 %, the bar 1 %)
        assert row["elastic_force_error_pct"] < 0.5
        assert row["fibre_angle_max_deg"] < 5.0
        # the planned motion: the roller's least is the descent's end, 5 mm above the
        # course's start (the touch-down stand-off); the arm and head stay farther
        assert row["motion_clearance_mm"] == pytest.approx(5.0, abs=0.2)
        assert row["arm_clearance_mm"] > 20.0 and row["arm_clearance_where"]
    assert v["motion_clearance_min_mm"] == pytest.approx(5.0, abs=0.2)
    text = (out / "ply.md").read_text()
    assert "| T20-T21 |" in text and "![ply_map.png](ply_map.png)" in text


def test_as_laid_arrays(ply):
    with np.load(ply.out_dir / "runs" / "T20" / "as_laid.npz") as a:
        centre, planned = a["centre"], a["planned_centre"]
        assert str(a["name"]) == "T20"
        assert float(a["band_width"]) == pytest.approx(0.010)
        assert a["profiles"].shape[1] == 20
        assert len(a["profile_s"]) == len(a["profiles"]) > 100
        # stations 0.5 mm apart along 0.1 m (the last one where pressing ends), on the
        # planned course to within a millimetre
        steps = np.linalg.norm(np.diff(centre, axis=0), axis=1)
        assert 180 < len(steps) < 220
        assert steps[:-1].min() >= 0.5e-3 and steps.max() < 0.6e-3
        # the probe sampled about the same centre line (the roller's mid-plane)
        t_profile = np.interp(a["profile_s"], np.r_[0, np.cumsum(steps)], a["t"])
        assert len(t_profile) == len(a["profile_centre"])
        d_mid = np.min(
            np.linalg.norm(a["profile_centre"][:, None, :] - centre[None, :, :], axis=2), axis=1
        )
        assert np.median(d_mid) < 0.3e-3  # within a station's spacing
        dense = Band("plan", planned, a["planned_normal"], 0.01).resampled(1e-4).centre
        d = np.min(np.linalg.norm(centre[:, None, :] - dense[None, :, :], axis=2), axis=1)
        assert d.max() < 1e-3


def test_the_probe_samples_about_the_roller_mid_plane(ply):
    with np.load(ply.out_dir / "runs" / "T21" / "log.npz") as log:
        prof, t = log["compaction"], log["t"]
        k = np.flatnonzero((np.arange(len(t)) % DIAGNOSTICS_EVERY == 0) & (prof[:, 24] > 0.5))
        assert len(k) > 500
        lateral = log["task_frame"][k][:, [7, 10, 13]]  # R_WT (row-major) column y_T
        expected = band_centre(log["p_contact_W"][k], log["p_WC"][k], lateral)
        assert np.abs(prof[k, 21:24] - expected).max() < 1e-9
        # and the as-laid centre line is on the same plane: C's lateral position
        shift = np.sum((log["p_WC"][k] - prof[k, 21:24]) * lateral, axis=1)
        assert np.abs(shift).max() < 1e-9


def test_a_neighbour_not_laid_fails_its_pairs(ply):
    from afp_drake.studies.ply import _missing_pairs

    band = Band(
        "T20", np.zeros((2, 3)) + [[0, 0, 0], [0.1, 0, 0]], np.tile([0, 0, 1.0], (2, 1)), 0.01
    )
    (row,) = _missing_pairs(ply.plan, {"T20": band})
    assert row == {"pair": "T20-T21", "pass": False, "not_laid": "T21"}
    assert _missing_pairs(ply.plan, {"T20": band, "T21": band}) == []


def test_a_ply_resumes(ply):
    before = (ply.out_dir / "ply.csv").read_text()
    again = lay_ply(
        ply.out_dir, short_ply_base(), courses="T20-T21", executor="serial", progress=False
    )
    assert again.ran == 0
    assert (ply.out_dir / "ply.csv").read_text().splitlines()[1:] == before.splitlines()[1:]


def test_a_chained_ply_carries_the_nets_weights(ply, tmp_path):
    out = tmp_path / "chained"
    shutil.copytree(ply.out_dir, out)
    chained = lay_ply(
        out,
        short_ply_base(),
        "T20-T21",
        executor="serial",
        progress=False,
        keep_logs=True,
        chained=True,
    )
    # T20 starts from the seeded pattern as before (read back); T21 from T20's end
    assert chained.ran == 1 and chained.chained
    start = out / "runs" / "T20" / "weights.npz"
    assert str(start.resolve()) in (out / "runs" / "T21" / "config.yaml").read_text()
    saved = np.load(start)["nn_position"]
    log = np.load(out / "runs" / "T21" / "log.npz")
    first = log["nn_position_weight_norm"][0]
    assert np.allclose(first, np.linalg.norm(saved, axis=1), rtol=1e-9)
    independent = np.load(ply.out_dir / "runs" / "T21" / "log.npz")
    assert not np.allclose(independent["nn_position_weight_norm"][0], first)
    assert "Chained" in (out / "ply.md").read_text()
    assert {r["course"]: r["status"] for r in chained.courses} == {"T20": "laid", "T21": "laid"}


def test_a_real_cell_is_commissioned_once_for_the_ply(monkeypatch):
    import afp_drake.studies.ply as ply_module

    calls = []

    class Found:  # what commissioning returns: the identified cell, applied to a config
        report = {"steps": ["part registration"]}

        def applied(self, config):
            out = dataclasses.replace(config)
            out.cell = dataclasses.replace(
                config.cell,
                identified=dataclasses.replace(
                    config.cell.identified,
                    part_p_WP=[0.381, -0.008, 0.159],
                    part_rpy_WP_deg=[0.0, 0.0, 90.0],
                ),
            )
            return out

    def fake_commission(run, progress=True):
        calls.append(run.config.scenario.courses)
        return Found()

    monkeypatch.setattr(ply_module, "commission", fake_commission)
    base = short_ply_base(**{"commission.enabled": True})
    plan = plan_ply(base, "T20-T21")
    assert calls == [["T20", "T21"]]  # once, over the ply's courses
    config = course_config(plan, "T21")
    assert not config.commission.enabled  # each course lays with what was found
    assert config.cell.identified.part_p_WP == [0.381, -0.008, 0.159]
    assert plan.commissioning == {"steps": ["part registration"]}


@pytest.mark.slow
def test_a_real_cell_ply_lays_with_one_commissioning(tmp_path):
    base = resolve_config("part", 1, "pid-nn", None, SHORT, (), None, "real").config
    result = lay_ply(tmp_path, base, "T20-T21", executor="serial", progress=False)
    assert result.verdict["courses_laid"] == 2
    text = (tmp_path / "ply.md").read_text()
    assert "Commissioned once before the ply" in text and "part at p_WP" in text
    for name in ("T20", "T21"):
        summary = json.loads((tmp_path / "runs" / name / "summary.json").read_text())
        assert "commissioning" not in summary  # the course did not commission again


def test_a_course_out_of_reach_is_reported_not_run():
    base = short_ply_base(
        **{"cell.part.placement.auto": False, "cell.part.placement.p_WP": [0.62, 0.0, 0.16]}
    )
    plan = plan_ply(base, "T01,T20,T41")
    assert plan.unreachable, "placed 0.62 m out, some course is out of reach"
    for name, why in plan.unreachable.items():
        assert name in why and "s =" in why
    assert set(plan.courses) | set(plan.unreachable) == {"T01", "T20", "T41"}
    one = course_config(plan, "T20")
    assert one.scenario.courses == ["T20"] and one.ply.log_compaction
    assert one.cell.part.placement.p_WP == [0.62, 0.0, 0.16]


@pytest.mark.slow
def test_serial_and_dask_plies_write_the_same_files(tmp_path):
    base = short_ply_base()
    a = lay_ply(tmp_path / "serial", base, "T20-T22", executor="serial", progress=False)
    b = lay_ply(tmp_path / "dask", base, "T20-T22", workers=2, progress=False)
    assert a.verdict == b.verdict
    for name in ("ply_pairs.csv",):
        assert filecmp.cmp(tmp_path / "serial" / name, tmp_path / "dask" / name, shallow=False)
    rows_a = [{k: v for k, v in r.items() if k != "cpu_time_s"} for r in a.courses]
    rows_b = [{k: v for k, v in r.items() if k != "cpu_time_s"} for r in b.courses]
    assert rows_a == rows_b
    for course in ("T20", "T21", "T22"):
        x = np.load(tmp_path / "serial" / "runs" / course / "as_laid.npz")
        y = np.load(tmp_path / "dask" / "runs" / course / "as_laid.npz")
        for key in x.files:
            assert np.array_equal(x[key], y[key]), (course, key)
