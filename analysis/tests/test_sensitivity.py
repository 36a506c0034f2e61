"""`hydrosweep analyze` against SALib on the rows of OUR datasets, and the sensitivity plots.

Small studies are run into temporary directories with the binary (HYDROSWEEP_BIN), analysed,
and SALib recomputes the indices from the runs table (read with pyarrow, ordered by run_id):

- Sobol' (cylinder, 4 factors, N = 64, second order; Ishigami, N = 512): SALib's
  `sobol.analyze` point estimates S1, ST, S2 equal ours (indices.parquet) to 1e-10, on the
  base points without a NaN (SALib has no NaN handling, so its input is the complete blocks);
- Morris (cylinder, 6 factors, r = 10, p = 4): `morris.analyze` mu, mu_star, sigma equal.

Bootstrap intervals are not compared (another RNG); only their order of magnitude.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from conftest import ANALYSIS, hydrosweep_bin

SALib = pytest.importorskip("SALib")
from SALib.analyze import morris as morris_analyze  # noqa: E402
from SALib.analyze import sobol as sobol_analyze  # noqa: E402

TOL = 1e-10

SOBOL_SPEC = """\
name = "py-cylinder-sobol"

[base]
direction = "hoist"
t_end = 8.0

[sensitivity]
method = "sobol"
n = 64
second_order = true
seed = 5

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.25, 0.35] }
k_delta = { loguniform = [2e3, 4e4] }
bulk_modulus = { normal = [1.25e9, 5e7], truncate = [1.0e9, 1.5e9] }
"""

MORRIS_SPEC = """\
name = "py-cylinder-morris"

[base]
direction = "lower"
t_end = 8.0

[sensitivity]
method = "morris"
r = 10
levels = 4
seed = 3

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.25, 0.35] }
rod = { uniform = [0.15, 0.22] }
k_delta = { loguniform = [2e3, 4e4] }
k_l = { uniform = [0.5, 2.0] }
dead_length = { uniform = [0.02, 0.2] }
"""

LOCAL_SPEC = """\
name = "py-cylinder-local"

[base]
H = 5.0
direction = "hoist"
t_end = 8.0

[sensitivity]
method = "local"
factors = ["H", "bore", "rod", "bulk_modulus", "mass"]
"""

ISHIGAMI_SPEC = """\
name = "py-ishigami"
model = "ishigami"

[sensitivity]
method = "sobol"
n = 512
second_order = true
seed = 9

