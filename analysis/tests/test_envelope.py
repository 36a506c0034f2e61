"""`hydrosweep envelope` against a pandas group-by of the same runs, with and without criteria.

The envelope is computed by the binary (src/envelope); here it is recomputed from the runs table
with pandas alone: per design (bore, rod) the worst value of each criterion column over the `ok`
runs (the largest value for a `max` limit, the smallest for a `min` limit, the least margin for a
two-sided one; the first run_id on a tie), where it occurs, the margin, the pass flag (inclusive)
and `feasible`.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import _make_dataset, hydrosweep_bin

SPEC = """\
# envelope interop test: bore x rod designs over H x direction x oil
name = "interop-envelope"

[[grid]]
bore = [0.28, 0.32, 0.35]
rod = [0.14, 0.2]
H = [1.0, 4.0, 7.0, 9.5]
direction = ["hoist", "lower"]
oil = ["ISO VG32", "Skydrol LD-4"]

[resonance]
bands = [[3.0, 4.5]]
"""

CRITERIA = """
[criteria]
resonance_margin = { min = 0.0 }
x_amplitude = { max = 2.5e-3 }
p_upper_min = { min = -2e6 }
f_d_lin = { min = 3.5, max = 20.0 }

[envelope]
design = ["bore", "rod"]
"""

LIMITS = {"resonance_margin": (0.0, None), "x_amplitude": (None, 2.5e-3), "p_upper_min": (-2e6, None), "f_d_lin": (3.5, 20.0)}
DESIGN = ["bore", "rod"]
OPERATING = ["H", "direction", "oil"]


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    return (_make_dataset(tmp_path_factory, "env_criteria", SPEC + CRITERIA),
            _make_dataset(tmp_path_factory, "env_bare", SPEC))


def envelope(ds, *extra) -> tuple[pd.DataFrame, dict]:
    proc = subprocess.run([str(hydrosweep_bin()), "envelope", str(ds.path), "--json", *extra],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    env = pd.read_parquet(ds.path / "envelope" / "envelope.parquet")
    return env.sort_values(DESIGN).reset_index(drop=True), json.loads(proc.stdout)


def runs(ds) -> pd.DataFrame:
    r = pd.read_parquet(ds.path / "runs")
    for c in ("direction", "oil", "status"):
        r[c] = r[c].astype(str)
    return r.sort_values("run_id").reset_index(drop=True)


def margin(col: str, x: pd.Series) -> pd.Series:
    lo, hi = LIMITS[col]
    m = pd.Series(np.inf, index=x.index)
    if lo is not None:
        m = np.minimum(m, x - lo)
    if hi is not None:
        m = np.minimum(m, hi - x)
    return m


def test_envelope_with_criteria_equals_a_pandas_group_by(datasets):
    ds, _ = datasets
    env, doc = envelope(ds)
    r = runs(ds)
    ok = r[r.status == "ok"]
    g = r.groupby(DESIGN)
    ref = pd.DataFrame({"n_conditions": g.size(), "n_failed": g["status"].apply(lambda s: int((s != "ok").sum()))}).reset_index()
    assert len(env) == len(ref) == 6
    assert env.n_conditions.tolist() == ref.n_conditions.tolist() == [16] * 6
    assert env.n_failed.tolist() == ref.n_failed.tolist()
    feasible = ref.n_failed == 0
    for col in LIMITS:
        # The worst run of each design: the least margin (idxmin keeps the first run_id on a tie).
        m = ok.assign(_m=margin(col, ok[col]))
        idx = m.groupby(DESIGN)["_m"].idxmin()
        worst = ok.loc[idx.values].sort_values(DESIGN).reset_index(drop=True)
        assert env[f"worst_{col}"].tolist() == worst[col].tolist(), col
        assert env[f"worst_{col}_run_id"].tolist() == worst.run_id.tolist(), col
        for k in OPERATING:
            assert env[f"worst_{col}_{k}"].astype(worst[k].dtype).tolist() == worst[k].tolist(), (col, k)
        assert env[f"margin_{col}"].tolist() == margin(col, worst[col]).tolist(), col
        passes = m.groupby(DESIGN)["_m"].min().reset_index(drop=True) >= 0
        assert env[f"pass_{col}"].tolist() == passes.tolist(), col
        feasible &= passes
    assert env.feasible.tolist() == feasible.tolist()
    cav = ok.groupby(DESIGN)["cavitation"].mean().reset_index(drop=True)
    assert np.allclose(env.cavitating_share, cav, rtol=0, atol=1e-15)
    # Both outcomes occur, so the comparison means something.
    assert 0 < env.feasible.sum() < len(env), env[DESIGN + ["feasible"]]
    assert [tuple(d.values()) for d in doc["feasible"]] == [tuple(x) for x in env.loc[env.feasible, DESIGN].values.tolist()]


def test_envelope_without_criteria_equals_a_pandas_group_by(datasets):
    _, ds = datasets
    env, doc = envelope(ds, "--design", "bore,rod")
    assert doc["criteria"] == [] and "binding" not in env.columns and "pass_x_amplitude" not in env.columns
    ok = runs(ds).query("status == 'ok'")
    g = ok.groupby(DESIGN)
    for col, agg, pick in (("x_amplitude", "max", "idxmax"), ("p_lower_min", "min", "idxmin"),
                           ("p_upper_min", "min", "idxmin"), ("resonance_margin", "min", "idxmin")):
        assert env[f"worst_{col}"].tolist() == g[col].agg(agg).tolist(), col
        assert env[f"worst_{col}_run_id"].tolist() == ok.loc[getattr(g[col], pick)().values, "run_id"].tolist(), col
    assert env.feasible.all()  # no criteria: only "no run failed"


def test_envelope_at_the_edge_of_a_criterion_is_inclusive(datasets, tmp_path):
    _, ds = datasets
    env, _ = envelope(ds, "--design", "bore,rod")
    w = float(env.loc[0, "worst_x_amplitude"])
    for limit, expect in ((w, True), (float(np.nextafter(w, -np.inf)), False)):
        spec = tmp_path / "edge.toml"
        spec.write_text(SPEC + f"\n[criteria]\nx_amplitude = {{ max = {limit!r} }}\n[envelope]\ndesign = [\"bore\", \"rod\"]\n")
        e, _ = envelope(ds, "--spec", str(spec))
        assert bool(e.loc[0, "feasible"]) is expect, (limit, w)
        assert e.loc[0, "margin_x_amplitude"] == limit - w


# --- the worked example's report, rendered by a real browser ---------------------------------

from pathlib import Path  # noqa: E402
import re  # noqa: E402

from conftest import REPO  # noqa: E402
from test_plot import browsers, chromium, images_of  # noqa: E402,F401

import report  # noqa: E402


@pytest.fixture(scope="module")
def worked_example(tmp_path_factory):
    """sweeps/hoist_envelope.toml (the README's worked example), run and enveloped as the README says."""
    ds = _make_dataset(tmp_path_factory, "hoist_envelope", (REPO / "sweeps" / "hoist_envelope.toml").read_text())
    proc = subprocess.run([str(hydrosweep_bin()), "envelope", str(ds.path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "feasible designs: 2 of 165" in proc.stdout, proc.stdout
    return ds


def test_feasibility_map_is_centred_on_zero(worked_example):
    st = plot_study(worked_example)
    env, info, stale = report.load_envelope(st)
    assert not stale
    fig = report.feasibility_figure(env, "rod", "bore", "p_back", [], info["units"])
    from matplotlib.collections import QuadMesh
    meshes = [c for ax in fig.axes if ax.get_label() != "<colorbar>" for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 3  # one panel per p_back
    for m in meshes:
        assert m.norm(0.0) == pytest.approx(0.5)  # a margin of 0 is the centre of the diverging map (white)
        assert m.norm(m.norm.vmin) == 0 and m.norm(m.norm.vmax) == 1
        assert m.norm.vmin < 0 < m.norm.vmax
        assert m.get_cmap().name == "RdBu"
    # The feasible designs are the blue cells: their margins map above the centre, every other below or on it.
    top = env.filter(report.pl.col("feasible"))["binding_margin"].to_numpy()
    assert (meshes[0].norm(top) > 0.5).all()


def plot_study(ds):
    import plot
    return plot.load_study(ds.path)


def test_report_of_the_worked_example_in_a_real_browser(chromium, worked_example, tmp_path):  # noqa: F811
    out = tmp_path / "report.html"
    report.main([str(worked_example.path), "--out", str(out), "--x", "rod", "--y", "bore", "--facet", "p_back"])
    page = out.read_text()
    (code, dom, err), = browsers(chromium, [["--dump-dom", out.resolve().as_uri()]])
    assert code == 0, err[-2000:]
    logs = [ln for ln in err.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not logs, logs
    # The verdict comes first, with the two feasible designs (mm and MPa as everywhere on the page).
    h2 = re.findall(r"<h2[^>]*>(.*?)</h2>", dom)
    assert h2[0] == "Verdict", h2
    verdict = dom.split('<h2 id="verdict">Verdict</h2>')[1].split("<h2")[0]
    assert "Feasible designs: 2 of 165" in verdict
    for d in ("bore = 340 mm, rod = 140 mm, p_back = 3 MPa", "bore = 350 mm, rod = 140 mm, p_back = 3 MPa"):
        assert d in verdict, d
    assert "Nearest misses" in verdict and "short by" in verdict
    assert "centred on 0" in verdict and "feasibility map" in verdict
    assert "below vacuum" in verdict and "air_fraction" in verdict
    assert len(images_of(verdict)) == 1
    # No empty section: every h2 is followed by text or a figure before the next one.
    for chunk in re.split(r"<h2\b", dom)[1:]:
        title = re.search(r">(.*?)</h2>", chunk).group(1)
        body = chunk.split("</h2>", 1)[1]
        text_left = re.sub(r"<[^>]+>", " ", body).strip()
        assert len(text_left) > 20 or "<img" in body, f"empty section {title!r}"
    assert len(images_of(dom)) == len(re.findall(r"<img\b", page)) >= 2


def test_report_refuses_a_map_key_that_is_not_a_design_key(worked_example, tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "analysis" / "report.py"), str(worked_example.path), "--out",
                           str(tmp_path / "r.html"), "--x", "H"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "not a design key" in proc.stderr and "bore, rod, p_back" in proc.stderr, proc.stderr
    assert not (tmp_path / "r.html").exists()
