"""The paper's presets field by field (docs/design.md §5), the refusals word for word, and
the cells a run can be on."""

import pytest

from afp_drake.controllers.config import CONTROLLERS, LYAPUNOV_NN, TUNED_PID_GAINS, PidConfig
from afp_drake.errors import AfpInputError
from afp_drake.sim import presets as ps
from afp_drake.sim.config import BLADE_COLLISION_FACES, PAPER_INITIAL_OFFSET, SimulationConfig


def test_scenario_ii_tests():
    for test, amplitude in ((1, 0.0), (2, 1.0), (3, 5.0)):
        c = ps.preset("II", test, "pid-nn")
        s = c.scenario
        assert (s.name, s.test, s.courses) == ("II", test, ["T1"])
        assert s.perturbation.amplitude == amplitude
        assert s.initial_offset == PAPER_INITIAL_OFFSET["II"]
        assert c.trajectory.touchdown_hold == SimulationConfig().trajectory.touchdown_hold
        assert c.controller.type == "pid-nn"
    assert ps.preset("II").scenario.test == 3  # the default test
    assert ps.preset().scenario.name == "II" and ps.preset().controller.type == "pid-nn"


def test_scenario_i_and_a_users_part():
    c = ps.preset("I", None, "pid")
    s = c.scenario
    assert (s.name, s.test) == ("I", 1)
    assert s.courses == ["T1", "T2", "T3", "T4", "T5", "T6"]
    assert s.perturbation.amplitude == 0.0
    assert s.initial_offset == PAPER_INITIAL_OFFSET["I"]
    assert c.trajectory.touchdown_hold == 0.5
    assert c.cell.part.placement.auto is False
    p = ps.preset("part", 1, "pid-nn")
    s = p.scenario
    assert (s.name, s.test, s.courses) == ("part", 1, [])
    assert s.initial_offset == PAPER_INITIAL_OFFSET["I"]
    assert s.perturbation.amplitude == 0.0
    assert p.trajectory.touchdown_hold == 0.5
    assert p.cell.part.stl == "" and p.cell.part.collision_faces == BLADE_COLLISION_FACES
    assert p.cell.part.placement.auto is True
    # each preset is its own object: changing one leaves the next alone
    s.initial_offset[0] = 9.0
    assert ps.preset("part").scenario.initial_offset == PAPER_INITIAL_OFFSET["I"]


def test_the_controllers():
    paper = PidConfig()
    for name in CONTROLLERS:
        c = ps.preset("II", 3, name).controller
        assert c.type == name
        tuned = name.startswith("pid-tuned")
        assert c.pid.kp == (TUNED_PID_GAINS["kp"] if tuned else paper.kp)
        assert c.pid.ki == (TUNED_PID_GAINS["ki"] if tuned else paper.ki)
        for label in ("nn_position", "nn_force"):
            nn = getattr(c, label)
            if name == "pid-nn-lyapunov":
                assert nn.update_rule == "lyapunov"
                for field, value in LYAPUNOV_NN[label].items():
                    assert getattr(nn, field) == [float(value)] * len(nn.output_gain)
            else:
                assert nn.update_rule == "backprop"
    c = ps.preset("II", 3, "pid-tuned")
    c.controller.pid.kp[0] = 1.0
    assert ps.preset("II", 3, "pid-tuned").controller.pid.kp == TUNED_PID_GAINS["kp"]


@pytest.mark.parametrize(
    "args, message",
    [
        (("III", None, "pid"), "scenario 'III' is unknown; use one of I, II, part"),
        (("II", 3, "pd"), f"controller 'pd' is unknown; use one of {', '.join(CONTROLLERS)}"),
        (("II", 4, "pid"), "test 4 is unknown for Scenario II; use 1, 2 or 3"),
        (("I", 2, "pid"), "test 2: Scenario I has one test (1); the tests 1/2/3 are Scenario II's"),
        (
            ("part", 3, "pid"),
            "test 3: a part's run has one test (1); the tests 1/2/3 are Scenario II's",
        ),
    ],
)
def test_refusals(args, message):
    with pytest.raises(AfpInputError) as e:
        ps.preset(*args)
    assert str(e.value) == message


def test_the_cells():
    assert ps.cell_fields("ideal") == {}
    real = ps.cell_fields("real")
    assert real["commission.enabled"] is True
    for fields in ps.REAL_CELL_DISTURBANCES.values():
        for key, value in fields.items():
            assert real[key] == value
    assert len(real) == 1 + sum(len(f) for f in ps.REAL_CELL_DISTURBANCES.values())
    real["commission.enabled"] = False
    assert ps.cell_fields("real")["commission.enabled"] is True  # a copy
    with pytest.raises(AfpInputError) as e:
        ps.cell_fields("lab")
    assert str(e.value) == "--cell 'lab' is unknown; use one of ideal, real"
    assert set(ps.REAL_CELL_DISTURBANCES) == {
        "ft_noise",
        "ft_bias",
        "part_pose",
        "payload",
        "joint_friction",
        "tow_tension",
    }
