"""Part registration's pieces (sim/commission_probe.py) without the closed loop: the
roller's outline as the contact model has it, the probe plan on the blade (every touch
reachable, the pose observable in all six DoF), the joint poses of a probe against
forward kinematics, the corrected F/T reading, the moves' timing, and each refusal with
its words. The closed loop, touches fitted to a misplaced part: tests/sim/test_commission.py."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from afp_drake.cell.config import IdentifiedCell
from afp_drake.cell.roller_model import RollerCompression
from afp_drake.errors import AfpInputError
from afp_drake.planning.ik import solve_tool_pose
from afp_drake.planning.registration import MIN_SINGULAR_VALUE, Probe
from afp_drake.sim import commission_probe as cp
from afp_drake.sim.commission import _Planner
from afp_drake.sim.resolve import resolve_config, with_values
from afp_drake.sim.scenario import prepare_run


def _config(values=None):
    config = resolve_config("II", 3, "pid-nn", None, {}, ()).config
    return with_values(config, values, "test") if values else config


@pytest.fixture(scope="module")
def blade():
    """The Scenario II blade run, its commissioning planner and the plan's inputs (7 s of
    CPU, once: of the code under test it runs only `roller_probe`, which the first test,
    the one mutmut maps it to, holds)."""
    config = _config()
    run = prepare_run(config)
    planner = _Planner(run)
    X_WP0 = config.cell.part.placement.X_WP()
    part_W = (X_WP0 @ np.asarray(run.part_mesh.mesh.vertices).T).T
    z_safe = float(part_W[:, 2].max()) + cp.SAFE_HEIGHT
    return SimpleNamespace(
        config=config,
        run=run,
        planner=planner,
        X_WP0=X_WP0,
        z_safe=z_safe,
        roller=cp.roller_probe(planner.cell),
        c=config.commission,
    )


def _fk(cell, q):
    context = cell.plant.CreateDefaultContext()
    cell.plant.SetPositions(context, q)
    return cell.contact_frame.CalcPoseInWorld(context)


def test_the_rollers_outline_is_its_contact_meshs_outer_circle(blade):
    """The hydroelastic cylinder's outer vertices in C's x–z: on the 25 mm circle about the
    axle (one radius above C), going round it in order; the roller's 30 mm width."""
    roller = blade.roller
    xz = roller.polygon_xz
    assert xz.shape[1] == 2 and len(xz) >= 12
    assert_allclose(np.linalg.norm(xz - [0.0, -0.025], axis=1), 0.025, atol=1e-9)
    angle = np.arctan2(xz[:, 0], xz[:, 1] + 0.025)
    assert np.all(np.diff(angle) > 0)
    assert len(np.unique(np.round(xz, 9), axis=0)) == len(xz)
    assert roller.width == pytest.approx(0.030, abs=1e-12)
    assert xz[:, 1].max() == pytest.approx(0.0, abs=1e-9)  # C on its lowest line


