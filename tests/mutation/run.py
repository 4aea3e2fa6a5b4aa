"""`make mutate`: mutation testing of the controller blocks, the F/T sensor, the contact
state and the metrics, each module against the tests that specify it (mutmut).

    .venv/bin/python tests/mutation/run.py [--modules force_pi,metrics] [--keep DIR]

For each module of TARGETS, a scratch copy of the working tree gets a `[tool.mutmut]`
section naming that module and its tests; `mutmut run` mutates it and runs those tests on
every mutant. The score of a module is killed / (all − equivalent), the equivalent
mutants being those listed in docs/testing.md (a mutant that changes no behaviour, with
the reason) and those of a kind that changes no behaviour (EQUIVALENT_KINDS, recognised
from the mutant's diff). Prints a table of scores and every survivor that is not
listed; exits 1 if a module scores under 90 %. Not part of `make test` (about 20 minutes here).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from afp_drake import PROJECT_ROOT

ROOT = PROJECT_ROOT
#: The blocks' plain-numpy references are what the blocks' tests run (the kernels are
#: mutated on their own, COMPILED); tests/controllers/test_kernels.py and
#: tests/cell/test_ft_kernel.py hold each kernel to its reference.
MUTATION_ENV = {**os.environ, "AFP_DRAKE_KERNELS": "0"}
LIST = ROOT / "docs" / "testing.md"
BAR = 0.90

#: Modules of compiled kernels (numba's @njit): mutmut leaves decorated functions alone,
#: so their scratch copy has the decorator taken off and the functions are mutated and
#: tested as plain Python (the tests compare them with the numpy references).
COMPILED = (
    "afp_drake/controllers/kernels.py",
    "afp_drake/cell/ft_kernel.py",
    "afp_drake/planning/task_frame.py",
)

#: module → the test files that specify it.
KERNELS = "tests/controllers/test_kernels.py"  # each compiled path against its reference
TARGETS: dict[str, tuple[str, ...]] = {
    "afp_drake/controllers/joint_pid.py": ("tests/controllers/test_joint_pid.py", KERNELS),
    "afp_drake/controllers/force_pi.py": ("tests/controllers/test_force_pi.py",),
    "afp_drake/controllers/neural_net.py": ("tests/controllers/test_neural_net.py",),
    "afp_drake/controllers/backprop_compensator.py": (
        "tests/controllers/test_backprop_compensator.py",
        KERNELS,
    ),
    "afp_drake/controllers/backprop_paths.py": (
        "tests/controllers/test_backprop_compensator.py",
        KERNELS,
    ),
    "afp_drake/controllers/selection_mixer.py": (
        "tests/controllers/test_selection_mixer.py",
        KERNELS,
    ),
    "afp_drake/controllers/hybrid_reference.py": (
        "tests/controllers/test_hybrid_reference.py",
        KERNELS,
    ),
    "afp_drake/controllers/contact_state.py": ("tests/controllers/test_contact_state.py",),
    "afp_drake/controllers/perturbation_source.py": (
        "tests/controllers/test_perturbation_source.py",
    ),
    "afp_drake/cell/ft_sensor.py": (
        "tests/cell/test_ft_sensor_wrench.py",
        "tests/cell/test_cell.py",
        "tests/cell/test_ft_kernel.py",
    ),
    "afp_drake/paths/surface_normals.py": ("tests/paths/test_surface_normals.py",),
    "afp_drake/cell/identification.py": ("tests/cell/test_identification.py",),
    "afp_drake/cell/config.py": ("tests/cell/test_cell_config.py",),
    "afp_drake/cell/workpiece.py": ("tests/cell/test_workpiece.py",),
    "afp_drake/controllers/config.py": ("tests/controllers/test_controller_config.py",),
    "afp_drake/controllers/_common.py": ("tests/controllers/test_common.py",),
    "afp_drake/controllers/friction_feedforward.py": (
        "tests/controllers/test_friction_feedforward.py",
    ),
    "afp_drake/controllers/dynamics_feedforward.py": (
        "tests/controllers/test_dynamics_feedforward.py",
    ),
    "afp_drake/controllers/disturbance_observer.py": (
        "tests/controllers/test_disturbance_observer.py",
    ),
    "afp_drake/sim/sanity.py": ("tests/sim/test_sanity.py",),
    "afp_drake/sim/presets.py": ("tests/sim/test_presets.py",),
    "afp_drake/sim/commission_config.py": ("tests/sim/test_commission_config.py",),
    "afp_drake/sim/config_io.py": ("tests/sim/test_config_io.py",),
    "afp_drake/sim/graph.py": ("tests/sim/test_graph.py",),
    "afp_drake/planning/reference.py": (
        "tests/planning/test_reference.py",
        "tests/planning/test_reference_course.py",
    ),
    "afp_drake/planning/task_frame.py": ("tests/planning/test_task_frame.py",),
    "afp_drake/planning/kinematics.py": ("tests/planning/test_task_frame.py",),
    "afp_drake/planning/clearance.py": ("tests/planning/test_clearance.py",),
    "afp_drake/planning/ik.py": ("tests/planning/test_ik.py",),
    "afp_drake/paths/toolpaths.py": (
        "tests/paths/test_toolpaths.py",
        "tests/paths/test_toolpaths_report.py",
    ),
    "afp_drake/paths/blade.py": ("tests/paths/test_blade.py",),
    "afp_drake/paths/course_quality.py": ("tests/paths/test_course_quality.py",),
    "afp_drake/paths/slicing.py": ("tests/paths/test_slicing.py",),
    "afp_drake/paths/course_fit.py": ("tests/paths/test_course_fit.py",),
    "afp_drake/paths/toolpath_io.py": ("tests/paths/test_toolpath_io.py",),
    "afp_drake/paths/mesh_io.py": ("tests/paths/test_mesh_io.py",),
    "afp_drake/paths/mesh_repair.py": ("tests/paths/test_mesh_repair.py",),
    "afp_drake/paths/shapes.py": ("tests/paths/test_shapes.py",),
    "afp_drake/paths/vertex_rows.py": ("tests/paths/test_vertex_rows.py",),
    "afp_drake/sim/metrics.py": (
        "tests/sim/test_metrics.py",
        "tests/sim/test_metrics_two_courses.py",
        "tests/sim/test_metrics_edges.py",
    ),
    "afp_drake/cell/disturbances.py": ("tests/cell/test_disturbances.py",),
    "afp_drake/cell/compaction.py": (
        "tests/cell/test_compaction_pieces.py",
        "tests/cell/test_compaction_probe.py",
        "tests/cell/test_compaction.py",
    ),
    "afp_drake/cell/ft_kernel.py": ("tests/cell/test_ft_kernel.py",),
    "afp_drake/controllers/kernels.py": (KERNELS,),
    "afp_drake/planning/motion_check.py": (
        "tests/planning/test_motion_check_pieces.py",
        "tests/planning/test_motion_check.py",
    ),
    "afp_drake/planning/registration.py": ("tests/planning/test_registration.py",),
    "afp_drake/sim/log_signals.py": (
        "tests/sim/test_log_signals.py",
        "tests/sim/test_summary_equivalence.py",
    ),
    "afp_drake/sim/schema.py": ("tests/sim/test_schema.py",),
    "afp_drake/sim/as_laid.py": ("tests/sim/test_as_laid.py",),
    "afp_drake/cell/contact_patch.py": ("tests/cell/test_contact_patch.py",),
    "afp_drake/sim/outputs.py": ("tests/sim/test_outputs.py",),
    "afp_drake/sim/commission.py": ("tests/sim/test_commission_steps.py",),
    "afp_drake/sim/commission_probe.py": ("tests/sim/test_commission_probe.py",),
    "afp_drake/cell/roller_fe.py": (
        "tests/cell/test_roller_fe_model.py",
        "tests/cell/test_roller_fe.py",
    ),
    "afp_drake/sim/plots.py": ("tests/sim/test_plots.py",),
    "afp_drake/cell/plant.py": ("tests/cell/test_plant_pieces.py", "tests/cell/test_cell.py"),
    "afp_drake/sim/simulation.py": ("tests/sim/test_simulation_run.py",),
    "afp_drake/sim/diagram.py": ("tests/sim/test_diagram.py",),
    "afp_drake/planning/trajectory.py": ("tests/planning/test_trajectory.py",),
    "afp_drake/sim/controller_wiring.py": ("tests/sim/test_controller_wiring.py",),
    "afp_drake/sim/commission_cell.py": ("tests/sim/test_commission_cell.py",),
    "afp_drake/sim/press.py": ("tests/sim/test_press.py",),
    "afp_drake/sim/scenario.py": ("tests/sim/test_scenario.py",),
    "afp_drake/planning/placement.py": ("tests/planning/test_placement.py",),
    "afp_drake/cell/roller_model.py": ("tests/cell/test_roller_model.py",),
    "afp_drake/cell/press_rig.py": ("tests/cell/test_press_rig.py",),
    "afp_drake/sim/config.py": ("tests/sim/test_sim_config.py",),
    "afp_drake/sim/resolve.py": ("tests/sim/test_resolve_rules.py", "tests/sim/test_resolve.py"),
}


def equivalent_mutants() -> set[tuple[str, str, str]]:
    """(function, removed line(s), added line(s)) of each mutant listed in docs/testing.md
    as equivalent: matched on the diff, not the mutant's number, which shifts whenever
    the function changes."""
    if not LIST.exists():
        return set()
    rows = re.findall(
        r"^\|\s*`([^`]+)`\s*\|\s*`- (.*?)`\s*\|\s*`\+ (.*?)`\s*\|", LIST.read_text(), re.M
    )
    return {(f, m.replace("\\|", "|"), p.replace("\\|", "|")) for f, m, p in rows}


def mutant_diff(copy: Path, name: str) -> tuple[str, str, str]:
    """(function, removed, added) of a mutant, lines stripped and joined by " / "."""
    mutmut = Path(sys.executable).with_name("mutmut")
    diff = subprocess.run(
        [str(mutmut), "show", name], cwd=copy, capture_output=True, text=True
    ).stdout.splitlines()
    minus = " / ".join(x[1:].strip() for x in diff if x.startswith("-") and not x.startswith("---"))
    plus = " / ".join(x[1:].strip() for x in diff if x.startswith("+") and not x.startswith("+++"))
    return re.sub(r"__mutmut_\d+$", "", name), minus, plus


#: Kinds of mutant that change no behaviour, recognised from the mutant's diff (so that
#: the list survives renumbering): (name, why, test on the removed and added lines).
EQUIVALENT_KINDS = (
    (
        "cache description",
        "the text of a cache entry's description (shown only in Drake's diagnostics)",
        lambda minus, plus: "description=" in minus and "description=" in plus,
    ),
    (
        "coarser prerequisites",
        "prerequisites_of_calc removed: the output then depends on all sources, the same "
        "value recomputed more often",
        lambda minus, plus: (
            "prerequisites_of_calc=" in minus and "prerequisites_of_calc=" not in plus
        ),
    ),
    (
        "NaN spelling",
        'float("nan") written float("NAN"): the same NaN',
        lambda minus, plus: 'float("nan")' in minus and 'float("NAN")' in plus,
    ),
    (
        "figure style",
        "a figure's drawing style (colour, line width and style, transparency, marker and "
        "font size, figure size, resolution, legend place) in sim/plots.py: what the "
        "figure shows is tested (tests/sim/test_plots.py), its look is judged by eye",
        lambda minus, plus: style_only(minus, plus),
    ),
    (
        "floating-point warning state",
        "np.errstate's setting: only whether numpy warns, not the value",
        lambda minus, plus: "np.errstate(" in minus and "np.errstate(" in plus,
    ),
)


#: A figure's drawing style, not its data, labels or limits (afp_drake/sim/plots.py): the
#: keyword arguments and line-format strings a "figure style" mutant may change.
STYLE_KWARGS = frozenset(
    "color lw ls alpha ms fontsize figsize dpi zorder ncol loc bbox_to_anchor labelsize "
    "bbox_inches".split()
)


def _style_spans(line: str) -> list[tuple[int, int, int]]:
    """(start of `kw=`, start of its value, end of its value) of each STYLE_KWARGS keyword
    argument in a line of code (the value up to its top-level comma or closing bracket)."""
    spans = []
    for m in re.finditer(r"\b(\w+)\s*=(?!=)\s*", line):
        if m.group(1) not in STYLE_KWARGS:
            continue
        depth, k = 0, m.end()
        while k < len(line):
            ch = line[k]
            if ch in "([{":
                depth += 1
            elif ch in ")]}":
                if depth == 0:
                    break
                depth -= 1
            elif ch == "," and depth == 0:
                break
            k += 1
        spans.append((m.start(), m.end(), k))
    return spans


def _one_value(text: str) -> bool:
    """No comma outside brackets, and the brackets balanced: one argument's value."""
    depth = 0
    for ch in text:
        depth += (ch in "([{") - (ch in ")]}")
        if depth < 0 or (ch == "," and depth == 0):
            return False
    return depth == 0


