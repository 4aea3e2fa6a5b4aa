"""Which side of a part is laid, and meshes that are not one surface: a reversed open skin is
laid as the up-facing one (the plant collides with the skin the courses are planned on), a
closed part's −z skin is laid when asked for, a hole's split courses and a triangle soup are
said on the terminal, and a soup is refused at once."""

import time

import numpy as np
import pytest
from part_runs import part_config

from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import write_binary_stl
from afp_drake.paths.surface_normals import face_normals
from afp_drake.paths.toolpaths import MAX_PIECES, SKINS, ToolpathParams, plan_courses, plan_lines
from afp_drake.sim.scenario import part_courses, resolve_placement, scenario_paths
from afp_drake.sim.simulation import run_simulation


def grid(size=(0.08, 0.05), n=(33, 21), height=lambda x, y: 0.004 * np.cos(x / 0.05)):
    """An open skin z = height(x, y) over a grid, its faces wound to face +z."""
    x, y = np.meshgrid(
        np.linspace(-size[0] / 2, size[0] / 2, n[0]),
        np.linspace(-size[1] / 2, size[1] / 2, n[1]),
        indexing="ij",
    )
    vertices = np.stack([x, y, height(x, y)], axis=-1).reshape(-1, 3)
    idx = np.arange(n[0] * n[1]).reshape(n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    quads = np.stack([a, b, c, d], axis=-1).reshape(-1, 4)
    return vertices, np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


@pytest.fixture(scope="module")
def skins(tmp_path_factory):
    d = tmp_path_factory.mktemp("skins")
    vertices, faces = grid(n=(17, 11))  # 5 mm triangles: fewer to collide with each step
    up = write_binary_stl(d / "up.stl", vertices, faces)
    down = write_binary_stl(d / "down.stl", vertices, faces[:, ::-1])  # normals away
    return up, down


def test_a_reversed_open_skin_is_laid_as_the_up_facing_one(skins, tmp_path):
    runs = {}
    for stl in skins:
        config = part_config(stl)
        _, courses = part_courses(config)
        config.scenario.courses = [courses[len(courses) // 2].name]  # one course each
        result = run_simulation(
            config, tmp_path / stl.stem, figures=False, progress=False, keep_log=False
        )
        cell_mesh = result.handles.cell.part_mesh
        # the plant collides with the very mesh the courses were planned on, facing the tool
        assert cell_mesh is part_courses(result.handles.config)[0]
        n = face_normals(np.asarray(cell_mesh.mesh.vertices), np.asarray(cell_mesh.mesh.faces))
        assert n[:, 2].min() > 0.9, stl.stem
        runs[stl.stem] = result.summary
    up, down = runs["up"], runs["down"]
    assert down["measured"] and down["warnings"] == up["warnings"]
    # one 60 mm course: its contact phase is short, which is the only warning either has
    assert all(w.startswith("the contact phase lasted") for w in down["warnings"]), down
    assert down["force_mean_n"] == pytest.approx(10.0, abs=0.5)
    assert down["force_mean_n"] == pytest.approx(up["force_mean_n"], rel=1e-6)
    assert down["rmse_xyz_m"] == pytest.approx(up["rmse_xyz_m"], rel=1e-6)


@pytest.mark.parametrize("skin", ["+z", "-z"])
def test_a_closed_part_is_laid_on_the_side_asked_for(tmp_path, skin):
    stl = shapes.curved_sheet(tmp_path / "slab.stl", amplitude=0.004, size=(0.08, 0.05))
    plan = plan_courses(stl, ToolpathParams(approach=SKINS[skin]))
    sign = 1.0 if skin == "+z" else -1.0
    for course in plan.courses:  # on the top or the bottom face, normals out of it
        assert np.all(sign * course.normals[:, 2] > 0.9)
        # the top (z ≥ 0) or the bottom (z ≤ −1 mm) of the 5 mm slab
        assert np.all(sign * (course.positions[:, 2] + 0.0005) > 0)
    assert f"layup side: the skin facing {skin} of the part frame" in plan_lines(plan)[0]
    config = part_config(stl, **{"scenario.toolpaths.skin": skin})
    placed, choice = resolve_placement(config)
    assert choice is not None and choice.courses_ok >= 1  # searched, and layable
    assert placed.cell.part.placement.rpy_WP_deg[0] == (0.0 if skin == "+z" else 180.0)
    for path in scenario_paths(placed):  # in the cell the laid skin faces the robot (up)
        assert np.all(path.normals_W[:, 2] > 0.9)


def test_simulate_says_which_side_it_lays(tmp_path, capsys):
    stl = shapes.curved_sheet(tmp_path / "slab.stl", amplitude=0.004, size=(0.08, 0.05))
    args = ["simulate", "--part", str(stl), "--skin", "-z", "--duration", "0.2"]
    main([*args, "--out", str(tmp_path / "o"), "--no-replay", "--allow-empty"])
    err = capsys.readouterr().err
    assert "layup side: the skin facing -z of the part frame" in err
    assert "--skin +z lays the other side" in err


def test_a_hole_splits_courses_and_the_terminal_says_so(tmp_path, capsys):
    vertices, faces = grid(size=(0.08, 0.08), n=(41, 41), height=lambda x, y: 0 * x)
    centre = vertices[faces].mean(axis=1)
    keep = ~((np.abs(centre[:, 0]) < 0.015) & (np.abs(centre[:, 1]) < 0.015))
    stl = write_binary_stl(tmp_path / "plate_with_hole.stl", vertices, faces[keep])
    assert main(["paths", str(stl), "--out", str(tmp_path / "p")]) == 0
    out = capsys.readouterr().out
    assert "planes cut the skin in more than one course (a hole or a gap)" in out
    plan = plan_courses(stl)
    assert len(plan.summary["split_strips"]) >= 2


@pytest.mark.parametrize("n_triangles", [100, 1000])
def test_a_triangle_soup_is_refused_at_once_with_one_line(tmp_path, capsys, n_triangles):
    rng = np.random.default_rng(0)
    corners = rng.uniform(-0.05, 0.05, (n_triangles, 3, 3)) * [1, 1, 0.1]
    vertices = corners.reshape(-1, 3)
    faces = np.arange(len(vertices)).reshape(-1, 3)
    stl = write_binary_stl(tmp_path / "soup.stl", vertices, faces)
    t0 = time.perf_counter()
    with pytest.raises(
        AfpInputError, match=rf"separate pieces.*triangle soup.*at most {MAX_PIECES}"
    ):
        plan_courses(stl)
    assert main(["paths", str(stl), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "triangle soup" in err[0]
    assert time.perf_counter() - t0 < 10.0
