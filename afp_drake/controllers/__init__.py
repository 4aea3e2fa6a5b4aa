"""Stage 4, the controller blocks of the paper's Figure 4 as Drake LeafSystems (docs/design.md §3).

One module a block:

* `joint_pid.JointPid` — joint-space PID (eq. 13).
* `force_pi.ForcePi` — force PI (eq. 14).
* `backprop_compensator.BackpropCompensator` — online 9-3-1 NN compensator per channel
  (§3.2–3.4); the network and both update laws are pure functions in `neural_net`.
* `selection_mixer.SelectionMixer` — τ = (I − S)τ_q + S τ_f (eq. 12) and saturation;
  `selection_mixer.selection_projector` computes S_joint(q).
* `hybrid_reference.HybridPositionReference` — the position branch's reference with the
  error along the force-controlled directions removed (no wind-up there).
* `contact_state.ContactState` — approach / in contact / lost, with hysteresis.
* `perturbation_source.PerturbationSource` — Scenario II's external wrench (docs/design.md §2).

All run at the sample period t_s (1 ms by default) with periodic *unrestricted* update
events, so that at each sample they update in the same batch as a discrete
MultibodyPlant's step (`use_sampled_output_ports=True`) and read the same sampled inputs.
They import nothing of the other stages: each is testable on its own (a 1-DoF plant).
Hands to the plant: the joint torque command τ (saturated, gravity feed-forward added).
"""

from afp_drake.controllers.backprop_compensator import BackpropCompensator
from afp_drake.controllers.contact_state import ContactState
from afp_drake.controllers.force_pi import ForcePi
from afp_drake.controllers.hybrid_reference import HybridPositionReference
from afp_drake.controllers.joint_pid import JointPid
from afp_drake.controllers.neural_net import FORCE_INPUT_SCALE, JOINT_INPUT_SCALE
from afp_drake.controllers.perturbation_source import PerturbationSource
from afp_drake.controllers.selection_mixer import (
    LWA4P_EFFORT_LIMITS,
    SelectionMixer,
    selection_projector,
)

__all__ = [
    "BackpropCompensator",
    "ContactState",
    "FORCE_INPUT_SCALE",
    "ForcePi",
    "HybridPositionReference",
    "JOINT_INPUT_SCALE",
    "JointPid",
    "LWA4P_EFFORT_LIMITS",
    "PerturbationSource",
    "SelectionMixer",
    "selection_projector",
]
