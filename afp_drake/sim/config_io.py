"""A run's configuration in a file: written with Drake's typed YAML, read back as a
mapping whose field types are checked with one error naming the file and the field.

    save_config(config, "run/config.yaml")
    config = load_config("run/config.yaml")     # afp_drake.sim.resolve
"""

import dataclasses
import difflib
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed

from afp_drake.errors import AfpInputError
from afp_drake.sim.config import SimulationConfig


def save_config(config: SimulationConfig, path: str | Path) -> None:
    Path(path).write_text(yaml_dump_typed(config))


def read_config_mapping(path: str | Path) -> tuple[dict, str]:
    """(mapping, text) of a YAML config file, or one AfpInputError naming the file."""
    path = Path(path)
    if not path.exists():
        raise AfpInputError(f"{path}: config file not found")
    if path.is_dir():
        raise AfpInputError(f"{path}: is a directory, expected a config .yaml file")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise AfpInputError(f"{path}: not a text file; expected a YAML config") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise AfpInputError(f"{path}: not valid YAML: {problem}{where}") from None
    if data is None:
        raise AfpInputError(
            f"{path}: empty config file; write the fields to change (e.g. `controller: "
            "{f_d: 10.0}`) or save a full one with afp_drake.save_config"
        )
    if not isinstance(data, dict):
        raise AfpInputError(
            f"{path}: the top level must be a mapping of fields (scenario:, controller:, …), "
            f"got a {type(data).__name__}"
        )
    return data, text


def _is_number(value) -> bool:
    """What Drake's loader reads as a number: a YAML number, or text float() reads (YAML
    1.1, which PyYAML follows, reads `1e-3` as text; Drake reads it as 0.001)."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def check_field_types(schema, data: dict, path: str | Path, prefix: str) -> None:
    """Names the field of a wrong-typed value (`f_d: ten`, `courses: T1`). Lenient where
    Drake's loader is (numbers as text, 10.0 for an integer)."""
    hints = {f.name: f.type for f in dataclasses.fields(schema)}
    for key, value in data.items():
        if key not in hints:  # named as --set names it, with the nearest field
            where = prefix.rstrip(".") or "the top level"
            near = difflib.get_close_matches(str(key), list(hints), n=1)
            raise AfpInputError(
                f"{path}: {prefix}{key} is not a field of {where}"
                + (f" (did you mean {prefix}{near[0]}?)" if near else "")
                + f"; valid: {', '.join(hints)}"
            )
        kind, name = hints[key], f"{prefix}{key}"
        origin = getattr(kind, "__origin__", None)
        if dataclasses.is_dataclass(kind):
            if not isinstance(value, dict):
                raise AfpInputError(f"{path}: {name} must be a mapping of fields, got {value!r}")
            check_field_types(kind, value, path, f"{name}.")
        elif kind in (float, int):
            if not _is_number(value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a number")
            if kind is int and not float(value).is_integer():
                raise AfpInputError(f"{path}: {name} = {value!r} must be an integer")
        elif kind is bool:
            if not isinstance(value, bool):
                raise AfpInputError(f"{path}: {name} = {value!r} must be true or false")
        elif kind is str:
            if not isinstance(value, str):
                raise AfpInputError(f"{path}: {name} = {value!r} must be text")
        elif origin is list and getattr(kind, "__args__", None) == (float,):
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a list of numbers")
        elif origin is list and getattr(kind, "__args__", None) == (str,):
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a list of names")
