"""Heat maps of a sweep: one PNG per controller, heatmap_<controller>.png.

Each cell is one (x, y) pair of the spec's heatmap fields (default: the first two grid fields),
one panel per value of heatmap.facet (e.g. the Jacobian placement). The colour is the median
total RMSe over the cell's flights flown to the end (all the other grid fields and seeds); a
cell where any flight diverged is hatched and shows the diverged fraction, and a thick red line
separates cells with divergence from cells without: the divergence boundary. One colour scale
for every controller of the sweep, so the maps compare.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard.sweep.spec import SweepSpec


def heat_axes(spec: SweepSpec) -> tuple[str, str, str | None] | None:
    """(x, y, facet) fields of the heat maps, or None when the grid has fewer than 2 fields."""
    keys = list(spec.grid)
    x = spec.heatmap.get("x") or next((k for k in keys if k != spec.heatmap.get("y")), None)
    y = spec.heatmap.get("y") or next((k for k in keys if k != x), None)
    if x is None or y is None or x == y:
        return None
    return x, y, spec.heatmap.get("facet")


def cells(rows: list[dict], x: str, y: str, xs: list, ys: list):
    """(median RMSe, diverged fraction, flights) arrays (len(ys), len(xs))."""
    med = np.full((len(ys), len(xs)), np.nan)
    frac = np.zeros((len(ys), len(xs)))
    count = np.zeros((len(ys), len(xs)), dtype=int)
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            rs = [r for r in rows if r[x] == xv and r[y] == yv and not r["error"]]
            count[j, i] = len(rs)
            if not rs:
                continue
            frac[j, i] = sum(r["diverged"] for r in rs) / len(rs)
            v = [r["rmse_total"] for r in rs if not r["diverged"]]
            v = [a for a in v if np.isfinite(a)]
            if v:
                med[j, i] = float(np.median(v))
    return med, frac, count


def _boundary(ax, frac: np.ndarray) -> None:
    """Red edges between cells with and without divergence."""
    div = frac > 0
    ny, nx = div.shape
    kw = {"color": "red", "linewidth": 3, "solid_capstyle": "butt"}
    for j in range(ny):
        for i in range(nx):
            if i + 1 < nx and div[j, i] != div[j, i + 1]:
                ax.plot([i + 0.5, i + 0.5], [j - 0.5, j + 0.5], **kw)
            if j + 1 < ny and div[j, i] != div[j + 1, i]:
                ax.plot([i - 0.5, i + 0.5], [j + 0.5, j + 0.5], **kw)


def _label(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def heatmaps(rows: list[dict], spec: SweepSpec, out_dir: Path) -> list[Path]:
    """Write heatmap_<controller>.png for every controller; returns the paths ([] when the
    grid has no two fields to map)."""
    axes = heat_axes(spec)
    if axes is None:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    x, y, facet = axes
    xs, ys = spec.grid[x], spec.grid[y]
    facets = spec.grid[facet] if facet else [None]
    data = {}
    for c in spec.controllers:
        for fv in facets:
            rs = [r for r in rows if r["controller"] == c and (facet is None or r[facet] == fv)]
            data[c, fv] = cells(rs, x, y, xs, ys)
    finite = np.concatenate([d[0][np.isfinite(d[0])] for d in data.values()] + [np.zeros(1)])
    norm = Normalize(vmin=0.0, vmax=max(float(finite.max()), 1e-3))
    paths = []
    for c in spec.controllers:
        fig, axs = plt.subplots(1, len(facets), figsize=(1.2 + 4.2 * len(facets), 4.4),
                                squeeze=False, constrained_layout=True)
        im = None
        for ax, fv in zip(axs[0], facets, strict=True):
            med, frac, count = data[c, fv]
            im = ax.imshow(np.ma.masked_invalid(med), origin="lower", cmap="viridis",
                           norm=norm, aspect="auto")
            for j in range(len(ys)):
                for i in range(len(xs)):
                    if count[j, i] == 0:
                        txt = ""
                    elif frac[j, i] > 0:
                        ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, fill=False,
                                                   hatch="xx", edgecolor="red", linewidth=0))
                        txt = f"div\n{frac[j, i]:.0%}"
                    else:
                        txt = f"{med[j, i]:.2f}"
                    dark = np.isfinite(med[j, i]) and norm(med[j, i]) < 0.6
                    ax.text(i, j, txt, ha="center", va="center", fontsize=7,
                            color="white" if dark else "black")
            ax.set_facecolor("0.88")  # cells with no finished flight: light grey
            _boundary(ax, frac)
            ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
            ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
            ax.set_xlabel(x)
            if ax is axs[0][0]:
                ax.set_ylabel(y)
            if facet:
                ax.set_title(f"{facet} = {fv}", fontsize=9)
        fig.suptitle(f"{c}: median total RMSe, {spec.mission}"
                     + (f" (0-{spec.t_end:g} s)" if spec.t_end else "")
                     + "\nhatched: some flights diverged (fraction shown); red: boundary",
                     fontsize=9)
        fig.colorbar(im, ax=axs[0].tolist(), label="total RMSe")
        p = out_dir / f"heatmap_{c}.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)
    return paths
