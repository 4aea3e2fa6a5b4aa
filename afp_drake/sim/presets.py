"""The paper's set-ups, one per scenario / test / controller (docs/design.md §5).

config = preset("II", test=3, controller="pid-nn")
"""

from afp_drake.cell.config import PartConfig
from afp_drake.cell.workpiece import SCENARIO_COURSES
from afp_drake.controllers.config import CONTROLLERS, LYAPUNOV_NN, TUNED_PID_GAINS
from afp_drake.errors import AfpInputError
from afp_drake.sim.config import (
    BLADE_COLLISION_FACES,
    DEFAULT_CONTROLLER,
    DEFAULT_SCENARIO,
    DEFAULT_TEST,
    PAPER_INITIAL_OFFSET,
    PART_SCENARIO,
    SCENARIO_NAMES,
    TEST_AMPLITUDE_N,
    TESTS,
    SimulationConfig,
)


def preset(
    scenario: str = DEFAULT_SCENARIO, test: int | None = None, controller: str = DEFAULT_CONTROLLER
) -> SimulationConfig:
    """The paper's set-up for a scenario, test and controller (docs/design.md §5).

    test None is the scenario's default: Test 3 (5 N) of Scenario II, 1 of Scenario I.
    """
    if test is None:
        test = DEFAULT_TEST if scenario == "II" else 1
    if scenario not in SCENARIO_NAMES:
        raise AfpInputError(
            f"scenario {scenario!r} is unknown; use one of {', '.join(SCENARIO_NAMES)}"
        )
    if controller not in CONTROLLERS:
        raise AfpInputError(
            f"controller {controller!r} is unknown; use one of {', '.join(CONTROLLERS)}"
        )
    if scenario == "II" and test not in TESTS:
        raise AfpInputError(f"test {test!r} is unknown for Scenario II; use 1, 2 or 3")
    if scenario != "II" and test != 1:
        which = "Scenario I has" if scenario == "I" else "a part's run has"
        raise AfpInputError(
            f"test {test!r}: {which} one test (1); the tests 1/2/3 are Scenario II's"
        )
    config = SimulationConfig()
    config.controller.type = controller
    if controller.startswith("pid-tuned"):
        config.controller.pid.kp = list(TUNED_PID_GAINS["kp"])
        config.controller.pid.ki = list(TUNED_PID_GAINS["ki"])
    if controller == "pid-nn-lyapunov":
        for label, constants in LYAPUNOV_NN.items():
            nn = getattr(config.controller, label)
            nn.update_rule = "lyapunov"
            for name, value in constants.items():
                setattr(nn, name, [float(value)] * len(nn.output_gain))
    s = config.scenario
    s.name = scenario
    s.initial_offset = list(PAPER_INITIAL_OFFSET.get(scenario, PAPER_INITIAL_OFFSET["I"]))
    if scenario == PART_SCENARIO:
        # A user's part: its two middle courses, placed by the search, started as
        # Scenario I starts (4.4 mm above the first course's start), no perturbation.
        s.test = 1
        s.courses = []
        s.initial_offset = list(PAPER_INITIAL_OFFSET["I"])
        s.perturbation.amplitude = 0.0
        config.trajectory.touchdown_hold = 0.5
        config.cell.part = PartConfig(stl="", collision_faces=BLADE_COLLISION_FACES)
        config.cell.part.placement.auto = True
    elif scenario == "I":
        s.test = 1
        s.courses = list(SCENARIO_COURSES)  # T1…T6, no perturbation
        s.perturbation.amplitude = 0.0
        # 4.4 mm from the start, not 0.17 m: a short wait at the touch-down stand-off.
        config.trajectory.touchdown_hold = 0.5
    else:
        s.test = int(test)
        s.courses = ["T1"]
        s.perturbation.amplitude = TEST_AMPLITUDE_N[int(test)]
    return config


#: What a real cell does to the controller, at the robustness study's magnitudes
#: (`afp-drake robustness`, docs/design.md §2.8, where each is explained): each a set of
#: dotted fields over the preset.
REAL_CELL_DISTURBANCES: dict[str, dict[str, object]] = {
    "ft_noise": {
        "ft_sensor.noise_force_std": 0.05,
        "ft_sensor.noise_torque_std": 0.002,
        "ft_sensor.lowpass_cutoff_hz": 200.0,
        "ft_sensor.delay_steps": 1,
    },
    "ft_bias": {"ft_sensor.bias_force": [0.0, 0.0, 0.2], "ft_sensor.bias_drift": [0.0, 0.0, 0.005]},
    "part_pose": {
        "cell.part.pose_error.dp_W": [0.002, -0.002, 0.001],
        "cell.part.pose_error.drpy_deg": [0.2, -0.2, 0.3],
    },
    "payload": {"cell.payload.mass": 0.1, "cell.payload.p_HPcm": [0.02, 0.0, 0.06]},
    "joint_friction": {
        "cell.joint_friction.coulomb": [7.1, 5.1, 6.8, 6.9, 2.1, 2.3],
        "cell.joint_friction.static": [8.52, 6.12, 8.16, 8.28, 2.52, 2.76],
    },
    "tow_tension": {
        "scenario.tow_tension.tension": 4.0,
        "scenario.tow_tension.amplitude": 1.0,
        "scenario.tow_tension.frequency": 0.5,
    },
}

#: The cells a run can be on (`--cell`): "ideal", the paper's (the preset itself), and
#: "real": every disturbance of REAL_CELL_DISTURBANCES at once, with commissioning first
#: (tool load, F/T offsets, part pose by touch and joint friction identified from the
#: cell's own sensors, docs/commissioning.md).
CELLS: dict[str, dict[str, object]] = {
    "ideal": {},
    "real": {
        **{k: v for fields in REAL_CELL_DISTURBANCES.values() for k, v in fields.items()},
        "commission.enabled": True,
    },
}


def cell_fields(cell: str) -> dict[str, object]:
    """The dotted fields of a cell of CELLS over the preset; an error naming the valid ones."""
    if cell not in CELLS:
        raise AfpInputError(f"--cell {cell!r} is unknown; use one of {', '.join(CELLS)}")
    return dict(CELLS[cell])
