"""Registration by touch without the dynamics: touches made exactly on a part at a known
pose are fitted back to it; a plan blind to a DoF is refused naming it; the roller's
compression model agrees with the press rig."""

import re

import numpy as np
import pytest
import trimesh
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake.cell.config import RollerConfig
from afp_drake.cell.press_rig import roller_compression
from afp_drake.cell.roller_model import RollerCompression
from afp_drake.errors import AfpInputError
from afp_drake.paths.toolpath_io import Course
from afp_drake.planning.registration import (
    RollerProbe,
    TouchModel,
    course_point_error,
    face_probes,
    fit_part_pose,
    pose_jacobian,
    pose_perturbed,
    rotation_error_deg,
    side_directions,
    skin_probes,
    unseen_dof_message,
)

ROLLER = RollerProbe.cylinder(0.025, 0.030)
X_WP0 = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), [0.35, 0.0, 0.18])
DOWN_P = X_WP0.rotation().inverse() @ np.array([0.0, 0.0, -1.0])


def _dome(radius=0.4, size=(0.24, 0.3), thickness=0.04, n=25):
    """A closed solid whose top is a sphere cap (doubly curved: the skin sees x and y
    only weakly, z and the tilts well) with flat side faces."""
    xs = np.linspace(-size[0] / 2, size[0] / 2, n)
    ys = np.linspace(-size[1] / 2, size[1] / 2, n)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = np.sqrt(radius**2 - X**2 - 0.3 * Y**2) - radius
    top = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    box = trimesh.creation.box([size[0], size[1], thickness])
    box.apply_translation([0, 0, -thickness / 2 - 0.02])
    hull = trimesh.convex.convex_hull(np.vstack([top, box.vertices]))
    return hull


def _courses(part, n=5):
    """Straight courses along x over the top at a few y, with the surface's normals."""
    out = []
    for k, y in enumerate(np.linspace(-0.1, 0.1, n)):
        x = np.linspace(-0.1, 0.1, 41)
        origins = np.column_stack([x, np.full_like(x, y), np.full_like(x, 0.1)])
        locations, rays, tris = part.ray.intersects_location(
            origins, np.tile([0.0, 0.0, -1.0], (len(x), 1)), multiple_hits=False
        )
        order = np.argsort(rays)
        p = locations[order]
        normals = part.face_normals[tris[order]]
        out.append(Course.from_points(f"T{k + 1:02d}", p, normals))
    return out


def _exact_touch(model, probe, X_true):
    """The roller pose along the probe's line where its contact line's middle just
    touches the part at X_true (bisection on the line gap)."""
    X_PC = probe.X_PC_at_touch()
    X_nominal = X_WP0 @ X_PC
    u_W = X_WP0.rotation() @ probe.u_P
    line = model.contact_line(probe.p_C_contact)
    lo, hi = -0.015, 0.015

    def at(s):
        return RigidTransform(X_nominal.rotation(), X_nominal.translation() + s * u_W)

    assert model.line_gap(X_true, at(lo), line) > 0 > model.line_gap(X_true, at(hi), line)
    for _ in range(32):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if model.line_gap(X_true, at(mid), line) > 0 else (lo, mid)
    return at(0.5 * (lo + hi))


def _nominal_jacobian(model, probes):
    return pose_jacobian(
        model,
        [X_WP0 @ p.X_PC_at_touch() for p in probes],
        X_WP0,
        np.zeros(6),
        [model.contact_line(p.p_C_contact) for p in probes],
    )


@pytest.fixture  # function scope: a module fixture maps `make mutate`'s mutants to
# the first test that asks for it only
def dome_plan():
    part = _dome()
    courses = _courses(part)
    model = TouchModel(part, ROLLER)
    probes = skin_probes(courses, ROLLER, 6)
    for d in side_directions(part, DOWN_P)[:2]:
        probes += face_probes(part, d, DOWN_P, ROLLER, 1)
    return part, courses, model, probes


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_touches_give_back_the_pose(dome_plan, seed):
    """Random poses within ±5 mm / ±1° (seeded): within 1 µm at every course point."""
    part, courses, model, probes = dome_plan
    rng = np.random.default_rng(seed)
    x_true = np.concatenate([rng.uniform(-0.005, 0.005, 3), np.radians(rng.uniform(-1, 1, 3))])
    X_true = pose_perturbed(X_WP0, x_true)
    touches = [_exact_touch(model, p, X_true) for p in probes]
    fit = fit_part_pose(
        model,
        touches,
        [p.p_C_contact for p in probes],
        lambda i, tilt: 0.0,
        X_WP0,
        [p.name for p in probes],
    )
    assert course_point_error(courses, fit.X_WP, X_true) < 1e-6
    assert rotation_error_deg(fit.X_WP, X_true) < 1e-4
    assert fit.residual_rms < 1e-7


