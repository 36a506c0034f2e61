"""analysis/plot.py and analysis/report.py on three kinds of study: a grid (conftest's H x bore x
direction x oil design, with time series), a Sobol' sensitivity design (sa_* provenance columns) and
the paper sweep (sweeps/paper.toml itself, with 1 ms time series). The report is rendered by a real
headless Chromium (analysis/tests/ensure_chromium.sh installs Debian's `chromium` when missing).

    HYDROSWEEP_BIN=target/release/hydrosweep .venv/bin/python -m pytest analysis/tests/test_plot.py -q
"""

from __future__ import annotations

import base64
import io
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import ANALYSIS, REPO, Dataset, _make_dataset

sys.path.insert(0, str(ANALYSIS))
import plot  # noqa: E402
import report  # noqa: E402
from sa_indices import write_indices  # noqa: E402

SOBOL_SPEC = """\
# test_plot: a small Sobol' design over H and bore, hoisting
name = "plot-sobol"
description = "Sobol' indices of H and bore while hoisting"

[base]
direction = "hoist"

[sensitivity]
method = "sobol"
n = 16

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.26, 0.34] }
"""


@pytest.fixture(scope="session")
def sobol_dataset(tmp_path_factory) -> Dataset:
    ds = _make_dataset(tmp_path_factory, "sobol", SOBOL_SPEC)
    write_indices(ds.path, ["x_amplitude", "f_d_lin", "p_upper_min"], ["H", "bore"])
    return ds


@pytest.fixture(scope="session")
def paper_sweep(tmp_path_factory) -> Dataset:
    """sweeps/paper.toml, unchanged: 18 runs with 1 ms time series."""
    return _make_dataset(tmp_path_factory, "paper_sweep", (REPO / "sweeps/paper.toml").read_text())


def n_colours(im: np.ndarray) -> int:
    """Distinct RGB colours of an image (packed into one integer each: fast)."""
    a = im.reshape(-1, 3).astype(np.uint32)
    return int(np.unique((a[:, 0] << 16) | (a[:, 1] << 8) | a[:, 2]).size)


def check_png(path: Path, min_bytes: int = 20_000) -> np.ndarray:
    assert path.is_file(), path
    assert path.stat().st_size > min_bytes, (path, path.stat().st_size)
    im = np.asarray(Image.open(path).convert("RGB"))
    assert im.shape[0] > 300 and im.shape[1] > 300, im.shape
    colours = n_colours(im)
    assert colours > 50, f"{path}: only {colours} colours"
    return im


def cli(args: list[str], capsys) -> tuple[int, str, str]:
    """plot.py in-process (fast), as its command line: (exit code, stdout, stderr)."""
    try:
        plot.run_cli(plot.main, [str(a) for a in args])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    out = capsys.readouterr()
    return code, out.out, out.err


# --- plot.py on each kind of study ------------------------------------------------------------

def test_timeseries_grid_and_paper(design_dataset, paper_sweep, tmp_path, capsys):
    for ds, runs in ((design_dataset, "0,1"), (paper_sweep, "0,1,2")):
        out = tmp_path / f"ts_{ds.path.parent.name}.png"
        code, _, err = cli(["timeseries", ds.path, "--runs", runs, "--out", out], capsys)
        assert code == 0, err
        check_png(out)


def test_timeseries_envelope_and_zoom_are_readable(paper_sweep):
    """H = 0 hoist (14.5 Hz over 15 s): the whole record is an envelope, the zoom a few periods."""
    study = plot.load_study(paper_sweep.path)
    fig = plot.timeseries_figure(study, [0, 1, 2])
    ax_x, ax_dx = fig.axes[0], fig.axes[1]
    assert "envelope" in ax_x.get_title()
    lo, hi = ax_dx.get_xlim()
    assert hi - lo < 1.5, (lo, hi)  # about ten periods of 14.5 Hz, not 3 s of solid colour
    t = np.linspace(0, 15, 15001)
    tc, emin, emax = plot.envelope(t, np.sin(2 * np.pi * 14.5 * t), 0.1)
    assert emin.max() < -0.95 and emax.min() > 0.95  # every bin holds a full swing
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_timeseries_refusals(sobol_dataset, design_dataset, tmp_path, capsys):
    code, _, err = cli(["timeseries", sobol_dataset.path, "--runs", "0"], capsys)
    assert code == 2 and "timeseries = true" in err
    code, _, err = cli(["timeseries", design_dataset.path, "--runs", "99999"], capsys)
    assert code == 2 and "run 99999 is not in" in err


