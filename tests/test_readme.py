"""The README's code runs as written."""

import re

import pytest

from afp_drake import PROJECT_ROOT

README = PROJECT_ROOT / "README.md"


def _library_blocks() -> list[str]:
    text = README.read_text()
    section = text.split("## Use it as a library", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def test_the_library_section_has_its_two_blocks_each_short():
    blocks = _library_blocks()
    assert len(blocks) == 2
    assert all(len(b.strip().splitlines()) <= 15 for b in blocks)


@pytest.mark.parametrize("index", [0, 1])
def test_readme_library_block_runs(index):
    namespace: dict = {}
    exec(compile(_library_blocks()[index], f"README.md block {index}", "exec"), namespace)
    if index == 0:
        assert namespace["result"].summary["completed"]
        assert namespace["result"].summary["sim_time_s"] == pytest.approx(3.0)
    else:
        assert namespace["in_contact"].max() > 0.5  # Scenario I touches within 2 s
