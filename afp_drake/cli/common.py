"""The arguments several commands share, declared once: the preset a run starts from
(`--scenario/--test/--controller`), its layers (`--config`, `--set`) and where many runs go
(`--workers`, `--scheduler`). Every default is None: the --config file's, else the default
preset (Scenario II, Test 3, pid-nn), as `afp_drake.sim.resolve.resolve_config` resolves it."""

from __future__ import annotations

import argparse

from afp_drake.cell.workpiece import SCENARIO_COURSES, PartPlacement
from afp_drake.controllers.config import CONTROLLER_HELP, CONTROLLERS
from afp_drake.errors import AfpInputError
from afp_drake.paths.toolpaths import SKINS
from afp_drake.sim.config import SCENARIO_NAMES, TEST_AMPLITUDE_N
from afp_drake.sim.presets import CELLS


def add_preset_arguments(
    p: argparse.ArgumentParser,
    *,
    controller: bool = True,
    config: str | None = "a YAML file: the fields it sets override the preset (a saved "
    "config.yaml sets them all)",
    set_help: str = "override one field last, YAML-typed (repeatable): --set controller.f_d=12 "
    "--set controller.pid.kp=[80,80,40,40,40,40]",
) -> None:
    """Adds --scenario, --test, [--controller], [--config] and --set to `p`."""
    tests = ", ".join(f"{t}: {a:g} N" for t, a in TEST_AMPLITUDE_N.items())
    p.add_argument(
        "--scenario",
        choices=SCENARIO_NAMES,
        default=None,
        help="the preset's scenario: I (T1–T6) or II (T1) on the bundled blade, whose T1–T6 "
        "are its courses "
        + ", ".join(f"{k} = {v}" for k, v in SCENARIO_COURSES.items())
        + "; part: a part's own courses (its STL from --part, --config or --set "
        "cell.part.stl=…); default: the --config file's, else II",
    )
    p.add_argument(
        "--test",
        type=int,
        choices=tuple(TEST_AMPLITUDE_N),
        default=None,
        help=f"Scenario II's test, its perturbation amplitude ({tests}); default: the "
        "--config file's, else 3",
    )
    if controller:
        add_controller_argument(p)
    if config:
        p.add_argument("--config", default="", help=config)
    add_cell_argument(p)
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help=set_help)


def add_controller_argument(p: argparse.ArgumentParser) -> None:
    """Adds --controller: one of the controller presets."""
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default=None,
        help="; ".join(f"{k}: {v}" for k, v in CONTROLLER_HELP.items())
        + "; default: the --config file's, else pid-nn",
    )


def add_cell_argument(p: argparse.ArgumentParser) -> None:
    """Adds --cell: the ideal or the real cell."""
    p.add_argument(
        "--cell",
        choices=tuple(CELLS),
        default="ideal",
        help="ideal: the paper's cell (default); real: every disturbance of the robustness "
        "study at once (F/T noise and bias, the part 2 mm / 0.3° off, a 0.1 kg payload the "
        "model does not know, the LWA 4P's joint friction, the tow's tension), with "
        "commissioning first",
    )


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """Adds --workers and --scheduler (where a study's runs go)."""
    p.add_argument("--workers", type=int, default=2, help="local worker processes")
    p.add_argument(
        "--scheduler", default=None, help="a running Dask scheduler, tcp://HOST:PORT, instead"
    )


def add_skin_argument(p: argparse.ArgumentParser, default: str | None = "+z") -> None:
    """Adds --skin: the side of the part that is laid."""
    p.add_argument(
        "--skin",
        choices=tuple(SKINS),
        default=default,
        help="the layup side: the skin facing +z of the part's frame (the tool approaches "
        "along −z; the default) or the one facing −z (the part is then placed upside down)",
    )


def parse_placement(text: str, flag: str = "--placement") -> PartPlacement | None:
    """`auto` (None: searched) or X,Y,Z,YAW_DEG as a PartPlacement (m, deg)."""
    text = text.strip()
    if text == "auto":
        return None
    try:
        x, y, z, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise AfpInputError(
            f"{flag} {text!r}: give 'auto' or X,Y,Z,YAW_DEG (the part frame's origin in world, "
            "m, and its turn about z, degrees), e.g. 0.35,0,0.15,90"
        ) from None
    return PartPlacement(p_WP=[x, y, z], rpy_WP_deg=[0.0, 0.0, yaw], auto=False)
