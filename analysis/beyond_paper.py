#!/usr/bin/env python3
"""Beyond the paper: the swing after the stop and its decay, paper model against a realistic one.

    python analysis/beyond_paper.py PAPER_DIR REALISTIC_DIR --out FIG.png [--select key=value ...]

PAPER_DIR and REALISTIC_DIR are datasets of `hydrosweep run`, typically of
sweeps/realistic_paper.toml (every extension term off) and sweeps/realistic.toml (air, seal
friction, leakage, end stops: docs/MODEL.md, "Model extensions"), both with time series.

One figure, one column per oil, four rows: for hoisting and for lowering,

- the swing: `x_amplitude` (half the peak-to-peak swing after the stop) in mm, over H;
- its decay: t_10, the time after the stop until the swing has fallen for good below 10 % of its
  first half-swing, measured on the time series (see `decay_time`). When the swing outlives the
  record (the paper model, zeta ~ 1e-4) t_10 is extrapolated from the measured decay,
  ln(10) / (2 pi f_sim zeta_sim), and drawn with open markers. A run whose load comes to rest
  without swinging back (friction; `x_amplitude` is 0 since model version 11, NaN before) is an x at 0 mm, and its t_10 is the
  time it stopped; a load already at rest at the stop (no move after it) has no t_10: an x at the
  bottom of the decay row.

Nothing is averaged. Every input key other than H, oil and direction that varies in a dataset
(e.g. bore) gives its own line, in its own colour, labelled with its value; paper runs are dashed,
realistic runs solid. More than MAX_LINES lines per panel is an error: pick a slice with
`--select key=value` (repeatable, e.g. `--select bore=0.3`). Failed runs are left out and counted
in the title; NaN values are gaps.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hsdata import DatasetError, load_runs, run_main, scan_timeseries  # noqa: E402

BUILTIN_OILS = ("ISO VG32", "Skydrol LD-4", "Skydrol 500B-4")
DIRECTIONS = ("hoist", "lower")
PARAM_KEYS = ("mass", "stroke", "bore", "rod", "speed", "H", "direction", "oil", "k_delta", "k_l", "t_move",
              "t_end", "t_ramp", "dead_length", "p_back", "bulk_modulus", "density", "viscosity_cst", "p_cav", "g")
# docs/MODEL.md (Model extensions) keys and their defaults (every term off).
EXTENSION_DEFAULTS = {
    "air_fraction": 0.0, "polytropic_index": 1.0, "p_atm": 101325.0, "wall_compliance": 0.0,
    "leak_internal": 0.0, "leak_external_lower": 0.0, "leak_external_upper": 0.0,
    "friction_coulomb": 0.0, "friction_pressure": 0.0, "friction_breakaway_ratio": 1.0,
    "friction_v_breakaway": 0.005, "friction_viscous": 0.0, "stop_stiffness": 0.0, "stop_damping": 0.0,
    "hold": "locked", "vent_conductance": 1e-8, "p_tank": 0.0,
}
INPUT_KEYS = PARAM_KEYS + tuple(EXTENSION_DEFAULTS)
# Keys that shape a term without switching it on: listed in the title only with their term on.
SHAPING = {"polytropic_index": "air_fraction", "p_atm": "air_fraction", "friction_breakaway_ratio": "friction_coulomb",
           "friction_v_breakaway": "friction_coulomb", "stop_damping": "stop_stiffness",
           "vent_conductance": "hold", "p_tank": "hold"}
REQUIRED = ("run_id", "H", "oil", "direction", "status", "t_move", "t_end", "x_amplitude", "f_sim", "zeta_sim",
            "f_d_lin")
DECAY_FRACTION = 0.10
MAX_LINES = 8
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def extrema(t: np.ndarray, x: np.ndarray, v: np.ndarray, v_min: float = 0.0,
            rest: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """Turning points (t, x) of a sampled record: where the motion reverses. A move is a stretch of
    samples of one sign of v in which |v| exceeds `v_min` somewhere (with friction the model's
    creep filter, 2 v_Coul = v_brk/5: a stuck piston creeps with |v| below it, MODEL.md); samples
    with v = 0 and stretches that never exceed v_min are no move. Between two consecutive moves of
    opposite sign the turning point is the extreme sample, refined by the parabola through it and
    its two neighbours. If the record goes on for `rest` or longer after the last sample of the
    last move with |v| > v_min, the load has come to rest there: that sample is the last turning
    point (friction: the load sticks, or creeps with the leakage)."""
    nz = np.nonzero(v)[0]
    if len(nz) < 2:
        return np.empty(0), np.empty(0)
    s = np.sign(v[nz])
    cut = np.nonzero(s[1:] != s[:-1])[0] + 1
    moves = []  # (sign, first sample, last sample) of each stretch that is a move
    for a, b in zip(np.concatenate([[0], cut]), np.concatenate([cut, [len(nz)]])):
        idx = nz[a:b]
        if np.abs(v[idx]).max() > v_min:
            last_fast = idx[np.nonzero(np.abs(v[idx]) > v_min)[0][-1]]
            if moves and moves[-1][0] == s[a]:
                moves[-1] = (s[a], moves[-1][1], idx[-1])  # the same move, across some creep
            else:
                moves.append((s[a], idx[0], idx[-1]))
    te, xe = [], []
    for (sa, _, ea), (_, sb, _) in zip(moves[:-1], moves[1:]):
        seg = x[ea:sb + 1]
        j = ea + int(np.argmax(seg) if sa > 0 else np.argmin(seg))
        if 0 < j < len(x) - 1:
            y0, y1, y2 = x[j - 1], x[j], x[j + 1]
            den = y0 - 2 * y1 + y2
            d = min(1.0, max(-1.0, 0.5 * (y0 - y2) / den)) if den != 0 else 0.0
            te.append(t[j] + d * (t[j + 1] - t[j]))
            xe.append(y1 - 0.25 * (y0 - y2) * d)
        else:
            te.append(t[j])
            xe.append(x[j])
    if moves and t[-1] - t[last_fast] >= rest:
        te.append(t[last_fast])
        xe.append(x[last_fast])
    return np.asarray(te), np.asarray(xe)


def decay_time(t: np.ndarray, x: np.ndarray, v: np.ndarray, t_stop: float,
               fraction: float = DECAY_FRACTION, period: float = math.nan, v_min: float = 0.0) -> tuple[float, bool]:
    """t_10 (for fraction 0.1), s after `t_stop`: the end of the last half-swing (half the distance
    between consecutive turning points of x after the stop) that is at least `fraction` of the
    first one. It counts as measured only when the record goes on for at least two periods after
    it (the period from the turning points up to there): then the swing has died in the record,
    whether it goes on with smaller half-swings or sticks (friction) or drifts (leakage) with no
    turning point. Otherwise the swing outlives the record: (NaN, False). `v_min`: see `extrema`.

    A load that comes to rest (friction, `extrema` with rest = 2 `period`, e.g. 1/f_d_lin) ends
    its last half-swing where it stopped; so a load that sticks right after its first turning
    point (no swing back) gets the time it stopped, and so does one that comes to rest with no
    turning point at all (its only one is where it stopped). Else without two turning points:
    (NaN, False)."""
    keep = t >= t_stop
    rest = 2 * period if period > 0 else math.inf
    te, xe = extrema(t[keep], x[keep], v[keep], v_min, rest=rest)
    if len(te) == 1 and t[keep][-1] - te[0] >= rest:
        return float(te[0] - t_stop), True
    if len(te) < 2:
        return math.nan, False
    half = np.abs(np.diff(xe)) / 2
    last = int(np.nonzero(half >= fraction * half[0])[0][-1])  # half-swing `last`: turning points last, last + 1
    t_dead = te[last + 1]
    period = 2 * (t_dead - te[0]) / (last + 1)
    if t[keep][-1] - t_dead < 2 * period:
        return math.nan, False
    return float(t_dead - t_stop), True


def decay_table(dataset: Path, runs: pl.DataFrame) -> pl.DataFrame:
    """run_id -> t_10, measured (True) or extrapolated from f_sim and zeta_sim (False)."""
    ts, _ = scan_timeseries(dataset)
    ids = runs["run_id"].to_list()
    series = (ts.filter(pl.col("run_id").is_in(ids)).select("run_id", "t", "x", "v")
              .sort("run_id", "t").collect())
    stop = dict(zip(runs["run_id"].to_list(), runs["t_move"].to_list()))
    period = dict(zip(runs["run_id"].to_list(), (1 / runs["f_d_lin"]).to_list()))
    # The creep filter of MODEL.md with friction on: 2 v_Coul = v_brk/5.
    on = (pl.col("friction_coulomb") > 0) | (pl.col("friction_pressure") > 0) | (pl.col("friction_viscous") > 0) \
        if "friction_coulomb" in runs.columns else pl.lit(False)
    creep = runs.select("run_id", pl.when(on).then(pl.col("friction_v_breakaway") / 5).otherwise(0.0).alias("c")) \
        if "friction_coulomb" in runs.columns else runs.select("run_id", pl.lit(0.0).alias("c"))
    v_min = dict(zip(creep["run_id"].to_list(), creep["c"].to_list()))
    rows = {"run_id": [], "t_10": [], "t_10_measured": []}
    for (rid,), g in series.group_by(["run_id"], maintain_order=True):
        t10, ok = decay_time(g["t"].to_numpy(), g["x"].to_numpy(), g["v"].to_numpy(), stop[rid], period=period[rid], v_min=v_min[rid])
        rows["run_id"].append(rid)
        rows["t_10"].append(t10)
        rows["t_10_measured"].append(ok)
    missing = set(ids) - set(rows["run_id"])
    if missing:
        raise DatasetError(f"{dataset}: {len(missing)} ok run(s) have no time series (e.g. run {min(missing)})")
    table = pl.DataFrame(rows, schema={"run_id": runs["run_id"].dtype, "t_10": pl.Float64, "t_10_measured": pl.Boolean})
    out = runs.join(table, on="run_id", how="left")
    # Outlived the record: extrapolate an exponential decay at the measured rate.
    extra = (math.log(1 / DECAY_FRACTION) / (2 * math.pi * pl.col("f_sim") * pl.col("zeta_sim")))
    return out.with_columns(
        pl.when(pl.col("t_10_measured")).then(pl.col("t_10"))
        .when((pl.col("zeta_sim") > 0) & pl.col("f_sim").is_finite()).then(extra)
        .otherwise(None).alias("t_10"))


def parse_select(items: list[str]) -> list[tuple[str, str]]:
    out = []
    for s in items:
        if "=" not in s:
            raise DatasetError(f"--select: expected KEY=VALUE, got {s!r}")
        k, v = (p.strip() for p in s.split("=", 1))
        if k not in INPUT_KEYS:
            raise DatasetError(f"--select: unknown key {k!r}; keys: {', '.join(INPUT_KEYS)}")
        out.append((k, v))
    return out


def apply_select(runs: pl.DataFrame, select: list[tuple[str, str]], name: str) -> pl.DataFrame:
    for k, v in select:
        col = runs[k]
        if col.dtype.is_numeric():
            runs = runs.filter((pl.col(k) - float(v)).abs() <= 1e-9 * max(1.0, abs(float(v))))
        else:
            runs = runs.filter(pl.col(k).cast(pl.String) == v)
        if runs.is_empty():
            raise DatasetError(f"{name}: no runs with {k} = {v}")
    return runs


def varying(runs: pl.DataFrame) -> list[str]:
    """Input keys other than H, oil and direction that take more than one value within one panel
    (oil x direction): the oil's own density, viscosity and bulk modulus do not count."""
    keys = [k for k in INPUT_KEYS if k in runs.columns and k not in ("H", "oil", "direction")]
    if runs.is_empty():
        return []
    counts = runs.group_by("oil", "direction").agg(pl.col(k).n_unique() for k in keys)
    return [k for k in keys if counts[k].max() > 1]


def fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def with_line_labels(runs: pl.DataFrame, keys: list[str]) -> pl.DataFrame:
    if not keys:
        return runs.with_columns(pl.lit("").alias("_line"))
    labels = [", ".join(f"{k} = {fmt(r[k])}" for k in keys) for r in runs.select(keys).iter_rows(named=True)]
    return runs.with_columns(pl.Series("_line", labels))


def extension_text(runs: pl.DataFrame) -> str:
    """The extension keys set away from their defaults (their value, or 'varies'); the keys that
    only shape a term are listed only when the term is on."""
    def values(k):
        col = runs[k]
        return sorted(col.unique().to_list()) if col.dtype.is_numeric() else sorted(col.cast(pl.String).unique().to_list())

    def off(k):
        return values(k) == [EXTENSION_DEFAULTS[k]]

    parts = []
    for k, d in EXTENSION_DEFAULTS.items():
        if k not in runs.columns or runs.is_empty() or off(k):
            continue
        if k in SHAPING and SHAPING[k] in runs.columns and off(SHAPING[k]):
            continue
        vals = values(k)
        parts.append(f"{k} varies" if len(vals) > 1 else f"{k} = {fmt(vals[0])}")
    return ", ".join(parts) if parts else "every term off (the paper model)"


def prepare(path: Path, select: list[tuple[str, str]], name: str) -> tuple[pl.DataFrame, int, list[str]]:
    runs, _ = load_runs(path, required=REQUIRED)
    runs = runs.with_columns(pl.col("oil").cast(pl.String), pl.col("direction").cast(pl.String),
                             pl.col("status").cast(pl.String))
    if "hold" in runs.columns:
        runs = runs.with_columns(pl.col("hold").cast(pl.String))
    if runs.is_empty():
        raise DatasetError(f"{path} has no runs")
    runs = apply_select(runs, select, name)
    n_failed = int((runs["status"] != "ok").sum())
    ok = runs.filter(pl.col("status") == "ok")
    keys = varying(runs)
    ok = with_line_labels(decay_table(path, ok), keys)
    return ok, n_failed, keys


