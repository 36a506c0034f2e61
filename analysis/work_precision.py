"""Work-precision study (issue #12): hydrosweep's own DOP853 and DOPRI5 against scipy's
solve_ivp (DOP853, LSODA, Radau) on the same paper model, each against one tight reference
(hydrosweep DOP853 at rtol 1e-12, `SolverSettings::reference`).

Re-run the committed figure (from the repository root; builds the example if needed; 23 minutes
with --jobs 2 on the shared 2-core project machine, almost all of it scipy, Radau half of that):

    .venv/bin/python analysis/work_precision.py --jobs 2 --out docs/work_precision.png

What it does:
1. `examples/work_precision.rs` (run through `cargo run --release --example work_precision`,
   or the binary given by `--example-bin`) prints n cases spread evenly over the 7,938-case
   bench workload (`hydrosweep::bench::workload_cases(None)`, index floor(k * 7938 / n)): every
   input of the right-hand side, resolved (oil properties included), hydrosweep's reference
   metrics, and hydrosweep's metrics and per-case CPU time at every method x rtol.
2. Here the paper model (docs/MODEL.md, Eq. 1-3, no extension terms: they are all off in the
   bench workload) is implemented again in plain Python/numpy from those inputs, with its own
   derived quantities (checked against hydrosweep's to 1e-14), integrated piecewise between
   the valve's breakpoints with a fresh solve_ivp on each smooth piece (the valve law is
   discontinuous at T), the piece's valve law chosen at its midpoint, as hydrosweep does.
   The x extrema of the post-stop window are solve_ivp's events on v (its root finding on the
   dense output), and f_sim, zeta_sim, x_amplitude follow MODEL.md to the letter.
3. Error: |metric - reference| / |reference| per case; median and max over the cases. Cost:
   transients/s per core = cases / (sum of the per-case CPU times), CPU time of the thread that
   ran the case (Rust: CLOCK_THREAD_CPUTIME_ID, median of --repeat runs; Python:
   time.thread_time() around the whole case, one run), one thread per case.
   Tolerances: atol = rtol x (0.1 m, 0.01 m/s, 1e6 Pa, 1e6 Pa) for every solver (the scaling of
   hydrosweep's defaults, rtol 2e-8). Radau and LSODA get the analytic Jacobian.
4. Writes the figure (one panel per metric: median error on x, transients/s per core on y,
   log-log, one line per solver, max error as a thin dashed line) and a CSV of every point
   next to it (same name, .csv), and prints the table.

`--check` exits 1 unless scipy's DOP853 at its tightest rtol agrees with the reference
(f_sim to 1e-6, x_amplitude to 1e-4 relative, every case): the cross-check of this model
implementation against hydrosweep's (analysis/tests/test_work_precision.py runs it).
"""

from __future__ import annotations

import os

# One thread per case: no BLAS thread pool under Radau's LU (a 4x4 matrix anyway).
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
METRICS = ("f_sim", "zeta_sim", "x_amplitude")
# atol = rtol x this, on (x, v, p_L, p_U): the scaling of hydrosweep's default tolerances.
ATOL_SCALE = (0.1, 0.01, 1e6, 1e6)
HS_RTOLS = "1e-5,1e-6,1e-7,2e-8,1e-8,1e-9,1e-10,1e-11"
SCIPY_RTOLS = {"DOP853": "1e-6,1e-8,1e-10,1e-12", "LSODA": "1e-6,1e-8,1e-10", "Radau": "1e-3,1e-4,1e-6"}
# The agreement --check asks of scipy's DOP853 at its tightest rtol (MODEL.md's bounds).
CHECK_BOUNDS = {"f_sim": 1e-6, "x_amplitude": 1e-4}
DEFAULT_RTOL = 2e-8  # hydrosweep's default (SolverSettings::default), marked in the figure
DEFAULT_METHOD = "taylor"  # hydrosweep's default method for the paper model


# ---------------------------------------------------------------------------------------------
# The paper model (docs/MODEL.md), from the resolved inputs.


