#!/usr/bin/env python3
"""Redraw the paper's Figs. 5-10 from a hydrosweep dataset with time series.

    python analysis/paper_figures.py DATASET_DIR --out FIGDIR [--zoom SECONDS] [--strict]

One PNG per paper case (hoist from H = 0, 5, 8 m; lower from H = 10, 5, 2 m):
fig05_hoist_H0.png ... fig10_lower_H2.png, every oil of the case overlaid. A thin wrapper over
`plot.py timeseries`: the whole record as a min-max envelope (so a 14.5 Hz oscillation over 15 s
reads as a band with visible edges, and no oil hides another), and a zoom on the first periods
after the stop with the real curves; pressures below p_cav and below -1 atm gauge are hatched.

A dataset without some of the six cases is not refused: the cases found are drawn and the missing
ones listed on stderr. A study with none of them, or that varies more than direction, H and oil
(bore, rod, ...), gets one figure per (direction, H) with a time series instead
(timeseries_<direction>_H<h>.png, the lowest run_id per oil, at most --max-figures). --strict restores the old
contract: exit 2 unless all six cases are present. Exit 2 when there is no time series.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import polars as pl

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot  # noqa: E402
from hsdata import DatasetError  # noqa: E402

# (figure number, case number, direction, H) in the paper's order.
CASES = (
    (5, 1, "hoist", 0.0),
    (6, 2, "hoist", 5.0),
    (7, 3, "hoist", 8.0),
    (8, 4, "lower", 10.0),
    (9, 5, "lower", 5.0),
    (10, 6, "lower", 2.0),
)
OIL_COLORS = {"ISO VG32": "#1f77b4", "Skydrol LD-4": "#d62728", "Skydrol 500B-4": "#2ca02c"}
REQUIRED = ("run_id", "direction", "H", "oil", "t_move", "t_end", "x_nominal", "f_d_lin", "status")


def figure_name(fig: int, direction: str, h: float) -> str:
    return f"fig{fig:02d}_{direction}_H{h:g}.png"


def same_h(h: float):
    return (pl.col("H") - h).abs() <= 1e-9 * max(1.0, h)


def one_per_oil(sel: pl.DataFrame, what: str, limit: int = 8) -> list[int]:
    first = sel.sort("run_id").group_by("oil", maintain_order=True).first()
    if first.height < sel.height:
        print(f"note: {what}: {sel.height} runs for {first.height} oil(s); plotting the lowest run_id per oil",
              file=sys.stderr)
    oils = plot.values_of(first, "oil")
    ids = [int(first.filter(pl.col("oil") == o)["run_id"][0]) for o in oils]
    return ids[:limit]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    ap.add_argument("--out", type=Path, default=Path("out/figures"), help="figure directory (default out/figures)")
    ap.add_argument("--zoom", type=float, help="seconds after the stop in the zoom panels (default: about 10 periods)")
    ap.add_argument("--strict", action="store_true", help="exit 2 unless all six paper cases are present")
    ap.add_argument("--max-figures", type=int, default=12, help="for other studies: at most this many figures")
    args = ap.parse_args()

    study = plot.load_study(args.dataset)
    plot.check_columns(study, REQUIRED)
    if not study.has_timeseries:
        raise DatasetError(f"{args.dataset} has no time series ({args.dataset / 'timeseries'}/part-*.parquet): "
                           "run the sweep with `[output] timeseries = true` in its spec")
    ts_ids = set(pl.scan_parquet(str(args.dataset / "timeseries" / "*.parquet")).select(pl.col("run_id").unique())
                 .collect()["run_id"].to_list())
    with_ts = study.runs.filter(pl.col("run_id").is_in(list(ts_ids)))
    jobs, missing = [], []
    # The paper's figures vary only direction, H and oil; a study that varies more (bore, rod, ...)
    # gets the general per-(direction, H) figures, unless --strict asks for the paper's cases.
    extra = [k for k in study.design_keys if k not in ("direction", "H", "oil")]
    for fig_no, case_no, direction, h in CASES if (args.strict or not extra) else ():
        sel = with_ts.filter((pl.col("direction") == direction) & same_h(h))
        if sel.is_empty():
            missing.append(f"case {case_no} (Fig. {fig_no}): {direction} from H = {h:g} m")
            continue
        verb = "hoisting" if direction == "hoist" else "lowering"
        stop = ", ".join(f"{t:g}" for t in sorted(set(sel["t_move"].to_list())))
        jobs.append((figure_name(fig_no, direction, h), one_per_oil(sel, f"{direction} H = {h:g}"),
                     f"Fig. {fig_no}. Case {case_no}: start {verb} at H = {h:g} m, stop after {stop} s"))
    if missing and (args.strict or jobs):
        msg = f"{args.dataset} lacks {len(missing)} of the paper's six cases (with a time series):\n  " + "\n  ".join(missing)
        if args.strict:
            raise DatasetError(msg)
        print(f"note: {msg}", file=sys.stderr)
    if not jobs:  # not the paper's study: one figure per (direction, H) that has time series
        if extra:
            print(f"note: the study varies {', '.join(extra)} besides direction, H and oil: one figure per "
                  "(direction, H), the lowest run_id per oil", file=sys.stderr)
        groups = with_ts.select("direction", "H").unique().sort("direction", "H")
        if groups.height > args.max_figures:
            print(f"note: {groups.height} (direction, H) groups; drawing the first {args.max_figures} "
                  "(--max-figures)", file=sys.stderr)
        for direction, h in groups.head(args.max_figures).iter_rows():
            sel = with_ts.filter((pl.col("direction") == direction) & same_h(h))
            jobs.append((f"timeseries_{direction}_H{h:g}.png", one_per_oil(sel, f"{direction} H = {h:g}"),
                         f"{direction} from H = {h:g} m"))
    args.out.mkdir(parents=True, exist_ok=True)
    for name, ids, title in jobs:
        oils = study.runs.filter(pl.col("run_id").is_in(ids)).sort("run_id")
        colors = {int(r["run_id"]): OIL_COLORS.get(r["oil"], None) for r in oils.iter_rows(named=True)}
        colors = {k: v for k, v in colors.items() if v} if all(colors.values()) else None
        fig = plot.timeseries_figure(study, ids, zoom=args.zoom, title=title, colors=colors)
        print(plot.save(fig, args.out / name))


if __name__ == "__main__":
    plot.run_cli(main)