def style_only(minus: str, plus: str) -> bool:
    """True if the one-line mutant changes only a drawing style: the value of a keyword
    in STYLE_KWARGS, or drops one, or a line-format string such as "r--" given to plot."""
    if not minus or " / " in minus or minus == plus:
        return False
    for start, v0, v1 in _style_spans(minus):
        # the keyword dropped, with its comma
        for a, b in ((start, v1), (start, min(len(minus), v1 + 2))):
            cut = minus[:a] + minus[b:]
            if cut == plus or cut.replace(", )", ")") == plus.replace(", )", ")"):
                return True
        # or its value changed, the rest of the line the same
        if minus[:v0] == plus[:v0] and minus[v1:] and plus.endswith(minus[v1:]):
            if _one_value(plus[v0 : len(plus) - len(minus[v1:])]):
                return True
    # a plot's line format ("r--", "g-", "b.", "k:") changed
    for m in re.finditer(r'"([rgbkcmy]?[-.:]+)"', minus):
        if ".plot(" in minus and minus[: m.start()] == plus[: m.start()]:
            rest = minus[m.end() :]
            if plus.endswith(rest) and re.fullmatch(
                r'"[^",]*"', plus[m.start() : len(plus) - len(rest)]
            ):
                return True
    return False


#: Kinds that hold only in some modules (module path suffix).
KIND_MODULES = {"figure style": "afp_drake/sim/plots.py"}


