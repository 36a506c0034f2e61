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
    # The accuracy audit's line (issue 29): the worked example's dataset audits 8 runs or more.
    line = re.search(r"Accuracy audit</td><td>(.*?)</td>", dom)
    assert line and "runs re-run at reference settings" in line.group(1) and "within every bound" in line.group(1), line


def test_report_refuses_a_map_key_that_is_not_a_design_key(worked_example, tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "analysis" / "report.py"), str(worked_example.path), "--out",
                           str(tmp_path / "r.html"), "--x", "H"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "not a design key" in proc.stderr and "bore, rod, p_back" in proc.stderr, proc.stderr
    assert not (tmp_path / "r.html").exists()


# --- issue 21's report and plot bullets, and plot.py's rough edges ----------------------------

import plot  # noqa: E402
from matplotlib.collections import PatchCollection, QuadMesh  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402


def plot_cli(args, capsys) -> tuple[int, str, str]:
    try:
        plot.run_cli(plot.main, [str(a) for a in args])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    out = capsys.readouterr()
    return code, out.out, out.err


def panels(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.get_visible() and ax.collections]


def colorbar_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]


def test_where_in_display_units_names_the_unit_and_the_nearest_values(worked_example, capsys):
    # The axes show rod in mm; --where takes the stored unit (m): 200 is 200 mm typed for 0.2 m.
    code, _, err = plot_cli(["map", worked_example.path, "--x", "rod", "--y", "bore", "--color", "f_d_lin",
                             "--facet", "p_back", "--agg", "min", "--where", "rod == 200"], capsys)
    assert code == 2, err
    assert "stored unit (m; the axes show mm)" in err, err
    assert "0.2 m (200 mm)" in err and "0.18 m (180 mm)" in err, err
    assert "did you mean `rod == 0.2` (200 mm = 0.2 m)?" in err, err
    # A value between grid values: the unit and the two neighbours, no "did you mean" (nothing matches in mm either).
    code, _, err = plot_cli(["map", worked_example.path, "--x", "rod", "--y", "bore", "--color", "f_d_lin",
                             "--facet", "p_back", "--agg", "min", "--where", "bore == 0.305"], capsys)
    assert code == 2 and "0.3 m (300 mm)" in err and "0.31 m (310 mm)" in err and "did you mean" not in err, err
    # The value itself selects (the filter is not broken by the check).
    code, out, err = plot_cli(["map", worked_example.path, "--x", "H", "--y", "bore", "--color", "f_d_lin",
                               "--facet", "p_back,direction", "--where", "rod == 0.2",
                               "--out", worked_example.path / "m.png"], capsys)
    assert code == 0, err


def test_extension_keys_are_listed_as_inputs(worked_example, capsys):
    code, _, err = plot_cli(["map", worked_example.path, "--x", "rod", "--y", "bore", "--color", "no_such"], capsys)
    assert code == 2
    inputs, outputs = err.split("its inputs:")[1].split("; outputs:")
    for k in plot.EXTENSION_KEYS:
        assert k in inputs.split(", ") or f" {k}," in inputs, k
        assert f" {k}," not in f" {outputs.strip()},", k
    assert "x_amplitude" in outputs and "x_amplitude" not in inputs


def test_every_plot_option_has_a_description():
    ap = plot.parser()
    sub = next(a for a in ap._actions if isinstance(a, plot.argparse._SubParsersAction))
    assert set(sub.choices) == {"timeseries", "map", "scatter"}
    for name, p in sub.choices.items():
        for act in p._actions:
            if act.dest == "help":
                continue
            assert act.help and len(act.help) > 10, (name, act.dest)
    # and in the text `--help` prints
    text = sub.choices["map"].format_help()
    assert "dataset directory" in text and "output (or true/false flag) shown as colour" in text


def test_a_flag_aggregated_by_max_is_not_labelled_a_share(worked_example):
    st = plot_study(worked_example)
    for agg, want, not_want in (("max", "resonant in any run of the cell", "share"),
                                ("min", "resonant in every run of the cell", "share"),
                                ("mean", "share of the cell's runs with resonant", "any run")):
        fig = plot.map_figure(st, "rod", "bore", "resonant", ["p_back"], None, agg)
        lab = colorbar_axes(fig)[0].get_ylabel()
        assert want in lab and not_want not in lab, (agg, lab)
        # max over a cell is 1 exactly when some run of the cell is resonant
        mesh = next(c for c in panels(fig)[0].collections if isinstance(c, QuadMesh))
        a = np.asarray(mesh.get_array())
        assert set(np.unique(a[~np.ma.getmaskarray(a)])) <= ({0.0, 1.0} if agg != "mean" else set(np.unique(a)))
        plot.plt.close(fig)


