"""How a run's configuration is put together, the same way on every path:

    preset(scenario, test, controller)   every field, the paper's set-up
      ← the config file                  what it sets
      ← the flags                        --duration, …
      ← --set dotted.key=VALUE           last, repeatable, YAML-typed

The preset is named by the flags, or else by the file (`scenario.name`, `scenario.test`,
`controller.type`), or else it is the default (Scenario II, Test 3, pid-nn). A saved
`config.yaml` names its preset and sets every field, so it reruns exactly. What differs
from the preset is listed (`Resolved.overrides`) and printed with the run, so a label
never hides a change: a run whose perturbation differs from its test's says so.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from afp_drake.cell.workpiece import SCENARIO_COURSES
from afp_drake.errors import AfpInputError
from afp_drake.sim.config import (
    DEFAULT_CONTROLLER,
    DEFAULT_SCENARIO,
    DEFAULT_TEST,
    PART_SCENARIO,
    TEST_AMPLITUDE_N,
    SimulationConfig,
    validate_config,
)
from afp_drake.sim.config_io import check_field_types, read_config_mapping
from afp_drake.sim.presets import cell_fields, preset

#: The fields that name the preset, and the flag that sets each.
LABEL_KEYS = {
    "scenario.name": "--scenario",
    "scenario.test": "--test",
    "controller.type": "--controller",
}


@dataclass
class Resolved:
    """A run's configuration and where each of its changes came from."""

    config: SimulationConfig
    scenario: str
    test: int
    controller: str
    #: "dotted.key = value (source)" for every field that differs from the preset.
    overrides: list[str] = field(default_factory=list)
    #: Lines worth a warning: a flag that overrode the file, a label the fields contradict.
    conflicts: list[str] = field(default_factory=list)

    @property
    def label(self) -> str:
        return preset_label(self.scenario, self.test, self.controller)


def preset_label(scenario: str, test: int, controller: str) -> str:
    if scenario == PART_SCENARIO:
        return f"Part (its own courses, no perturbation), {controller}"
    if scenario == "I":
        return f"Scenario I (T1–T6, no perturbation), {controller}"
    return f"Scenario II Test {test} ({TEST_AMPLITUDE_N[test]:g} N perturbation), {controller}"