def test_map_grid_faceted(design_dataset, tmp_path, capsys):
    out = tmp_path / "map.png"
    code, _, err = cli(["map", design_dataset.path, "--x", "H", "--y", "bore", "--color", "x_amplitude",
                        "--facet", "direction,oil", "--out", out], capsys)
    assert code == 0, err
    check_png(out)


def test_map_refuses_to_average(design_dataset, tmp_path, capsys):
    """direction varies inside an (H, bore, oil) cell: exit 2 naming it, unless faceted/filtered/aggregated."""
    base = ["map", design_dataset.path, "--x", "H", "--y", "bore", "--color", "x_amplitude", "--facet", "oil"]
    code, _, err = cli(base + ["--out", tmp_path / "a.png"], capsys)
    assert code == 2, err
    assert "direction" in err and "averaged" in err and "--agg" in err and "--where" in err
    assert not (tmp_path / "a.png").exists()
    for extra in (["--where", "direction == hoist"], ["--agg", "max"]):
        code, _, err = cli(base + extra + ["--out", tmp_path / "b.png"], capsys)
        assert code == 0, (extra, err)
    code, _, err = cli(base[:-2] + ["--out", tmp_path / "c.png"], capsys)  # neither oil nor direction faceted
    assert code == 2 and "direction" in err and "oil" in err


def test_unknown_columns_exit_2_with_suggestions(design_dataset, capsys):
    cases = [
        (["map", "--x", "H", "--y", "bores", "--color", "x_amplitude"], "bore"),
        (["map", "--x", "H", "--y", "bore", "--color", "x_amplitud", "--facet", "direction,oil"], "x_amplitude"),
        (["scatter", "--x", "Hh", "--y", "f_d_lin"], "H"),
        (["map", "--x", "H", "--y", "bore", "--color", "f_d_lin", "--facet", "directon,oil"], "direction"),
        (["scatter", "--x", "H", "--y", "f_d_lin", "--where", "rodd == 0.2"], "rod"),
    ]
    for args, near in cases:
        code, _, err = cli([args[0], design_dataset.path, *args[1:]], capsys)
        assert code == 2, (args, err)
        assert "is not a column" in err and f"`{near}`" in err, (args, err)


