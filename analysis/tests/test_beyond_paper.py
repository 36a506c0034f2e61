"""analysis/beyond_paper.py: the decay measure on known signals, and the figure from small
versions of sweeps/realistic_paper.toml and sweeps/realistic.toml (same [base], fewer points)."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import polars as pl
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import REPO, _make_dataset  # noqa: E402
from test_interop import check_png, run_script  # noqa: E402

import beyond_paper  # noqa: E402


def small(spec: str) -> str:
    """The spec with 3 start positions and 2 bores per direction, and the same [base]."""
    spec, n = re.subn(r"H = \{ linspace = \[0, 9\.6, 25\] \}", "H = [0, 4.8, 9.6]", spec)
    assert n == 1, "the hoist H axis of the realistic specs changed: update this test"
    spec, n = re.subn(r"H = \{ linspace = \[0\.4, 10, 25\] \}", "H = [0.4, 5.2, 10]", spec)
    assert n == 1, "the lower H axis of the realistic specs changed: update this test"
    return spec.replace("bore = [0.25, 0.3, 0.35]", "bore = [0.25, 0.35]")


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    paper = _make_dataset(tmp_path_factory, "bp_paper", small((REPO / "sweeps/realistic_paper.toml").read_text()))
    real = _make_dataset(tmp_path_factory, "bp_real", small((REPO / "sweeps/realistic.toml").read_text()))
    return paper, real


def test_decay_time_of_an_exponential_decay():
    f, sigma, t0 = 4.0, 1.5, 5.0
    t = np.arange(0.0, 15.0, 0.002)
    tau = np.clip(t - t0, 0, None)
    x = 1e-3 * np.exp(-sigma * tau) * np.cos(2 * np.pi * f * tau)
    v = np.gradient(x, t)
    t10, measured = beyond_paper.decay_time(t, x, v, t0)
    assert measured
    # The envelope falls by 10x in ln(10)/sigma; counted from the first half-swing (which ends at
    # the first turning point after the stop, half a period in) to the end of the last one above.
    assert math.log(10) / sigma < t10 < math.log(10) / sigma + 1 / f, t10


def test_decay_time_of_a_coulomb_decay_and_of_no_decay():
    # A Coulomb oscillator (smooth friction law, as the model's): the half-swing falls by
    # 2 mu/omega^2 = 0.05 of the start amplitude per half period, linearly, until it sticks.
    f = 5.0
    w = 2 * np.pi * f
    mu = 0.025 * w**2
    dt = 1e-4
    n = int(4.0 / dt)
    t = np.arange(n) * dt
    x, v = np.empty(n), np.empty(n)
    x[0], v[0] = 1.0, 0.0
    for i in range(n - 1):
        a = -w**2 * x[i] - mu * np.tanh(v[i] / 1e-4)
        v[i + 1] = v[i] + dt * a
        x[i + 1] = x[i] + dt * v[i + 1]
    t10, measured = beyond_paper.decay_time(t[::10], x[::10], v[::10], 0.0)
    # First half-swing 0.95 (from the turning point at 0.1 s); below 0.095 from the 18th on.
    assert measured and 1.7 < t10 < 1.95, t10
    # An undamped swing outlives any record.
    x = np.cos(w * t)
    t10, measured = beyond_paper.decay_time(t, x, -np.sin(w * t), 0.0)
    assert not measured and math.isnan(t10)


def test_figure_from_both_sweeps(datasets, tmp_path):
    paper, real = datasets
    runs = pl.read_parquet(real.path / "runs" / "*.parquet")
    assert (runs["status"].cast(pl.String) == "ok").all(), runs.filter(pl.col("status").cast(pl.String) != "ok")["message"]
    # The realistic terms really are on, and shorten the swing's life.
    assert (runs["friction_coulomb"] == 5000).all() and (runs["air_fraction"] == 0.005).all()
    out = tmp_path / "beyond.png"
    proc = run_script("beyond_paper.py", paper.path, real.path, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(out)
    check_png(out, min_bytes=60_000)
    p = beyond_paper.decay_table(paper.path, pl.read_parquet(paper.path / "runs" / "*.parquet"))
    r = beyond_paper.decay_table(real.path, runs)
    # Paper: the swing outlives the 10 s record (zeta ~ 1e-4), extrapolated beyond it; realistic: dies in it.
    assert not p["t_10_measured"].any() and (p["t_10"] > 10).all()
    # Every realistic swing dies within the record, except where the load sticks at the stop
    # already or right after one overshoot (no oscillation: its message says so; since model
    # version 11 its x_amplitude is the overshoot, 0 without one, where it was NaN).
    no_osc = runs.filter(pl.col("message").str.contains("no oscillation after the stop"))["run_id"]
    stuck = r["run_id"].is_in(no_osc.implode()) | r["x_amplitude"].is_nan()
    assert (r["t_10_measured"] | stuck).all(), r.filter(~pl.col("t_10_measured")).select("run_id", "H", "direction")
    assert r["t_10_measured"].sum() >= 0.8 * len(r)
    assert (r["t_10"].drop_nulls() < 10).all(), r["t_10"]


def test_select_and_bad_input(datasets, tmp_path):
    paper, real = datasets
    out = tmp_path / "one_bore.png"
    proc = run_script("beyond_paper.py", paper.path, real.path, "--out", out, "--select", "bore=0.35")
    assert proc.returncode == 0, proc.stderr
    check_png(out)
    for extra, words in ((["--select", "bor=0.3"], ["unknown key", "bor"]),
                         (["--select", "bore=0.5"], ["no runs", "bore = 0.5"])):
        proc = run_script("beyond_paper.py", paper.path, real.path, "--out", tmp_path / "x.png", *extra)
        assert proc.returncode == 2, proc.stderr
        assert all(w in proc.stderr for w in words), proc.stderr
    proc = run_script("beyond_paper.py", tmp_path / "nothing", real.path, "--out", tmp_path / "y.png")
    assert proc.returncode == 2 and "error:" in proc.stderr
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "y.png").exists()