def test_a_plan_blind_to_a_translation_is_named(dome_plan):
    """On a cylinder-like skin (a straight extrusion) the touches on the skin alone cannot
    see a slide along its axis: the message names it."""
    part = trimesh.creation.box([0.24, 0.3, 0.04])  # flat top: x and y unseen, and yaw
    courses = _courses(part)
    model = TouchModel(part, ROLLER)
    probes = skin_probes(courses, ROLLER, 6)
    J = _nominal_jacobian(model, probes)
    message = unseen_dof_message(J, [p.name for p in probes])
    assert message is not None
    assert "cannot see the part's" in message and "probes_face" in message
    assert any(f"see the part's {dof}" in message for dof in ("x", "y", "yaw"))
    # with the side faces touched it sees all six
    for d in side_directions(part, DOWN_P):
        probes += face_probes(part, d, DOWN_P, ROLLER, 2)
    J = _nominal_jacobian(model, probes)
    assert unseen_dof_message(J, [p.name for p in probes]) is None


def test_line_gap_moves_with_the_part_along_its_normal(dome_plan):
    part, courses, model, probes = dome_plan
    face = next(p for p in probes if p.kind == "face")
    X = X_WP0 @ face.X_PC_at_touch()
    line = model.contact_line(face.p_C_contact)
    n_W = X_WP0.rotation() @ face.n_P
    g0 = model.line_gap(X_WP0, X, line)
    moved = RigidTransform(X_WP0.rotation(), X_WP0.translation() + 0.001 * n_W)
    assert abs(g0) < 1e-9
    assert model.line_gap(moved, X, line) == pytest.approx(g0 - 0.001, abs=1e-9)


def test_face_probes_lie_on_the_face_with_the_roller_edge_inside_it(dome_plan):
    part, courses, model, probes = dome_plan
    faces = [p for p in probes if p.kind == "face"]
    assert len(faces) == 4  # one on each of ±d, for the two side directions
    for p in faces:
        _, distance, _ = trimesh.proximity.closest_point(part, p.p_P[None, :])
        assert distance[0] < 1e-9
        assert np.dot(p.u_P, p.n_P) == pytest.approx(-1.0)


def test_skin_probes_need_three_places():
    with pytest.raises(AfpInputError, match="probes_skin = 2: at least 3"):
        skin_probes([], ROLLER, 2)


def test_the_roller_compression_model_matches_the_press_rig():
    """The static hydroelastic query against the roller pressed on a plate at rest (the
    rig's plant after 1 s: 1–3 µm apart, the rig still settling at the low force)."""
    roller = RollerConfig()
    model = RollerCompression(roller)
    for force in (1.5, 3.0):
        assert model.depth(force) == pytest.approx(roller_compression(roller, force), abs=4e-6)
    # the front edge is the lowest edge turned by 90° (the 16-gon is symmetric)
    from afp_drake.cell.roller_model import DEPTHS, _forces

    front = np.interp(2.5, _forces(roller, 0.0, "front"), DEPTHS)
    assert front == pytest.approx(model.depth(2.5), abs=1e-6)
    # a tilted edge sinks less in the middle at the same force; a curved part more
    assert model.depth(2.5, tilt=np.radians(1.0)) < model.depth(2.5) - 2e-5
    assert model.depth(2.5, curvature=8.0) > model.depth(2.5)
    with pytest.raises(AfpInputError, match="tilted|off the surface"):
        model.depth(2.5, tilt=np.radians(5.0))


# --- the fit's pieces -------------------------------------------------------------------