def test_unknown_column_exit_code_from_a_real_process(design_dataset):
    proc = subprocess.run([sys.executable, str(ANALYSIS / "plot.py"), "scatter", str(design_dataset.path),
                           "--x", "H", "--y", "amplitude"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "`x_amplitude`" in proc.stderr


def test_sensitivity_dataset_plots(sobol_dataset, tmp_path, capsys):
    study = plot.load_study(sobol_dataset.path)
    assert study.design_keys == ["bore", "H"] or sorted(study.design_keys) == ["H", "bore"]
    assert not any(c.startswith("sa_") for c in study.inputs + study.outputs)
    out = tmp_path / "map.png"
    code, _, err = cli(["map", sobol_dataset.path, "--x", "H", "--y", "bore", "--color", "x_amplitude", "--out", out], capsys)
    assert code == 0, err
    check_png(out)
    out = tmp_path / "scatter.png"
    code, _, err = cli(["scatter", sobol_dataset.path, "--x", "H", "--y", "p_upper_min", "--color", "bore",
                        "--out", out], capsys)
    assert code == 0, err
    check_png(out)


def test_scatter_grid_and_paper(design_dataset, paper_sweep, tmp_path, capsys):
    for ds, extra in ((design_dataset, ["--facet", "direction", "--where", "oil == 'ISO VG32'"]),
                      (paper_sweep, ["--color", "oil"])):
        out = tmp_path / f"sc_{ds.path.parent.name}.png"
        code, _, err = cli(["scatter", ds.path, "--x", "H", "--y", "x_amplitude", *extra, "--out", out], capsys)
        assert code == 0, err
        check_png(out)


def test_engineering_units_come_from_the_metadata(design_dataset):
    study = plot.load_study(design_dataset.path)
    assert study.units["x_amplitude"] == "m" and plot.label("x_amplitude", study.units) == "x_amplitude [mm]"
    assert plot.label("p_upper_min", study.units) == "p_upper_min [MPa]"
    assert plot.label("f_d_lin", study.units) == "f_d_lin [Hz]"
    assert plot.fmt(0.00123, "x_amplitude", study.units) == "1.23 mm"
    assert plot.label("x_amplitude", {"x_amplitude": "mm"}) == "x_amplitude [mm]"  # no double conversion


def test_where_parser(design_dataset):
    study = plot.load_study(design_dataset.path)
    n = lambda w: plot.apply_where(study, study.runs, [w]).height  # noqa: E731
    assert n("bore == 0.3") == 42
    assert n("bore in [0.25, 0.35] and direction == lower") == 42
    assert n("H >= 5 and oil != 'ISO VG32'") == n("H >= 5") * 2 // 3
    with pytest.raises(plot.UsageError, match="no value"):
        n("oil == 'HLP 46'")
    # A value no run has: the stored unit and the nearest values (issue 21).
    with pytest.raises(plot.UsageError, match=r"no run has bore = 0.31; --where numbers are in the stored unit \(m; the axes show mm\)"):
        n("bore == 0.31")
    # Values that exist, in a combination that selects nothing.
    with pytest.raises(plot.UsageError, match="selects no run"):
        n("bore == 0.3 and bore == 0.35")


# --- the paper-figure and design-map wrappers -------------------------------------------------

def run_script(name: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ANALYSIS / name), *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def test_paper_figures_on_any_study(design_dataset, tmp_path):
    """The grid varies bore too: not the paper's figures, one per (direction, H) instead."""
    proc = run_script("paper_figures.py", design_dataset.path, "--out", tmp_path, "--max-figures", "1")
    assert proc.returncode == 0, proc.stderr
    assert "varies bore" in proc.stderr and "--max-figures" in proc.stderr
    figs = sorted(tmp_path.glob("*.png"))
    assert [p.name for p in figs] == ["timeseries_hoist_H0.5.png"], figs
    check_png(figs[0])


def test_design_maps_refuse_a_study_that_is_not_h_by_bore(paper_sweep, tmp_path):
    proc = run_script("design_maps.py", paper_sweep.path, "--out", tmp_path)
    assert proc.returncode == 2
    assert "does not vary bore" in proc.stderr and "plot.py map" in proc.stderr
    assert not list(tmp_path.glob("*.png"))


# --- the report, rendered by a real browser ---------------------------------------------------

@pytest.fixture(scope="session")
def chromium() -> str:
    proc = subprocess.run(["bash", str(Path(__file__).with_name("ensure_chromium.sh"))], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, f"no headless Chromium: {proc.stderr[-2000:]}"
    return proc.stdout.strip().splitlines()[-1]


BROWSER_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                 "--enable-logging=stderr", "--v=0")


def browsers(exe: str, jobs: list[list[str]], timeout: int = 120) -> list[tuple[int, str, str]]:
    """Run several headless Chromium invocations at once (each with its own profile)."""
    with tempfile.TemporaryDirectory() as root:
        procs = []
        for i, args in enumerate(jobs):
            procs.append(subprocess.Popen([exe, *BROWSER_FLAGS, f"--user-data-dir={root}/p{i}", *args],
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        out = []
        for p in procs:
            o, e = p.communicate(timeout=timeout)
            out.append((p.returncode, o, e))
        return out


def images_of(html: str) -> list[np.ndarray]:
    srcs = re.findall(r'<img\b[^>]*\bsrc="([^"]*)"', html)
    out = []
    for s in srcs:
        assert s.startswith("data:image/png;base64,"), s[:60]
        im = np.asarray(Image.open(io.BytesIO(base64.b64decode(s.split(",", 1)[1], validate=True))).convert("RGB"))
        assert im.shape[0] > 100 and im.shape[1] > 100
        assert n_colours(im) > 20, "a blank figure"
        out.append(im)
    return out


@pytest.fixture(scope="session")
def reports(design_dataset, sobol_dataset, paper_sweep, tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("reports")
    out = {}
    for name, ds in (("grid", design_dataset), ("sobol", sobol_dataset), ("paper", paper_sweep)):
        p = d / f"{name}.html"
        try:
            report.main([str(ds.path), "--out", str(p)])
        except SystemExit as e:  # pragma: no cover - a failure shows the message
            pytest.fail(f"report.py {ds.path} exited {e.code}")
        out[name] = p
    return out


def test_report_content(reports, sobol_dataset):
    for name, p in reports.items():
        html = p.read_text()
        assert html.startswith("<!DOCTYPE html>") and "</html>" in html
        assert "http://" not in html and "https://" not in html, "the page must be self-contained"
        assert "<script" not in html
        for section in ("Summary", "Worst designs", "Cavitation", "Design maps", "Output ranges", "Provenance"):
            assert section in html, (name, section)
        assert "matches the text" in html  # the spec's sha256 checked against its text
        assert "x_amplitude" in html and "mm" in html and "MPa" in html
        assert len(images_of(html)) >= 1, name
    sobol = reports["sobol"].read_text()
    assert "Sensitivity ranking" in sobol and "ST" in sobol and "sa_sample" not in sobol.split("spec text")[0]
    assert "Time series of the worst runs" in reports["paper"].read_text()
    assert "resonance_margin" not in reports["grid"].read_text().split("<pre>")[0]  # absent column: no section


def test_report_handles_resonance_columns_and_refuses_non_datasets(design_dataset, tmp_path):
    import polars as pl
    ds = tmp_path / "ds"
    (ds / "runs").mkdir(parents=True)
    src = sorted((design_dataset.path / "runs").glob("part-*.parquet"))
    import pyarrow as pa
    import pyarrow.compute  # noqa: F401
    import pyarrow.parquet as pq
    t = pa.concat_tables([pq.read_table(f) for f in src])
    t = t.filter(pa.compute.equal(t["oil"].cast(pa.string()), "ISO VG32"))  # fewer panels: faster
    f_res = 4.0
    margin = pa.array(np.abs(t["f_d_lin"].to_numpy() - f_res) / f_res)
    t = t.append_column(pa.field("resonance_margin", pa.float64(), metadata={"unit": "-"}), margin)
    t = t.append_column(pa.field("resonant", pa.bool_(), metadata={"unit": "-"}), pa.array(margin.to_numpy() < 0.05))
    pq.write_table(t, ds / "runs/part-000000000.parquet")
    page = report.build(ds)
    assert "Least resonance margin" in page and "resonant" in page
    low = pl.read_parquet(ds / "runs/part-000000000.parquet").sort("resonance_margin")["run_id"][0]
    assert f"<td class=\"n\">{low}</td>" in page.split("Least resonance margin")[1]
    proc = run_script("report.py", tmp_path / "nothing", "--out", tmp_path / "r.html")
    assert proc.returncode == 2 and "error:" in proc.stderr


def test_report_in_a_real_browser(chromium, reports, tmp_path):
    """Chromium loads every page without console errors, its DOM keeps every image, and the
    screenshot of the sensitivity report is a real page (not blank)."""
    shot = tmp_path / "report.png"
    names = list(reports)
    jobs = [["--dump-dom", reports[n].resolve().as_uri()] for n in names]
    jobs.append([f"--screenshot={shot}", "--window-size=1280,2400", reports["sobol"].resolve().as_uri()])
    results = browsers(chromium, jobs)
    for name, (code, dom, err) in zip(names, results):
        assert code == 0, err[-2000:]
        assert "</html>" in dom or "</body>" in dom
        logs = [ln for ln in err.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
        assert not logs, logs
        n_src = len(re.findall(r"<img\b", reports[name].read_text()))
        assert len(images_of(dom)) == n_src >= 1, name
    code, _, err = results[-1]
    assert code == 0, err[-2000:]
    im = check_png(shot, min_bytes=50_000)
    assert im.shape[:2] == (2400, 1280)
    # Text and figures all over the page, not one colour: several bands each hold many colours.
    for band in range(0, 2400, 600):
        assert n_colours(im[band:band + 600]) > 30, band