def equivalent_kind(minus: str, plus: str, module: str = "") -> str | None:
    """The EQUIVALENT_KINDS entry a survivor's diff matches, if any (in `module`)."""
    for kind, _, matches in EQUIVALENT_KINDS:
        if kind in KIND_MODULES and not module.endswith(KIND_MODULES[kind]):
            continue
        if minus and matches(minus, plus):
            return kind
    return None


#: mutmut's exit codes of a mutant run: a test failed (1, 3), the run timed out or crashed
#: (a signal, or mutmut's own timeout codes): killed. 0: every test passed (survived);
#: 5 and 33: no test ran the mutated function, 34: skipped, 35: suspicious. Only the
#: first group counts as killed (before 2026-12-21, "no tests" counted as killed).
KILLED_CODES = frozenset({1, 3, 24, 36, 152, 255})
NO_TESTS = frozenset({5, 33})


def killed_by(code) -> bool:
    """Whether a mutant with this exit code was killed (KILLED_CODES, or a signal)."""
    return code is not None and (code in KILLED_CODES or code < 0)


def run_module(module: str, tests: tuple[str, ...], workdir: Path) -> dict:
    """Mutates one module in a scratch copy; returns counts and survivor names."""
    copy = workdir / _short(module).replace("/", "_")  # cell/config and controllers/config
    shutil.copytree(
        ROOT,
        copy,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "results", "mutants", "__pycache__", "cache"
        ),
    )
    if module in COMPILED:  # mutmut skips decorated functions: mutate them as Python
        source = copy / module
        source.write_text(re.sub(r"^@njit\(cache=True\)\n", "", source.read_text(), flags=re.M))
    config = copy / "pyproject.toml"
    config.write_text(
        config.read_text()
        + "\n[tool.mutmut]\n"
        + f"source_paths = [{json.dumps(module)}]\n"
        + f"pytest_add_cli_args_test_selection = {json.dumps(list(tests))}\n"
        + 'pytest_add_cli_args = ["-p", "no:cacheprovider", "-x", "-q"]\n'
        + 'also_copy = ["afp_drake", "models", "data"]\n'
    )
    mutmut = Path(sys.executable).with_name("mutmut")
    meta = copy / "mutants" / (module + ".meta")
    t0 = time.perf_counter()
    for _ in range(3):  # mutmut resumes: a run cut short (e.g. by a slow start) goes on
        done = subprocess.run(
            [str(mutmut), "run"], cwd=copy, capture_output=True, text=True, env=MUTATION_ENV
        )
        codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
        if codes and None not in codes.values():
            break
    seconds = time.perf_counter() - t0
    if not codes or None in codes.values():
        tail = (done.stdout + done.stderr).strip().replace("\r", "\n").splitlines()[-5:]
        raise RuntimeError(f"mutmut did not finish {module}: " + " / ".join(tail))
    survivors = sorted(k for k, c in codes.items() if not killed_by(c))
    listed = equivalent_mutants()
    diffs = {name: mutant_diff(copy, name) for name in survivors}
    equivalent = [
        name
        for name, (func, minus, plus) in diffs.items()
        if (func, minus, plus) in listed or equivalent_kind(minus, plus, module) is not None
    ]
    return {
        "total": len(codes),
        "killed": sum(1 for c in codes.values() if killed_by(c)),
        "untested": sorted(k for k, c in codes.items() if c in NO_TESTS),
        "survivors": [name for name in survivors if name not in equivalent],
        "equivalent": equivalent,
        "diffs": diffs,
        "seconds": seconds,
    }