def test_touches_pressed_into_the_part_fit_back_with_their_depth(dome_plan):
    """Each touch pressed 0.4 mm in along its probe (the roller's compression): the fit,
    told that depth, gives back the pose; told none, it is off by about the depth."""
    part, courses, model, probes = dome_plan
    X_true = pose_perturbed(X_WP0, np.r_[0.002, -0.003, 0.001, np.radians([0.3, -0.2, 0.4])])
    depth = 4e-4
    touches = []
    for p in probes:
        X = _exact_touch(model, p, X_true)
        u_W = X_WP0.rotation() @ p.u_P
        touches.append(RigidTransform(X.rotation(), X.translation() + depth * u_W))
    contacts = [p.p_C_contact for p in probes]
    names = [p.name for p in probes]
    seen = []

    def depth_at(i, tilt):
        seen.append((i, tilt))
        return depth

    fit = fit_part_pose(model, touches, contacts, depth_at, X_WP0, names)
    assert course_point_error(courses, fit.X_WP, X_true) < 2e-5
    assert fit.residual_rms < 2e-6 and np.all(np.abs(fit.residuals) < 1e-5)
    assert sorted({i for i, _ in seen}) == list(range(len(probes)))
    assert len(seen) == 4 * len(probes)  # the first depths, then after each of 3 fits
    assert all(t == 0.0 for _, t in seen[: len(probes)])  # at first: no tilt
    assert all(0.0 <= t < np.radians(1.0) for _, t in seen[len(probes) :])
    assert 1 <= fit.iterations < 20
    assert fit.singular_values.shape == (6,) and fit.singular_values.min() > 0
    assert fit.sigma.shape == (6,) and np.all(fit.sigma < 1e-4)
    np.testing.assert_allclose(
        pose_perturbed(X_WP0, fit.x).GetAsMatrix4(), fit.X_WP.GetAsMatrix4(), atol=1e-15
    )
    blind = fit_part_pose(model, touches, contacts, lambda i, tilt: 0.0, X_WP0, names)
    assert course_point_error(courses, blind.X_WP, X_true) > 2e-4  # the depth unmodelled


def test_the_tilt_of_the_axle_is_what_the_depth_model_is_asked_for(dome_plan):
    """depth_at sees the tilt of each touch's line against the surface found: a tilt the
    model turns into depth moves the fit."""
    part, courses, model, probes = dome_plan
    touches = [_exact_touch(model, p, X_WP0) for p in probes]
    contacts = [p.p_C_contact for p in probes]
    names = [p.name for p in probes]
    flat = fit_part_pose(model, touches, contacts, lambda i, t: 0.0, X_WP0, names)
    steep = fit_part_pose(model, touches, contacts, lambda i, t: 0.2 * t, X_WP0, names)
    tilts = [
        model.tilt(flat.X_WP, T, model.contact_line(c))
        for T, c in zip(touches, contacts, strict=True)
    ]
    assert max(tilts) > 1e-4  # the dome's skin is curved under the flat roller's edge
    assert course_point_error(courses, steep.X_WP, flat.X_WP) > 1e-5
    fewer = fit_part_pose(model, touches, contacts, lambda i, t: 0.0, X_WP0, names, iterations=1)
    assert fewer.iterations == 1
    once = fit_part_pose(model, touches, contacts, lambda i, t: 0.2 * t, X_WP0, names, outer=1)
    assert course_point_error(courses, once.X_WP, steep.X_WP) > 1e-7  # more rounds move it


def test_a_blind_plan_is_refused_before_the_fit_with_its_names():
    part = trimesh.creation.box([0.24, 0.3, 0.04])
    courses = _courses(part)
    model = TouchModel(part, ROLLER)
    probes = skin_probes(courses, ROLLER, 6)
    touches = [X_WP0 @ p.X_PC_at_touch() for p in probes]
    names = [p.name for p in probes]
    with pytest.raises(AfpInputError) as e:
        fit_part_pose(
            model, touches, [p.p_C_contact for p in probes], lambda i, t: 0.0, X_WP0, names
        )
    text = str(e.value)
    assert text.startswith("part registration: the probe plan cannot see the part's ")
    assert f"touches: {', '.join(names)}); add touches on faces" in text


def test_the_unseen_combination_is_named_largest_first():
    J = np.zeros((8, 6))
    J[:, 2] = 1.0  # z seen
    J[:, 3:] = np.eye(8, 3) * 0.0 + np.random.default_rng(1).normal(size=(8, 3))  # the tilts
    J[:, 0] = np.random.default_rng(2).normal(size=8)  # x
    # y unseen, yaw seen: the message names y alone
    message = unseen_dof_message(J, ["a", "b"])
    assert message.startswith("the probe plan cannot see the part's y (in the world frame;")
    assert re.search(r"smallest singular value \S+ < 0\.05; touches: a, b\)", message)
    mix = np.random.default_rng(3).normal(size=(8, 6))
    mix[:, 1] = mix[:, 0] * 0.5  # x and y seen only together: a blind x − 2y
    text = unseen_dof_message(mix, ["t"])
    assert "cannot see the part's y with x (" in text
    seen = np.random.default_rng(4).normal(size=(8, 6)) * SCALE_FOR_TEST
    assert unseen_dof_message(seen, ["t"]) is None
    few = np.random.default_rng(5).normal(size=(5, 6))  # five touches for six unknowns
    assert "smallest singular value 0 <" in unseen_dof_message(few, ["t"])
    weak = seen.copy()
    weak[:, 5] *= 1e-4  # yaw barely seen: below the least singular value
    assert "cannot see the part's yaw" in unseen_dof_message(weak, ["t"])


