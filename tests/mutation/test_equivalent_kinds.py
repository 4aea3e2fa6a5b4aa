"""make mutate's recognition of mutants that change no behaviour from their diff
(tests/mutation/run.py): a figure's drawing style, only in sim/plots.py."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import run  # noqa: E402

PLOT = 'ax.plot(*real.T, color="tab:green", lw=0.8, label="real (contact point)")'
SUBPLOTS = 'fig, axes = plt.subplots(3, 3, figsize=(15, 7.5), sharex="col")'
LEGEND = 'axes[0].legend(ncol=1, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))'
FORMAT = 'axes[i, 0].plot(d.t, d.p_d[:, i] * 1e3, "r--", label="desired")'


@pytest.mark.parametrize(
    "minus, plus, style",
    [
        (PLOT, PLOT.replace("lw=0.8", "lw=1.8"), True),
        (PLOT, PLOT.replace('"tab:green"', '"XXtab:greenXX"'), True),
        (PLOT, PLOT.replace("lw=0.8, ", ""), True),
        (PLOT, PLOT.replace('"real (contact point)"', '"XXreal (contact point)XX"'), False),
        (PLOT, PLOT.replace("*real.T, ", ""), False),
        (FORMAT, FORMAT.replace('"r--"', '"XXr--XX"'), True),
        (FORMAT, FORMAT.replace("1e3", "1e4"), False),
        (FORMAT, FORMAT.replace("d.t, ", ""), False),
        (SUBPLOTS, SUBPLOTS.replace("(15, 7.5)", "(16, 7.5)"), True),
        (SUBPLOTS, SUBPLOTS.replace("figsize=(15, 7.5), ", ""), True),
        (SUBPLOTS, SUBPLOTS.replace('"col"', '"XXcolXX"'), False),
        (SUBPLOTS, SUBPLOTS.replace("(3, 3,", "(4, 3,"), False),
        (LEGEND, LEGEND.replace(" bbox_to_anchor=(1.01, 1.0)", " "), True),
        (LEGEND, LEGEND.replace("fontsize=8", "fontsize=9"), True),
        (
            'a.axhline(level, color="0.4", lw=0.8, ls="--")',
            'a.axhline(None, color="0.4", lw=0.8, ls="--")',
            False,
        ),
        ("ax.set_ylim(0, max(5 * f, 1))", "ax.set_ylim(0, max(5 * f, 2))", False),
        ("x = f(a, lw=1)", "x = f(a, lw=1, b)", False),
        ("x = f(a, lw=1) / y = 2", "x = f(a, lw=2) / y = 2", False),  # two lines: never
    ],
)
def test_a_style_only_mutant_is_recognised(minus, plus, style):
    assert run.style_only(minus, plus) is style


def test_the_style_kind_holds_in_the_figures_module_only():
    plus = PLOT.replace("lw=0.8", "lw=1.8")
    assert run.equivalent_kind(PLOT, plus, "afp_drake/sim/plots.py") == "figure style"
    assert run.equivalent_kind(PLOT, plus, "afp_drake/sim/metrics.py") is None
    assert run.equivalent_kind('x = float("nan")', 'x = float("NAN")', "m.py") == "NaN spelling"
