"""The compaction model checked (`afp-drake compaction-check`, docs/compaction_check.md).

Drake's hydroelastic roller is an elastic foundation: its pressure is the modulus times the
depth of a point inside the undeformed cylinder over its radius, interpolated on a
tetrahedral mesh, and its contact patch is the cylinder's intersection with the part. A
rubber roller is a nearly incompressible solid on a rigid core. Each case presses both on a
rigid flat with the same force and compares the indentation, the contact length and width,
the peak and the mean pressure:

* the FE model (`cell/roller_fe.py`, felupe, plane strain): the reference;
* Drake's roller at its configured hydroelastic modulus (`cell/press_rig.pressed_patch`);
* Drake's roller at the modulus calibrated so that it sinks as deep as the FE roller under
  the case's force (bisection on the rig): what a calibration can fix, and what it cannot.

Cases: `published` (a Ø70 mm, 28 mm wide roller on a Ø35 mm core, E = 0.275 MPa, ν 0.475,
under 380 N, reported with a 30 mm contact length and a 0.62 MPa peak) and `project` (this
project's Ø50 × 30 mm roller, E = 2 MPa, at 10 N and 50 N; its core is not specified, taken
as the published case's proportion, half the radius). Written into DIR:

    compaction_check.md    the tables and what they mean
    compaction_check.json  every figure
    compaction_check.png   force against indentation, and the pressure along the contact
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from afp_drake.cell.config import RollerConfig  # noqa: E402
from afp_drake.cell.press_rig import PressedPatch, pressed_patch  # noqa: E402
from afp_drake.cell.roller_fe import FeCurve, FeRoller, press_fe  # noqa: E402


@dataclass
class Case:
    name: str
    what: str
    fe: FeRoller
    hydro: RollerConfig  # Drake's roller as configured
    forces: tuple[float, ...]  # N
    delta_max: float  # m, the FE press's travel (past the largest force)
    reported: dict = field(default_factory=dict)  # figures published for this case (SI)


CASES = (
    Case(
        "published",
        "Ø70 mm × 28 mm, Ø35 mm rigid core, E = 0.275 MPa, ν = 0.475, 380 N (reported: "
        "30 mm contact length, 0.62 MPa peak)",
        FeRoller(0.035, 0.0175, 0.028, 0.275e6, 0.475),
        RollerConfig(radius=0.035, width=0.028, hydroelastic_modulus=0.275e6),
        (380.0,),
        0.0105,
        {"contact_length": 0.030, "peak_pressure": 0.62e6},
    ),
    Case(
        "project",
        "this project's roller: Ø50 mm × 30 mm, E = 2 MPa (cell.roller), ν = 0.475, a rigid "
        "core of half the radius (assumed), at 10 N (the paper's f_d) and 50 N",
        FeRoller(0.025, 0.0125, 0.030, 2.0e6, 0.475),
        RollerConfig(),
        (10.0, 50.0),
        0.0009,
    ),
)


def calibrate_modulus(
    roller: RollerConfig, force: float, delta: float, rounds: int = 12
) -> tuple[float, PressedPatch]:
    """The hydroelastic modulus (Pa) at which Drake's roller pressed with `force` sinks
    `delta` (m): bisection in log(E) on the rig (a softer roller sinks deeper)."""
    lo, hi = roller.hydroelastic_modulus / 100.0, roller.hydroelastic_modulus * 100.0
    best = None
    for _ in range(rounds):
        mid = float(np.sqrt(lo * hi))
        patch = pressed_patch(dataclasses.replace(roller, hydroelastic_modulus=mid), force)
        best = (mid, patch)
        if patch.delta > delta:
            lo = mid  # too deep: stiffer
        else:
            hi = mid
    return best


def _row(label: str, fe: dict, figures: dict, modulus: float | None) -> dict:
    """One model's figures beside the FE's, each with its error against the FE (%)."""
    row = {"model": label, "modulus_pa": modulus}
    for k in ("delta", "contact_length", "contact_width", "peak_pressure", "mean_pressure"):
        v = figures.get(k)
        row[k] = v
        ref = fe.get(k)
        row[f"{k}_error_pct"] = (
            100.0 * (v - ref) / ref if v is not None and ref not in (None, 0.0) else None
        )
    return row


def _patch_figures(patch: PressedPatch) -> dict:
    return {
        k: getattr(patch, k)
        for k in ("delta", "contact_length", "contact_width", "peak_pressure", "mean_pressure")
    }


def run_case(case: Case, quick: bool = False) -> dict:
    """The case's FE press, Drake's roller as configured and calibrated, at each force."""
    mesh = {"n_r": 8, "n_t": 160, "increments": 10} if quick else {}
    curve: FeCurve = press_fe(case.fe, case.delta_max, **mesh)
    out = {"case": case.name, "what": case.what, "forces": [], "curve": curve}
    for force in case.forces:
        fe = curve.at_force(force)
        fe["stiffness_n_per_m"] = curve.stiffness_at(force)
        as_configured = pressed_patch(case.hydro, force)
        modulus, calibrated = calibrate_modulus(case.hydro, force, fe["delta"], 9 if quick else 12)
        fe["contact_width"] = case.fe.width  # plane strain: the roller's width
        rows = [
            _row("FE (felupe, plane strain)", fe, fe, case.fe.youngs_modulus),
            _row(
                "Drake, as configured",
                fe,
                _patch_figures(as_configured),
                case.hydro.hydroelastic_modulus,
            ),
            _row(
                "Drake, calibrated to the FE's indentation", fe, _patch_figures(calibrated), modulus
            ),
        ]
        if case.reported and force == case.forces[0]:
            rows.append(_row("reported (published case)", fe, dict(case.reported), None))
        notes = []
        if as_configured.delta > 0.5 * case.hydro.radius:
            notes.append(
                f"Drake's roller at its configured {case.hydro.hydroelastic_modulus * 1e-6:g} "
                f"MPa cannot carry {force:g} N: it sinks {as_configured.delta * 1e3:.0f} mm, "
                "past half its radius, until the head's block meets the plate (its row is "
                "not a roller's contact)."
            )
        out["forces"].append(
            {
                "force_n": force,
                "stiffness_n_per_m": fe["stiffness_n_per_m"],
                "notes": notes,
                "rows": rows,
                "calibrated_modulus_pa": modulus,
                "patches": {"as configured": as_configured, "calibrated": calibrated},
            }
        )
    return out


def _mm(v) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v * 1e3:.3g}"


def _kpa(v) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v * 1e-3:.4g}"


def _pct(v) -> str:
    return "" if v is None or not np.isfinite(v) else f" ({v:+.0f} %)"


def markdown(results: list[dict]) -> str:
    lines = [
        "# The compaction model checked",
        "",
        "Each model pressed on a rigid flat with the same force; in brackets the error "
        "against the FE model. Indentation: the core's (FE) or the contact frame C's "
        "(Drake) travel past the first touch. Contact length along the rolling direction, "
        "width along the axle (plane strain: the roller's width).",
    ]
    for r in results:
        lines += ["", f"## {r['case']}: {r['what']}"]
        for f in r["forces"]:
            lines += [
                "",
                f"At {f['force_n']:g} N (FE stiffness {f['stiffness_n_per_m'] * 1e-3:.3g} N/mm; "
                f"the modulus that makes Drake's roller sink as deep: "
                f"{f['calibrated_modulus_pa'] * 1e-6:.3g} MPa):",
                "",
                "| model | modulus (MPa) | indentation (mm) | contact length (mm) | width (mm) "
                "| peak pressure (kPa) | mean pressure (kPa) |",
                "|---|---|---|---|---|---|---|",
            ]
            for row in f["rows"]:
                m = row["modulus_pa"]
                cells = [
                    row["model"],
                    "–" if m is None else f"{m * 1e-6:.3g}",
                    _mm(row["delta"]) + _pct(row["delta_error_pct"]),
                    _mm(row["contact_length"]) + _pct(row["contact_length_error_pct"]),
                    _mm(row["contact_width"]),
                    _kpa(row["peak_pressure"]) + _pct(row["peak_pressure_error_pct"]),
                    _kpa(row["mean_pressure"]) + _pct(row["mean_pressure_error_pct"]),
                ]
                lines.append("| " + " | ".join(cells) + " |")
            for note in f.get("notes", []):
                lines += ["", note]
    lines += [
        "",
        "![Force against indentation, and the pressure along the contact](compaction_check.png)",
        "",
    ]
    return "\n".join(lines)


def figure(results: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(2, len(results), figsize=(6 * len(results), 8), squeeze=False)
    for col, r in enumerate(results):
        curve: FeCurve = r["curve"]
        ax = axes[0, col]
        ax.plot(curve.delta * 1e3, curve.force, "k-", label="FE (felupe, plane strain)")
        for f in r["forces"]:
            for label, patch, style in (
                ("Drake, as configured", f["patches"]["as configured"], "o"),
                ("Drake, calibrated", f["patches"]["calibrated"], "s"),
            ):
                if patch.delta < curve.delta[-1] * 3:
                    ax.plot(
                        patch.delta * 1e3, patch.force, style, label=f"{label} ({f['force_n']:g} N)"
                    )
        ax.set_xlabel("indentation (mm)")
        ax.set_ylabel("force (N)")
        ax.set_title(f"{r['case']}: force against indentation")
        ax.grid(True)
        ax.legend(fontsize=7)
        ax = axes[1, col]
        f = r["forces"][0]
        fe = press_profile_at(r, f["force_n"])
        ax.plot(fe[0] * 1e3, fe[1] * 1e-3, "k-", label="FE")
        for label, patch in f["patches"].items():
            if patch.delta < curve.delta[-1] * 3:
                ax.plot(patch.x_profile * 1e3, patch.p_profile * 1e-3, label=f"Drake, {label}")
        ax.set_xlabel("along the rolling direction (mm)")
        ax.set_ylabel("pressure (kPa)")
        ax.set_title(f"pressure along the contact at {f['force_n']:g} N")
        ax.grid(True)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def press_profile_at(result: dict, force: float) -> tuple[np.ndarray, np.ndarray]:
    """The FE pressure profile at `force`: the increment nearest it."""
    curve: FeCurve = result["curve"]
    k = int(np.argmin(np.abs(curve.force - force)))
    return curve.profiles[k]


def check_compaction(out: Path, quick: bool = False) -> list[dict]:
    """Every case (module doc) into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = [run_case(case, quick) for case in CASES]
    figure(results, out / "compaction_check.png")
    (out / "compaction_check.md").write_text(markdown(results))
    plain = [
        {
            "case": r["case"],
            "what": r["what"],
            "forces": [{k: v for k, v in f.items() if k != "patches"} for f in r["forces"]],
        }
        for r in results
    ]
    (out / "compaction_check.json").write_text(json.dumps(plain, indent=2, default=float) + "\n")
    return results
