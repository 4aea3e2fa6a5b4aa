"""`afp-drake claims`: the paper's claims, one by one, beside what `afp-drake reproduce`
measures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from afp_drake.errors import AfpInputError
from afp_drake.studies.claims import write_claims
from afp_drake.studies.claims_table import claims_markdown, update_doc


def _run_cli(args: argparse.Namespace) -> int:
    source = Path(args.source) / "summaries.json"
    if not source.exists():
        raise AfpInputError(
            f"{source}: not found; run afp-drake reproduce --out {args.source} first"
        )
    try:
        rows = json.loads(source.read_text())
    except json.JSONDecodeError as e:
        raise AfpInputError(f"{source}: not JSON ({e.msg}, line {e.lineno})") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise AfpInputError(f"{source}: expected a list of run summaries")
    try:
        table = write_claims(rows, args.source)
    except (KeyError, TypeError) as e:
        raise AfpInputError(f"{source}: a run summary lacks a field the claims need: {e}") from None
    if args.doc:
        update_doc(args.doc, claims_markdown(table))
    if args.keep_summaries:  # the summaries docs/results.md's table is made from (a test checks)
        kept = [{k: v for k, v in r.items() if k != "folder"} for r in rows]
        Path(args.keep_summaries).write_text(json.dumps(kept, indent=1, default=str) + "\n")
    print(claims_markdown(table))
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "claims",
        help="the paper's claims beside a reproduce run's figures (claims.md, claims.csv)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--from", dest="source", required=True, help="a reproduce --out folder")
    p.add_argument(
        "--doc", default="", help="also rewrite the claims block of this file (docs/results.md)"
    )
    p.add_argument(
        "--keep-summaries",
        default="",
        help="also copy the summaries to this JSON file (docs/reproduce_summaries.json: the "
        "table of docs/results.md is checked against it)",
    )
    p.set_defaults(func=_run_cli)