SCALE_FOR_TEST = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])


def test_the_roller_polygon_and_its_vertex_lines():
    r = RollerProbe.cylinder(0.025, 0.030)
    assert r.polygon_xz.shape == (16, 2) and r.width == 0.030 and r.spacing == 0.001
    np.testing.assert_allclose(r.polygon_xz[0], [0.0, 0.0], atol=1e-15)  # C: the lowest
    np.testing.assert_allclose(np.linalg.norm(r.polygon_xz - [0, -0.025], axis=1), 0.025)
    np.testing.assert_allclose(r.polygon_xz[4], [0.025, -0.025], atol=1e-15)  # a quarter on
    turned = RollerProbe.cylinder(0.025, 0.03, sides=8, phase=np.pi / 8)
    assert turned.polygon_xz.shape == (8, 2)
    assert turned.polygon_xz[0][0] == pytest.approx(0.025 * np.sin(np.pi / 8))
    pts = r.feature_points_C([0, 4])
    assert pts.shape == (2 * 31, 3)
    np.testing.assert_allclose(pts[:31, 1], np.linspace(-0.015, 0.015, 31))
    np.testing.assert_allclose(pts[:31, [0, 2]], 0.0, atol=1e-15)
    np.testing.assert_allclose(pts[31:, [0, 2]], [[0.025, -0.025]] * 31, atol=1e-15)
    coarse = RollerProbe(r.polygon_xz, 0.03, spacing=0.01)
    assert len(coarse.feature_points_C([0])) == 4
    assert r.nearest_vertex(np.array([0.024, 0.3, -0.026])) == 4
    assert r.nearest_vertex(np.array([0.0, -0.01, 0.001])) == 0


def test_the_tilt_of_a_roller_line_on_a_flat_part():
    part = trimesh.creation.box([0.3, 0.3, 0.04])
    part.apply_translation([0, 0, -0.02])  # top face at z = 0
    model = TouchModel(part, ROLLER)
    line = model.contact_line(np.zeros(3))
    down = RotationMatrixFromRpy(np.pi, 0.0, 0.0)
    X_flat = RigidTransform(down, [0.0, 0.0, 0.0])
    assert model.tilt(RigidTransform(), X_flat, line) == pytest.approx(0.0, abs=1e-12)
    for deg in (0.5, 2.0):
        tilted = RigidTransform(down @ RotationMatrixFromRpy(np.radians(deg), 0, 0), [0, 0, 0.001])
        # on a flat part the gaps are linear along the line: the tilt is exact
        assert model.tilt(RigidTransform(), tilted, line) == pytest.approx(
            np.radians(deg), rel=1e-9
        )
    steep = RigidTransform(down @ RotationMatrixFromRpy(np.radians(80), 0, 0), [0, 0, 0.02])
    assert model.tilt(RigidTransform(), steep, line) == pytest.approx(np.radians(80), rel=1e-9)
    gaps = model.feature_gaps(RigidTransform(), RigidTransform(down, [0, 0, 0.003]), line)
    np.testing.assert_allclose(gaps, 0.003, atol=1e-12)  # above the top face: outside
    inside = model.feature_gaps(RigidTransform(), RigidTransform(down, [0, 0, -0.002]), line)
    np.testing.assert_allclose(inside, -0.002, atol=1e-12)
    away = model.feature_gaps(RigidTransform(), RigidTransform(down, [2.0, 0, 0]), line)
    assert np.isinf(away).all()  # no face near: infinitely far


def RotationMatrixFromRpy(r, p, y):  # noqa: N802 (Drake's naming)
    return RollPitchYaw(r, p, y).ToRotationMatrix()


def test_the_error_measures():
    courses = [
        Course.from_points(
            "T01", np.array([[0.1, 0, 0], [0.2, 0, 0]]), np.tile([0, 0, 1.0], (2, 1))
        )
    ]
    a = RigidTransform()
    b = RigidTransform(RollPitchYaw(0, 0, 0.01), [0.0, 0.001, 0.0])
    expected = max(np.linalg.norm(b @ p - p) for p in courses[0].positions)
    assert course_point_error(courses, a, b) == pytest.approx(expected)
    assert rotation_error_deg(a, b) == pytest.approx(np.degrees(0.01))
    x = np.r_[0.001, 0.002, 0.003, 0.01, -0.02, 0.03]
    X = pose_perturbed(X_WP0, x)
    np.testing.assert_allclose(X.translation(), X_WP0.translation() + x[:3])
    R = RollPitchYaw(x[3:]).ToRotationMatrix() @ X_WP0.rotation()
    np.testing.assert_allclose(X.rotation().matrix(), R.matrix(), atol=1e-15)
