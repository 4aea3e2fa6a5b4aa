"""Contact phase detection from the measured normal force, with hysteresis (paper §5.1:
every run is free motion to the surface, then contact)."""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import Context, State, ValueProducer

from afp_drake.controllers._common import ParameterizedSystem, as_time_step, as_vector
from afp_drake.errors import AfpInputError

APPROACH, IN_CONTACT, LOST = 0, 1, 2
PHASE_NAMES = {APPROACH: "approach", IN_CONTACT: "in contact", LOST: "lost"}


def next_phase(phase: int, f_n: float, f_on: float, f_off: float) -> int:
    """The hysteresis: approach/lost → in contact when f_n ≥ f_on; in contact → lost when
    f_n < f_off; otherwise the phase stays (so does a NaN force, which is neither)."""
    if phase == IN_CONTACT:
        return LOST if f_n < f_off else IN_CONTACT
    return IN_CONTACT if f_n >= f_on else phase


def next_phase_debounced(
    phase: int, count: int, f_n: float, f_on: float, f_off: float, dwell: int
) -> tuple[int, int]:
    """`next_phase` that switches only after the force has called for the switch on
    `dwell` consecutive samples; returns (phase, samples counted towards a switch).

    In fast free motion the F/T reading carries the tool's inertia (several N for a 1 kg
    head), so a single sample over f_on is not contact; dwell = 1 is the plain hysteresis.
    """
    wanted = next_phase(phase, f_n, f_on, f_off)
    if wanted == phase:
        return phase, 0
    count += 1
    if count >= dwell:
        return wanted, 0
    return phase, count


class ContactState(ParameterizedSystem):
    """Approach (0), in contact (1) or lost (2), from the measured normal force.

    The phase of sample t_k is `next_phase(phase(t_{k−1}), f_n(t_k))`: the outputs are
    direct feedthrough of f_n (no lag of a sample in gating the force PI integral and the
    force NN learning), and the periodic unrestricted update stores them as the state.

    Input ports:
        f_n (1, N): measured normal contact force (pushing on the surface is positive).
        armed (1, optional): contact can be declared only while > 0.5 (e.g. while the
            reference is on a course); disarmed, the phase is "approach", and leaving
            contact that way is a planned lift-off, not a loss. Unconnected means armed.
    Output ports:
        contact_state (1): 0 approach, 1 in contact, 2 lost.
        in_contact (1): 1.0 in contact, else 0.0.
        contact_losses (1): number of in-contact → lost transitions so far.
    State (discrete, one group): [phase of the previous sample, contact losses, samples
        counted towards a switch].
    Numeric parameters: f_on (1, N), f_off (1, N), f_on > f_off ≥ 0; dwell (1, samples):
        a switch needs the force to call for it on this many consecutive samples.
    """

    def __init__(
        self, f_on: float = 1.0, f_off: float = 0.5, time_step: float = 1e-3, dwell: int = 1
    ) -> None:
        """
        Args:
            f_on: force at or above which contact is declared (N).
            f_off: force below which contact is lost (N), below f_on (hysteresis).
            time_step: sample period t_s in s.
            dwell: consecutive samples the force must call for a switch (≥ 1).
        """
        super().__init__()
        owner = type(self).__name__
        f_on = as_vector(owner, "f_on", f_on, 1, positive=True)
        f_off = as_vector(owner, "f_off", f_off, 1, nonnegative=True)
        if not f_off[0] < f_on[0]:
            raise AfpInputError(
                f"{owner}: f_off must be below f_on for hysteresis, got f_on={f_on[0]}, "
                f"f_off={f_off[0]}"
            )
        self._time_step = as_time_step(owner, time_step)
        self._f_n = self.DeclareVectorInputPort("f_n", 1)
        self._armed = self.DeclareVectorInputPort("armed", 1)
        self._declare_parameter("f_on", f_on)
        self._declare_parameter("f_off", f_off)
        if isinstance(dwell, bool) or int(dwell) != dwell or dwell < 1:
            raise AfpInputError(f"{owner}: dwell must be an integer >= 1, got {dwell!r}")
        self._declare_parameter("dwell", [float(dwell)])
        self._declare_parameter_cache()
        self._state_index = self.DeclareDiscreteState(3)
        # The phase of this sample, computed once and shared by the outputs and the update.
        self._phase = self.DeclareCacheEntry(
            description="phase, losses, samples counted towards a switch",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_phase
            ),
        )
        ticket = {self._phase.ticket()}
        self.DeclareVectorOutputPort(
            "contact_state", 1, self._calc_contact_state, prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "in_contact", 1, self._calc_in_contact, prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "contact_losses", 1, self._calc_contact_losses, prerequisites_of_calc=ticket
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._time_step, 0.0, self._update)

    @property
    def time_step(self) -> float:
        return self._time_step

    def _calc_phase(self, context: Context, value) -> None:
        value.set_value(self._phase_and_losses(context))

    def _prepare_parameters(self, p) -> None:
        # Floats and ints once per parameter change (numpy scalars cost more per sample).
        p.f_on_value, p.f_off_value = float(p.f_on[0]), float(p.f_off[0])
        p.dwell_value = int(p.dwell[0])

    def _phase_and_losses(self, context: Context) -> tuple[int, float, int]:
        p = self._params(context)
        previous, losses, count = context.get_discrete_state(self._state_index).get_value().tolist()
        if self._armed.HasValue(context) and self._armed.Eval(context)[0] <= 0.5:
            return APPROACH, losses, 0
        phase, count = next_phase_debounced(
            int(previous),
            int(count),
            float(self._f_n.Eval(context)[0]),
            p.f_on_value,
            p.f_off_value,
            p.dwell_value,
        )
        if previous == IN_CONTACT and phase == LOST:
            losses += 1.0
        return phase, losses, count

    def _calc_contact_state(self, context: Context, output) -> None:
        output.SetAtIndex(0, float(self._phase.Eval(context)[0]))

    def _calc_in_contact(self, context: Context, output) -> None:
        output.SetAtIndex(0, 1.0 if self._phase.Eval(context)[0] == IN_CONTACT else 0.0)

    def _calc_contact_losses(self, context: Context, output) -> None:
        output.SetAtIndex(0, self._phase.Eval(context)[1])

    def _update(self, context: Context, state: State) -> None:
        phase, losses, count = self._phase.Eval(context)
        state.get_mutable_discrete_state(self._state_index).set_value(
            [float(phase), losses, float(count)]
        )
