"""The figures of a sweep: a metric against one swept key, heat maps for two, and path
RMSE against force RMSE with the Pareto front for any number of keys."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as transforms  # noqa: E402
import numpy as np  # noqa: E402

METRICS = (
    ("rmse_xyz_m", "path RMSE in contact (mm)", 1e3),
    ("force_rmse_pct", "force RMSE (% of f_d)", 1.0),
)


def _values(rows, key, scale=1.0):
    out = []
    for r in rows:
        v = r.get(key)
        out.append(
            float(v) * scale if isinstance(v, int | float) and not r.get("error") else np.nan
        )
    return np.array(out)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both x and y (lower is better)."""
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    front = [
        i
        for i in ok
        if not any((x[j] <= x[i] and y[j] <= y[i]) and (x[j] < x[i] or y[j] < y[i]) for j in ok)
    ]
    return np.array(sorted(front, key=lambda i: x[i]), dtype=int)


def sweep_figures(result, out_dir: str | Path) -> list[Path]:
    """Writes the sweep's figures (none for a metric no run measured); returns them."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows, keys = result.rows, result.keys
    written = []
    if len(keys) == 1:
        written += _against_one_key(rows, keys[0], out)
    elif len(keys) == 2:
        written += _heat_maps(rows, keys, out)
    written += _pareto(rows, keys, out)
    return written


def _levels(rows, key):
    levels = []
    for r in rows:
        if r[key] not in levels:
            levels.append(r[key])
    return levels


def _against_one_key(rows, key, out: Path) -> list[Path]:
    levels = _levels(rows, key)
    fig, axes = plt.subplots(1, len(METRICS), figsize=(11, 3.8))
    for ax, (metric, label, scale) in zip(axes, METRICS, strict=True):
        y = _values(rows, metric, scale)
        x = [levels.index(r[key]) for r in rows]
        ax.plot(x, y, "o-")
        failed = [xi for xi, yi in zip(x, y, strict=True) if not np.isfinite(yi)]
        if failed:  # shown at the foot of the axis, not dropped
            foot = transforms.blended_transform_factory(ax.transData, ax.transAxes)
            ax.plot(
                failed,
                [0.04] * len(failed),
                "x",
                color="tab:red",
                ms=9,
                transform=foot,
                label=f"failed or measured nothing ({len(failed)})",
            )
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.28))
        ax.set_xticks(range(len(levels)), [str(v) for v in levels], rotation=20, fontsize=8)
        ax.set_xlabel(key)
        ax.set_ylabel(label)
        if np.isfinite(y).any() and np.nanmin(y) > 0 and np.nanmax(y) / np.nanmin(y) > 20:
            ax.set_yscale("log")
    fig.suptitle(f"sweep of {key}")
    fig.tight_layout()
    path = out / "metrics_vs_parameter.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [path]


def _heat_maps(rows, keys, out: Path) -> list[Path]:
    kx, ky = keys
    lx, ly = _levels(rows, kx), _levels(rows, ky)
    fig, axes = plt.subplots(1, len(METRICS), figsize=(12, 4.5))
    for ax, (metric, label, scale) in zip(axes, METRICS, strict=True):
        grid = np.full((len(ly), len(lx)), np.nan)
        for r, v in zip(rows, _values(rows, metric, scale), strict=True):
            grid[ly.index(r[ky]), lx.index(r[kx])] = v
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        for (i, j), v in np.ndenumerate(grid):
            ax.text(
                j,
                i,
                "failed" if np.isnan(v) else f"{v:.3g}",
                ha="center",
                va="center",
                color="w",
                fontsize=8,
            )
        ax.set_xticks(range(len(lx)), [str(v) for v in lx], rotation=20, fontsize=8)
        ax.set_yticks(range(len(ly)), [str(v) for v in ly], fontsize=8)
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        ax.set_title(label)
        fig.colorbar(image, ax=ax)
    fig.tight_layout()
    path = out / "heat_maps.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def _pareto(rows, keys, out: Path) -> list[Path]:
    (mx, lx, sx), (my, ly, sy) = METRICS
    x, y = _values(rows, mx, sx), _values(rows, my, sy)
    if not (np.isfinite(x) & np.isfinite(y)).any():
        return []
    front = pareto_front(x, y)
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(x, y, "o", color="0.6", label="runs")
    ax.plot(x[front], y[front], "o-", color="tab:red", label="Pareto front")
    for i in front:
        text = ", ".join(f"{k.split('.')[-1]}={rows[i][k]}" for k in keys)
        ax.annotate(text, (x[i], y[i]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    missing = int(np.count_nonzero(~(np.isfinite(x) & np.isfinite(y))))
    if missing:
        ax.plot(
            [], [], "x", color="tab:red", label=f"failed or measured nothing: {missing} (not shown)"
        )
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    ax.set_title("path against force error (lower left is better)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)  # outside the data
    fig.tight_layout()
    path = out / "pareto.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [path]
