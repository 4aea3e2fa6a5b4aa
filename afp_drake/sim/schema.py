"""The configuration's schema, read from the dataclasses themselves: every field with its
meaning and unit (the comment beside or above it in the source) and its default.

    afp-drake config show [--scenario … --test … --config … --set …]

prints the fully resolved configuration as YAML with that comment on every field.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import re
import textwrap
import tokenize
from functools import cache

import yaml


@cache
def field_docs(cls) -> dict[str, str]:
    """Field name → its comment in the class source: a trailing `# …` on the field's
    line, or the `#:` lines just above it (both joined)."""
    source = textwrap.dedent(inspect.getsource(cls))
    comments: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string
    lines = source.splitlines()
    docs = {}
    for f in dataclasses.fields(cls):
        row = next(
            (i + 1 for i, line in enumerate(lines) if re.match(rf"\s+{f.name}\s*:", line)), None
        )
        if row is None:
            continue
        above, k = [], row - 1
        while k in comments and comments[k].startswith("#:"):
            above.insert(0, comments[k][2:].strip())
            k -= 1
        beside = comments.get(row, "")
        beside = (
            beside[1:].strip() if beside.startswith("#") and not beside.startswith("#:") else ""
        )
        docs[f.name] = " ".join(p for p in (" ".join(above), beside) if p)
    for name, text in _docstring_entries(inspect.getdoc(cls) or "").items():
        if name in docs and not docs[name]:
            docs[name] = text
    return docs


def _docstring_entries(doc: str) -> dict[str, str]:
    """`name: text` (or `a / b: text`) entries of a class docstring, continuation lines
    (indented deeper) joined."""
    entries: dict[str, str] = {}
    current: list[str] = []
    for line in doc.splitlines():
        m = re.match(r"^\s*(\w+(?:\s*/\s*\w+)*):\s+(\S.*)$", line)
        if m and not line.startswith("        "):
            current = [n.strip() for n in m.group(1).split("/")]
            for n in current:
                entries[n] = m.group(2).strip()
        elif current and line.startswith("    ") and line.strip():
            for n in current:
                entries[n] += " " + line.strip()
        else:
            current = []
    return entries


def undocumented(cls, prefix: str = "") -> list[str]:
    """Dotted keys of fields without a comment (a test keeps this empty)."""
    out = []
    docs = field_docs(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(f.type):
            out += undocumented(f.type, f"{prefix}{f.name}.")
        elif not docs.get(f.name):
            out.append(f"{prefix}{f.name}")
    return out


def _flow(value) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000, allow_unicode=True)
    return text.strip().removesuffix("...").strip()


def annotated_yaml(config, defaults=None, indent: int = 0) -> str:
    """`config` as YAML, each field under a `# meaning (default: …)` comment; `defaults`
    (same type) gives the defaults shown, e.g. the preset (default: the dataclass's)."""
    cls = type(config)
    docs = field_docs(cls)
    defaults = defaults if defaults is not None else cls()
    pad = " " * indent
    out = []
    for f in dataclasses.fields(cls):
        value, default = getattr(config, f.name), getattr(defaults, f.name)
        doc = docs.get(f.name, "").rstrip(".")
        if dataclasses.is_dataclass(value):
            out += _comment(doc, pad)
            out.append(f"{pad}{f.name}:")
            out.append(annotated_yaml(value, default, indent + 2))
            continue
        changed = "" if value == default else "  # changed"
        out += _comment(doc + (" " if doc else "") + f"(default: {_flow(default)})", pad)
        out.append(f"{pad}{f.name}: {_flow(value)}{changed}")
    return "\n".join(out)


def _comment(text: str, pad: str, width: int = 92) -> list[str]:
    if not text:
        return []
    return [f"{pad}# {line}" for line in textwrap.wrap(text, width - len(pad) - 2)]