@dataclass
class Case:
    index: int
    sign: float
    speed: float
    dead: float
    stroke: float
    bulk: float
    area_lower: float
    area_upper: float
    weight: float
    damping: float
    inv_mass: float
    t_ramp: float
    t_move: float
    t_end: float
    y0: tuple[float, float, float, float]
    breakpoints: tuple[float, ...]
    reference: dict


def derive(inputs: dict) -> dict:
    """MODEL.md's derived quantities, initial state and breakpoints."""
    p = inputs
    D, d = p["bore"], p["rod"]
    area_lower = math.pi * D * D / 4.0
    area_upper = math.pi * (D * D - d * d) / 4.0
    nu = p["viscosity_cst"] * 1e-6  # cSt -> m^2/s
    damping = math.pi * p["density"] * nu * p["k_delta"] * p["k_l"] * D  # Eq. 13
    sign = {"hoist": 1.0, "lower": -1.0}[p["direction"]]
    tau, T, t_end = p["t_ramp"], p["t_move"], p["t_end"]
    bps = [0.0]
    for t in (tau, T - tau, T, t_end):  # {0, tau, T - tau, T} sorted, unique, then t_end
        if t > bps[-1]:
            bps.append(t)
    return {
        "area_lower": area_lower,
        "area_upper": area_upper,
        "damping_c": damping,
        "x_nominal": p["H"] + sign * p["speed"] * (T - tau),
        "sign": sign,
        "weight": p["mass"] * p["g"],
        "inv_mass": 1.0 / p["mass"],
        # At rest in static equilibrium: p_U = p_b, p_L = (m g + p_b A_U) / A_L.
        "y0": [p["H"], 0.0, (p["mass"] * p["g"] + p["p_back"] * area_upper) / area_lower, p["p_back"]],
        "breakpoints": bps,
    }


def case_from_json(c: dict, tol: float = 1e-14) -> Case:
    """A case from the example's JSON, its derived quantities computed here and checked
    against hydrosweep's (an error names the first that differs by more than `tol`)."""
    p = c["inputs"]
    mine = derive(p)
    theirs = dict(c["derived"], y0=c["y0"], breakpoints=c["breakpoints"])
    for k, ours in mine.items():
        a, b = np.atleast_1d(ours), np.atleast_1d(theirs[k])
        if a.shape != b.shape or not np.all(np.abs(a - b) <= tol * np.maximum(np.abs(b), 1e-300)):
            raise ValueError(f"case {c['index']}: {k} = {ours} here, {theirs[k]} in hydrosweep")
    return Case(
        index=c["index"], sign=mine["sign"], speed=p["speed"], dead=p["dead_length"], stroke=p["stroke"],
        bulk=p["bulk_modulus"], area_lower=mine["area_lower"], area_upper=mine["area_upper"],
        weight=mine["weight"], damping=mine["damping_c"], inv_mass=mine["inv_mass"],
        t_ramp=p["t_ramp"], t_move=p["t_move"], t_end=p["t_end"], y0=tuple(mine["y0"]),
        breakpoints=tuple(mine["breakpoints"]), reference=c["reference"],
    )


def valve_piece(tau: float, T: float, t0: float, t1: float) -> tuple[float, float]:
    """u = u0 + slope * t on the smooth piece [t0, t1], the law chosen at its midpoint
    (MODEL.md choice 7: the right limit at its start, the left limit at its end)."""
    tm = 0.5 * (t0 + t1)
    if tm >= T or tm < 0.0:
        return 0.0, 0.0
    if tau > 0.0 and tm < tau:
        return 0.0, 1.0 / tau
    if tau > 0.0 and tm > T - tau:
        return T / tau, -1.0 / tau
    return 1.0, 0.0


