"""`afp-drake config show`: the resolved configuration with every field's meaning, unit
and default."""

from __future__ import annotations

from afp_drake.cli.common import add_preset_arguments
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import resolve_config
from afp_drake.sim.schema import annotated_yaml


def _run_cli(args) -> int:

    resolved = resolve_config(
        args.scenario,
        args.test,
        args.controller,
        args.config or None,
        None,
        args.set or (),
        cell=args.cell,
    )
    base = preset(resolved.scenario, resolved.test, resolved.controller)
    print(f"# preset: {resolved.label}")
    for line in resolved.overrides:
        print(f"# override: {line}")
    for line in resolved.conflicts:
        print(f"# note: {line}")
    print(annotated_yaml(resolved.config, base))
    return 0


def register_cli(subparsers) -> None:
    p = subparsers.add_parser(
        "config",
        help="show the resolved configuration with every field's meaning, unit and default",
        description=__doc__.split("\n\n")[0],
    )
    commands = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    show = commands.add_parser(
        "show",
        help="the fully resolved configuration as commented YAML",
        description="The configuration a run would use: the preset, then --config, then "
        "--set; each field with its meaning, unit and the preset's default.",
    )
    add_preset_arguments(show)
    show.set_defaults(func=_run_cli)
