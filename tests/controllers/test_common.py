"""The controller blocks' shared pieces: the input checks word for word at their edges, the
parameters a user changes (through the system's own or the root context, checked, cached
until changed), and the model's joint damping."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.controllers import _common as cm
from afp_drake.errors import AfpInputError


def refused(call) -> str:
    with pytest.raises(AfpInputError) as e:
        call()
    return str(e.value)


def test_as_vector_shapes():
    assert_allclose(cm.as_vector("B", "k", 2.0, 3), [2.0, 2.0, 2.0])  # a scalar broadcast
    assert_allclose(cm.as_vector("B", "k", [1, 2, 3], 3), [1.0, 2.0, 3.0])
    assert cm.as_vector("B", "k", [1, 2], None).dtype == float
    assert_allclose(cm.as_vector("B", "k", np.diag([70.0, 40.0]), 2), [70.0, 40.0])
    assert_allclose(cm.as_vector("B", "k", np.diag([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])
    d = np.diag([1.0, 2.0])
    cm.as_vector("B", "k", d, 2)[0] = 9.0
    assert d[0, 0] == 1.0  # the diagonal is copied, not a view
    assert refused(lambda: cm.as_vector("B", "k", [[1.0, 0.5], [0.0, 2.0]], 2)) == (
        "B: k must be diagonal, got [[1.0, 0.5], [0.0, 2.0]]"
    )
    assert refused(lambda: cm.as_vector("B", "k", [1.0, 2.0], 3)) == (
        "B: k must be 3 values (or one scalar), got shape (2,)"
    )
    assert refused(lambda: cm.as_vector("B", "k", np.eye(3), 2)) == (
        "B: k must be 2 values (or one scalar), got shape (3, 3)"
    )
    assert refused(lambda: cm.as_vector("B", "k", [], None)) == (
        "B: k must be a non-empty vector, got shape (0,)"
    )
    assert refused(lambda: cm.as_vector("B", "k", 3.0)) == (
        "B: k must be a non-empty vector, got shape ()"
    )
    assert refused(lambda: cm.as_vector("B", "k", "fast", 2)) == (
        "B: k must be numbers, got 'fast'"
    )
    assert refused(lambda: cm.as_vector("B", "k", [1, None], 2)).startswith("B: k must be")


def test_as_vector_values():
    assert refused(lambda: cm.as_vector("B", "k", [1.0, np.nan], 2)) == (
        "B: k must be finite, got [1.0, nan]"
    )
    assert refused(lambda: cm.as_vector("B", "k", [1.0, np.inf], 2)) == (
        "B: k must be finite, got [1.0, inf]"
    )
    assert_allclose(cm.as_vector("B", "k", [1.0, np.inf], 2, allow_inf=True), [1.0, np.inf])
    assert refused(lambda: cm.as_vector("B", "k", [np.nan], 1, allow_inf=True)) == (
        "B: k must be not NaN, got [nan]"
    )
    assert refused(lambda: cm.as_vector("B", "k", [0.0, 1.0], 2, positive=True)) == (
        "B: k must be > 0, got [0.0, 1.0]"
    )
    assert refused(lambda: cm.as_vector("B", "k", [-0.1, 1.0], 2, nonnegative=True)) == (
        "B: k must be >= 0, got [-0.1, 1.0]"
    )
    assert_allclose(cm.as_vector("B", "k", [0.0, 1.0], 2, nonnegative=True), [0.0, 1.0])
    assert_allclose(cm.as_vector("B", "k", [1e-12], 1, positive=True), [1e-12])
    assert_allclose(cm.as_vector("B", "k", [-5.0], 1), [-5.0])  # no sign asked: any


def test_choice_time_step_and_selection():
    assert cm.as_choice("B", "mode", "clamp", ("clamp", "none")) == "clamp"
    assert refused(lambda: cm.as_choice("B", "mode", "x", ("clamp", "none"))) == (
        "B: mode must be one of 'clamp', 'none', got 'x'"
    )
    assert cm.as_time_step("B", 0.001) == 0.001 and isinstance(cm.as_time_step("B", 1), float)
    assert refused(lambda: cm.as_time_step("B", 0.0)) == "B: time_step must be > 0, got [0.0]"
    assert refused(lambda: cm.as_time_step("B", [0.001, 0.002])).startswith(
        "B: time_step must be 1 values"
    )
    assert_allclose(cm.as_selection("B", "S", np.diag([0, 0, 1, 0, 0, 0]), 6), [0, 0, 1, 0, 0, 0])
    assert_allclose(cm.as_selection("B", "S", 1, 3), [1, 1, 1])
    assert refused(lambda: cm.as_selection("B", "S", [0, 0.5, 1], 3)) == (
        "B: S entries must be 0 or 1, got [0.0, 0.5, 1.0]"
    )


class Gains(cm.ParameterizedSystem):
    """A block with two gains and a derived quantity, counting its cache's computations."""

    def __init__(self):
        super().__init__()
        self.computed = 0
        self._declare_parameter("kp", [1.0, 2.0])
        self._declare_parameter("ki", [0.5])
        self._declare_parameter_cache()
        self.DeclareVectorOutputPort("y", 2, self._calc)

    def _prepare_parameters(self, p):
        self.computed += 1
        p.total = p.kp.sum() + p.ki[0]

    def _calc(self, context, output):
        p = self._params(context)
        output.SetFromVector(p.kp * p.total)


