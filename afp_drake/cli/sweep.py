"""`afp-drake sweep`: gain studies at scale, a grid (or random points) of configurations
on Dask."""

from __future__ import annotations

import argparse
from pathlib import Path

from afp_drake.cli.common import add_executor_arguments, add_preset_arguments
from afp_drake.errors import AfpInputError
from afp_drake.sim.resolve import resolve_config
from afp_drake.studies.sweep import parse_grid, sweep


def _run_cli(args: argparse.Namespace) -> int:

    resolved = resolve_config(
        args.scenario,
        args.test,
        args.controller,
        args.config or None,
        None,
        args.set or (),
        cell=args.cell,
    )
    grid = parse_grid(args.grid or [])
    if not grid:
        raise AfpInputError("give at least one --grid KEY=V1,V2,…")
    result = sweep(
        resolved.config,
        grid,
        args.out,
        random=args.random,
        seed=args.seed,
        duration=args.duration,
        workers=args.workers,
        scheduler=args.scheduler,
        keep_logs=args.keep_logs,
        allow_empty=args.allow_empty,
    )
    failed = [r for r in result.rows if r["error"]]
    print(f"sweep of {resolved.label}: {len(result.rows)} points, {len(failed)} failed")
    print(f"  results: {Path(args.out) / 'results.csv'}")
    print(f"  figures: {Path(args.out) / 'figures'}")
    return 1 if failed else 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="run a grid (or random points) of configurations on Dask; results.csv, figures",
        description=__doc__.split("\n\n")[0],
    )
    add_preset_arguments(
        p, config="the base configuration (YAML)", set_help="override the base (repeatable)"
    )
    p.add_argument(
        "--grid",
        action="append",
        metavar="KEY=V1,V2,…",
        help="a swept dotted key and its YAML values (repeatable; vectors as [a,b,…])",
    )
    p.add_argument("--random", type=int, default=0, help="run N points drawn from the grid")
    p.add_argument("--seed", type=int, default=0, help="seed of --random")
    p.add_argument("--duration", type=float, default=None, help="simulated s per run")
    p.add_argument("--out", required=True, help="the sweep's folder")
    add_executor_arguments(p)
    p.add_argument("--keep-logs", action="store_true", help="keep each run's log.npz")
    p.add_argument(
        "--allow-empty",
        action="store_true",
        help="keep a run that measured nothing it claims (no contact phase, …) as a point; "
        "without it such a run is a failed point",
    )
    p.set_defaults(func=_run_cli)