def plot(paper: pl.DataFrame, real: pl.DataFrame, notes: dict, out: Path) -> None:
    oils_present = set(paper["oil"].to_list()) | set(real["oil"].to_list())
    oils = [o for o in BUILTIN_OILS if o in oils_present] + sorted(oils_present - set(BUILTIN_OILS))
    dirs = [d for d in DIRECTIONS if d in set(paper["direction"].to_list()) | set(real["direction"].to_list())]
    lines = list(dict.fromkeys(sorted(set(paper["_line"].to_list()) | set(real["_line"].to_list()))))
    if len(lines) > MAX_LINES:
        raise DatasetError(f"{len(lines)} lines per panel (varying {', '.join(notes['keys'])}): more than {MAX_LINES}; "
                           "pick a slice with --select key=value")
    colour = {ln: COLOURS[i % len(COLOURS)] for i, ln in enumerate(lines)}
    # One line per model: tell the models apart by colour too.
    model_colour = {"paper": "0.35", "realistic": "tab:red"} if len(lines) == 1 else None
    rows = [(d, m) for d in dirs for m in ("swing", "decay")]
    fig, axes = plt.subplots(len(rows), len(oils), figsize=(4.6 * len(oils) + 1.0, 2.9 * len(rows) + 1.6),
                             squeeze=False, sharex="col")
    t_rec = notes["t_record"]
    for i, (d, metric) in enumerate(rows):
        for j, oil in enumerate(oils):
            ax = axes[i][j]
            for model, df, style in (("paper", paper, "--"), ("realistic", real, "-")):
                sub = df.filter((pl.col("oil") == oil) & (pl.col("direction") == d))
                for ln in lines:
                    g = sub.filter(pl.col("_line") == ln).sort("H")
                    if g.is_empty():
                        continue
                    c = model_colour[model] if model_colour else colour[ln]
                    h = g["H"].to_numpy()
                    if metric == "swing":
                        y = g["x_amplitude"].fill_null(np.nan).to_numpy() * 1e3
                        ax.plot(h, y, style, color=c, marker="o", ms=3, lw=1.4)
                        # No swing: x_amplitude 0 (model version 11: the load stops without an
                        # overshoot) or NaN (earlier datasets, or a piston still moving at t_end).
                        none = np.isnan(y) | (y == 0)
                        ax.plot(h[none], np.zeros(none.sum()), "x", color=c, ms=6, mew=1.5, clip_on=False)
                    else:
                        y = g["t_10"].fill_null(np.nan).to_numpy()
                        meas = g["t_10_measured"].fill_null(False).to_numpy()
                        ax.plot(h, y, style, color=c, lw=1.4)
                        ax.plot(h[meas], y[meas], "o", color=c, ms=3)
                        ax.plot(h[~meas], y[~meas], "o", mfc="white", mec=c, ms=4)
                        # No t_10 at all: the load never moved again after the stop (or no two turning points).
                        none = np.isnan(y)
                        ax.plot(h[none], np.full(none.sum(), 0.03), "x", color=c, ms=6, mew=1.5,
                                transform=ax.get_xaxis_transform())
            if metric == "decay":
                ax.set_yscale("log")
                ax.axhline(t_rec, color="0.4", lw=0.8, ls=":")
                ax.text(0.01, t_rec, f" end of record ({t_rec:g} s after the stop)", transform=ax.get_yaxis_transform(),
                        va="bottom", fontsize=7, color="0.3")
            ax.grid(True, which="major", alpha=0.3)
            if i == 0:
                ax.set_title(oil, fontsize=12, fontweight="bold")
            if j == 0:
                ax.set_ylabel(f"{d}\n" + ("swing x_amplitude [mm]" if metric == "swing"
                                          else f"t_{int(DECAY_FRACTION * 100)}: swing < {DECAY_FRACTION:.0%} [s]"))
            if i == len(rows) - 1:
                ax.set_xlabel("start position H [m]")
            else:
                ax.tick_params(labelbottom=True)
    from matplotlib.lines import Line2D
    mc = model_colour or {"paper": "k", "realistic": "k"}
    handles = [Line2D([], [], color=mc["paper"], ls="--", label="paper model"),
               Line2D([], [], color=mc["realistic"], ls="-", label="realistic"),
               Line2D([], [], color="k", marker="x", ls="", ms=6, mew=1.5,
                      label="no swing back: the load sticks (x_amplitude 0)"),
               Line2D([], [], color="k", marker="o", ls="", ms=4, label="t_10 measured on the time series"),
               Line2D([], [], mec="k", mfc="white", marker="o", ls="", ms=4,
                      label="t_10 beyond the record: ln(10)/(2π f_sim zeta_sim)")]
    if not model_colour:
        handles += [Line2D([], [], color=colour[ln], lw=3, label=ln) for ln in lines if ln]
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, fontsize=9)
    fig.subplots_adjust(left=0.08, right=0.985, top=1 - 1.3 / fig.get_figheight(), bottom=1.15 / fig.get_figheight(),
                        hspace=0.32, wspace=0.22)
    sel = f" (selected: {', '.join(f'{k} = {v}' for k, v in notes['select'])})" if notes["select"] else ""
    fig.suptitle(f"Swing after the stop and its decay: the paper model against a realistic cylinder{sel}\n"
                 f"paper: {notes['paper_ext']}{notes['paper_failed']}\n"
                 f"realistic: {notes['real_ext']}{notes['real_failed']}", fontsize=10.5)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paper", type=Path, help="dataset of the paper model (e.g. of sweeps/realistic_paper.toml)")
    ap.add_argument("realistic", type=Path, help="dataset with extension terms on (e.g. of sweeps/realistic.toml)")
    ap.add_argument("--out", type=Path, default=Path("out/beyond_paper.png"), help="figure file (PNG)")
    ap.add_argument("--select", action="append", default=[], metavar="KEY=VALUE",
                    help="keep only runs with this input value, in both datasets (repeatable)")
    args = ap.parse_args()
    select = parse_select(args.select)
    paper, p_failed, p_keys = prepare(args.paper, select, str(args.paper))
    real, r_failed, r_keys = prepare(args.realistic, select, str(args.realistic))
    if paper.is_empty() and real.is_empty():
        raise DatasetError("no ok runs in either dataset")
    both = pl.concat([paper.select("t_end", "t_move"), real.select("t_end", "t_move")])
    t_rec = float((both["t_end"] - both["t_move"]).min())
    failed = lambda n: f"; {n} failed run(s) left out" if n else ""  # noqa: E731
    notes = {"paper_ext": extension_text(paper), "real_ext": extension_text(real), "keys": sorted(set(p_keys) | set(r_keys)),
             "select": select, "paper_failed": failed(p_failed), "real_failed": failed(r_failed), "t_record": t_rec}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot(paper, real, notes, args.out)
    print(args.out)


if __name__ == "__main__":
    run_main(main)