def test_parameters_read_written_cached_and_checked():
    block = Gains()
    assert block.parameter_names() == ("kp", "ki")
    ctx = block.CreateDefaultContext()
    assert_allclose(block.get_parameter(ctx, "kp"), [1.0, 2.0])
    port = block.get_output_port()
    assert_allclose(port.Eval(ctx), [3.5, 7.0])
    p = block._params(ctx)
    assert not p.kp.flags.writeable  # read-only views
    block._params(ctx)
    assert block.computed == 1  # cached until a parameter changes
    block.set_parameter(ctx, "ki", 1.5)  # a scalar
    assert_allclose(block.get_parameter(ctx, "ki"), [1.5])
    assert_allclose(port.Eval(ctx), [4.5, 9.0])
    assert block.computed == 2
    copy = block.get_parameter(ctx, "kp")
    copy[0] = 100.0
    assert_allclose(block.get_parameter(ctx, "kp"), [1.0, 2.0])  # a copy
    block.set_parameter(ctx, "kp", [np.inf, 0.0])  # a notebook may try infinities
    assert block.get_parameter(ctx, "kp")[0] == np.inf
    assert refused(lambda: block.set_parameter(ctx, "kd", 1.0)) == (
        "Gains: unknown parameter 'kd'; valid: kp, ki"
    )
    assert refused(lambda: block.get_parameter(ctx, "kd")).startswith("Gains: unknown")
    assert refused(lambda: block.set_parameter(ctx, "kp", [1.0, 2.0, 3.0])) == (
        "Gains: kp must be 2 values (or one scalar), got shape (3,)"
    )
    assert refused(lambda: block.set_parameter(ctx, "kp", [np.nan, 1.0])) == (
        "Gains: kp must be not NaN, got [nan, 1.0]"
    )


def test_parameters_through_the_root_context_of_a_diagram():
    builder = DiagramBuilder()
    block = builder.AddSystem(Gains())
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    block.set_parameter(root, "kp", [4.0, 5.0])
    own = block.GetMyContextFromRoot(root)
    assert_allclose(block.get_parameter(own, "kp"), [4.0, 5.0])
    assert_allclose(block.get_parameter(root, "kp"), [4.0, 5.0])


def test_joint_damping_in_velocity_order():
    cell = add_afp_cell(DiagramBuilder(), CellConfig(joint_damping=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
    d = cm.joint_damping(cell.plant)
    assert d.shape == (cell.plant.num_velocities(),)
    for k, joint in enumerate(cell.arm_joints):
        assert d[joint.velocity_start()] == pytest.approx(k + 1.0)
    empty = MultibodyPlant(0.0)
    empty.Finalize()
    assert cm.joint_damping(empty).shape == (0,)
