"""The desired task frame and the contact-frame kinematics: the sampled reference's rows
on a reference of known segments, the zero-order hold, the phase masks, the task-frame
Jacobian against finite differences of the contact frame's pose, and the tool
orientation's convention."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError
from afp_drake.planning import kinematics as kin
from afp_drake.planning import task_frame as tf
from afp_drake.planning.reference import (
    CartesianReference,
    FreeMotionSegment,
    HoldSegment,
    Phase,
    quintic,
)

R0 = RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.0))  # tool axis (z) down


def _reference():
    """Hold 0–0.01 s, a touch-down 0.01–0.02 s (10 mm down), a landing 0.02–0.03 s, an
    unload 0.03–0.04 s, all at R0."""
    a = RigidTransform(R0, [0.1, 0.2, 0.3])
    b = RigidTransform(R0, [0.1, 0.2, 0.29])
    return CartesianReference(
        [
            HoldSegment(0.0, 0.01, Phase.HOLD, 0, X=a),
            FreeMotionSegment(0.01, 0.02, Phase.TOUCHDOWN, 0, X_a=a, X_b=b),
            HoldSegment(0.02, 0.03, Phase.LAND, 0, X=b),
            HoldSegment(0.03, 0.04, Phase.UNLOAD, 2, X=b),
        ]
    )


def test_the_sampled_reference_rows():
    times, v = tf.sample_reference(_reference(), dt=1e-3)
    assert_allclose(times, np.arange(41) * 1e-3, atol=1e-15)
    assert v.shape == (tf.TASK_FRAME_SIZE, 41)
    s = tf.TASK_FRAME_SLICES
    assert sum(x.stop - x.start for x in s.values()) == tf.TASK_FRAME_SIZE
    p = v[s["p_WC_desired"]]
    assert_allclose(p[:, 0], [0.1, 0.2, 0.3])
    assert_allclose(p[2, 15], 0.3 - 0.01 * quintic(0.5)[0], atol=1e-12)  # mid touch-down
    assert_allclose(p[:, 40], [0.1, 0.2, 0.29])
    assert_allclose(v[s["normal_W"]].T, np.tile([0, 0, 1.0], (41, 1)), atol=1e-12)  # −z_C
    assert_allclose(v[s["R_WT"]][:, 7], R0.matrix().ravel(), atol=1e-12)  # row-major
    assert list(v[15, [0, 9, 10, 19, 20, 29, 30, 40]]) == [
        Phase.HOLD,
        Phase.HOLD,
        Phase.TOUCHDOWN,
        Phase.TOUCHDOWN,
        Phase.LAND,
        Phase.LAND,
        Phase.UNLOAD,
        Phase.UNLOAD,
    ]
    assert list(v[16, [0, 30]]) == [0.0, 2.0]
    armed = v[s["force_armed"]][0]
    assert (armed[:10] == 0).all() and (armed[10:] == 1).all()
    unload = v[s["unload"]][0]
    assert (unload[:10] == 0).all() and (unload[10:20] == 1).all()  # touch-down: 1
    assert_allclose(unload[20:30], 1 - quintic((np.arange(20, 30) * 1e-3 - 0.02) / 0.01)[0])
    assert_allclose(
        unload[30:], quintic(np.clip((np.arange(30, 41) * 1e-3 - 0.03) / 0.01, 0, 1))[0]
    )


def test_the_sampled_reference_after_its_end_and_zero_length_phases():
    a = RigidTransform(R0, [0.0, 0.0, 0.1])
    ref = CartesianReference(
        [
            HoldSegment(0.0, 0.002, Phase.HOLD, 0, X=a),
            HoldSegment(0.002, 0.002, Phase.LAND, 0, X=a),  # no landing
            HoldSegment(0.002, 0.002, Phase.UNLOAD, 0, X=a),
            HoldSegment(0.002, 0.0035, Phase.COURSE, 0, X=a),
        ]
    )
    times, v = tf.sample_reference(ref, dt=1e-3)
    assert_allclose(times, [0.0, 0.001, 0.002, 0.003])  # through the end, 3.5 ms
    assert list(v[15]) == [Phase.HOLD, Phase.HOLD, Phase.COURSE, Phase.COURSE]
    assert list(v[18]) == [0.0] * 4 and list(v[17]) == [0.0, 0.0, 1.0, 1.0]
    # a reference that ends in a zero-length unload or landing: sampled at its end, no NaN
    for phase in (Phase.UNLOAD, Phase.LAND):
        ref = CartesianReference(
            [
                HoldSegment(0.0, 0.002, Phase.COURSE, 0, X=a),
                HoldSegment(0.002, 0.002, phase, 0, X=a),
            ]
        )
        _, v = tf.sample_reference(ref, dt=1e-3)
        assert np.isfinite(v).all() and v[15, -1] == phase
    assert len(tf.sample_reference(ref)[0]) == 3  # 1 ms by default


def test_sampled_signal_source_holds_each_sample():
    times = np.array([0.5, 0.6, 0.7])
    values = np.array([[1.0, 2.0, 3.0], [10.0, 20.0, 30.0]])
    src = tf.SampledSignalSource(times, values)
    ctx = src.CreateDefaultContext()
    port = src.get_output_port()
    for t, expected in (
        (0.0, 1.0),
        (0.5, 1.0),
        (0.6 - 1e-12, 2.0),
        (0.65, 2.0),
        (0.7, 3.0),
        (9.0, 3.0),
    ):
        ctx.SetTime(t)
        assert port.Eval(ctx)[0] == expected, t
    assert_allclose(port.Eval(ctx), [3.0, 30.0])
    assert_allclose(src.values_at([0.0, 0.55, 0.7, 2.0]), [[1, 10], [1, 10], [3, 30], [3, 30]])
    one = tf.SampledSignalSource(np.array([0.0]), np.array([[4.0]]))
    assert_allclose(one.values_at([-1.0, 0.0, 5.0]).ravel(), [4.0, 4.0, 4.0])
    with pytest.raises(ValueError, match=r"values must be n × 3, got \(2, 2\)"):
        tf.SampledSignalSource(times, values[:, :2])
    with pytest.raises(ValueError, match="^times must be uniformly spaced$"):
        tf.SampledSignalSource(np.array([0.0, 0.1, 0.3]), values)
    # uniform to 1e-9 s, absolutely: 5e-9 s off is not, nor 5 µs in 1 s
    for uneven in ([0.0, 0.1, 0.2 + 5e-9], [0.0, 1.0, 2.000005]):
        with pytest.raises(ValueError, match="uniformly spaced"):
            tf.SampledSignalSource(np.array(uneven), values)
    tf.SampledSignalSource(np.array([0.0, 0.1, 0.2 + 5e-10]), values)
    assert src.get_output_port().get_name() == "y"
    two = tf.SampledSignalSource(np.array([0.5, 0.75]), np.array([[1.0, 2.0]]))  # one step
    assert_allclose(two.values_at([0.6, 0.76, 3.0]).ravel(), [1.0, 2.0, 2.0])
    with pytest.raises(ValueError):
        tf.SampledSignalSource(np.array([]), np.zeros((2, 0)))


def test_the_task_frame_source_holds_the_sampled_reference():
    """The source of a reference gives its samples, held between them and after its end,
    sampled at the dt asked for."""
    ref = _reference()
    source, times, values = tf.desired_task_frame_source(ref, dt=2e-3)
    t_ref, v_ref = tf.sample_reference(ref, 2e-3)
    assert_allclose(times, t_ref, atol=0)
    assert_allclose(values, v_ref, atol=0)
    assert_allclose(np.diff(times), 2e-3, atol=1e-15) and times[-1] == pytest.approx(0.04)
    context = source.CreateDefaultContext()
    for t, k in ((0.0, 0), (0.0131, 6), (0.025, 12), (0.5, len(times) - 1)):
        context.SetTime(t)
        assert_allclose(source.get_output_port().Eval(context), values[:, k], atol=0)
    assert len(tf.desired_task_frame_source(ref)[1]) == 41  # 1 ms by default


def test_phase_masks():
    phase = np.array([Phase.HOLD, Phase.COURSE, Phase.LAND, Phase.TOUCHDOWN, Phase.UNLOAD], float)
    phase += np.array([0.0, 0.2, -0.2, 0.1, 0.0])  # rounded
    assert list(tf.on_course(phase)) == [False, True, False, False, False]
    assert list(tf.in_landing(phase)) == [False, False, True, True, False]
    assert set(tf.FORCE_ARMED) == {Phase.COURSE, Phase.UNLOAD, Phase.LAND, Phase.TOUCHDOWN}


def test_jacobian_in_task_frame_is_the_rotated_reordered_world_jacobian():
    rng = np.random.default_rng(1)
    J_W = rng.normal(size=(6, 6))
    R = RotationMatrix(RollPitchYaw(0.3, -0.2, 1.1)).matrix()
    out = tf.jacobian_in_task_frame(J_W, R.ravel()).reshape(6, 6)
    assert_allclose(out[:3], R.T @ J_W[3:], atol=1e-14)  # v rows first, in T
    assert_allclose(out[3:], R.T @ J_W[:3], atol=1e-14)


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def arm():
    return add_afp_cell(DiagramBuilder(), CellConfig())


def test_contact_kinematics_against_finite_differences(arm):
    plant, frame_C = arm.plant, arm.contact_frame
    ck = tf.ContactKinematics(plant, frame_C)
    ctx = ck.CreateDefaultContext()
    n = plant.num_positions()
    q = np.array([0.2, 0.6, 1.3, -0.3, 0.9, 0.4])
    R_WT = RotationMatrix(RollPitchYaw(0.4, 0.1, -0.7)).matrix()
    ck.GetInputPort("state").FixValue(ctx, np.r_[q, np.zeros(n)])
    ck.GetInputPort("R_WT").FixValue(ctx, R_WT.ravel())
    J = ck.GetOutputPort("J_C").Eval(ctx).reshape(6, n)
    p = ck.GetOutputPort("p_WC").Eval(ctx)
    z = ck.GetOutputPort("z_WC").Eval(ctx)
    pc = plant.CreateDefaultContext()
    X = kin.contact_frame_pose(plant, pc, frame_C, q)
    assert_allclose(p, X.translation(), atol=1e-15)
    assert_allclose(z, X.rotation().matrix()[:, 2], atol=1e-15)
    h = 1e-6
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = h
        Xp = kin.contact_frame_pose(plant, pc, frame_C, q + dq)
        Xm = kin.contact_frame_pose(plant, pc, frame_C, q - dq)
        v = (Xp.translation() - Xm.translation()) / (2 * h)
        dR = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h)
        W = dR @ X.rotation().matrix().T  # the skew matrix of ω
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert_allclose(J[:3, j], R_WT.T @ v, atol=1e-7)
        assert_allclose(J[3:, j], R_WT.T @ w, atol=1e-7)
    pz = ck.position_and_axis(np.array([q, q]))
    assert_allclose(pz[0], [p, p], atol=1e-15)
    assert_allclose(pz[1], [z, z], atol=1e-15)


def test_tool_orientation_convention():
    n = [0, 0, 2]  # not unit, integers
    t = [2, 0, 1]  # not in the tangent plane, nor unit, integers
    R = kin.R_WC_from_normal_tangent(n, t).matrix()
    assert_allclose(R[:, 2], [0, 0, -1])  # into the part
    assert_allclose(R[:, 0], [1, 0, 0])  # the feed, made tangent
    assert_allclose(R[:, 1], np.cross(R[:, 2], R[:, 0]))
    assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    # a unit feed already in the tangent plane is kept as it is
    R = kin.R_WC_from_normal_tangent(n, [0.0, 1.0, 0.0]).matrix()
    assert_allclose(R[:, 0], [0, 1, 0], atol=1e-15)
    with pytest.raises(AfpInputError) as e:
        kin.R_WC_from_normal_tangent(n, np.array([0.0, 0.0, -5.0]))
    assert str(e.value) == "feed direction is parallel to the surface normal"


def test_joint_bounds_shrink_the_limits(arm):
    lo, hi = kin.joint_bounds(arm.plant)
    assert_allclose(lo, arm.plant.GetPositionLowerLimits() + kin.JOINT_LIMIT_MARGIN)
    assert_allclose(hi, arm.plant.GetPositionUpperLimits() - kin.JOINT_LIMIT_MARGIN)
    lo, hi = kin.joint_bounds(arm.plant, 0.1)
    assert_allclose(
        hi - lo, arm.plant.GetPositionUpperLimits() - arm.plant.GetPositionLowerLimits() - 0.2
    )
