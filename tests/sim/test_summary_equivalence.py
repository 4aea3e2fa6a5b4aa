"""A 5 s closed loop gives the same summary and the same logged signals as the code before
the speed work of issue 16 (numba kernels, lean logging), to 1e-6 relative.

Why 1e-6 and not tighter: the reference is a file written on another machine, and numpy
picks its SIMD code path by CPU (AVX2 or AVX-512 kernels), which changes the last bits of
reductions and linear algebra; the planner's IK and the closed loop carry them on.
Measured against this file with the pinned versions (constraints.txt) on an AMD EPYC
machine: with numpy's default (AVX-512) path 1.8e-8 relative in the summary and 3.5e-8 in
the logged rows (q_d); with `NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR"` (the
AVX2 path the file was written with) 7e-12 and 2e-13. 1e-6 leaves 28× above the largest and
is still far below what a change of behaviour does (a gain changed by 0.1 % moves the path
RMSE by more than 1e-3 relative). Comparisons of two code paths in one process (a kernel
against its numpy reference, tests/controllers/test_kernels.py) stay exact to 1e-12.

The reference, tests/sim/data/summary_s2t3_5s.json, was first written by the code before
those changes (commit 1dee1f0) and written again when the behaviour changed by design
(issue 25: the force-guarded landing and the disturbance observer; then the dynamics
feed-forward), and again for new summary fields (the planned motion's clearance: every
earlier value the same to 1.2e-13 relative in the summary and 2.5e-9 in the logged rows),
on the AVX2 path, with

    NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR" \
        python tests/sim/test_summary_equivalence.py --write

It holds the summary of Scenario II Test 3 PID+NN over 5 s and, per logged signal, its
column means and maxima of |value| over the run and its rows every 250 ms. Timing fields
(wall time, realtime factor, build time) are left out: they are not results.
"""

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from afp_drake.sim.log_signals import DIAGNOSTIC_NAMES  # noqa: E402
from afp_drake.sim.presets import preset
from afp_drake.sim.simulation import AfpSimulation  # noqa: E402

REFERENCE = Path(__file__).parent / "data" / "summary_s2t3_5s.json"
DURATION_S = 5.0
RTOL = 1e-6  # across machines and SIMD code paths (see above)
TIMING = {"wall_time_s", "cpu_time_s", "realtime_factor", "build_time_s"}
ROW_STRIDE = 250  # log samples (1 ms) between stored rows


def run_reference_case():
    config = preset("II", 3, "pid-nn")
    config = dataclasses.replace(
        config, scenario=dataclasses.replace(config.scenario, duration=DURATION_S)
    )
    return AfpSimulation(config).run()


def fingerprint(result) -> dict:
    summary = {k: v for k, v in result.summary.items() if k not in TIMING}
    signals = {}
    for name, values in result.log.items():
        values = np.asarray(values, dtype=float).reshape(len(values), -1)
        signals[name] = {
            "shape": list(values.shape),
            "mean": values.mean(axis=0).tolist(),
            "max_abs": np.abs(values).max(axis=0).tolist(),
            "rows": values[::ROW_STRIDE].tolist(),
        }
    return {"summary": summary, "signals": signals}


def _close(a, b, scale=None) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None:
        return a == b
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= RTOL * max(abs(a), abs(b), 0.0 if scale is None else scale)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)  # "nan", "inf": JSON has neither
    return value


def _from_json(value):
    if isinstance(value, dict):
        return {k: _from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    if value in ("nan", "inf", "-inf"):
        return float(value)
    return value


@pytest.fixture(scope="module")
def now_and_before():
    return fingerprint(run_reference_case()), _from_json(json.loads(REFERENCE.read_text()))


#: Summary fields added after the fixture was written (the claims' per-axis settling and
#: overshoot, Theorem 1's weight norms).
ADDED_SINCE = {
    "settling_axis_s",
    "overshoot_axis_pct",
    "nn_position_weight_norm_max",
    "nn_force_weight_norm_max",
    "courses",
    "course_aliases",
    "warnings",  # the sanity guard's (sim/sanity.py)
    "measured",
}
#: Per-course fields added since: whether the run reached the course.
ADDED_PER_COURSE = {"reached"}


def _as_before(summary: dict) -> dict:
    """The summary in the fixture's naming: its per-course rows named by the paper's label
    (T1), which is now the alias of the course name (T36), without the fields added since."""
    out = dict(summary)
    out["per_course"] = [
        {
            **{k: v for k, v in row.items() if k != "alias" and k not in ADDED_PER_COURSE},
            "course": row.get("alias", row["course"]),
        }
        for row in summary.get("per_course", [])
    ]
    return out


def test_summary_and_logged_signals_are_unchanged(now_and_before):
    """One test for both (`make mutate` maps a mutant to the tests that run it, and a
    module fixture runs in the first test that asks for it only)."""
    _summary_is_unchanged(*now_and_before)
    _logged_signals_are_unchanged(*now_and_before)


def _summary_is_unchanged(now, before):
    now = {**now, "summary": _as_before(now["summary"])}
    assert now["summary"]["course_aliases"] == {"T36": "T1"}
    reference = before["summary"]
    # Every field of the reference, the same; fields added since are named here.
    assert now["summary"].keys() == reference.keys() | ADDED_SINCE
    differ = {
        k: (now["summary"][k], v) for k, v in reference.items() if not _close(now["summary"][k], v)
    }
    assert not differ


def _logged_signals_are_unchanged(now, before):
    """Every signal the log held before is still there, same shape, same values (a signal
    now reconstructed after the run, or logged at a slower diagnostics rate and held onto
    the 1 ms grid, is compared at the stored rows, every 250 ms)."""
    assert now["signals"].keys() >= before["signals"].keys()
    for name, ref in before["signals"].items():
        got = now["signals"][name]
        assert got["shape"] == ref["shape"], name
        scale = ref["max_abs"]
        for row_now, row_ref in zip(got["rows"], ref["rows"], strict=True):
            assert all(_close(a, b, s) for a, b, s in zip(row_now, row_ref, scale, strict=True)), (
                name,
                "rows",
            )
        if name not in DIAGNOSTIC_NAMES:  # held from a 10 ms log: the same at the rows
            for key in ("mean", "max_abs"):
                assert all(
                    _close(a, b, s) for a, b, s in zip(got[key], ref[key], scale, strict=True)
                ), (name, key)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="(re)write the reference file")
    args = parser.parse_args()
    print_only = not args.write
    data = fingerprint(run_reference_case())
    data["summary"] = _as_before(data["summary"])
    data = _jsonable(data)
    text = json.dumps(data, separators=(",", ":")) + "\n"
    if print_only:
        print(json.dumps(data["summary"], indent=1))
    else:
        REFERENCE.write_text(text)
        print(f"wrote {REFERENCE} ({len(text) / 1e3:.0f} kB)")