def resolve_config(
    scenario: str | None = None,
    test: int | None = None,
    controller: str | None = None,
    config_file: str | Path | None = None,
    flags: dict[str, object] | None = None,
    sets: list[str] | tuple[str, ...] = (),
    flag_names: dict[str, str] | None = None,
    cell: str = "ideal",
) -> Resolved:
    """The run's configuration by the rule of this module, validated.

    Args:
        scenario, test, controller: the preset (None: from the file, else the default).
        config_file: a YAML file overriding the fields it sets.
        flags: dotted keys set by command-line flags, e.g. {"scenario.duration": 5.0}.
        sets: "dotted.key=VALUE" strings (VALUE is YAML: 3, 1e-3, [1, 2, 3], pid).
        flag_names: the flag that set a key of `flags` (default: --<last part of the key>),
            e.g. {"cell.part.stl": "--part"}, named in the overrides and the errors.
        cell: "ideal" or "real" (`sim.presets.CELLS`, the --cell flag): the real cell's
            fields are set first, as flags, so that the other flags and --set override them.
    """
    data, text, path = {}, "", None
    if config_file:
        path = Path(config_file)
        data, text = read_config_mapping(path)
    if path is not None:  # a wrongly typed field is named before it is used
        check_field_types(SimulationConfig, data, path, "")
    file_s = data.get("scenario", {}) if isinstance(data.get("scenario"), dict) else {}
    file_c = data.get("controller", {}) if isinstance(data.get("controller"), dict) else {}
    conflicts = []
    picked = {}
    for key, flag, in_file, default in (
        ("scenario.name", scenario, file_s.get("name"), DEFAULT_SCENARIO),
        ("scenario.test", test, file_s.get("test"), None),
        ("controller.type", controller, file_c.get("type"), DEFAULT_CONTROLLER),
    ):
        if flag is not None and in_file is not None and flag != in_file:
            conflicts.append(f"{LABEL_KEYS[key]} {flag} overrides {path}'s {key}: {in_file}")
        picked[key] = flag if flag is not None else in_file if in_file is not None else default
    name = picked["scenario.name"]
    test_ = picked["scenario.test"]
    if scenario is not None and test is None and file_s.get("name") not in (None, scenario):
        # --scenario names another preset than the file's: its test too, not the file's.
        if test_ is not None:
            conflicts.append(f"--scenario {scenario} also replaces {path}'s scenario.test: {test_}")
        test_ = None
    if test_ is None:
        test_ = DEFAULT_TEST if name == "II" else 1
    if name in ("I", PART_SCENARIO) and int(test_) != 1:
        source = "--test" if test is not None else f"{path}: scenario.test"
        which = "Scenario I has one test (1: T1–T6" if name == "I" else "a part's run has one "
        which += ", no perturbation)" if name == "I" else "test (1: no perturbation)"
        raise AfpInputError(
            f"{source} {test_}: {which}; the tests 1/2/3 (0/1/5 N) are Scenario II's"
        )
    base = preset(name, int(test_), picked["controller.type"])
    config = base
    if path is not None:
        config = _load_over(config, text, str(path))
    # The preset named by the flags wins over the file's own labels.
    config.scenario.name, config.scenario.test = base.scenario.name, base.scenario.test
    config.controller.type = base.controller.type
    sources = {key: str(path) for key in _dotted_keys(data)}
    for key, value in cell_fields(cell).items():
        config = with_values(config, {key: value}, f"--cell {cell}")
        sources[key] = f"--cell {cell}"
    for key, value in (flags or {}).items():
        flag = (flag_names or {}).get(key) or f"--{key.split('.')[-1].replace('_', '-')}"
        config = with_values(config, {key: value}, flag)
        sources[key] = flag
    for item in sets:
        key, value = parse_set(item)
        if key in LABEL_KEYS:
            raise AfpInputError(
                f"--set {item}: {key} names the preset, which supplies every field; give it "
                f"with {LABEL_KEYS[key]} (or in the config file) instead"
            )
        config = with_values(config, {key: value}, f"--set {item}")
        sources[key] = "--set"
    try:
        validate_config(config)
    except AfpInputError as e:
        raise AfpInputError(_with_source(str(e), sources)) from None
    resolved = Resolved(config, name, int(test_), picked["controller.type"], conflicts=conflicts)
    for key, value in diff_configs(base, config):
        origin = _source_of(key, sources)
        resolved.overrides.append(f"{key} = {value}" + (f" ({origin})" if origin else ""))
    conflicts += alias_lookalikes(config)
    amplitude = config.scenario.perturbation.amplitude
    if name == "II" and amplitude != TEST_AMPLITUDE_N[int(test_)]:
        conflicts.append(
            f"the perturbation is {amplitude:g} N, not Test {test_}'s "
            f"{TEST_AMPLITUDE_N[int(test_)]:g} N"
        )
    return resolved


def alias_lookalikes(config: SimulationConfig) -> list[str]:
    """A note for each course of the paper's scenarios named like one of the paper's labels
    but not it: T03 is the bundled blade's third course, the paper's T3 is T24."""
    if config.scenario.name == PART_SCENARIO:
        return []
    notes = []
    for name in config.scenario.courses:
        alias = f"T{int(name[1:])}" if name[1:].isdigit() else ""
        if name != alias and alias in SCENARIO_COURSES:
            notes.append(
                f"scenario.courses: {name} is the bundled blade's course {name}, not the paper's "
                f"{alias} (which is {SCENARIO_COURSES[alias]}); write {alias} for the paper's"
            )
    return notes


def parse_set(item: str) -> tuple[str, object]:
    """ "dotted.key=VALUE" → (key, YAML value), or one line saying what is wrong."""
    key, sep, raw = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise AfpInputError(f"--set {item!r}: write dotted.key=VALUE, e.g. controller.f_d=12")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        raise AfpInputError(f"--set {item!r}: {raw!r} is not a YAML value") from None
    _field_at(key)  # names an unknown key and what is valid
    return key, value