[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
"""


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _study(tmp_path_factory, name: str, spec: str, resamples: int = 20) -> Path:
    exe = str(hydrosweep_bin())
    root = tmp_path_factory.mktemp(name)
    (root / "spec.toml").write_text(spec)
    out = root / "ds"
    _run([exe, "run", str(root / "spec.toml"), "--out", str(out), "--quiet"])
    _run([exe, "analyze", str(out), "--resamples", str(resamples), "--json"])
    return out


@pytest.fixture(scope="module")
def sobol_ds(tmp_path_factory) -> Path:
    return _study(tmp_path_factory, "sa_sobol", SOBOL_SPEC)


@pytest.fixture(scope="module")
def morris_ds(tmp_path_factory) -> Path:
    return _study(tmp_path_factory, "sa_morris", MORRIS_SPEC)


@pytest.fixture(scope="module")
def local_ds(tmp_path_factory) -> Path:
    return _study(tmp_path_factory, "sa_local", LOCAL_SPEC)


@pytest.fixture(scope="module")
def ishigami_ds(tmp_path_factory) -> Path:
    return _study(tmp_path_factory, "sa_ishigami", ISHIGAMI_SPEC)


def runs_table(ds: Path):
    t = pq.read_table(ds / "runs").sort_by("run_id")
    assert t.column("run_id").to_pylist() == list(range(t.num_rows))
    return t


def indices(ds: Path):
    df = pq.read_table(ds / "sensitivity" / "indices.parquet").to_pandas()
    for c in ("output", "method", "index", "factor", "factor2"):
        df[c] = df[c].astype(object)
    return df


def factor_names(df) -> list[str]:
    return list(dict.fromkeys(df[df["index"].isin(["S1", "mu_star", "elasticity"])]["factor"]))


def output_values(t, name: str) -> np.ndarray:
    # An output uses every row where it is finite, whatever the run's status (a failed
    # transient keeps its linear columns; issue 20); nulls are NaN.
    return np.array([np.nan if v is None else v for v in t.column(name).to_pylist()], dtype=float)


def _check_sobol(ds: Path, second_order: bool) -> int:
    t = runs_table(ds)
    df = indices(ds)
    names = factor_names(df)
    d = len(names)
    step = 2 * d + 2 if second_order else d + 2
    matrices = t.column("sa_matrix").to_pylist()[:step]
    assert matrices[0] == "A" and matrices[-1] == "B"
    problem = {"num_vars": d, "names": names, "bounds": [[0.0, 1.0]] * d}
    checked = 0
    for output in dict.fromkeys(df["output"]):
        ours = df[df["output"] == output]
        y = output_values(t, output).reshape(-1, step)
        keep = np.all(np.isfinite(y), axis=1)
        assert int(ours["n_used"].iloc[0]) == keep.sum()
        yk = y[keep].ravel()
        if np.std(yk) == 0:
            # Constant output: we report 0 (SALib divides by a zero standard deviation).
            assert np.all(ours["value"] == 0), output
            continue
        si = sobol_analyze.analyze(problem, yk, calc_second_order=second_order, num_resamples=10,
                                   print_to_console=False, seed=1)
        for i, f in enumerate(names):
            for idx in ("S1", "ST"):
                v = ours[(ours["index"] == idx) & (ours["factor"] == f)]["value"].item()
                assert abs(v - si[idx][i]) < TOL, (output, idx, f, v, si[idx][i])
        if second_order:
            s2 = ours[ours["index"] == "S2"]
            assert len(s2) == d * (d - 1) // 2
            for _, r in s2.iterrows():
                i, j = names.index(r["factor"]), names.index(r["factor2"])
                assert abs(r["value"] - si["S2"][i, j]) < TOL, (output, r["factor"], r["factor2"])
        # Our intervals come from the replicates (Student t), SALib's from its bootstrap: the
        # same order of magnitude.
        conf = ours[ours["index"] == "ST"]["conf"].to_numpy(float)
        ratio = conf / np.maximum(si["ST_conf"], 1e-300)
        assert np.all(np.isfinite(conf)) and np.median(ratio) > 0.1 and np.median(ratio) < 10, (output, ratio)
        checked += 1
    return checked


def test_sobol_cylinder_equals_salib(sobol_ds):
    assert _check_sobol(sobol_ds, True) >= 10


def test_sobol_ishigami_equals_salib(ishigami_ds):
    assert _check_sobol(ishigami_ds, True) == 1


def test_convergence_table(sobol_ds):
    c = pq.read_table(sobol_ds / "sensitivity" / "convergence.parquet").to_pandas()
    for col in ("output", "index", "factor", "factor2"):
        c[col] = c[col].astype(object)
    assert sorted(set(c["n"])) == [8, 16, 32, 64]
    full = c[(c["n"] == 64) & (c["index"] == "ST")].set_index(["output", "factor"])["value"]
    ours = indices(sobol_ds)
    st = ours[ours["index"] == "ST"].set_index(["output", "factor"])["value"]
    assert np.allclose(full.sort_index().to_numpy(), st.sort_index().to_numpy(), rtol=0, atol=0)
    meta = pq.read_schema(sobol_ds / "sensitivity" / "convergence.parquet").metadata
    assert b"hydrosweep.spec_sha256" in meta and SOBOL_SPEC.encode() in meta[b"hydrosweep.spec_toml"]


def test_morris_cylinder_equals_salib(morris_ds):
    t = runs_table(morris_ds)
    df = indices(morris_ds)
    names = factor_names(df)
    d = len(names)
    x = np.column_stack([np.array(t.column(f).to_pylist(), dtype=float) for f in names])
    problem = {"num_vars": d, "names": names, "bounds": [[0.0, 1.0]] * d}
    checked = 0
    for output in dict.fromkeys(df["output"]):
        ours = df[df["output"] == output]
        y = output_values(t, output).reshape(-1, d + 1)
        keep = np.all(np.isfinite(y), axis=1)
        assert int(ours["n_used"].iloc[0]) == keep.sum()
        xk = x.reshape(-1, d + 1, d)[keep].reshape(-1, d)
        mi = morris_analyze.analyze(problem, xk, y[keep].ravel(), num_levels=4, num_resamples=10, seed=1)
        for i, f in enumerate(names):
            for idx in ("mu", "mu_star", "sigma"):
                v = ours[(ours["index"] == idx) & (ours["factor"] == f)]["value"].item()
                assert abs(v - mi[idx][i]) <= TOL * max(1.0, abs(mi[idx][i])), (output, idx, f, v, mi[idx][i])
        checked += 1
    assert checked >= 10


def _nontrivial_png(p: Path) -> None:
    import matplotlib.image as mpimg

    assert p.stat().st_size > 5000, p
    img = mpimg.imread(p)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    flat = img[..., :3].reshape(-1, 3)
    assert len(np.unique(flat, axis=0)) > 20, p  # not a blank canvas
    assert flat.std() > 0.05, p


def test_local_exact_and_differences(local_ds):
    df = indices(local_ds)
    el = df[df["index"] == "elasticity"].set_index(["output", "factor"])["value"]
    ex = df[df["index"] == "derivative"].set_index(["output", "factor"])["value"]
    assert set(ex.index.get_level_values(0)) == {"k_hyd", "f_n_lin", "f_d_lin", "zeta_lin"}
    for key, v in ex.items():
        assert abs(v - el[key]) < 1e-5 * (1 + abs(v)), (key, v, el[key])


def test_plots(sobol_ds, morris_ds, local_ds, tmp_path):
    out = tmp_path / "figs"
    cmd = [sys.executable, str(ANALYSIS / "sensitivity_plots.py")]
    _run(cmd + [str(sobol_ds), "--out", str(out), "--outputs", "x_stop,k_hyd"])
    _run(cmd + [str(morris_ds), "--out", str(out), "--outputs", "x_stop"])
    _run(cmd + [str(local_ds), "--out", str(out), "--outputs", "k_hyd"])
    expected = ["sobol_x_stop.png", "s2_x_stop.png", "convergence_x_stop.png", "sobol_k_hyd.png", "morris_x_stop.png",
                "local_k_hyd.png", "dist_x_stop.png", "dist_k_hyd.png"]
    for name in expected:
        _nontrivial_png(out / name)
    bad = subprocess.run(cmd + [str(sobol_ds), "--out", str(out), "--outputs", "nope"], capture_output=True, text=True)
    assert bad.returncode != 0 and "--outputs" in bad.stderr


def test_constant_outputs_are_not_plotted(sobol_ds, tmp_path):
    """eig3_re is constant (issue 20): listed in the metadata, not plotted, refused by name."""
    sys.path.insert(0, str(ANALYSIS))
    import sensitivity_plots

    idx = sobol_ds / "sensitivity" / "indices.parquet"
    const = sensitivity_plots.constant_outputs(idx)
    assert "eig3_re" in const and "k_hyd" not in const
    out = tmp_path / "figs"
    files = sensitivity_plots.make_plots(sobol_ds, out)
    names = {p.name for p in files}
    assert "sobol_k_hyd.png" in names and not any("eig3" in n for n in names), names
    cmd = [sys.executable, str(ANALYSIS / "sensitivity_plots.py")]
    bad = subprocess.run(cmd + [str(sobol_ds), "--out", str(out), "--outputs", "eig3_re"], capture_output=True, text=True)
    assert bad.returncode != 0 and "constant" in bad.stderr


ISHIGAMI_GROUPS_SPEC = ISHIGAMI_SPEC.replace("seed = 9\n", "seed = 9\ngroups = { x13 = [\"x1\", \"x3\"] }\n")


def test_sobol_groups_equal_salib(tmp_path_factory):
    """Factor groups (issue 20): the grouped design moves x1 and x3 together in AB/BA, and the
    per-group S1, ST, S2 equal SALib's `sobol.analyze` with `groups` on the same rows."""
    ds = _study(tmp_path_factory, "sa_groups", ISHIGAMI_GROUPS_SPEC)
    t = runs_table(ds)
    df = indices(ds)
    names = factor_names(df)
    assert names == ["x13", "x2"]
    step = 2 * 2 + 2
    mats = t.column("sa_matrix").to_pylist()[:step]
    facs = t.column("sa_factor").to_pylist()[:step]
    assert mats == ["A", "AB", "AB", "BA", "BA", "B"] and facs[1:3] == ["x13", "x2"]
    x = np.column_stack([np.array(t.column(c).to_pylist(), dtype=float) for c in ("x1", "x2", "x3")])
    a, b, ab13 = x[0], x[step - 1], x[1]
    assert ab13[0] == b[0] and ab13[2] == b[2] and ab13[1] == a[1]
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3, "groups": ["x13", "x2", "x13"]}
    y = output_values(t, "y")
    si = sobol_analyze.analyze(problem, y, calc_second_order=True, num_resamples=10, print_to_console=False, seed=1)
    for k, g in enumerate(names):
        for idx in ("S1", "ST"):
            v = df[(df["index"] == idx) & (df["factor"] == g)]["value"].item()
            assert abs(v - si[idx][k]) < TOL, (idx, g, v, si[idx][k])
    s2 = df[df["index"] == "S2"]["value"].item()
    assert abs(s2 - si["S2"][0, 1]) < TOL
    # And the analytic group index: S1 of {x1, x3} = 1 - S1(x2) = 0.5576 within the interval.
    r = df[(df["index"] == "S1") & (df["factor"] == "x13")]
    assert abs(r["value"].item() - 0.5576) <= r["conf"].item() + 1e-3