def rhs_and_jac(c: Case, u0: float, slope: float):
    """dy/dt of Eq. 1-3 for y = (x, v, p_L, p_U) on one valve piece, in the form the code
    evaluates (the areas cancel in Eq. 2-3), and its Jacobian."""
    sign, speed, dead, stroke, bulk = c.sign, c.speed, c.dead, c.stroke, c.bulk
    AL, AU, W, cd, im = c.area_lower, c.area_upper, c.weight, c.damping, c.inv_mass

    def q_at(t):  # commanded speed s u(t) v_s
        return sign * (u0 + slope * t) * speed

    def f(t, y):
        x, v, pl, pu = y.tolist()
        q = q_at(t)
        ll = x + dead  # V_L / A_L
        lu = stroke - x + dead  # V_U / A_U
        e_over = bulk / (ll * lu)
        return [
            v,
            (pl * AL - pu * AU - W - cd * v) * im,  # Eq. 1
            e_over * lu * (q - v),  # Eq. 2: E/V_L (Q1 - A_L v)
            e_over * ll * (v - q),  # Eq. 3: E/V_U (A_U v - Q2)
        ]

    def jac(t, y):
        x, v, _, _ = y.tolist()
        q = q_at(t)
        ll = x + dead
        lu = stroke - x + dead
        return np.array([
            [0.0, 1.0, 0.0, 0.0],
            [0.0, -cd * im, AL * im, -AU * im],
            [-bulk * (q - v) / (ll * ll), -bulk / ll, 0.0, 0.0],
            [bulk * (v - q) / (lu * lu), bulk / lu, 0.0, 0.0],
        ])

    return f, jac


def _v_event(t, y):
    return y[1]


def metrics(extrema: list[tuple[float, float, bool]]) -> dict:
    """f_sim, zeta_sim, x_amplitude of MODEL.md from the post-stop x extrema (t, x, is_max)."""
    nan = float("nan")
    maxima = [e for e in extrema if e[2]]
    minima = [e for e in extrema if not e[2]]
    f_sim = (len(maxima) - 1) / (maxima[-1][0] - maxima[0][0]) if len(maxima) >= 3 else nan
    # a_i = maximum i minus the first minimum after it; kept if > 0; OLS slope of ln a_i on i.
    logs = []
    for k, (_, x, is_max) in enumerate(extrema):
        if not is_max:
            continue
        nxt = next((e for e in extrema[k + 1:] if not e[2]), None)
        if nxt is not None and x - nxt[1] > 0.0:
            logs.append(math.log(x - nxt[1]))
    if len(logs) >= 3:
        n = float(len(logs))
        i = np.arange(len(logs), dtype=float)
        si, sii, sl, sil = i.sum(), (i * i).sum(), sum(logs), float((i * np.array(logs)).sum())
        delta = -(n * sil - si * sl) / (n * sii - si * si)
        zeta = delta / math.sqrt(4.0 * math.pi**2 + delta * delta)
    else:
        zeta = nan
    amp = 0.5 * (max(e[1] for e in maxima) - min(e[1] for e in minima)) if maxima and minima else nan
    return {"f_sim": f_sim, "zeta_sim": zeta, "x_amplitude": amp}


def simulate(c: Case, method: str, rtol: float) -> dict:
    """One transient with solve_ivp: piecewise between breakpoints; events on v after the
    stop. Returns the metrics, the CPU time of the whole case, steps and evaluations."""
    atol = np.array(ATOL_SCALE) * rtol
    t_cpu = time.thread_time()
    y = np.array(c.y0, dtype=float)
    extrema: list[tuple[float, float, bool]] = []
    nfev = njev = steps = 0
    status, message = "ok", ""
    bps = c.breakpoints
    for t0, t1 in zip(bps[:-1], bps[1:]):
        u0, slope = valve_piece(c.t_ramp, c.t_move, t0, t1)
        f, jac = rhs_and_jac(c, u0, slope)
        post = t0 >= c.t_move
        kw = {"jac": jac} if method in ("Radau", "LSODA", "BDF") else {}
        sol = solve_ivp(f, (t0, t1), y, method=method, rtol=rtol, atol=atol,
                        events=_v_event if post else None, **kw)
        nfev += sol.nfev
        njev += sol.njev
        steps += len(sol.t) - 1
        if sol.status != 0:
            status, message = "failed", f"{method} rtol {rtol:g} on [{t0}, {t1}]: {sol.message}"
            break
        if post:
            for te, ye in zip(sol.t_events[0], sol.y_events[0]):
                # A zero of v: a maximum of x where the acceleration is negative.
                acc = f(te, ye)[1]
                extrema.append((float(te), float(ye[0]), acc < 0.0))
        y = sol.y[:, -1]
    out = metrics(extrema) if status == "ok" else {m: float("nan") for m in METRICS}
    cpu = time.thread_time() - t_cpu
    return dict(out, cpu_s=cpu, status=status, message=message, nfev=nfev, njev=njev, steps=steps)


