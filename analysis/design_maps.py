#!/usr/bin/env python3
"""Design maps: f_d_lin and x_amplitude over start position H x bore, one PNG per oil.

    python analysis/design_maps.py DATASET_DIR --out FIGDIR

For each oil in the runs table, design_map_<oil>.png (e.g. design_map_ISO_VG32.png) shows two
maps side by side, pivoted on H (x axis) and bore (y axis):

- left: the damped natural frequency of the linearised hold, f_d_lin;
- right: the simulated oscillation amplitude after the stop, x_amplitude.

When several runs fall into one (H, bore) cell (other keys swept too, e.g. direction, k_delta),
the cell shows their mean, and the title says over how many runs and which keys vary. Failed runs
and NaN values are left out of the means (the title counts failed runs). Cells where any run has
`cavitation` true are hatched. Colorbar units come from the dataset's unit metadata.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hsdata import DatasetError, axis_label, load_runs, run_main  # noqa: E402

BUILTIN_OILS = ("ISO VG32", "Skydrol LD-4", "Skydrol 500B-4")
PARAM_KEYS = ("mass", "stroke", "bore", "rod", "speed", "H", "direction", "oil", "k_delta", "k_l", "t_move",
              "t_end", "t_ramp", "dead_length", "p_back", "bulk_modulus", "density", "viscosity_cst", "p_cav", "g")
MAPS = (("f_d_lin", "viridis", "damped natural frequency of the hold"),
        ("x_amplitude", "magma", "oscillation amplitude after the stop"))
REQUIRED = ("run_id", "H", "bore", "oil", "cavitation", "status", *(m[0] for m in MAPS))


def file_stem(oil: str) -> str:
    return "design_map_" + re.sub(r"[^A-Za-z0-9.-]+", "_", oil).strip("_")


def edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half-way between neighbours)."""
    if len(centres) == 1:
        half = 0.05 * abs(centres[0]) or 0.5
        return np.array([centres[0] - half, centres[0] + half])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def cell_table(sub: pl.DataFrame) -> pl.DataFrame:
    """One row per (H, bore) cell: the means of the mapped columns over ok runs, counts, cavitation."""
    ok = pl.col("status").cast(pl.String) == "ok"
    return (
        sub.with_columns(pl.col("H").round(9).alias("_H"), pl.col("bore").round(9).alias("_bore"))
        .group_by("_H", "_bore")
        .agg(
            pl.len().alias("n"),
            ok.sum().alias("n_ok"),
            pl.col("cavitation").any().alias("cav"),
            *(pl.col(m).filter(ok).fill_nan(None).mean().alias(m) for m, _, _ in MAPS),
        )
        .sort("_H", "_bore")
    )


def varying_keys(sub: pl.DataFrame) -> list[str]:
    return [k for k in PARAM_KEYS if k in sub.columns and k not in ("H", "bore", "oil") and sub[k].n_unique() > 1]


def plot_oil(oil: str, sub: pl.DataFrame, units: dict[str, str], out: Path) -> None:
    cells = cell_table(sub)
    hs = np.array(sorted(set(cells["_H"].to_list())))
    bores = np.array(sorted(set(cells["_bore"].to_list())))
    ih = {v: i for i, v in enumerate(hs)}
    ib = {v: j for j, v in enumerate(bores)}
    grid = {m: np.full((len(bores), len(hs)), np.nan) for m, _, _ in MAPS}
    cav = np.zeros((len(bores), len(hs)), dtype=bool)
    for r in cells.iter_rows(named=True):
        i, j = ih[r["_H"]], ib[r["_bore"]]
        for m, _, _ in MAPS:
            grid[m][j, i] = np.nan if r[m] is None else r[m]
        cav[j, i] = bool(r["cav"])
    he, be = edges(hs), edges(bores)

    n_min, n_max = cells["n"].min(), cells["n"].max()
    vary = varying_keys(sub)
    if n_max == 1:
        how = "one run per cell"
    else:
        per = f"{n_min}" if n_min == n_max else f"{n_min}-{n_max}"
        how = f"mean over {per} runs per cell" + (f" (averaged over {', '.join(vary)})" if vary else "")
    n_failed = int(cells["n"].sum() - cells["n_ok"].sum())
    failed = f"; {n_failed} failed run(s) left out" if n_failed else ""

    fig, axes = plt.subplots(1, 2, figsize=(14, 5.6), layout="constrained")
    for ax, (m, cmap, meaning) in zip(axes, MAPS):
        ax.set_facecolor("0.85")  # cells without any (ok) run
        mesh = ax.pcolormesh(he, be, np.ma.masked_invalid(grid[m]), cmap=cmap, shading="flat")
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label(("mean " if n_max > 1 else "") + axis_label(m, units))
        if cav.any():
            rects = [Rectangle((he[i], be[j]), he[i + 1] - he[i], be[j + 1] - be[j])
                     for j, i in zip(*np.nonzero(cav))]
            ax.add_collection(PatchCollection(rects, facecolor="none", edgecolor="white", hatch="///",
                                              linewidth=0.0))
            ax.add_collection(PatchCollection(rects, facecolor="none", edgecolor="black", hatch="\\\\\\",
                                              linewidth=0.0))
        ax.set_xlim(he[0], he[-1])
        ax.set_ylim(be[0], be[-1])
        ax.set_xlabel(axis_label("H", units))
        ax.set_ylabel(axis_label("bore", units))
        ax.set_xticks(hs if len(hs) <= 12 else ax.get_xticks()[1:-1])
        ax.set_yticks(bores if len(bores) <= 12 else ax.get_yticks()[1:-1])
        ax.set_title(f"{m}: {meaning}", fontsize=11)
    handles = [(Patch(facecolor="0.55", edgecolor="white", hatch="///", linewidth=0.0),
                Patch(facecolor="none", edgecolor="black", hatch="\\\\\\", linewidth=0.0))]
    labels = [f"cavitation (any run in the cell): {int(cav.sum())} of {cav.size} cells"]
    if np.isnan(grid[MAPS[0][0]]).any() or np.isnan(grid[MAPS[1][0]]).any():
        handles.append(Patch(facecolor="0.85", edgecolor="0.5"))
        labels.append("no ok run / NaN")
    fig.legend(handles, labels, loc="outside lower center", ncol=len(handles), frameon=False)
    fig.suptitle(f"Design map, oil {oil}: {len(sub):,} runs on {len(hs)} H x {len(bores)} bore cells, {how}{failed}",
                 fontsize=12)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    ap.add_argument("--out", type=Path, default=Path("out/figures"), help="figure directory (default out/figures)")
    args = ap.parse_args()

    runs, units = load_runs(args.dataset, required=REQUIRED)
    if runs.is_empty():
        raise DatasetError(f"{args.dataset} has no runs")
    oils = runs["oil"].cast(pl.String).unique().to_list()
    oils = [o for o in BUILTIN_OILS if o in oils] + sorted(o for o in oils if o not in BUILTIN_OILS)
    args.out.mkdir(parents=True, exist_ok=True)
    for oil in oils:
        sub = runs.filter(pl.col("oil").cast(pl.String) == oil)
        out = args.out / f"{file_stem(oil)}.png"
        plot_oil(oil, sub, units, out)
        print(out)


if __name__ == "__main__":
    run_main(main)