def test_the_plan_on_the_blade_sees_all_six_dof_with_reachable_touches(blade):
    probes, model, courses, skipped = cp.plan(
        blade.run, blade.roller, blade.c, blade.planner, blade.z_safe
    )
    kinds = [p.kind for p in probes]
    assert kinds.count("skin") == blade.c.probes_skin  # every skin touch reachable
    assert 1 <= kinds.count("face") <= 2 * blade.c.probes_face
    assert len({p.name for p in probes}) == len(probes)
    assert [len(p.q) for p in probes] == [3] * len(probes)
    assert all(name.startswith("face") for name in skipped)
    assert len(courses) > 0
    skin = [p for p in probes if p.kind == "skin"]
    # the skin alone cannot see the span; the face touches the greedy search added do
    assert cp._smallest_sv(model, skin, blade.X_WP0) < MIN_SINGULAR_VALUE
    assert cp._smallest_sv(model, probes, blade.X_WP0) >= MIN_SINGULAR_VALUE
    assert cp._smallest_sv(model, skin[:1], blade.X_WP0) == 0.0  # fewer than 6 rows
    for probe in probes[:: len(probes) // 3]:
        X_touch = blade.X_WP0 @ probe.X_PC_at_touch()
        u_W = blade.X_WP0.rotation() @ probe.u_P
        X_above, X_begin, X_end = (_fk(blade.planner.cell, q) for q in probe.q)
        standoff = blade.c.probe_standoff
        assert_allclose(X_begin.translation(), X_touch.translation() - standoff * u_W, atol=1e-5)
        assert_allclose(X_end.translation(), X_touch.translation() + standoff * u_W, atol=1e-5)
        assert X_above.translation()[2] >= blade.z_safe - 1e-5
        assert_allclose(X_above.rotation().matrix(), X_touch.rotation().matrix(), atol=1e-4)


def test_a_plan_without_face_touches_is_refused_naming_what_it_cannot_see(blade):
    c = dataclasses.replace(blade.c, probes_face=0)
    with pytest.raises(AfpInputError, match=r"^part registration \(.*blade.*\): .*cannot see"):
        cp.plan(blade.run, blade.roller, c, blade.planner, blade.z_safe)


def test_a_face_probe_turned_touches_with_the_rollers_back_edge():
    polygon = np.array([[-0.02, -0.01], [0.0, 0.0], [0.015, -0.005]])
    roller = SimpleNamespace(polygon_xz=polygon)
    R = RotationMatrix(RollPitchYaw(0.2, -0.1, 0.5))
    probe = Probe(
        "face +1",
        "face",
        np.array([0.1, 0, 0]),
        np.array([1.0, 0, 0]),
        R,
        np.array([-1.0, 0, 0]),
        p_C_contact=np.array([0.015, 0.0, -0.005]),
    )
    turned = cp._flipped(probe, roller)
    assert turned.name == "face +1 (turned)" and probe.name == "face +1"
    assert_allclose(turned.R_PC.matrix(), R.matrix() @ np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    assert_allclose(turned.p_C_contact, [-0.02, 0.0, -0.01], atol=0)
    assert_allclose(turned.p_P, probe.p_P, atol=0)
    assert_allclose(turned.u_P, probe.u_P, atol=0)
    assert turned.kind == "face"


def test_shifted_and_raised_poses_keep_their_orientation():
    R = RotationMatrix(RollPitchYaw(0.3, 0.2, -0.4))
    X = RigidTransform(R, [0.4, -0.1, 0.2])
    shifted = cp._shifted(X, np.array([0.01, 0.02, -0.03]))
    assert_allclose(shifted.translation(), [0.41, -0.08, 0.17], atol=1e-15)
    assert_allclose(shifted.rotation().matrix(), R.matrix(), atol=0)
    assert_allclose(cp._raised(X, 0.5).translation(), [0.4, -0.1, 0.5], atol=0)
    assert_allclose(cp._raised(X, 0.1).translation(), [0.4, -0.1, 0.2], atol=0)  # already above
    assert_allclose(cp._raised(X, 0.5).rotation().matrix(), R.matrix(), atol=0)
    assert_allclose(X.translation(), [0.4, -0.1, 0.2], atol=0)  # X itself untouched


def _key(q):
    return tuple(np.round(np.asarray(q), 9))


class _Rig:
    """What register and the moves read of the commissioning rig, with a fixed reading."""

    def __init__(self, cell, wrench=(0.0,) * 6, touches=True, g_S=(0.0, 0.0, -9.81), at=None):
        """at: {the guarded move's end q (rounded, a tuple): the q where it touches}."""
        self.cell, self.time, self.moves = cell, 0.0, []
        self._q = np.array([0.0, 0.5, 1.5, 0.0, 1.0, 0.0])
        self._wrench, self._touches, self._g = np.asarray(wrench), touches, np.asarray(g_S)
        self._at = at or {}

    def q_commanded(self):
        return self._q.copy()

    def move_to(self, q, duration):
        self.moves.append((np.asarray(q).copy(), duration))
        self._q, self.time = np.asarray(q).copy(), self.time + duration

    def guarded_move(self, q_end, duration, force, reading):
        self.guarded = (np.asarray(q_end).copy(), duration, force)
        self._q = self._at.get(_key(q_end), self._q)
        self.time += 0.5 * duration
        return self._touches

    def hold(self, duration):
        self.time += duration

    def samples(self):
        t = np.linspace(0.0, self.time, 11)
        return SimpleNamespace(
            between=lambda t0, t1: SimpleNamespace(
                t=t, q=np.tile(self._q, (11, 1)), wrench_S=np.tile(self._wrench, (11, 1))
            )
        )

    def sensor_gravity_S(self, q):
        return self._g


def test_the_reading_takes_off_the_identified_offsets_and_extra_tool_weight():
    rig = _Rig(cell=None, g_S=(0.0, 3.0, -9.0))
    ident = IdentifiedCell(
        tool_mass=1.25,
        p_SToolcm=[0.0, 0.0, 0.06],
        ft_force_offset=[0.5, -0.2, 0.1],
        ft_force_drift=[0.01, 0.0, -0.02],
        ft_torque_offset=[0.3, 0.3, 0.3],
    )
    reading = cp._Reading(rig, ident, 1.0)
    assert reading.dm == pytest.approx(0.25, rel=1e-12)
    t, q = 2.0, np.zeros(6)
    wrench = np.array([1.0, 2.0, -3.0, 5.0, 5.0, 5.0])
    expected = wrench[:3] - (np.array([0.5, -0.2, 0.1]) + 2.0 * np.array([0.01, 0.0, -0.02]))
    expected -= 0.25 * np.array([0.0, 3.0, -9.0])
    assert reading.one(t, q, wrench) == pytest.approx(np.linalg.norm(expected), rel=1e-12)
    series = reading.force(np.array([0.0, 2.0]), np.zeros((2, 6)), np.tile(wrench, (2, 1)))
    assert series[1] == pytest.approx(np.linalg.norm(expected), rel=1e-12)
    assert series[0] != pytest.approx(series[1], rel=1e-6)  # the drift at t = 0 and 2 s
    nominal = cp._Reading(rig, IdentifiedCell(), 1.0)  # nothing identified: the raw |F|
    assert nominal.dm == 0.0
    assert nominal.one(t, q, wrench) == pytest.approx(np.linalg.norm(wrench[:3]), rel=1e-15)


def test_a_transfer_takes_the_longest_of_its_joint_and_cartesian_times(blade):
    cell = blade.planner.cell
    rig = _Rig(cell)
    q0 = rig.q_commanded()
    short = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.01])
    cp._move(rig, short)
    assert rig.moves[-1][1] == 0.4  # at least 0.4 s
    joint = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.2])  # the wrist turns, C stays nearly
    rig._q = q0
    cp._move(rig, joint)
    assert rig.moves[-1][1] == pytest.approx(1.2 / cp.TRANSFER_JOINT_SPEED, rel=1e-12)
    far = q0 + np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # the base turns: C moves far
    rig._q = q0
    cp._move(rig, far)
    dp = np.linalg.norm(_fk(cell, far).translation() - _fk(cell, q0).translation())
    assert dp / cp.TRANSFER_SPEED > 0.5 / cp.TRANSFER_JOINT_SPEED
    assert rig.moves[-1][1] == pytest.approx(dp / cp.TRANSFER_SPEED, rel=1e-12)
    assert_allclose(rig.moves[-1][0], far, atol=0)


