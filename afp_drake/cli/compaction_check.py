"""`afp-drake compaction-check`: Drake's hydroelastic roller against a hyperelastic
finite-element roller (felupe) and a published case (docs/compaction_check.md)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from afp_drake.studies.compaction_check import check_compaction


def _run_cli(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    out = Path(args.out)
    results = check_compaction(out, quick=args.quick)
    for r in results:
        for f in r["forces"]:
            fe, drake, calibrated = f["rows"][:3]
            print(
                f"{r['case']} at {f['force_n']:g} N: FE {fe['delta'] * 1e3:.3g} mm deep, "
                f"{fe['contact_length'] * 1e3:.3g} mm long, peak {fe['peak_pressure'] * 1e-3:.4g} "
                f"kPa; Drake as configured {drake['delta'] * 1e3:.3g} mm, "
                f"{drake['contact_length'] * 1e3:.3g} mm, {drake['peak_pressure'] * 1e-3:.4g} "
                f"kPa; the modulus that sinks as deep: {f['calibrated_modulus_pa'] * 1e-6:.3g} MPa "
                f"(then {calibrated['contact_length'] * 1e3:.3g} mm long, peak "
                f"{calibrated['peak_pressure'] * 1e-3:.4g} kPa)"
            )
    print(
        f"compaction-check: {out / 'compaction_check.md'} ({time.perf_counter() - t0:.0f} s)",
        file=sys.stderr,
    )
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "compaction-check",
        help="Drake's hydroelastic roller against a hyperelastic FE roller (felupe)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--out", required=True, help="the folder for compaction_check.md/.json/.png")
    p.add_argument(
        "--quick",
        action="store_true",
        help="a coarse FE mesh and a short calibration (the same steps; for tests)",
    )
    p.set_defaults(func=_run_cli)