def test_distribution_equals_numpy_on_the_sample_rows(sobol_ds):
    """distribution.parquet's point estimates are numpy's on the A rows the plot draws: mean,
    sd (ddof = 1), every quantile (type 7, numpy's default), min, max; n_used = the finite rows."""
    sys.path.insert(0, str(ANALYSIS))
    import sensitivity_plots

    dist = pq.read_table(sobol_ds / "sensitivity" / "distribution.parquet").to_pandas()
    checked = 0
    for output in ("k_hyd", "x_stop", "f_d_lin"):
        y = sensitivity_plots.sample_values(sobol_ds, output)
        d = dist[dist["output"].astype(str) == output].set_index("statistic")
        assert int(d.loc["mean", "n_used"]) == len(y) > 0, output
        want = {"mean": y.mean(), "sd": y.std(ddof=1), "min": y.min(), "max": y.max()}
        for q in (1, 5, 25, 50, 75, 95, 99):
            want[f"q{q:02d}"] = np.quantile(y, q / 100.0)
        for stat, v in want.items():
            got = float(d.loc[stat, "value"])
            assert abs(got - v) <= 1e-12 * max(1.0, abs(v)), (output, stat, got, v)
            if stat in ("mean", "sd", "q25", "q50", "q75"):
                lo, hi = float(d.loc[stat, "conf_low"]), float(d.loc[stat, "conf_high"])
                assert lo <= got <= hi, (output, stat, lo, got, hi)
        checked += 1
    assert checked == 3
