"""What the command line tells a user: units that contradict the part, the repairs made
to a mesh, a summary without lines that do not apply, defaults in --help."""

import numpy as np
from conftest import cylinder_patch, save

from afp_drake.cli import build_parser, main
from afp_drake.sim.outputs import format_summary


def test_units_mm_on_a_part_in_metres_points_at_the_units(tmp_path, capsys):
    stl = save(cylinder_patch(), tmp_path / "metres.stl")  # a 0.3 m part
    code = main(["paths", stl, "--units", "mm", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert "which says metres" in err and "--units m" in err
    assert "no course could be laid" not in err


def test_paths_says_what_it_repaired(tmp_path, capsys):
    mesh = cylinder_patch()
    faces = mesh.faces.copy()
    faces[::7] = faces[::7, ::-1]  # every 7th face wound the wrong way
    mesh.faces = faces
    stl = save(mesh, tmp_path / "flipped.stl")
    assert main(["paths", stl, "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    flipped = int(np.ceil(len(faces) / 7))
    assert "units: m" in out
    assert f"repaired: flipped {flipped} faces" in out


def test_a_pid_summary_has_no_nn_line_and_a_pid_nn_one_has():
    base = {"scenario": "II", "test": 1, "sim_time_s": 1.0, "rmse_xyz_m": 1e-3}
    assert "NN diverged" not in format_summary({**base, "controller": "pid"})
    assert "NN diverged" in format_summary({**base, "controller": "pid-nn"})


def test_help_shows_defaults():
    parser = build_parser()
    sub = parser._subparsers._group_actions[0].choices  # noqa: SLF001
    assert "(default: 0.01)" in sub["paths"].format_help()
    assert "(default: results/simulate)" in sub["simulate"].format_help()
    assert "1: 0 N, 2: 1 N, 3: 5 N" in " ".join(sub["simulate"].format_help().split())