def test_margin_maps_are_centred_on_zero_and_frequency_maps_show_the_band(worked_example):
    st = plot_study(worked_example)
    assert st.bands == [(3.0, 4.5)]
    fig = plot.map_figure(st, "rod", "bore", "resonance_margin", ["p_back"], None, "min")
    meshes = [c for ax in panels(fig) for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 3
    assert [ax.get_title() for ax in panels(fig)] == ["p_back = 1 MPa", "p_back = 2 MPa", "p_back = 3 MPa"]  # units as the axes
    for m in meshes:
        assert isinstance(m.norm, TwoSlopeNorm) and m.norm.vcenter == 0 and m.norm(0.0) == pytest.approx(0.5)
        assert m.get_cmap().name == "RdBu" and m.norm.vmin < 0 < m.norm.vmax
    plot.plt.close(fig)
    # f_d_lin: the band edges as contours on every panel, and the band shaded on the colour bar.
    fig = plot.map_figure(st, "rod", "bore", "f_d_lin", ["p_back"], None, "min")
    from matplotlib.contour import ContourSet
    levels = [tuple(c.levels) for c in fig.findobj(ContourSet)]
    assert len(levels) == 3 and all(lv == (3.0, 4.5) for lv in levels), levels
    cb = colorbar_axes(fig)[0]
    spans = [p for p in cb.patches if p.get_hatch() == ".."]
    assert len(spans) == 1
    lo, hi = cb.transData.inverted().transform(spans[0].get_window_extent())[:, 1]
    assert lo == pytest.approx(3.0, abs=1e-6) and hi == pytest.approx(4.5, abs=1e-6)
    assert "resonance band 3–4.5 Hz" in " ".join(t.get_text() for t in fig.legends[0].get_texts())
    plot.plt.close(fig)
    # A scatter of a frequency: the band as a shaded span of the frequency axis.
    fig = plot.scatter_figure(st, "H", "f_d_lin", where=["p_back == 3e6"])
    ax = fig.axes[0]
    bands = [p for p in ax.patches if p.get_label() == "resonance band"]
    assert len(bands) == 1
    lo, hi = ax.transData.inverted().transform(bands[0].get_window_extent())[:, 1]
    assert lo == pytest.approx(3.0, abs=1e-6) and hi == pytest.approx(4.5, abs=1e-6)
    plot.plt.close(fig)


def _render(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def test_the_cavitation_hatch_is_light_and_optional(worked_example):
    st = plot_study(worked_example)
    # p_back = 1 MPa: every design cavitates at H = 9.8 m, so every cell of the map is hatched.
    args = (st, "rod", "bore", "resonance_margin", [], ["p_back == 1e6"], "min")
    fig = plot.map_figure(*args)
    hatches = [c for c in panels(fig)[0].collections if isinstance(c, PatchCollection)]
    assert len(hatches) == 1 and len(hatches[0].get_paths()) == 55
    assert hatches[0].get_hatch() == "//" and hatches[0].get_edgecolor()[0][3] <= 0.5
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "55 of 55" in legend
    with_hatch = _render(fig)
    fig2 = plot.map_figure(*args, hatch=False)
    assert not [c for c in panels(fig2)[0].collections if isinstance(c, PatchCollection)]
    assert "55 of 55 (not hatched)" in " ".join(t.get_text() for t in fig2.legends[0].get_texts())
    without = _render(fig2)
    # Inside the panel, most pixels keep the cell's colour: the hatch covers a small share.
    ax = panels(fig)[0]
    (x0, y0), (x1, y1) = ax.get_window_extent().get_points()
    h = with_hatch.shape[0]
    box = (slice(int(h - y1) + 3, int(h - y0) - 3), slice(int(x0) + 3, int(x1) - 3))
    changed = np.abs(with_hatch[box] - without[box]).sum(axis=2) > 30
    assert changed.mean() < 0.2, changed.mean()
    assert changed.mean() > 0.01  # but it is there
    plot.plt.close(fig)
    plot.plt.close(fig2)


def test_report_lists_designs_by_least_resonance_margin_and_bins_the_cavitation_breakdown(worked_example):
    st = plot_study(worked_example)
    page = report.build(worked_example.path)
    sec = page.split("Least resonance margin (designs)</h3>")[1].split("<h3")[0].split("<h2")[0]
    rows = re.findall(r"<tr><td>(.*?)</td>", sec)
    assert len(rows) == 8
    # The reference: a pandas group-by over the design keys, the least margin first.
    r = pd.read_parquet(worked_example.path / "runs")
    g = r[r.status.astype(str) == "ok"].groupby(["bore", "rod", "p_back"])["resonance_margin"].min().sort_values(kind="stable")
    for (bore, rod, pb), row in zip(g.index[:8], rows):
        assert row == f"bore = {bore * 1e3:.4g} mm, rod = {rod * 1e3:.4g} mm, p_back = {pb * 1e-6:.4g} MPa", row
    # each design appears once (designs, not runs)
    assert len(set(rows)) == 8
    # The cavitation breakdown covers every varying input; H (17 values) and bore (11) are binned.
    cav = page.split('<h2 id="cavitation">Cavitation</h2>')[1].split("<h2")[0]
    for k in ("bore in [", "rod = ", "H in [", "direction = ", "p_back = "):
        assert k in cav, k
    assert "Binned (6 equal-width bins" in cav
    h = r["H"].to_numpy()
    edges_ = np.linspace(h.min(), h.max(), 7)
    top = (h >= edges_[5])
    n_top = re.search(r"H in \[8\.2 m, 9\.8 m\]</td><td class=\"n\">([\d,]+)</td><td class=\"n\">([\d,]+)</td>", cav)
    assert n_top, cav
    assert int(n_top.group(1).replace(",", "")) == int(top.sum())
    assert int(n_top.group(2).replace(",", "")) == int(r.loc[top, "cavitation"].sum())
    # Design maps over the envelope's design keys by default (rod x bore per p_back), any axes on request.
    maps = page.split('<h2 id="maps">Design maps</h2>')[1].split("<h2")[0]
    assert "over rod × bore, faceted by p_back; max over H, direction" in maps
    assert "resonance_margin</code> over rod × bore" in maps and "centred on 0" in maps
    assert "Black contours: the resonance band edges (3–4.5 Hz)" in maps
    page2 = report.build(worked_example.path, map_x="H", map_y="p_back", map_facet=["direction"], hatch=False)
    maps = page2.split('<h2 id="maps">Design maps</h2>')[1].split("<h2")[0]
    assert "over H × p_back, faceted by direction; max over bore, rod" in maps and "not hatched" in maps
    with pytest.raises(plot.UsageError, match="not a varying input"):
        report.build(worked_example.path, map_x="mass", map_y="bore")


SA_SPEC = """\
# the sensitivity report of issue 21: criteria give exceedance probabilities
name = "sa-report"

[base]
direction = "hoist"

[sensitivity]
method = "sobol"
n = 32

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.26, 0.34] }

[criteria]
x_amplitude = { max = 2e-3 }
"""


@pytest.fixture(scope="module")
def sa_report(tmp_path_factory):
    ds = _make_dataset(tmp_path_factory, "sa_report", SA_SPEC)
    proc = subprocess.run([str(hydrosweep_bin()), "analyze", str(ds.path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (ds.path / "sensitivity" / "distribution.parquet").is_file()
    return ds


def test_sensitivity_report_leaves_out_constant_outputs_and_shows_the_chosen_ones(sa_report):
    st = plot_study(sa_report)
    idx = pd.read_parquet(sa_report.path / "sensitivity" / "indices.parquet")
    outputs = list(dict.fromkeys(idx.output.astype(str)))
    ok = st.ok().to_pandas()
    const = [o for o in outputs if o in ok.columns and ok[o].replace([np.inf, -np.inf], np.nan).dropna().nunique() <= 1]
    assert const, "the study has constant outputs (e.g. mass-independent areas are not varied): the test means something"
    page = report.build(sa_report.path)
    sa = page.split('<h2 id="sa">')[1].split("<h2")[0]
    shown = re.findall(r"<h3>(\w+)</h3>", sa)
    assert shown == [o for o in ("x_amplitude", "f_d_lin", "p_upper_min", "p_lower_min") if o in outputs and o not in const]
    for c in const:
        assert f"<h3>{c}</h3>" not in sa
    assert "Left out, constant over the runs" in sa and "choose with <code>--outputs</code>" in sa
    # The distribution and the criterion's exceedance probability, equal to the file's values.
    dist = pd.read_parquet(sa_report.path / "sensitivity" / "distribution.parquet")
    pe = dist[(dist.output == "x_amplitude") & (dist.statistic == "p_exceed")].iloc[0]
    assert "Exceedance probabilities" in sa and f"{100 * pe.value:.3g} %" in sa
    assert f"P[x_amplitude &gt; {plot.fmt(2e-3, 'x_amplitude', st.units)}]" in sa
    # --outputs chooses; an unknown name is a usage error.
    page = report.build(sa_report.path, outputs=["f_d_lin"])
    assert re.findall(r"<h3>(\w+)</h3>", page.split('<h2 id="sa">')[1].split("<h2")[0]) == ["f_d_lin"]
    with pytest.raises(plot.UsageError, match="not an output"):
        report.build(sa_report.path, outputs=["no_such"])


def test_summary_names_the_designs_below_vacuum_and_points_to_air_in_oil(worked_example):
    page = report.build(worked_example.path)
    finds = page.split('<ul class="findings">')[1].split("</ul>")[0]
    item = next(li for li in re.findall(r"<li>(.*?)</li>", finds) if "below −1 atm" in li)
    r = pd.read_parquet(worked_example.path / "runs")
    pmin = np.minimum(r.p_lower_min, r.p_upper_min)
    designs = r[pmin < -101325.0].groupby(["bore", "rod", "p_back"]).size()
    assert f"<b>{int((pmin < -101325.0).sum()):,}</b> of 5,610" in item and f"in {len(designs):,} design(s)" in item, item
    assert "air_fraction" in item and "Model extensions" in item