def test_an_unreachable_lift_names_what_and_where(blade):
    cell = blade.planner.cell
    X = RigidTransform(RollPitchYaw(np.pi, 0.0, 0.0), [2.0, 0.0, 0.5])
    message = (
        r"^part registration: a lift at \[2.0, 0.0, 0.5\] m is out of the arm's reach; "
        r"commission.probes_skin / probes_face choose fewer, or place the part elsewhere$"
    )
    with pytest.raises(AfpInputError, match=message):
        cp._ik(blade.planner, X, blade.planner.q_air, "a lift")
    X_near = _fk(cell, blade.planner.q_air)
    q = cp._ik(blade.planner, X_near, blade.planner.q_air + 0.02, "a lift")
    assert_allclose(_fk(cell, q).translation(), X_near.translation(), atol=1e-5)


def test_a_probe_out_of_reach_is_named_and_left_out(blade):
    probes, *_ = cp.plan(blade.run, blade.roller, blade.c, blade.planner, blade.z_safe)
    good = probes[0]
    far = dataclasses.replace(good, name="skin far", p_P=good.p_P + np.array([3.0, 0, 0]))
    kept, skipped = cp._reachable([good, far], blade.planner, blade.X_WP0, blade.c, blade.z_safe)
    assert [p.name for p in kept] == [good.name] and skipped == ["skin far"]
    assert cp._joint_poses(far, blade.planner, blade.X_WP0, blade.c, blade.z_safe) is None
    # turned, where it is tried both ways: still out of reach, named once
    kept, skipped = cp._reachable(
        [far], blade.planner, blade.X_WP0, blade.c, blade.z_safe, blade.roller
    )
    assert kept == [] and skipped == ["skin far"]


