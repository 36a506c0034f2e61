#!/usr/bin/env python3
"""Design maps: f_d_lin and x_amplitude over start position H x bore, one PNG per oil.

    python analysis/design_maps.py DATASET_DIR --out FIGDIR [--agg mean|median|min|max] [--where "..."]

For each oil in the runs table, design_map_<oil>.png (e.g. design_map_ISO_VG32.png) shows
f_d_lin (left) and x_amplitude (right, in mm) over H (x axis) and bore (y axis), one row per
direction when both are in the dataset. A thin wrapper over `plot.py map`:

- Nothing is averaged silently. Any other input that varies (rod, k_delta, k_l, ...) is fixed at
  the grid value nearest the model default (rod = 0.2 m, k_delta = 2e4, k_l = 1, ...; the title
  says which value), unless --agg says how to combine its values, or --where selects them.
- f_d_lin uses a log colour scale when it spans more than 3x (the stiff H ~ 0 column would flatten
  a linear one); x_amplitude a linear scale over the 1st-99th percentile.
- Cells where a run cavitates (a chamber below p_cav) are hatched; grey cells have no ok run.

Exit code 2 with a message when the dataset has no runs table or does not vary both H and bore
(use `plot.py map --x A --y B` for other axes).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot  # noqa: E402
from hsdata import DatasetError  # noqa: E402

MAPS = (("f_d_lin", "viridis", "damped natural frequency of the hold"),
        ("x_amplitude", "magma", "oscillation amplitude after the stop"))
# MODEL.md parameter defaults: where a swept key is fixed when no --agg is given.
DEFAULTS = {"mass": 50010.0, "stroke": 10.0, "bore": 0.3, "rod": 0.2, "speed": 2 / 60, "k_delta": 2.0e4, "k_l": 1.0,
            "t_move": 5.0, "t_end": 15.0, "t_ramp": 0.0, "dead_length": 0.05, "p_back": 1.0e6, "p_cav": -1.0e5,
            "g": 9.81}


def file_stem(oil: str) -> str:
    return "design_map_" + re.sub(r"[^A-Za-z0-9.-]+", "_", oil).strip("_")


def slice_at_defaults(study: plot.Study, df: pl.DataFrame, keys: list[str]) -> tuple[pl.DataFrame, list[str]]:
    """Fix each of `keys` at its value nearest the model default (or its median value)."""
    said = []
    for k in keys:
        vals = plot.values_of(df, k)
        if df.schema[k].is_numeric():
            target = DEFAULTS.get(k, vals[len(vals) // 2])
            v = min(vals, key=lambda a: abs(a - target))
            df = df.filter((pl.col(k) - v).abs() <= 1e-12 * max(1.0, abs(v)))
        else:
            v = vals[0]
            df = df.filter(pl.col(k) == v)
        said.append(f"{k} = {plot.fmt(v, k, study.units)}")
    return df, said


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    ap.add_argument("--out", type=Path, default=Path("out/figures"), help="figure directory (default out/figures)")
    ap.add_argument("--agg", choices=plot.AGGS, help="combine the other varying inputs instead of fixing them")
    ap.add_argument("--where", action="append", help='select runs first, e.g. "rod == 0.16" (as in plot.py)')
    args = ap.parse_args()

    study = plot.load_study(args.dataset)
    plot.check_columns(study, ["H", "bore", "oil", *(m for m, _, _ in MAPS)])
    df = plot.apply_where(study, study.runs, args.where)
    flat = [k for k in ("H", "bore") if df[k].n_unique() < 2]
    if flat:
        raise DatasetError(f"{args.dataset} does not vary {' and '.join(flat)}: design_maps.py draws H × bore maps. "
                           f"The study varies {', '.join(study.design_keys) or 'nothing'}; draw other axes with "
                           "`analysis/plot.py map DIR --x KEY --y KEY --color x_amplitude`")
    facet = ["direction"] if df["direction"].n_unique() > 1 else []
    args.out.mkdir(parents=True, exist_ok=True)
    for oil in plot.values_of(df, "oil"):
        sub = df.filter(pl.col("oil") == oil)
        others = plot.varying_in_cells(study, sub, ["H", "bore", "oil", *facet])
        how = ""
        if others and args.agg is None:
            sub, said = slice_at_defaults(study, sub, others)
            how = f"at {', '.join(said)}"
        elif others:
            how = f"{args.agg} over {', '.join(others)}"
        fig = plt.figure(figsize=(15, 4.2 * max(1, len(facet and plot.values_of(sub, "direction"))) + 1.4),
                         layout="constrained")
        panels = fig.subfigures(1, len(MAPS), wspace=0.04)
        for sf, (col, cmap, meaning) in zip(panels, MAPS):
            plot.map_figure(study, "H", "bore", col, facet, None, args.agg if others and args.agg else None,
                            cmap=cmap, title=f"{col}: {meaning}", fig=sf, df=sub, subtitle=False, facet_rows=True)
        n_failed = int((sub["status"] != "ok").sum()) if "status" in sub.columns else 0
        fig.suptitle(f"Design map, oil {oil}: {sub.height:,} runs on {sub['H'].n_unique()} H × {sub['bore'].n_unique()} bore"
                     + (f", {how}" if how else ", one run per cell") + (f"; {n_failed} failed" if n_failed else "")
                     + f"\n{plot.version_line(study)}", fontsize=12)
        out = args.out / f"{file_stem(oil)}.png"
        plot.save(fig, out)
        print(out)


if __name__ == "__main__":
    plot.run_cli(main)
