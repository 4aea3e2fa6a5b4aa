"""The configuration's schema read from the dataclasses: each field's comment (beside it,
the `#:` lines above it, or the class docstring's entry) and the annotated YAML that
`afp-drake config show` prints, line for line."""

# No `from __future__ import annotations`: the schema recurses on field types, which must
# be classes, as in the configuration itself.
import dataclasses

import pytest

from afp_drake.sim import schema


@dataclasses.dataclass
class Inner:
    """An inner block.

    gain: the loop's gain, from the docstring
        continued on a deeper line.
    """

    gain: float = 2.0
    #: a name
    #: in two lines
    name: str = "x"  # and beside


@dataclasses.dataclass
class Outer:
    """Outer.

    left / right: both sides
    bare: text of bare
            too deep to be an entry: not one
    """

    speed: float = 1.5  # feed speed, m/s
    #: above only
    items: list = dataclasses.field(default_factory=lambda: [1, 2])
    # a plain comment above is not a field's doc
    bare: int = 3
    left: int = 0
    right: int = 0
    none: int = 0
    inner: Inner = dataclasses.field(default_factory=Inner)


def test_a_fields_doc_is_its_comment_beside_above_or_in_the_docstring():
    docs = schema.field_docs(Outer)
    assert docs["speed"] == "feed speed, m/s"
    assert docs["items"] == "above only"
    assert docs["bare"] == "text of bare too deep to be an entry: not one"
    assert docs["left"] == docs["right"] == "both sides"
    assert docs["none"] == ""
    inner = schema.field_docs(Inner)
    assert inner["name"] == "a name in two lines and beside"
    assert inner["gain"] == "the loop's gain, from the docstring continued on a deeper line."


def test_docstring_entries():
    doc = "\n".join(
        [
            "Title.",
            "",
            "a: first",
            "    more of a",
            "b / c: shared",
            "        deep: not an entry",
            "",
            "    d: after a blank, still an entry",
            "plain line ends the entry",
            "    indented after a plain line",
        ]
    )
    assert schema._docstring_entries(doc) == {
        "a": "first more of a",
        "b": "shared deep: not an entry",
        "c": "shared deep: not an entry",
        "d": "after a blank, still an entry",
    }
    assert schema._docstring_entries("a:b no space") == {}


def test_undocumented_names_each_bare_field_with_its_dotted_key():
    @dataclasses.dataclass
    class Bare:
        x: int = 0
        y: int = 0  # documented

    @dataclasses.dataclass
    class Holder:
        inner: Bare = dataclasses.field(default_factory=Bare)
        z: int = 0

    assert schema.undocumented(Holder) == ["inner.x", "z"]
    assert schema.undocumented(Holder, "cfg.") == ["cfg.inner.x", "cfg.z"]
    assert schema.undocumented(Outer) == ["none"]


def test_flow_is_one_yaml_line_without_the_document_end():
    assert schema._flow([1, 2.5]) == "[1, 2.5]"
    assert schema._flow("T1") == "T1"
    assert schema._flow(3) == "3"
    assert schema._flow({"a": [1]}) == "{a: [1]}"
    assert schema._flow("ü") == "ü"
    long = list(range(60))
    assert "\n" not in schema._flow(long)


def test_annotated_yaml_line_for_line():
    config = Outer(speed=2.0, inner=Inner(name="y"))
    text = schema.annotated_yaml(config)
    assert text.splitlines() == [
        "# feed speed, m/s (default: 1.5)",
        "speed: 2.0  # changed",
        "# above only (default: [1, 2])",
        "items: [1, 2]",
        "# text of bare too deep to be an entry: not one (default: 3)",
        "bare: 3",
        "# both sides (default: 0)",
        "left: 0",
        "# both sides (default: 0)",
        "right: 0",
        "# (default: 0)",
        "none: 0",
        "inner:",
        "  # the loop's gain, from the docstring continued on a deeper line (default: 2.0)",
        "  gain: 2.0",
        "  # a name in two lines and beside (default: x)",
        "  name: y  # changed",
    ]


def test_annotated_yaml_takes_the_defaults_it_is_given():
    base = Outer(speed=2.0)
    text = schema.annotated_yaml(Outer(speed=2.0, bare=4), defaults=base)
    assert "speed: 2.0\n" in text + "\n" and "(default: 2.0)" in text
    assert "bare: 4  # changed" in text


def test_comments_wrap_inside_the_width_with_the_indent():
    words = " ".join(["word"] * 40)
    lines = schema._comment(words, "    ")
    assert len(lines) > 1
    assert all(line.startswith("    # ") for line in lines)
    assert max(len(line) for line in lines) <= 92
    assert max(len(line) for line in lines) > 85  # filled, not wrapped short
    assert " ".join(line[6:] for line in lines) == words
    assert schema._comment("", "  ") == []
    narrow = schema._comment(words, "", width=30)
    assert max(len(line) for line in narrow) <= 30 < max(len(line) for line in lines)


@pytest.mark.parametrize("indent", [0, 4])
def test_nested_blocks_indent_by_two(indent):
    text = schema.annotated_yaml(Inner(), indent=indent)
    pad = " " * indent
    assert text.splitlines()[1] == f"{pad}gain: 2.0"


@dataclasses.dataclass
class Block:
    inner: Inner = dataclasses.field(default_factory=Inner)  # the inner block
    after: int = 1  # a field after a block


@dataclasses.dataclass
class Derived(Block):
    extra: int = 2  # only here


def test_a_field_after_a_block_and_the_blocks_own_defaults():
    text = schema.annotated_yaml(Block(after=5), defaults=Block(inner=Inner(gain=3.0)))
    lines = text.splitlines()
    assert lines[0] == "# the inner block"
    assert (
        "  # the loop's gain, from the docstring continued on a deeper line (default: 3.0)" in lines
    )
    assert "  gain: 2.0  # changed" in lines  # against the block's default given, 3.0
    assert lines[-2:] == ["# a field after a block (default: 1)", "after: 5  # changed"]


def test_an_inherited_field_is_shown_without_a_doc():
    assert "inner" not in schema.field_docs(Derived)  # its source is the base's
    text = schema.annotated_yaml(Derived())
    assert text.splitlines()[:2] == [
        "inner:",
        "  # the loop's gain, from the docstring continued on a deeper line (default: 2.0)",
    ]
    assert "# (default: 1)\nafter: 1" in text and "# only here (default: 2)\nextra: 2" in text


def test_a_comment_fills_its_lines_to_the_width():
    text = "a" * 40 + " " + "b" * 46 + " c"  # 87 + 2 characters
    assert schema._comment(text, "") == ["# " + "a" * 40 + " " + "b" * 46 + " c"]  # 91
    assert schema._comment(text + "d", "") == ["# " + "a" * 40 + " " + "b" * 46 + " cd"]  # 92
    assert schema._comment(text + "de", "") == ["# " + "a" * 40 + " " + "b" * 46, "# cde"]
    assert schema._comment(text + "d", " ") == [" # " + "a" * 40 + " " + "b" * 46, " # cd"]
