#!/usr/bin/env python3
"""Redraw the paper's Figs. 5-10 from a hydrosweep dataset with time series.

    python analysis/paper_figures.py DATASET_DIR --out FIGDIR

One PNG per paper case (hoist from H = 0, 5, 8 m; lower from H = 10, 5, 2 m):
fig05_hoist_H0.png ... fig10_lower_H2.png. Each shows x(t), the oscillation after the stop
(x - x_nominal in mm, first --zoom seconds), and both chamber pressures p_lower(t), p_upper(t) in MPa, with every oil
of the dataset overlaid and the stop t = t_move (from the runs table) marked.

The runs table and the time series are joined on run_id with Polars. Exit code 2 (with a message)
when the dataset has no time series or lacks one of the six cases.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hsdata import DatasetError, axis_label, file_metadata, load_runs, part_files, run_main, scan_timeseries  # noqa: E402

# (figure number, case number, direction, H) in the paper's order.
CASES = (
    (5, 1, "hoist", 0.0),
    (6, 2, "hoist", 5.0),
    (7, 3, "hoist", 8.0),
    (8, 4, "lower", 10.0),
    (9, 5, "lower", 5.0),
    (10, 6, "lower", 2.0),
)
BUILTIN_OILS = ("ISO VG32", "Skydrol LD-4", "Skydrol 500B-4")
OIL_STYLE = {
    "ISO VG32": dict(color="#1f77b4"),
    "Skydrol LD-4": dict(color="#d62728"),
    "Skydrol 500B-4": dict(color="#2ca02c"),
}
RUN_COLUMNS = ("run_id", "direction", "H", "oil", "t_move", "t_end", "x_nominal", "f_d_lin", "f_sim",
               "x_amplitude", "cavitation", "p_cav", "status")


def figure_name(fig: int, direction: str, h: float) -> str:
    return f"fig{fig:02d}_{direction}_H{h:g}.png"


def select_cases(runs: pl.DataFrame, ts_ids: pl.Series) -> tuple[dict[tuple[str, float], pl.DataFrame], list[str]]:
    """For each case, one run per oil that has a time series; the cases not found."""
    with_ts = runs.filter(pl.col("run_id").is_in(ts_ids.to_list()))
    found, missing, notes = {}, [], []
    for fig, case, direction, h in CASES:
        sel = with_ts.filter(
            (pl.col("direction").cast(pl.String) == direction) & ((pl.col("H") - h).abs() <= 1e-9 * max(1.0, h))
        ).sort("run_id")
        if sel.is_empty():
            missing.append(f"case {case} (Fig. {fig}): {direction} from H = {h:g} m")
            continue
        first = sel.group_by("oil", maintain_order=True).first()
        dropped = sel.height - first.height
        if dropped:
            notes.append(f"{direction} H = {h:g}: {sel.height} runs for {first.height} oil(s); "
                         f"plotting the lowest run_id per oil, {dropped} ignored")
        found[(direction, h)] = first
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    return found, missing


def oil_order(oils: list[str]) -> list[str]:
    return [o for o in BUILTIN_OILS if o in oils] + sorted(o for o in oils if o not in BUILTIN_OILS)


def plot_case(fig_no: int, case_no: int, direction: str, h: float, sel: pl.DataFrame, ts: pl.DataFrame,
              ts_units: dict[str, str], version: str, out: Path, zoom: float) -> None:
    for col in ("p_lower", "p_upper"):
        if ts_units.get(col, "Pa") != "Pa":
            raise DatasetError(f"timeseries column {col} is in {ts_units[col]!r}, expected Pa")
    mpa = 1e-6
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), layout="constrained")
    ax_x, ax_pl = axes[0]
    ax_dx, ax_pu = axes[1]
    t_moves = sorted(set(sel["t_move"].to_list()))
    t_end = max(sel["t_end"].to_list())
    cav = bool(sel["cavitation"].any())
    dx_lim = 0.0  # largest |x - x_nominal| after the stop, mm

    # The fast oscillation makes each curve a band over 10 s: draw the widest swings first (below).
    amp_rank = {o: i for i, o in enumerate(sel.sort("x_amplitude", descending=True)["oil"].cast(pl.String).to_list())}
    for oil in oil_order(sel["oil"].cast(pl.String).to_list()):
        run = sel.filter(pl.col("oil").cast(pl.String) == oil).row(0, named=True)
        d = ts.filter(pl.col("run_id") == run["run_id"]).sort("t")
        style = dict(color=OIL_STYLE.get(oil, {}).get("color"), lw=0.8, alpha=0.85, zorder=2 + amp_rank[oil])
        label = (f"{oil}  (run {run['run_id']}: f_sim = {run['f_sim']:.3f} Hz, f_d_lin = {run['f_d_lin']:.3f} Hz, "
                 f"amplitude {run['x_amplitude'] * 1e3:.2f} mm{', cavitation' if run['cavitation'] else ''}"
                 f"{', FAILED' if run['status'] != 'ok' else ''})")
        t = d["t"].to_numpy()
        ax_x.plot(t, d["x"].to_numpy(), label=label, **style)
        win = d.filter((pl.col("t") >= run["t_move"] - 0.5) & (pl.col("t") <= run["t_move"] + zoom))
        ax_dx.plot(win["t"].to_numpy(), (win["x"].to_numpy() - run["x_nominal"]) * 1e3, **style)
        post = win.filter(pl.col("t") >= run["t_move"])
        if post.height:
            dx_post = (post["x"].to_numpy() - run["x_nominal"]) * 1e3
            dx_lim = max(dx_lim, float(abs(dx_post).max()))
        ax_pl.plot(t, d["p_lower"].to_numpy() * mpa, **style)
        ax_pu.plot(t, d["p_upper"].to_numpy() * mpa, **style)

    for ax in (ax_x, ax_dx, ax_pl, ax_pu):
        for i, tm in enumerate(t_moves):
            ax.axvline(tm, color="k", lw=1.1, ls="--", label=f"stop: t = t_move = {tm:g} s" if (i == 0 and ax is ax_x) else None)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(axis_label("t", ts_units))
    # The cavitation threshold, on the chamber panels whose pressure goes below zero (gauge).
    p_cav = sel["p_cav"].min()
    for ax, col in ((ax_pl, "p_lower"), (ax_pu, "p_upper")):
        if ts[col].min() < 0.0:
            ax.axhline(p_cav * mpa, color="k", lw=0.9, ls="-.")
            ax.annotate(f"p_cav = {p_cav * mpa:g} MPa", xy=(0.99, p_cav * mpa), xycoords=("axes fraction", "data"),
                        ha="right", va="top", fontsize=8, bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))
    for ax in (ax_x, ax_pl, ax_pu):
        ax.set_xlim(0, t_end)
    ax_dx.set_xlim(min(t_moves) - 0.5, min(max(t_moves) + zoom, t_end))
    if dx_lim > 0:
        ax_dx.set_ylim(-1.3 * dx_lim, 1.3 * dx_lim)  # the approach before the stop runs off the top/bottom

    ax_x.set_ylabel(axis_label("x", ts_units))
    ax_x.set_title("piston position x(t)")
    ax_dx.set_ylabel("x - x_nominal [mm]")
    ax_dx.set_title(f"position around x_nominal, first {zoom:g} s after the stop")
    ax_pl.set_ylabel("p_lower [MPa]")
    ax_pl.set_title("lower (cap-side) chamber pressure p_lower(t)")
    ax_pu.set_ylabel("p_upper [MPa]")
    ax_pu.set_title("upper (rod-side) chamber pressure p_upper(t)")
    fig.legend(*ax_x.get_legend_handles_labels(), loc="outside lower center", ncol=1, fontsize=9, frameon=False)

    verb = "hoisting" if direction == "hoist" else "lowering"
    stop = ", ".join(f"{tm:g}" for tm in t_moves)
    fig.suptitle(f"Fig. {fig_no}. Case {case_no}: start {verb} at H = {h:g} m, stop after {stop} s"
                 f"    [hydrosweep {version}]", fontsize=12)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    ap.add_argument("--out", type=Path, default=Path("out/figures"), help="figure directory (default out/figures)")
    ap.add_argument("--zoom", type=float, default=3.0, help="length (s) of the after-stop window panel (default 3)")
    args = ap.parse_args()

    runs, _ = load_runs(args.dataset, required=RUN_COLUMNS)
    ts_lazy, ts_units = scan_timeseries(args.dataset)
    ts_ids = ts_lazy.select(pl.col("run_id").unique()).collect()["run_id"]
    found, missing = select_cases(runs.select(RUN_COLUMNS), ts_ids)
    if missing:
        raise DatasetError(f"{args.dataset} lacks {len(missing)} of the paper's six cases (with a time series):\n  "
                           + "\n  ".join(missing))

    chosen = pl.concat(list(found.values()))
    # Join runs <-> timeseries on run_id (only the chosen runs are read from the time series).
    joined = (
        ts_lazy.filter(pl.col("run_id").is_in(chosen["run_id"].to_list()))
        .join(chosen.lazy().select("run_id", "direction", "H", "oil"), on="run_id", how="inner")
        .collect()
    )
    meta = file_metadata(part_files(args.dataset, "runs")[0])
    version = f"{meta.get('hydrosweep.version', '?')}, model {meta.get('hydrosweep.model_version', '?')}"
    args.out.mkdir(parents=True, exist_ok=True)
    for fig_no, case_no, direction, h in CASES:
        sel = found[(direction, h)]
        ts = joined.filter(pl.col("run_id").is_in(sel["run_id"].to_list()))
        out = args.out / figure_name(fig_no, direction, h)
        plot_case(fig_no, case_no, direction, h, sel, ts, ts_units, version, out, args.zoom)
        print(out)


if __name__ == "__main__":
    run_main(main)