def with_values(config: SimulationConfig, values: dict[str, object], source: str = "--set"):
    """A copy of `config` with dotted keys set to values (typed and checked as --set is);
    a number for a list of numbers sets every entry."""
    for key, value in values.items():
        value = _broadcast(config, key, value)
        config = _load_over(config, yaml.safe_dump(_nest(key, value)), f"{source} {key}")
    return config


def _broadcast(config: SimulationConfig, key: str, value):
    """A number given for a list of numbers sets every entry (`controller.pid.ki=50`)."""
    f = _field_at(key)
    if getattr(f.type, "__args__", None) == (float,) and isinstance(value, int | float):
        if not isinstance(value, bool):
            current = config
            for part in key.split("."):
                current = getattr(current, part)
            return [float(value)] * max(1, len(current))
    return value


def field_type(key: str):
    """The type of the configuration field at a dotted key (AfpInputError if none)."""
    return _field_at(key).type


def _field_at(key: str):
    """The dataclass field at a dotted key of SimulationConfig, or AfpInputError."""
    schema, parts = SimulationConfig, key.split(".")
    for i, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(schema)}
        if part not in fields:
            where = ".".join(parts[:i]) or "the top level"
            raise AfpInputError(
                f"--set {key}: {part!r} is not a field of {where}; valid: {', '.join(fields)}"
            )
        f = fields[part]
        if i < len(parts) - 1:
            if not dataclasses.is_dataclass(f.type):
                raise AfpInputError(f"--set {key}: {'.'.join(parts[: i + 1])} has no fields")
            schema = f.type
    return f


def _nest(key: str, value) -> dict:
    out = value
    for part in reversed(key.split(".")):
        out = {part: out}
    return out


def _load_over(config: SimulationConfig, text: str, source: str) -> SimulationConfig:
    data = yaml.safe_load(text) or {}
    check_field_types(SimulationConfig, data, source, "")
    try:
        return yaml_load_typed(schema=SimulationConfig, data=text, defaults=config)
    except Exception as e:
        raise AfpInputError(f"{source}: {e}") from e


def _dotted_keys(data: dict, prefix: str = "") -> list[str]:
    keys = []
    for k, v in data.items():
        if isinstance(v, dict):
            keys += _dotted_keys(v, f"{prefix}{k}.")
        else:
            keys.append(f"{prefix}{k}")
    return keys


def _flatten(obj, prefix: str = "") -> dict[str, object]:
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out |= _flatten(value, f"{prefix}{f.name}.")
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def diff_configs(a: SimulationConfig, b: SimulationConfig) -> list[tuple[str, object]]:
    """(dotted key, b's value) for every field where b differs from a."""
    fa, fb = _flatten(a), _flatten(b)
    return [(k, fb[k]) for k in fb if fa.get(k) != fb[k]]


def _source_of(key: str, sources: dict[str, str]) -> str:
    if key in sources:
        return sources[key]
    parents = [k for k in sources if key.startswith(k + ".")]
    return sources[max(parents, key=len)] if parents else ""


def _with_source(message: str, sources: dict[str, str]) -> str:
    """Prefixes a validation message with where its field was set (file or flag)."""
    key = message.split(" ", 1)[0].rstrip(":")
    origin = _source_of(key, sources)
    return f"{origin}: {message}" if origin and not message.startswith(origin) else message


def describe_config(config: SimulationConfig) -> Resolved:
    """The preset `config` names (scenario.name, scenario.test, controller.type) and how it
    differs from it (sources unknown: a config built in code)."""
    s = config.scenario
    base = preset(s.name, s.test if s.name == "II" else 1, config.controller.type)
    resolved = Resolved(config, s.name, base.scenario.test, config.controller.type)
    resolved.overrides = [f"{k} = {v}" for k, v in diff_configs(base, config)]
    return resolved


def dump_with_provenance(resolved: Resolved) -> str:
    """The config as YAML, headed by its preset and its overrides (as comments)."""
    head = [f"# preset: {resolved.label}"]
    head += [f"# override: {line}" for line in resolved.overrides] or ["# no overrides"]
    return "\n".join(head) + "\n" + yaml_dump_typed(resolved.config)


def load_config(path: str | Path) -> SimulationConfig:
    """A config file over the preset it names (afp_drake.sim.resolve: the fields the file
    sets override that preset; a saved config.yaml sets them all)."""

    return resolve_config(config_file=path).config
