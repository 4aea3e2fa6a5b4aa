"""The external perturbation wrench of Scenario II (paper §5.2 Tests 2–3; docs/design.md §2)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Context

from afp_drake.controllers._common import ArrayLike, ParameterizedSystem, as_choice, as_vector
from afp_drake.errors import AfpInputError

FORMS = ("one_minus_sin", "sin")


class PerturbationSource(ParameterizedSystem):
    """F_pert = f(t)·d_W applied at a point of one body: force only, in world coordinates.

    docs/design.md §2: F_pert = [f, 0, f, 0, 0, 0], i.e. d_W = (1, 0, 1), with

        f(t) = A (1 − sin(ω t))    form "one_minus_sin" (docs/design.md §2; 1 N and 5 N tests)
        f(t) = A sin(ω t)          form "sin"

    for t ≥ t_on, and 0 before. ω = 0.2 rad/s, t_on = 0.5 s (paper). The output depends on
    time (and the optional `enabled` input) only; there is no state.

    Input ports:
        enabled (1, optional): the force acts while > 0.5; unconnected means always. The
            paper's wrench acts "at the contact point": the AFP diagram connects the
            contact state, so that in free motion the F/T sensor does not read the
            disturbance as contact.
        scale (1, optional): the force is multiplied by this, clipped to [0, 1];
            unconnected means 1. The AFP diagram ramps it down with the force set-point
            in the controlled unload at a course's end: the disturbance stands for process
            forces (tool friction, tow tension) that vanish with the compaction force.

    Output ports:
        applied_spatial_force (abstract, list[ExternallyAppliedSpatialForce]): one entry on
            `body_index` at p_BoBq_B, for `plant.get_applied_spatial_force_input_port()`.
        f_pert_W (3, N): the force, world frame, for logging.
    Numeric parameters:
        amplitude (1, N), t_on (1, s), omega (1, rad/s), direction_W (3, dimensionless).
    """

    def __init__(
        self,
        amplitude: float,
        t_on: float = 0.5,
        form: str = "one_minus_sin",
        omega: float = 0.2,
        *,
        body_index: BodyIndex | int,
        p_BoBq_B: ArrayLike = (0.0, 0.0, 0.0),
        direction_W: ArrayLike = (1.0, 0.0, 1.0),
    ) -> None:
        """
        Args:
            amplitude: A in N (the paper's tests: 0, 1, 5).
            t_on: onset time in s.
            form: "one_minus_sin" or "sin".
            omega: ω in rad/s.
            body_index: the body that receives the force (the AFP head or roller).
            p_BoBq_B: the application point (the contact point) in that body's frame, m.
            direction_W: the components that f multiplies, world frame.
        """
        super().__init__()
        owner = type(self).__name__
        self._form = as_choice(owner, "form", form, FORMS)
        if not isinstance(body_index, BodyIndex | int | np.integer) or isinstance(body_index, bool):
            raise AfpInputError(
                f"{owner}: body_index must be a BodyIndex (e.g. plant.GetBodyByName(...).index()),"
                f" got {body_index!r}"
            )
        self._body_index = BodyIndex(int(body_index))
        self._p_BoBq_B = as_vector(owner, "p_BoBq_B", p_BoBq_B, 3)
        self._declare_parameter("amplitude", as_vector(owner, "amplitude", amplitude, 1))
        self._declare_parameter("t_on", as_vector(owner, "t_on", t_on, 1, nonnegative=True))
        self._declare_parameter("omega", as_vector(owner, "omega", omega, 1))
        self._declare_parameter("direction_W", as_vector(owner, "direction_W", direction_W, 3))
        self._declare_parameter_cache()

        self._zero = np.zeros(3)
        self._scratch_force = ExternallyAppliedSpatialForce()
        self._scratch_force.body_index = self._body_index
        self._scratch_force.p_BoBq_B = self._p_BoBq_B
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._scale = self.DeclareVectorInputPort("scale", 1)
        time_and_parameters = {
            self.time_ticket(),
            self.all_parameters_ticket(),
            self.input_port_ticket(self._enabled.get_index()),
            self.input_port_ticket(self._scale.get_index()),
        }
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: Value[list[ExternallyAppliedSpatialForce]]([]),
            self._calc_applied_spatial_force,
            prerequisites_of_calc=time_and_parameters,
        )
        self.DeclareVectorOutputPort(
            "f_pert_W", 3, self._calc_f_pert_W, prerequisites_of_calc=time_and_parameters
        )

    @property
    def form(self) -> str:
        return self._form

    def _prepare_parameters(self, p) -> None:
        p.a = float(p.amplitude[0])
        p.t_start = float(p.t_on[0])
        p.w = float(p.omega[0])

    def magnitude(self, context: Context) -> float:
        """f(t) in N at the time of `context` (this system's or the root's)."""
        own = self._own_context(context)
        return self._magnitude(self._params(own), own.get_time())

    def _magnitude(self, p, t: float) -> float:
        if t < p.t_start:
            return 0.0
        if self._form == "one_minus_sin":
            return p.a * (1.0 - math.sin(p.w * t))
        return p.a * math.sin(p.w * t)

    def _force_W(self, context: Context) -> np.ndarray:
        p = self._params(context)
        if self._enabled.HasValue(context) and self._enabled.Eval(context)[0] <= 0.5:
            return self._zero
        f = self._magnitude(p, context.get_time())
        if self._scale.HasValue(context):
            f *= min(max(float(self._scale.Eval(context)[0]), 0.0), 1.0)
        return f * p.direction_W

    def force_W_series(
        self, context: Context, t: np.ndarray, enabled: np.ndarray, scale: np.ndarray
    ) -> np.ndarray:
        """The output f_pert_W at the times t (rows), given the `enabled` and `scale`
        inputs at those times, with the parameters in `context` (this system's or the
        root's): the whole series at once, after a run."""
        p = self._params(self._own_context(context))
        t = np.asarray(t, dtype=float)
        wave = np.sin(p.w * t)
        f = p.a * (1.0 - wave) if self._form == "one_minus_sin" else p.a * wave
        f = np.where(t < p.t_start, 0.0, f) * np.clip(scale, 0.0, 1.0)
        f = np.where(np.asarray(enabled) <= 0.5, 0.0, f)
        return f[:, None] * p.direction_W

    def _calc_f_pert_W(self, context: Context, output) -> None:
        output.SetFromVector(self._force_W(context))

    def _calc_applied_spatial_force(self, context: Context, output) -> None:
        # The list is copied into the output's C++ value, so one Python object serves as
        # scratch for every call (and every context).
        force = self._scratch_force
        force.F_Bq_W = SpatialForce(tau=self._zero, f=self._force_W(context))
        output.set_value([force])