def test_registration_refuses_a_compliant_part_before_probing():
    config = _config({"cell.part.hydroelastic_modulus": 5e7})
    run = SimpleNamespace(config=config)
    with pytest.raises(AfpInputError, match=r"hydroelastic_modulus = 5e\+07 Pa would sink"):
        cp.register(None, None, run, IdentifiedCell(), (1.0, np.zeros(3)), config.commission)


def test_a_probe_that_finds_nothing_or_holds_no_force_says_which(blade):
    c = blade.c
    rig = _Rig(blade.planner.cell, touches=False)
    with pytest.raises(
        AfpInputError,
        match=r"^part registration: probe skin T11 at 44 mm "
        r"missed the part \(no contact within 12 mm",
    ):
        cp.register(rig, blade.planner, blade.run, IdentifiedCell(), (1.0, np.zeros(3)), c)
    assert rig.guarded[1] == pytest.approx(2 * c.probe_standoff / c.probe_speed)
    assert rig.guarded[2] == c.probe_force
    rig = _Rig(blade.planner.cell, wrench=np.array([0.0, 0.0, 1.2, 0, 0, 0]))
    with pytest.raises(
        AfpInputError,
        match=r"probe skin T11 at 44 mm stopped at 2.5 N but "
        r"held 1.2 N at rest",
    ):
        cp.register(rig, blade.planner, blade.run, IdentifiedCell(), (1.0, np.zeros(3)), c)
    guarded = 0.5 * rig.guarded[1]  # the fake rig's guarded move takes half its time
    assert rig.time == pytest.approx(sum(d for _, d in rig.moves) + guarded + 0.4)  # + hold


def test_the_fits_sigma_is_reported_in_metres_and_degrees():
    fit = SimpleNamespace(sigma=np.array([1e-4, 2e-4, 3e-4, np.radians(0.1), 0.0, np.pi]))
    assert_allclose(cp._sigma(fit), [1e-4, 2e-4, 3e-4, 0.1, 0.0, 180.0], rtol=1e-12)
    assert all(type(v) is float for v in cp._sigma(fit))


def test_the_registration_errors_are_against_the_true_pose():
    config = _config(
        {
            "cell.part.pose_error.dp_W": [0.002, 0.0, -0.001],
            "cell.part.pose_error.drpy_deg": [0.0, 0.0, 0.5],
        }
    )
    X_true = config.cell.part.pose_error.applied_to(config.cell.part.placement.X_WP())
    courses = [SimpleNamespace(positions=np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]))]
    exact = SimpleNamespace(X_WP=X_true)
    errors = cp.registration_errors(config, exact, courses)
    assert errors == pytest.approx(
        {"part_course_point_m": 0.0, "part_rotation_deg": 0.0, "part_translation_m": 0.0},
        abs=1e-12,
    )
    nominal = SimpleNamespace(X_WP=config.cell.part.placement.X_WP())
    errors = cp.registration_errors(config, nominal, courses)
    assert errors["part_translation_m"] == pytest.approx(np.sqrt(0.002**2 + 0.001**2))
    assert errors["part_rotation_deg"] == pytest.approx(0.5, rel=1e-9)
    assert errors["part_course_point_m"] > errors["part_translation_m"] * 0.5


