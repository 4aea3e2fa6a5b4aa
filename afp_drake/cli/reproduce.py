"""`afp-drake reproduce`: the paper's experiments end to end (docs/design.md §5–7)."""

import argparse
from pathlib import Path

from afp_drake.sim.presets import CELLS
from afp_drake.studies.reproduce import reproduce


def _run_cli(args: argparse.Namespace) -> int:
    rows = reproduce(args.out, args.jobs, args.duration, args.scheduler, args.cell)
    print((Path(args.out) / "table.md").read_text().replace("&nbsp;", " "))
    print(f"table: {Path(args.out) / 'table.md'}, {Path(args.out) / 'table.csv'}")
    print(f"claims: {Path(args.out) / 'claims.md'}, {Path(args.out) / 'claims.csv'}")
    print(f"figure: {Path(args.out) / 'rmse_bars.png'}")
    failed = [r for r in rows if r.get("error") or not r.get("completed", True)]
    for r in failed:
        print(f"failed: {r['folder']}: {r.get('error', 'did not complete')}")
    return 1 if failed else 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="the paper's experiments: Scenario II (3 tests × 4 controller presets), "
        "Scenario I and the claims' variants; tables, claims, figures",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--cell",
        choices=tuple(CELLS),
        default="ideal",
        help="ideal: the paper's cell (default); real: every run on the real cell (the "
        "robustness study's disturbances at once, commissioning first)",
    )
    p.add_argument("--jobs", type=int, default=1, help="parallel local processes")
    p.add_argument(
        "--scheduler", default=None, help="a running Dask scheduler, tcp://HOST:PORT, instead"
    )
    p.add_argument(
        "--duration",
        type=float,
        default=0.0,
        help="simulated time per run (s); 0: approach plus one pass (default)",
    )
    p.set_defaults(func=_run_cli)