def _task(args):
    case, method, rtol = args
    return simulate(case, method, rtol)


# ---------------------------------------------------------------------------------------------
# The study.


def hydrosweep_json(args) -> dict:
    cmd_args = ["--cases", str(args.cases), "--rtols", args.hs_rtols, "--methods", args.hs_methods,
                "--repeat", str(args.repeat)] + (["--lanes"] if args.lanes else [])
    if args.example_bin:
        cmd = [str(args.example_bin)] + cmd_args
    else:
        cmd = ["cargo", "run", "--release", "--quiet", "--example", "work_precision", "--"] + cmd_args
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"`{' '.join(cmd)}` failed ({proc.returncode}):\n{proc.stderr}")
    return json.loads(proc.stdout)


def rel_errors(values, reference) -> np.ndarray:
    """|a - b| / |b| per case; a NaN (or a failed run) is an infinite error."""
    a = np.array([np.nan if v is None else v for v in values], dtype=float)
    b = np.array([np.nan if v is None else v for v in reference], dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(a == b, 0.0, np.abs(a - b) / np.abs(b))
    return np.where(np.isnan(e), np.inf, e)


def summarize(label: str, solver: str, method: str, rtol: float, per_case: dict, ref: dict) -> dict:
    row = {"label": label, "solver": solver, "method": method, "rtol": rtol, "cases": len(per_case["cpu_s"])}
    cpu = np.asarray(per_case["cpu_s"], dtype=float)
    row["cpu_s_total"] = float(cpu.sum())
    row["transients_per_s_per_core"] = float(len(cpu) / cpu.sum())
    row["failed"] = int(sum(s != "ok" for s in per_case["status"]))
    for m in METRICS:
        e = rel_errors(per_case[m], ref[m])
        row[f"{m}_median"] = float(np.median(e))
        row[f"{m}_max"] = float(e.max())
        row[f"{m}_nonfinite"] = int((~np.isfinite(e)).sum())
    if "n_steps" in per_case:
        row["steps_mean"] = float(np.mean(per_case["n_steps"]))
    elif "steps" in per_case:
        row["steps_mean"] = float(np.mean(per_case["steps"]))
    return row


COLORS = {
    "hydrosweep Taylor": "#111111", "hydrosweep Taylor (4 lanes)": "#777777",
    "hydrosweep DOP853": "#1f4e9c", "hydrosweep DOP853 (4 lanes)": "#6a9ae0", "hydrosweep DOPRI5": "#2a9d8f",
    "scipy DOP853": "#d62828", "scipy LSODA": "#f77f00", "scipy Radau": "#7b2cbf",
}


def plot(rows: list[dict], out: Path, n_cases: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    titles = {"f_sim": "f_sim (frequency)", "zeta_sim": "zeta_sim (damping ratio)", "x_amplitude": "x_amplitude (swing)"}
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.6), sharey=True)
    labels = list(dict.fromkeys(r["label"] for r in rows))
    floor = 1e-16  # an exact agreement would not show on a log axis
    for ax, m in zip(axes, METRICS):
        for lab in labels:
            rs = sorted((r for r in rows if r["label"] == lab), key=lambda r: -r["rtol"])
            col = COLORS.get(lab)
            y = [r["transients_per_s_per_core"] for r in rs]
            med = [max(r[f"{m}_median"], floor) for r in rs]
            mx = [max(r[f"{m}_max"], floor) for r in rs]
            ok = [math.isfinite(v) for v in med]
            ax.plot([v for v, k in zip(med, ok) if k], [v for v, k in zip(y, ok) if k], "o-", color=col, label=lab, ms=4)
            ok = [math.isfinite(v) for v in mx]
            ax.plot([v for v, k in zip(mx, ok) if k], [v for v, k in zip(y, ok) if k], "--", color=col, lw=0.8, alpha=0.6)
            for r in rs:
                if r["solver"] == "hydrosweep" and r["method"] == DEFAULT_METHOD and r["rtol"] == DEFAULT_RTOL and "lanes" not in lab:
                    ax.plot([max(r[f"{m}_median"], floor)], [r["transients_per_s_per_core"]], "*", color=col, ms=13, zorder=5)
            # rtol labels on the solid line, at the ends
            for r in (rs[0], rs[-1]):
                v = max(r[f"{m}_median"], floor)
                if math.isfinite(v):
                    ax.annotate(f"{r['rtol']:.0e}", (v, r["transients_per_s_per_core"]), fontsize=6, color=col,
                                xytext=(3, 3), textcoords="offset points")
        if m in CHECK_BOUNDS:
            ax.axvline(CHECK_BOUNDS[m], color="grey", lw=0.8, ls=":")
        if m == "zeta_sim":
            ax.axvline(1e-2, color="grey", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"relative error of {m} against the reference\n(median over cases: solid; max: dashed)")
        ax.set_title(titles[m])
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("transients / s per core (1 thread, CPU time)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8.5, frameon=False)
    fig.suptitle(f"Work-precision on {n_cases} cases of the bench workload; reference hydrosweep DOP853 rtol 1e-12; "
                 f"atol = rtol x (0.1 m, 0.01 m/s, 1e6 Pa); star: hydrosweep default (rtol 2e-8); dotted: MODEL.md accuracy bounds",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


# Errors at which the printed table compares throughput (median over the cases).
MATCH_AT = {"f_sim": 1e-8, "zeta_sim": 1e-3, "x_amplitude": 1e-6}


def at_error(rows: list[dict], label: str, metric: str, target: float) -> float:
    """Transients/s per core of `label` at a median `metric` error of `target`, interpolated
    log-log between its two tolerances that bracket it; NaN outside its range."""
    pts = sorted((r[f"{metric}_median"], r["transients_per_s_per_core"]) for r in rows
                 if r["label"] == label and 0 < r[f"{metric}_median"] < math.inf)
    for (e0, y0), (e1, y1) in zip(pts, pts[1:]):
        if e0 <= target <= e1 and e1 > e0:
            w = math.log(target / e0) / math.log(e1 / e0)
            return math.exp(math.log(y0) + w * math.log(y1 / y0))
    return math.nan


def read_csv(path: Path) -> list[dict]:
    import csv

    rows = []
    for r in csv.DictReader(path.open()):
        rows.append({k: (v if k in ("label", "solver", "method") else float(v)) for k, v in r.items()})
    return rows


def report(rows: list[dict]) -> None:
    print(f"{'solver':30s} {'rtol':>7s} {'tr/s/core':>10s} " + " ".join(f"{m + ' med':>14s} {'max':>8s}" for m in METRICS))
    for r in rows:
        print(f"{r['label']:30s} {r['rtol']:7.0e} {r['transients_per_s_per_core']:10.1f} "
              + " ".join(f"{r[f'{m}_median']:14.2e} {r[f'{m}_max']:8.1e}" for m in METRICS))
    print("\ntransients/s per core at a matched median error (log-log interpolation; nan: outside the solver's range)")
    labels = list(dict.fromkeys(r["label"] for r in rows))
    print(f"{'solver':30s} " + " ".join(f"{m + f' {t:.0e}':>20s}" for m, t in MATCH_AT.items()))
    for lab in labels:
        print(f"{lab:30s} " + " ".join(f"{at_error(rows, lab, m, t):20.1f}" for m, t in MATCH_AT.items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "work_precision.png", help="figure (the CSV goes next to it)")
    ap.add_argument("--cases", type=int, default=200, help="cases spread evenly over the bench workload")
    ap.add_argument("--hs-rtols", default=HS_RTOLS, help="hydrosweep rtols (every method)")
    ap.add_argument("--hs-methods", default="taylor,dop853,dopri5", help="hydrosweep methods")
    for m, r in SCIPY_RTOLS.items():
        ap.add_argument(f"--{m.lower()}-rtols", default=r, help=f"scipy {m} rtols ('' skips it)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per case on the hydrosweep side (median)")
    ap.add_argument("--no-lanes", dest="lanes", action="store_false", help="skip hydrosweep's batched (4-lane) path")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes for scipy (CPU time is per thread either way)")
    ap.add_argument("--example-bin", type=Path, help="the built examples/work_precision (default: cargo run --release)")
    ap.add_argument("--from-csv", type=Path, help="only redraw the figure and the tables from a CSV this script wrote")
    ap.add_argument("--check", action="store_true", help="exit 1 unless scipy DOP853 at its tightest rtol matches the reference")
    args = ap.parse_args(argv)

    if args.from_csv:
        rows = read_csv(args.from_csv)
        plot(rows, args.out, int(rows[0]["cases"]))
        report(rows)
        return 0

    t_start = time.time()
    doc = hydrosweep_json(args)
    cases = [case_from_json(c) for c in doc["cases"]]
    ref = {m: [c.reference[m] for c in cases] for m in METRICS}
    n = len(cases)
    print(f"{n} cases (of {doc['n_workload']}); reference {doc['reference']}; hydrosweep side {time.time() - t_start:.1f} s",
          file=sys.stderr)

    rows = []
    for run in doc["runs"]:
        s = run["settings"]
        name = "Taylor" if s["method"] == "taylor" else s["method"].upper()
        lab = f"hydrosweep {name}" + (" (4 lanes)" if run["path"] == "lanes" else "")
        rows.append(summarize(lab, "hydrosweep", s["method"] + ("-lanes" if run["path"] == "lanes" else ""),
                              s["rtol"], run["cases"], ref))

    tasks = []
    for method in SCIPY_RTOLS:
        for r in getattr(args, f"{method.lower()}_rtols").split(","):
            if r.strip():
                tasks.append((method, float(r)))
    pool = ProcessPoolExecutor(args.jobs) if args.jobs > 1 else None
    try:
        for method, rtol in tasks:
            t0 = time.time()
            work = [(c, method, rtol) for c in cases]
            res = list(pool.map(_task, work, chunksize=4)) if pool else [_task(w) for w in work]
            per_case = {k: [r[k] for r in res] for k in res[0]}
            rows.append(summarize(f"scipy {method}", "scipy", method, rtol, per_case, ref))
            bad = [r["message"] for r in res if r["status"] != "ok"]
            print(f"scipy {method} rtol {rtol:g}: {time.time() - t0:.1f} s wall" + (f"; {len(bad)} failed: {bad[0]}" if bad else ""),
                  file=sys.stderr)
    finally:
        if pool:
            pool.shutdown()

    out_csv = args.out.with_suffix(".csv")
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    cols = list(rows[0].keys())
    for r in rows:
        cols += [k for k in r if k not in cols]
    with out_csv.open("w") as fh:
        fh.write(",".join(cols) + "\n")
        for r in rows:
            fh.write(",".join(f"{r[k]:.6g}" if isinstance(r.get(k), float) else str(r.get(k, "")) for k in cols) + "\n")
    plot(rows, args.out, n)

    report(rows)
    print(f"wrote {args.out} and {out_csv} ({time.time() - t_start:.0f} s)", file=sys.stderr)

    if args.check:
        dop = [r for r in rows if r["label"] == "scipy DOP853"]
        if not dop:
            print("--check: no scipy DOP853 run", file=sys.stderr)
            return 1
        tight = min(dop, key=lambda r: r["rtol"])
        fails = [f"{m} max {tight[f'{m}_max']:.2e} > {b:g}" for m, b in CHECK_BOUNDS.items() if not tight[f"{m}_max"] <= b]
        if fails:
            print(f"--check: scipy DOP853 rtol {tight['rtol']:g} against the reference: " + "; ".join(fails), file=sys.stderr)
            return 1
        print(f"--check: scipy DOP853 rtol {tight['rtol']:g} agrees with the reference: "
              + ", ".join(f"{m} max {tight[f'{m}_max']:.1e} (bound {b:g})" for m, b in CHECK_BOUNDS.items()), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
