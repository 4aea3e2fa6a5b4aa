"""A run saves its nets' weights at its end (weights.npz) and a later run can start from
them (controller.initial_weights): what a cell laying courses in sequence carries."""

import dataclasses

import numpy as np
import pytest

from afp_drake.controllers.config import ControllerConfig
from afp_drake.errors import AfpInputError
from afp_drake.sim.controller_wiring import load_initial_weights
from afp_drake.sim.outputs import WEIGHTS
from afp_drake.sim.presets import preset
from afp_drake.sim.simulation import AfpSimulation, run_simulation


def _short(config, **controller):
    return dataclasses.replace(
        config,
        scenario=dataclasses.replace(config.scenario, duration=0.3),
        controller=dataclasses.replace(config.controller, **controller),
    )


def test_a_run_starts_from_the_weights_another_ended_with(tmp_path):
    base = preset("II", 3, "pid-nn")
    first = run_simulation(_short(base), tmp_path / "a", figures=False, progress=False)
    saved = np.load(tmp_path / "a" / WEIGHTS)
    for name in ("nn_position", "nn_force"):
        assert np.array_equal(saved[name], first.final_weights[name])
    # the nets learned in 0.3 s: the saved weights are not the seeded pattern
    fresh = AfpSimulation(_short(base))
    seeded = fresh.system("nn_position").get_weights(fresh.context)
    assert not np.allclose(saved["nn_position"], seeded)
    chained = AfpSimulation(_short(base, initial_weights=str(tmp_path / "a" / WEIGHTS)))
    for name in ("nn_position", "nn_force"):
        assert np.array_equal(chained.system(name).get_weights(chained.context), saved[name])
    chained.run(0.1)
    chained.reset()  # a reset returns to the weights it started from, not the pattern
    got = chained.system("nn_position").get_weights(chained.context)
    assert np.array_equal(got, saved["nn_position"])


def test_a_bad_weights_file_is_refused(tmp_path):
    missing = ControllerConfig(initial_weights=str(tmp_path / "missing.npz"))
    with pytest.raises(AfpInputError, match="controller.initial_weights.*no such file"):
        missing.validate()
    np.savez(tmp_path / "other.npz", nn_position=np.zeros((6, 34)))
    with pytest.raises(AfpInputError, match="nn_position, nn_force"):
        load_initial_weights(str(tmp_path / "other.npz"))
    (tmp_path / "text.npz").write_text("not an npz")
    with pytest.raises(AfpInputError, match="cannot read it"):
        load_initial_weights(str(tmp_path / "text.npz"))
    assert load_initial_weights("") == {}