def test_touches_where_the_part_is_register_it_there(blade, capsys):
    """A rig that touches each probe where the nominal part is, its roller δ(F, κ) deep at a
    steady 3 N: the fit gives back the nominal pose within its own 3σ and the courses
    within 0.1 mm, and the report says what was touched,
    with what force, how well it fits, how sure it is and how long it took."""
    cell, c = blade.planner.cell, blade.c
    probes, model, _, skipped = cp.plan(blade.run, blade.roller, c, blade.planner, blade.z_safe)
    compression = RollerCompression(blade.config.cell.roller)
    at = {}
    for p in probes:
        X_touch = blade.X_WP0 @ p.X_PC_at_touch()
        tilt = model.tilt(blade.X_WP0, X_touch, model.contact_line(p.p_C_contact))
        deep = compression.depth(3.0, p.curvature, tilt) * (blade.X_WP0.rotation() @ p.u_P)
        X = cp._shifted(X_touch, deep)
        q, ok = solve_tool_pose(cell.plant, cell.contact_frame, X, p.q[1], 1e-8, 1e-7)
        assert ok
        at[_key(p.q[2])] = q
    rig = _Rig(cell, wrench=(0.0, 0.0, 3.0, 0.0, 0.0, 0.0), at=at)
    fit, report, courses = cp.register(
        rig, blade.planner, blade.run, IdentifiedCell(), (1.0, np.zeros(3)), c, progress=True
    )
    # the fit's own uncertainty is what it is sure of: the span (y) to 81 µm (1σ) here
    assert np.all(np.abs(fit.x) <= 3 * fit.sigma), (fit.x, fit.sigma)
    assert cp.course_point_error(courses, fit.X_WP, blade.X_WP0) < 1e-4  # the bar
    assert report["touches"] == [p.name for p in probes]
    assert report["forces_n"] == pytest.approx([3.0] * len(probes), rel=1e-12)
    assert report["out_of_reach"] == skipped
    assert report["residual_rms_m"] == fit.residual_rms < 2e-5
    assert report["residuals_m"] == fit.residuals.tolist() and len(fit.residuals) == len(probes)
    assert list(report["sigma"]) == ["x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg"]
    assert list(report["sigma"].values()) == cp._sigma(fit)
    assert report["iterations"] == fit.iterations >= 1
    assert report["sim_time_s"] == pytest.approx(rig.time)
    assert_allclose(report["p_WP"], fit.X_WP.translation(), atol=0)
    rpy = np.degrees(RollPitchYaw(fit.X_WP.rotation()).vector())
    assert_allclose(report["rpy_WP_deg"], rpy, atol=0)
    assert_allclose(report["rpy_WP_deg"], blade.config.cell.part.placement.rpy_WP_deg, atol=0.01)
    assert len(courses) == len(cp.plan(blade.run, blade.roller, c, blade.planner, blade.z_safe)[2])
    out = capsys.readouterr().out
    assert (
        out
        == f"commission: part registered from {len(probes)} touches ({rig.time:.1f} s simulated)\n"
    )
    # each probe: (back off, lift,) above, begin; then back off and lift at the end
    assert len(rig.moves) == 4 * len(probes)
    assert_allclose(rig.moves[0][0], probes[0].q[0], atol=0)
    assert_allclose(rig.moves[1][0], probes[0].q[1], atol=0)
    assert_allclose(rig.moves[2][0], probes[0].q[1], atol=0)  # back to where it began
    assert_allclose(rig.moves[4][0], probes[1].q[0], atol=0)
    assert_allclose(rig.moves[-2][0], probes[-1].q[1], atol=0)
    lift = _fk(cell, rig.moves[-1][0]).translation()
    assert lift[2] == pytest.approx(
        max(blade.z_safe, _fk(cell, probes[-1].q[1]).translation()[2]), abs=1e-5
    )
