"""A run laid with what commissioning found holds its nominal path and force (its own
file: the longest of the commissioning tests, so that the suite's workers share them)."""

from afp_drake.sim.resolve import resolve_config, with_values
from afp_drake.sim.simulation import run_simulation


def _config(values=()):
    base = resolve_config("II", 3, "pid-nn", None, {}, ()).config
    return with_values(base, dict(values), "test")


def test_a_run_laid_with_the_identified_cell_holds_its_nominal_path_and_force():
    """The part off its pose, a payload and an F/T bias at once: uncommissioned the tow
    lands beside the course and the force is off by the payload's weight and the bias;
    commissioned both are within 1.5× the nominal run's."""
    short = {"scenario.duration": 8.0}
    disturbed = {
        "cell.payload.mass": 0.1,
        "cell.payload.p_HPcm": [0.02, 0.0, 0.06],
        "ft_sensor.bias_force": [0.0, 0.0, 0.2],
        "ft_sensor.bias_drift": [0.0, 0.0, 0.005],
        "cell.part.pose_error.dp_W": [0.002, -0.002, 0.001],
        "cell.part.pose_error.drpy_deg": [0.2, -0.2, 0.3],
    }
    fast = {"commission.joint_friction": False, "commission.load_poses": 7}
    runs = {
        name: run_simulation(_config(short | values), figures=False, progress=False).summary
        for name, values in (
            ("nominal", {}),
            ("disturbed", disturbed),
            ("commissioned", disturbed | fast | {"commission.enabled": True}),
        )
    }
    nominal = runs["nominal"]["force_rmse_pct"]
    assert runs["disturbed"]["force_rmse_pct"] > 2.0 * nominal
    assert runs["disturbed"]["rmse_xyz_m"] > 5.0 * runs["nominal"]["rmse_xyz_m"]
    assert runs["commissioned"]["force_rmse_pct"] <= 1.5 * nominal
    assert runs["commissioned"]["rmse_xyz_m"] <= 1.5 * runs["nominal"]["rmse_xyz_m"]
    assert runs["commissioned"]["contact_losses"] == 0
    c = runs["commissioned"]["commissioning"]
    assert abs(c["errors"]["tool_mass_kg"]) < 0.002 and c["sim_time_s"] > 0
