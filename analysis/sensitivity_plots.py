"""Plots of `hydrosweep analyze` results.

    python analysis/sensitivity_plots.py DIR --out FIGDIR [--outputs k_hyd,x_stop]

Reads DIR/sensitivity/indices.parquet (and convergence.parquet for Sobol' studies) and writes,
per output:

- `sobol_<output>.png`: S1 and ST bars per factor (ranked by ST) with the intervals
  `[conf_low, conf_high]` as error bars (Student t over the replicates; the bootstrap's
  percentiles for a single-scramble dataset);
- `s2_<output>.png`: the second-order indices S_ij as a heat map (second-order studies);
- `convergence_<output>.png`: S1 and ST against the number of base points N/8 ... N, with
  the normal half-width as a band;
- `morris_<output>.png`: the Morris mu*-sigma plane, one labelled point per factor, with the
  lines sigma / mu* = 0.1 and 1 (linear / monotonic / non-linear or interacting);
- `local_<output>.png`: the elasticities, ranked by magnitude (and the exact derivative's
  elasticity where there is one);
- `pce_<output>.png` (and `pce_s2_<output>.png`): the PCE indices (`method = "pce"`), bars without
  intervals;
- `dist_<output>.png` (with DIR/sensitivity/distribution.parquet): the empirical CDF of the
  output on the sample rows (the A rows), the quantiles with their intervals, and each
  `[criteria]` limit as a dashed line labelled with its exceedance probability and interval.

Outputs that were constant over their used rows (listed in the file's
`hydrosweep.constant_outputs` metadata, e.g. the eig3 columns) have no variance to apportion:
their zero indices mean nothing and they are not plotted (a note on stderr says so; naming
one in --outputs is an error).

Prints the files written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402


def _read(path: Path):
    df = pq.read_table(path).to_pandas()
    for c in ("output", "method", "index", "factor", "factor2"):
        if c in df.columns:
            df[c] = df[c].astype(object)
    return df


def constant_outputs(path: Path) -> list[str]:
    """The outputs `hydrosweep analyze` found constant (file metadata; [] for older files)."""
    import json

    meta = pq.read_metadata(path).metadata or {}
    raw = meta.get(b"hydrosweep.constant_outputs")
    return list(json.loads(raw)) if raw else []


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def plot_sobol(df, output: str, out: Path, prefix: str = "sobol") -> list[Path]:
    """S1/ST bars (and the S2 map); `prefix` "pce" for the PCE indices (no intervals)."""
    files = []
    s1 = df[(df["index"] == "S1")].set_index("factor")
    st = df[(df["index"] == "ST")].set_index("factor")
    order = st["value"].sort_values(ascending=False).index.tolist()
    x = np.arange(len(order))
    fig, ax = plt.subplots(figsize=(max(4.0, 0.8 * len(order) + 2), 3.6))
    for k, (tab, label, color) in enumerate(((s1, "S1", "tab:blue"), (st, "ST", "tab:orange"))):
        v = tab.loc[order, "value"].to_numpy(float)
        lo = tab.loc[order, "conf_low"].to_numpy(float)
        hi = tab.loc[order, "conf_high"].to_numpy(float)
        err = np.vstack([np.clip(v - lo, 0, None), np.clip(hi - v, 0, None)])
        err = np.where(np.isfinite(err), err, 0.0)
        ax.bar(x + (k - 0.5) * 0.38, v, 0.38, yerr=err, capsize=3, label=label, color=color)
    ax.set_xticks(x, order, rotation=30, ha="right")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel("Sobol' index")
    n_used = int(s1["n_used"].iloc[0]) if len(s1) else 0
    what = "PCE" if prefix == "pce" else "Saltelli"
    ax.set_title(f"{output}: first-order and total indices ({what}, N used = {n_used})")
    ax.legend()
    fig.tight_layout()
    p = out / f"{prefix}_{_safe(output)}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(p)

    s2 = df[df["index"] == "S2"]
    if len(s2):
        names = order
        m = np.full((len(names), len(names)), np.nan)
        for _, r in s2.iterrows():
            i, j = names.index(r["factor"]), names.index(r["factor2"])
            m[i, j] = m[j, i] = r["value"]
        fig, ax = plt.subplots(figsize=(max(4.0, 0.7 * len(names) + 2), max(3.5, 0.6 * len(names) + 1.5)))
        lim = np.nanmax(np.abs(m)) if np.isfinite(m).any() else 1.0
        im = ax.imshow(m, cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
        ax.set_yticks(range(len(names)), names)
        for i in range(len(names)):
            for j in range(len(names)):
                if np.isfinite(m[i, j]):
                    dark = abs(m[i, j]) > 0.6 * lim
                    ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=8,
                            color="white" if dark else "black")
        fig.colorbar(im, ax=ax, label="S2")
        ax.set_title(f"{output}: second-order indices")
        fig.tight_layout()
        p = out / (f"s2_{_safe(output)}.png" if prefix == "sobol" else f"{prefix}_s2_{_safe(output)}.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
    return files


def plot_convergence(conv, output: str, out: Path) -> list[Path]:
    c = conv[(conv["output"] == output) & conv["index"].isin(["S1", "ST"])]
    if c.empty:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharex=True)
    for ax, idx in zip(axes, ("S1", "ST")):
        for factor, g in c[c["index"] == idx].groupby("factor", sort=True):
            g = g.sort_values("n")
            n = g["n"].to_numpy(float)
            v = g["value"].to_numpy(float)
            e = np.nan_to_num(g["conf"].to_numpy(float))
            line, = ax.plot(n, v, marker="o", label=factor)
            ax.fill_between(n, v - e, v + e, color=line.get_color(), alpha=0.15)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("base points N")
        ax.set_title(f"{output}: {idx}")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    p = out / f"convergence_{_safe(output)}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]


def plot_morris(df, output: str, out: Path) -> list[Path]:
    ms = df[df["index"] == "mu_star"].set_index("factor")
    sg = df[df["index"] == "sigma"].set_index("factor")
    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    x = ms["value"].to_numpy(float)
    y = sg.loc[ms.index, "value"].to_numpy(float)
    xerr = np.nan_to_num(ms["conf"].to_numpy(float))
    ax.errorbar(x, y, xerr=xerr, fmt="o", capsize=3)
    for f, xi, yi in zip(ms.index, x, y):
        ax.annotate(f, (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8)
    top = max(np.nanmax(x + xerr) if len(x) else 1.0, 1e-300) * 1.1
    for r, ls in ((1.0, "--"), (0.1, ":")):
        ax.plot([0, top], [0, r * top], color="grey", ls=ls, lw=0.8, label=f"σ/μ* = {r:g}")
    ax.set_xlim(0, top)
    ax.set_ylim(0, max(np.nanmax(y) if len(y) and np.isfinite(y).any() else 1.0, 1e-300) * 1.15)
    ax.set_xlabel("μ* (mean |elementary effect|)")
    ax.set_ylabel("σ")
    ax.set_title(f"{output}: Morris screening (r used = {int(ms['n_used'].iloc[0])})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / f"morris_{_safe(output)}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]


def plot_local(df, output: str, out: Path) -> list[Path]:
    el = df[df["index"] == "elasticity"].set_index("factor")
    order = el["value"].abs().sort_values(ascending=False).index.tolist()
    ex = df[df["index"] == "derivative"].set_index("factor")
    fig, ax = plt.subplots(figsize=(max(4.0, 0.8 * len(order) + 2), 3.6))
    x = np.arange(len(order))
    w = 0.38 if len(ex) else 0.7
    ax.bar(x - (w / 2 if len(ex) else 0), el.loc[order, "value"], w, label="central differences")
    if len(ex):
        ax.bar(x + w / 2, ex.loc[order, "value"], w, label="exact")
    ax.set_xticks(x, order, rotation=30, ha="right")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel("elasticity ∂ln y/∂ln θ")
    ax.set_title(f"{output}: local elasticities")
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / f"local_{_safe(output)}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]


def make_plots(dataset: Path, out: Path, outputs: list[str] | None = None) -> list[Path]:
    sens = dataset / "sensitivity"
    idx_path = sens / "indices.parquet"
    if not idx_path.is_file():
        raise SystemExit(f"{idx_path}: not found; run `hydrosweep analyze {dataset}` first")
    df = _read(idx_path)
    conv = _read(sens / "convergence.parquet") if (sens / "convergence.parquet").is_file() else None
    out.mkdir(parents=True, exist_ok=True)
    names = list(dict.fromkeys(df["output"]))
    constant = set(constant_outputs(idx_path))
    if outputs:
        unknown = [o for o in outputs if o not in names]
        if unknown:
            raise SystemExit(f"--outputs: {', '.join(unknown)} not in {idx_path} (has {', '.join(names)})")
        flat = [o for o in outputs if o in constant]
        if flat:
            raise SystemExit(f"--outputs: {', '.join(flat)} constant over the analysed runs: no indices to plot")
        names = outputs
    else:
        skipped = [o for o in names if o in constant]
        if skipped:
            print(f"not plotted (constant, no variance to apportion): {', '.join(skipped)}", file=sys.stderr)
        names = [o for o in names if o not in constant]
    dist = _read(sens / "distribution.parquet") if (sens / "distribution.parquet").is_file() else None
    files: list[Path] = []
    for o in names:
        for method in dict.fromkeys(df.loc[df["output"] == o, "method"]):
            d = df[(df["output"] == o) & (df["method"] == method)]
            if method == "sobol":
                files += plot_sobol(d, o, out)
                if conv is not None:
                    files += plot_convergence(conv, o, out)
            elif method == "pce":
                files += plot_sobol(d, o, out, prefix="pce")
            elif method == "morris":
                files += plot_morris(d, o, out)
            else:
                files += plot_local(d, o, out)
        if dist is not None and (dist["output"] == o).any():
            files += plot_distribution(dataset, dist[dist["output"] == o], o, out)
    return files


def sample_values(dataset: Path, output: str) -> np.ndarray:
    """The output's finite values on the sample rows (`sa_matrix` = A: one per Saltelli base
    point, every run of a PCE design), the rows `distribution.parquet` describes."""
    parts = sorted((dataset / "runs").glob("part-*.parquet"))
    t = pq.read_table([str(p) for p in parts], columns=["sa_matrix", output]) if len(parts) > 1 else pq.read_table(parts[0], columns=["sa_matrix", output])
    m = np.asarray(t.column("sa_matrix").to_pylist(), dtype=object)
    y = np.asarray(t.column(output).to_numpy(zero_copy_only=False), dtype=float)
    y = y[m == "A"]
    return y[np.isfinite(y)]


def plot_distribution(dataset: Path, dist, output: str, out: Path) -> list[Path]:
    """`dist_<output>.png`: the empirical CDF of the sample, the quantiles with their intervals
    (horizontal bars) and every [criteria] limit as a vertical line labelled with P[exceed]."""
    y = np.sort(sample_values(dataset, output))
    if len(y) == 0:
        return []
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    ax.step(y, np.arange(1, len(y) + 1) / len(y), where="post", color="tab:blue", lw=1.2, label=f"ECDF ({len(y)} points)")
    q = dist[dist["statistic"].astype(str).str.match(r"^q\d\d$")]
    for _, r in q.iterrows():
        p = int(str(r["statistic"])[1:]) / 100.0
        lo, hi = float(r["conf_low"]), float(r["conf_high"])
        lo = lo if np.isfinite(lo) else float(r["value"])
        hi = hi if np.isfinite(hi) else float(r["value"])
        ax.errorbar([float(r["value"])], [p], xerr=[[float(r["value"]) - lo], [hi - float(r["value"])]], fmt="o", ms=3,
                    color="k", capsize=2, lw=0.8)
    lim = dist[dist["statistic"].astype(str) == "p_exceed"]
    for _, r in lim.iterrows():
        op = ">" if r["side"] == "above" else "<"
        ax.axvline(float(r["threshold"]), color="tab:red", ls="--", lw=1.0)
        ax.text(float(r["threshold"]), 0.5 if op == ">" else 0.1, f" P[{op} {r['threshold']:.4g}] = {r['value']:.3g}\n [{r['conf_low']:.3g}, {r['conf_high']:.3g}]",
                color="tab:red", fontsize=8, va="bottom")
    ax.set_xlabel(output)
    ax.set_ylabel("P[output <= x]")
    ax.set_ylim(0, 1.02)
    ax.set_title(f"{output}: distribution over the sample (quantiles with their intervals)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    p = out / f"dist_{_safe(output)}.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path, help="the dataset directory (after `hydrosweep analyze DIR`)")
    ap.add_argument("--out", type=Path, required=True, help="directory for the PNG files")
    ap.add_argument("--outputs", help="comma-separated outputs (default: all in indices.parquet)")
    a = ap.parse_args(argv)
    outputs = [s.strip() for s in a.outputs.split(",") if s.strip()] if a.outputs else None
    for p in make_plots(a.dataset, a.out, outputs):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
