"""analysis/work_precision.py: the numpy paper model against hydrosweep's reference (a
cross-check of both implementations of docs/MODEL.md), the metrics on known extrema, and the
figure from a small study (10 cases, 2 tolerances per solver, 1 for Radau: it is the slow one;
scipy's DOP853 at rtol 1e-12, the tight cross-check)."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import REPO, hydrosweep_bin  # noqa: E402
from test_interop import check_png, run_script  # noqa: E402

import work_precision as wp  # noqa: E402


def example_bin() -> Path:
    """examples/work_precision next to the hydrosweep binary, built (or found up to date) by
    `cargo build --release --example work_precision`: `cargo test --all-targets` compiles the
    examples only as test harnesses, so scripts/test-all leaves no runnable binary of it. Without
    cargo an existing binary is used as it is."""
    exe = hydrosweep_bin().parent / "examples" / "work_precision"
    if shutil.which("cargo") is not None:
        proc = subprocess.run(["cargo", "build", "--release", "--example", "work_precision", "--message-format=json"],
                              cwd=REPO, capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stderr
        built = [m["executable"] for m in map(json.loads, proc.stdout.splitlines())
                 if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "work_precision"]
        assert built, proc.stdout[-2000:]
        exe = Path(built[-1])
    if not exe.is_file():
        pytest.fail(f"{exe} not found and no cargo to build it (cargo build --release --example work_precision)")
    return exe


def test_metrics_of_a_damped_oscillation():
    # x = exp(-sigma t) cos(w_d t): its extrema are where tan(w_d t) = -sigma / w_d, every half
    # period, and successive maxima (and minima) fall by exp(-sigma T_d): f_sim and zeta_sim
    # are then exact.
    f_d, zeta = 3.7, 2e-3
    w_d = 2 * math.pi * f_d
    w_n = w_d / math.sqrt(1 - zeta**2)
    sigma = zeta * w_n
    t = (np.arange(40) * math.pi - math.atan(sigma / w_d)) / w_d + math.pi / w_d
    x = 0.3 + 1e-3 * np.exp(-sigma * t) * np.cos(w_d * t)
    extrema = [(ti, xi, k % 2 == 1) for k, (ti, xi) in enumerate(zip(t, x))]  # starts with a minimum
    m = wp.metrics(extrema)
    assert m["f_sim"] == pytest.approx(f_d, rel=1e-12)
    assert m["zeta_sim"] == pytest.approx(zeta, rel=1e-9)
    assert m["x_amplitude"] == pytest.approx(0.5 * (max(x[1::2]) - min(x[0::2])), rel=1e-14)
    # Fewer than 3 maxima / pairs: NaN, as MODEL.md says; no minimum: no amplitude.
    few = wp.metrics(extrema[:4])
    assert math.isnan(few["f_sim"]) and math.isnan(few["zeta_sim"]) and math.isfinite(few["x_amplitude"])
    assert math.isnan(wp.metrics([e for e in extrema if e[2]])["x_amplitude"])


def test_valve_pieces_and_breakpoints():
    # tau = 0: u = 1 on [0, T], 0 after; with ramps the laws of MODEL.md choice 7.
    assert wp.valve_piece(0.0, 5.0, 0.0, 5.0) == (1.0, 0.0)
    assert wp.valve_piece(0.0, 5.0, 5.0, 15.0) == (0.0, 0.0)
    assert wp.valve_piece(0.5, 5.0, 0.0, 0.5) == (0.0, 2.0)
    assert wp.valve_piece(0.5, 5.0, 4.5, 5.0) == (10.0, -2.0)
    d = wp.derive({"bore": 0.3, "rod": 0.2, "viscosity_cst": 15.9869, "density": 844.4, "k_delta": 2e4, "k_l": 1.0,
                   "direction": "lower", "t_ramp": 0.5, "t_move": 5.0, "t_end": 15.0, "H": 5.0, "speed": 2 / 60,
                   "mass": 50010.0, "g": 9.81, "p_back": 1e6})
    assert d["breakpoints"] == [0.0, 0.5, 4.5, 5.0, 15.0]
    assert d["x_nominal"] == pytest.approx(5.0 - 2 / 60 * 4.5)


def test_rel_errors_count_nan_as_infinite():
    e = wp.rel_errors([1.0, None, 2.0, float("nan")], [1.0, 1.0, 1.0, 1.0])
    assert list(e) == [0.0, math.inf, 1.0, math.inf]


def test_small_study_figure_and_agreement(tmp_path):
    exe = example_bin()
    out = tmp_path / "wp.png"
    proc = run_script("work_precision.py", "--cases", "10", "--example-bin", exe, "--out", out,
                      "--hs-rtols", "1e-6,1e-9", "--repeat", "1",
                      "--dop853-rtols", "1e-6,1e-12", "--lsoda-rtols", "1e-6,1e-8", "--radau-rtols", "1e-3",
                      "--jobs", "2", "--check")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "agrees with the reference" in proc.stderr
    check_png(out)
    rows = list(csv.DictReader((tmp_path / "wp.csv").open()))
    labels = {r["label"] for r in rows}
    assert labels == {"hydrosweep Taylor", "hydrosweep Taylor (4 lanes)", "hydrosweep DOP853", "hydrosweep DOP853 (4 lanes)",
                      "hydrosweep DOPRI5", "scipy DOP853", "scipy LSODA", "scipy Radau"}, labels
    assert len(rows) == 15
    for r in rows:
        assert int(r["cases"]) == 10 and int(r["failed"]) == 0, r
        assert float(r["transients_per_s_per_core"]) > 0, r
        for m in wp.METRICS:
            assert int(r[f"{m}_nonfinite"]) == 0, (m, r)
    by = {(r["label"], float(r["rtol"])): r for r in rows}
    # Measured 2026-12-17 on these 10 cases (scipy 1.17.1, numpy 2, model version 7; the
    # command of this test, `--cases 10 ... --dop853-rtols 1e-6,1e-12 --check`, prints the
    # table). Each bound below is 2.5-3x the measured value, so that a 3x regression of either
    # implementation fails here; `--check` itself keeps the looser MODEL.md bounds.
    # The cross-check: scipy's DOP853 on this file's model at rtol 1e-12 reproduces hydrosweep's
    # reference (hydrosweep's own model and DOP853 at rtol 1e-12) to rounding in f_sim.
    # Measured maxima: f_sim 8.9e-15, zeta_sim 1.6e-9, x_amplitude 8.5e-12.
    tight = by[("scipy DOP853", 1e-12)]
    assert float(tight["f_sim_max"]) <= 2.5e-14, tight
    assert float(tight["zeta_sim_max"]) <= 4e-9, tight
    assert float(tight["x_amplitude_max"]) <= 2.5e-11, tight
    # The same method (Hairer's DOP853) and tolerances on the same model: hydrosweep's steps are
    # scipy's, further capped by the hold frequency (omega*h <= 0.75, docs/MODEL.md, Solver), so at
    # rtol 1e-6 its median errors are far smaller (before the cap they agreed within 2x).
    # Measured ratios hydrosweep / scipy: f_sim 0.047, zeta_sim 0.028, x_amplitude 0.0014.
    for m, most in {"f_sim": 0.14, "zeta_sim": 0.08, "x_amplitude": 0.004}.items():
        a, b = float(by[("scipy DOP853", 1e-6)][f"{m}_median"]), float(by[("hydrosweep DOP853", 1e-6)][f"{m}_median"])
        assert b <= most * a, (m, a, b, b / a)
    # The default method (the Taylor series of order 22) at the default-scaled tolerances, here
    # at rtol 1e-6, against scipy's DOP853 at the same rtol. Measured ratios: f_sim 7.4e-5,
    # zeta_sim 1.8e-5, x_amplitude 2.2e-4.
    for m, most in {"f_sim": 2.2e-4, "zeta_sim": 5.4e-5, "x_amplitude": 6.6e-4}.items():
        a, b = float(by[("scipy DOP853", 1e-6)][f"{m}_median"]), float(by[("hydrosweep Taylor", 1e-6)][f"{m}_median"])
        assert b <= most * a, (m, a, b, b / a)
    # Tighter is more accurate, for every solver.
    for lab, (lo, hi) in {"hydrosweep DOP853": (1e-9, 1e-6), "hydrosweep DOPRI5": (1e-9, 1e-6),
                          "scipy LSODA": (1e-8, 1e-6)}.items():
        assert float(by[(lab, lo)]["x_amplitude_median"]) < float(by[(lab, hi)]["x_amplitude_median"]), lab
