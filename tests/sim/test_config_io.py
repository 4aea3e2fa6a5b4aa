"""A run's configuration in a file: written and read back, every refusal of a bad file or
a wrong-typed field naming the file and the field, and what counts as a number."""

import dataclasses
from dataclasses import field

import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim import config_io as io
from afp_drake.sim.config import SimulationConfig


def refused(call) -> str:
    with pytest.raises(AfpInputError) as e:
        call()
    return str(e.value)


def write(tmp_path, text, name="c.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_save_and_read_back(tmp_path):
    path = tmp_path / "run.yaml"
    io.save_config(SimulationConfig(), path)
    data, text = io.read_config_mapping(path)
    assert text == path.read_text()
    assert set(data) >= {"scenario", "controller", "cell", "trajectory"}
    io.check_field_types(SimulationConfig, data, path, "")  # a saved file passes its check


def test_bad_files(tmp_path):
    missing = tmp_path / "none.yaml"
    assert refused(lambda: io.read_config_mapping(missing)) == f"{missing}: config file not found"
    assert refused(lambda: io.read_config_mapping(tmp_path)) == (
        f"{tmp_path}: is a directory, expected a config .yaml file"
    )
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    assert refused(lambda: io.read_config_mapping(binary)) == (
        f"{binary}: not a text file; expected a YAML config"
    )
    bad = write(tmp_path, "controller:\n  f_d: [1, 2\n")
    assert refused(lambda: io.read_config_mapping(bad)) == (
        f"{bad}: not valid YAML: expected ',' or ']', but got '<stream end>' at line 3, column 1"
    )
    # an error without a place or a problem (the reader's): its first line
    control = write(tmp_path, "a: 1\x07\n", "ctl.yaml")
    assert refused(lambda: io.read_config_mapping(control)) == (
        f"{control}: not valid YAML: unacceptable character #x0007: special characters are "
        "not allowed"
    )
    empty = write(tmp_path, "\n# nothing\n")
    assert refused(lambda: io.read_config_mapping(empty)) == (
        f"{empty}: empty config file; write the fields to change (e.g. `controller: "
        "{f_d: 10.0}`) or save a full one with afp_drake.save_config"
    )
    listed = write(tmp_path, "- a\n- b\n")
    assert refused(lambda: io.read_config_mapping(listed)) == (
        f"{listed}: the top level must be a mapping of fields (scenario:, controller:, …), "
        "got a list"
    )


def test_what_counts_as_a_number():
    for value in (1, 2.5, "1e-3", "10", "-0.5"):
        assert io._is_number(value), value
    for value in (True, False, "ten", None, [1.0], {"a": 1}):
        assert not io._is_number(value), value


@dataclasses.dataclass
class Inner:
    gain: float = 1.0


@dataclasses.dataclass
class Schema:
    count: int = 1
    gain: float = 1.0
    flag: bool = False
    name: str = ""
    values: list[float] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    inner: Inner = field(default_factory=Inner)


ALL = "count, gain, flag, name, values, names, inner"


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"gian": 1.0},
            "f.yaml: gian is not a field of the top level (did you mean gain?); valid: " + ALL,
        ),
        (
            {"zzz": 1.0},
            "f.yaml: zzz is not a field of the top level; valid: " + ALL,
        ),
        (
            {"inner": {"gane": 1.0}},
            "f.yaml: inner.gane is not a field of inner (did you mean inner.gain?); valid: gain",
        ),
        ({"inner": 3}, "f.yaml: inner must be a mapping of fields, got 3"),
        ({"inner": {"gain": "x"}}, "f.yaml: inner.gain = 'x' must be a number"),
        ({"gain": "ten"}, "f.yaml: gain = 'ten' must be a number"),
        ({"gain": True}, "f.yaml: gain = True must be a number"),
        ({"count": 2.5}, "f.yaml: count = 2.5 must be an integer"),
        ({"count": "2.5"}, "f.yaml: count = '2.5' must be an integer"),
        ({"flag": "yes"}, "f.yaml: flag = 'yes' must be true or false"),
        ({"flag": 1}, "f.yaml: flag = 1 must be true or false"),
        ({"name": 3}, "f.yaml: name = 3 must be text"),
        ({"values": 1.0}, "f.yaml: values = 1.0 must be a list of numbers"),
        ({"values": [1.0, "x"]}, "f.yaml: values = [1.0, 'x'] must be a list of numbers"),
        ({"names": "T1"}, "f.yaml: names = 'T1' must be a list of names"),
        ({"names": ["T1", 2]}, "f.yaml: names = ['T1', 2] must be a list of names"),
    ],
)
def test_each_wrong_field_is_named(data, message):
    assert refused(lambda: io.check_field_types(Schema, data, "f.yaml", "")) == message


def test_what_the_loader_accepts():
    io.check_field_types(
        Schema,
        {
            "count": 10.0,  # an integer written as 10.0
            "gain": "1e-3",  # a number as YAML 1.1 text
            "flag": True,
            "name": "x",
            "values": [1, "2.5"],
            "names": ["T1"],
            "inner": {"gain": 2},
        },
        "f.yaml",
        "",
    )
    with pytest.raises(
        AfpInputError, match=r"^f\.yaml: controller\.gian is not a field of controller"
    ):
        io.check_field_types(Inner, {"gian": 1}, "f.yaml", "controller.")