def _short(module: str) -> str:
    """afp_drake/cell/config.py → cell/config."""
    return module.removeprefix("afp_drake/").removesuffix(".py")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--modules",
        default="",
        help="comma-separated stems, or stage/stem where a stem is in two stages "
        "(e.g. cell/config); default: all",
    )
    parser.add_argument("--keep", default="", help="keep the scratch copies in this folder")
    args = parser.parse_args()
    chosen = {
        m: t
        for m, t in TARGETS.items()
        if not args.modules or {Path(m).stem, _short(m)} & set(args.modules.split(","))
    }
    asked = [m for m in args.modules.split(",") if m]
    unknown = [m for m in asked if not any(m in (Path(t).stem, _short(t)) for t in TARGETS)]
    if unknown:
        parser.error(
            f"--modules: {', '.join(unknown)} not among the targets; valid: "
            + ", ".join(sorted(_short(t) for t in TARGETS))
        )
    workdir = Path(args.keep or tempfile.mkdtemp(prefix="afp_mutate_"))
    workdir.mkdir(parents=True, exist_ok=True)
    rows, failed = [], False
    try:
        for module, tests in chosen.items():
            r = run_module(module, tests, workdir)
            listed, open_ = r["equivalent"], r["survivors"]
            scored = r["total"] - len(listed)
            score = r["killed"] / scored if scored else 1.0
            failed |= score < BAR
            rows.append((module, r["total"], len(listed), r["killed"], score, r["seconds"]))
            print(
                f"{module}: {r['killed']}/{scored} killed ({100 * score:.1f} %), "
                f"{len(listed)} equivalent, {r['seconds']:.0f} s",
                flush=True,
            )
            if r["untested"]:
                print(f"    {len(r['untested'])} mutants no test ran (not killed)")
            for name in open_:
                _, minus, plus = r["diffs"][name]
                tag = "untested" if name in r["untested"] else "survived"
                print(f"    {tag}: {name}\n        - {minus}\n        + {plus}")
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)
    print("\n| module | mutants | equivalent | killed | score |\n|---|---|---|---|---|")
    for module, total, eq, killed, score, _ in rows:
        print(f"| `{module}` | {total} | {eq} | {killed} | {100 * score:.1f} % |")
    print(
        f"\nbar: ≥ {100 * BAR:.0f} % of non-equivalent mutants on each module: "
        f"{'NOT met' if failed else 'met'}"
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
