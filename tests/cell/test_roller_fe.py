"""The roller's FE model (cell/roller_fe.py) against the 2-D Hertz solution, and the
compaction check's calibration (studies/compaction_check.py) on Drake's press rig."""

import json

import numpy as np
import pytest

from afp_drake.cell.config import RollerConfig
from afp_drake.cell.roller_fe import FeRoller, press_fe
from afp_drake.errors import AfpInputError
from afp_drake.studies.compaction_check import calibrate_modulus, check_compaction


def test_a_small_indentation_is_hertzian():
    # A thick elastomer (core 8 mm in R = 35 mm), compressible enough not to lock (ν 0.3),
    # pressed 0.3 mm: a contact 5 mm long, small against R and the layer, as Hertz assumes.
    E, nu, R, w = 0.275e6, 0.3, 0.035, 0.028
    curve = press_fe(FeRoller(R, 0.008, w, E, nu), 0.0003, increments=3, n_r=24, n_t=320)
    f = curve.force[-1] / w  # N/m
    E_star = E / (1 - nu**2)
    a = np.sqrt(4 * f * R / (np.pi * E_star))  # Hertz, a cylinder on a rigid plane
    p0 = 2 * f / (np.pi * a)
    assert curve.contact_length[-1] == pytest.approx(2 * a, rel=0.03)
    assert curve.peak_pressure[-1] == pytest.approx(p0, rel=0.03)
    assert curve.max_penetration < 1e-3 * curve.delta[-1]  # the penalty holds the plane
    # the force rises with the indentation, faster than linearly (the contact grows)
    assert np.all(np.diff(curve.force) > 0) and curve.force[-1] > 2 * curve.force[1]


def test_bad_rollers_are_refused():
    with pytest.raises(AfpInputError, match="core_radius"):
        press_fe(FeRoller(0.025, 0.03, 0.03, 2e6), 1e-4)
    with pytest.raises(AfpInputError, match="ν"):
        press_fe(FeRoller(0.025, 0.01, 0.03, 2e6, 0.5), 1e-4)
    curve = press_fe(FeRoller(0.025, 0.0125, 0.03, 2e6), 1e-4, increments=2, n_r=4, n_t=80)
    with pytest.raises(AfpInputError, match="past it"):
        curve.at_force(1e3)


def test_the_calibrated_modulus_sinks_as_deep():
    roller = RollerConfig()
    modulus, patch = calibrate_modulus(roller, 10.0, 0.0004, rounds=10)
    assert patch.delta == pytest.approx(0.0004, rel=0.02)
    assert patch.force == pytest.approx(10.0, rel=0.01)  # at rest: the press force
    # stiffer than the configured 2 MPa, which sinks 0.71 mm under 10 N
    assert roller.hydroelastic_modulus < modulus < 100 * roller.hydroelastic_modulus
    # the patch is the rigid plane's cut through the roller: as wide as the roller
    assert patch.contact_width == pytest.approx(roller.width, rel=1e-6)


def test_the_check_writes_its_report(tmp_path):
    results = check_compaction(tmp_path, quick=True)
    for name in ("compaction_check.md", "compaction_check.json", "compaction_check.png"):
        assert (tmp_path / name).stat().st_size > 0
    saved = json.loads((tmp_path / "compaction_check.json").read_text())
    assert [r["case"] for r in saved] == ["published", "project"]
    project = results[1]["forces"][0]
    fe, as_configured, calibrated = project["rows"][:3]
    # the calibrated roller sinks as deep as the FE one (the bisection's tolerance)
    assert calibrated["delta_error_pct"] == pytest.approx(0.0, abs=3.0)
    # the configured roller is softer than the FE rubber on its core
    assert as_configured["delta"] > fe["delta"]
