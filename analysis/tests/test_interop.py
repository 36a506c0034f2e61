"""Interop tests: the Parquet datasets `hydrosweep run` writes, read by Polars, pandas, DuckDB and
pyarrow, checked against the contract (analysis/tests/contract.py), against physics the Python
side can recompute on its own, and fed to the two figure scripts.

    HYDROSWEEP_BIN=target/release/hydrosweep .venv/bin/python -m pytest analysis/tests -q
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from conftest import ANALYSIS, REPO, Dataset, hydrosweep_bin
from contract import FILE_METADATA_KEYS, OILS, PAPER_CASES, RUN_COLUMNS, TIMESERIES_COLUMNS

TABLE2 = {  # MODEL.md Table 2: density kg/m^3, viscosity cSt, bulk modulus Pa
    "ISO VG32": (844.4, 15.9869, 1266530000.0),
    "Skydrol LD-4": (961.873, 7.12831, 1242850000.0),
    "Skydrol 500B-4": (1016.6, 6.95191, 1331860000.0),
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PAPER_FIGURES = ["fig05_hoist_H0.png", "fig06_hoist_H5.png", "fig07_hoist_H8.png",
                 "fig08_lower_H10.png", "fig09_lower_H5.png", "fig10_lower_H2.png"]
DESIGN_FIGURES = ["design_map_ISO_VG32.png", "design_map_Skydrol_LD-4.png", "design_map_Skydrol_500B-4.png"]


# --- helpers ---------------------------------------------------------------------------------

def parts(ds: Dataset, table: str) -> list[Path]:
    files = sorted((ds.path / table).glob("part-*.parquet"))
    assert files, f"no part files in {ds.path / table}"
    return files


def kv_metadata(path: Path) -> dict[str, str]:
    raw = pq.read_metadata(path).metadata or {}
    return {k.decode(): v.decode() for k, v in raw.items()}


def expected_run_count(spec_text: str) -> int:
    """Runs a spec expands to: the sum over [[grid]] blocks of the product of their lengths."""
    spec = tomllib.loads(spec_text)
    total = 0
    for block in spec.get("grid", []):
        n = 1
        for v in block.values():
            n *= int(next(iter(v.values()))[2]) if isinstance(v, dict) else (len(v) if isinstance(v, list) else 1)
        total += n
    return total


def same_values(a: list, b: list) -> bool:
    """Equal element by element, NaN equal to NaN (and None, as DuckDB or pandas may surface it)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        xn = x is None or (isinstance(x, float) and math.isnan(x))
        yn = y is None or (isinstance(y, float) and math.isnan(y))
        if xn or yn:
            if not (xn and yn):
                return False
        elif x != y or isinstance(x, bool) != isinstance(y, bool) or isinstance(x, str) != isinstance(y, str):
            return False
    return True


def rel_close(a, b, rtol, atol=0.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.all(np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b)) + atol)


def check_png(path: Path, min_bytes: int = 20_000) -> None:
    import matplotlib.image as mpimg

    assert path.is_file(), f"{path} was not written"
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert len(data) > min_bytes, f"{path} is only {len(data)} bytes"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 400 and img.shape[1] >= 600, f"{path}: odd size {img.shape}"
    rgb = img[..., :3]
    assert float(rgb.std()) > 0.03, f"{path} is (nearly) a single colour"
    n_colours = len(np.unique((rgb[::4, ::4] * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert n_colours > 50, f"{path} has only {n_colours} distinct colours"


def run_script(script: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ANALYSIS / script), *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=180, env={**os.environ, "MPLBACKEND": "Agg"})


@pytest.fixture(params=["paper", "design", "plain", "batched"])
def dataset(request) -> Dataset:
    """Every test dataset: the paper cases and the design grid (with time series), plain and
    batched (without; batched goes through the SIMD-lane batches)."""
    return request.getfixturevalue(f"{request.param}_dataset")


@pytest.fixture(params=["paper", "design"])
def ts_dataset(request) -> Dataset:
    """The datasets with time series."""
    return request.getfixturevalue(f"{request.param}_dataset")


# --- the contract on the Python side vs. the Rust source -------------------------------------

_COL_RE = re.compile(r'col\("(\w+)", "([^"]*)", ColType::(\w+)\)')
# A row of `key_table!` in src/model/params.rs: `field "key": Params type => Inputs type = default,
# resolve, "default text", "unit", range, "meaning";` (rows may span lines; the unit is the quoted
# string right before the range, which is POS or a Range:: expression).
_KEY_RE = re.compile(r'(?m)^\s*\w+ "(\w+)": [^;]*?=> (\w+) = [^;]*?"[^"]*", "([^"]*)",\s*(?:[A-Z][A-Z_]*\b|Range::)')


def _rust_definitions(pattern: re.Pattern, what: str, min_count: int) -> tuple[Path, list]:
    """The one file under src/ (searched recursively, so a module move is followed) whose
    matches of `pattern` form the definition list; fail, never skip, when it cannot be found:
    a refactor must not quietly switch the drift check off."""
    src = REPO / "src"
    assert src.is_dir(), f"contract drift check: no Rust sources at {src}"
    hits = []
    for f in sorted(src.rglob("*.rs")):
        found = pattern.findall(f.read_text())
        if len(found) >= min_count:
            hits.append((f, found))
    assert hits, (f"contract drift check: no file under {src} defines {what} (expected at least {min_count} "
                  f"matches of {pattern.pattern!r}); the Rust side was refactored: update this check "
                  f"and analysis/tests/contract.py")
    assert len(hits) == 1, f"contract drift check: {what} seems defined in several files: {[str(f) for f, _ in hits]}"
    return hits[0]


def test_contract_matches_columns_rs():
    """contract.py is a transcription of the Rust column table (src/columns.rs, moving to
    src/dataset/columns.rs) and the parameter key table (src/model/params.rs): keep them in step.
    The files are located by their contents, anywhere under src/."""
    kinds = {"F64": "f64", "U64": "u64", "Bool": "bool", "Dict": "dict", "Str": "str"}
    # Thresholds well below the real counts (35 output columns, 20 keys), well above a stray match.
    columns_rs, out = _rust_definitions(_COL_RE, 'the output columns (col("name", "unit", ColType::...))', 20)
    params_rs, keys = _rust_definitions(_KEY_RE, 'the parameter keys (rows `field "key": ... "unit", range, "meaning";` of key_table!)', 10)
    unknown = sorted({k for _, _, k in out} - kinds.keys())
    assert not unknown, f"{columns_rs}: unknown ColType {unknown}: update the drift check"
    out = [(n, u, kinds[k]) for n, u, k in out]

    out = [c for c in out if c[0] != "run_id"]
    # Inputs type f64 is a float column; the string-valued keys (Direction, String, Hold) are dictionaries.
    params = [(n, u, "f64" if t == "f64" else "dict") for n, t, u in keys]
    assert [("run_id", "-", "u64"), *params, *out] == RUN_COLUMNS, f"contract.py differs from {columns_rs} + {params_rs}"


# --- layout, schema, metadata ----------------------------------------------------------------

def test_runs_ordered_by_run_id_across_parts(dataset):
    ids = np.concatenate([pq.read_table(f, columns=["run_id"])["run_id"].to_numpy() for f in parts(dataset, "runs")])
    n = expected_run_count(dataset.spec_text)
    assert len(ids) == n
    assert ids.dtype == np.uint64
    assert np.array_equal(ids, np.arange(n, dtype=np.uint64)), "run_id is not 0..n-1 in part/file order"


def _check_schema(files: list[Path], contract: list[tuple[str, str, str]], spec_text: str) -> None:
    expected_type = {"f64": pa.float64(), "u64": pa.uint64(), "bool": pa.bool_(), "str": pa.string()}
    units = {n: u for n, u, _ in contract}
    metas = [kv_metadata(f) for f in files]
    for f, meta in zip(files, metas):
        schema = pq.read_schema(f)
        assert schema.names == [n for n, _, _ in contract], f"{f.name}: column names/order"
        for field, (name, unit, kind) in zip(schema, contract):
            if kind == "dict":
                assert pa.types.is_dictionary(field.type) and field.type.value_type in (pa.string(), pa.large_string()), \
                    f"{name}: {field.type}"
            elif kind == "str":
                assert field.type in (pa.string(), pa.large_string()), f"{name}: {field.type}"
            else:
                assert field.type == expected_type[kind], f"{name}: {field.type}"
            assert (field.metadata or {}).get(b"unit", b"").decode() == unit, f"{f.name}: unit of {name}"
        assert pq.ParquetFile(f).metadata.row_group(0).column(0).compression == "ZSTD"
        for key in FILE_METADATA_KEYS:
            assert meta.get(key), f"{f.name}: file metadata {key} missing or empty"
        assert json.loads(meta["hydrosweep.units"]) == units
        # The same key-values ride on the embedded Arrow schema (pyarrow's schema route).
        schema_meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()}
        assert all(schema_meta.get(k) == meta[k] for k in FILE_METADATA_KEYS), f"{f.name}: schema metadata"
        assert hashlib.sha256(meta["hydrosweep.spec_toml"].encode()).hexdigest() == meta["hydrosweep.spec_sha256"]
        assert tomllib.loads(meta["hydrosweep.spec_toml"]) == tomllib.loads(spec_text)
        table = pq.read_table(f)
        for name in table.column_names:
            assert table[name].null_count == 0, f"{f.name}: nulls in {name} (NaN expected for missing floats)"
    assert all(m == metas[0] for m in metas), "file metadata differs between part files"


def test_runs_schema_units_and_metadata(dataset):
    _check_schema(parts(dataset, "runs"), RUN_COLUMNS, dataset.spec_text)
    meta = kv_metadata(parts(dataset, "runs")[0])
    version = subprocess.run([str(hydrosweep_bin()), "--version"], capture_output=True, text=True).stdout.split()[-1]
    assert meta["hydrosweep.version"] == version


def test_timeseries_schema_units_and_metadata(ts_dataset):
    _check_schema(parts(ts_dataset, "timeseries"), TIMESERIES_COLUMNS, ts_dataset.spec_text)
    runs_meta = kv_metadata(parts(ts_dataset, "runs")[0])
    ts_meta = kv_metadata(parts(ts_dataset, "timeseries")[0])
    for key in ("hydrosweep.version", "hydrosweep.model_version", "hydrosweep.spec_sha256"):
        assert ts_meta[key] == runs_meta[key]


@pytest.mark.parametrize("name", ["plain", "batched"])
def test_no_timeseries_when_not_asked(name, request):
    ds = request.getfixturevalue(f"{name}_dataset")
    assert not list((ds.path / "timeseries").glob("part-*.parquet"))


def test_duckdb_sees_the_file_metadata(paper_dataset):
    f = parts(paper_dataset, "runs")[0]
    rows = duckdb.sql(f"SELECT key, value FROM parquet_kv_metadata('{f}')").fetchall()
    kv = {bytes(k).decode(): bytes(v).decode() for k, v in rows}
    assert kv["hydrosweep.spec_sha256"] == kv_metadata(f)["hydrosweep.spec_sha256"]


# --- Polars, pandas, DuckDB and pyarrow agree -------------------------------------------------

def test_readers_agree_on_runs(dataset):
    d = dataset.path / "runs"
    glob = str(d / "*.parquet")
    names = [n for n, _, _ in RUN_COLUMNS]
    kinds = {n: k for n, _, k in RUN_COLUMNS}

    df_pl = pl.read_parquet(glob)
    lazy = pl.scan_parquet(glob).collect()
    df_pd = pd.read_parquet(d)
    rel = duckdb.sql(f"SELECT * FROM read_parquet('{glob}')")
    duck_types = dict(zip(rel.columns, map(str, rel.types)))
    duck_rows = rel.fetchall()
    table = pq.read_table(d)

    n = expected_run_count(dataset.spec_text)
    assert df_pl.height == lazy.height == len(df_pd) == len(duck_rows) == table.num_rows == n
    assert df_pl.columns == list(df_pd.columns) == rel.columns == table.column_names == names
    assert lazy.equals(df_pl)

    pl_types = {"f64": (pl.Float64,), "u64": (pl.UInt64,), "bool": (pl.Boolean,),
                "dict": (pl.Categorical, pl.Enum), "str": (pl.String,)}
    duck = {"f64": ("DOUBLE",), "u64": ("UBIGINT",), "bool": ("BOOLEAN",), "dict": ("VARCHAR",), "str": ("VARCHAR",)}
    for name in names:
        k = kinds[name]
        assert isinstance(df_pl.schema[name], pl_types[k]) or df_pl.schema[name] in pl_types[k], \
            f"polars {name}: {df_pl.schema[name]}"
        dt = df_pd[name].dtype
        ok_pd = {"f64": dt == np.float64, "u64": dt == np.uint64, "bool": dt == np.bool_,
                 "dict": isinstance(dt, pd.CategoricalDtype),
                 "str": dt == object or pd.api.types.is_string_dtype(dt)}[k]
        assert ok_pd, f"pandas {name}: {dt}"
        assert duck_types[name] in duck[k], f"duckdb {name}: {duck_types[name]}"

    duck_cols = list(zip(*duck_rows))
    for i, name in enumerate(names):
        ref = df_pl[name].cast(pl.String).to_list() if kinds[name] == "dict" else df_pl[name].to_list()
        from_pd = [x.item() if hasattr(x, "item") else x for x in df_pd[name].astype(object).tolist()]
        from_pa = table[name].to_pylist()
        if kinds[name] == "dict":
            from_pa = [str(x) for x in from_pa]
        assert same_values(ref, from_pd), f"pandas differs from polars in {name}"
        assert same_values(ref, list(duck_cols[i])), f"duckdb differs from polars in {name}"
        assert same_values(ref, from_pa), f"pyarrow differs from polars in {name}"
    # the floats bit for bit (NaN payloads aside)
    for name in (n for n in names if kinds[n] == "f64"):
        a = df_pl[name].to_numpy()
        assert np.array_equal(a, df_pd[name].to_numpy(), equal_nan=True)
        assert np.array_equal(a, np.array(duck_cols[names.index(name)], dtype=float), equal_nan=True)


def test_readers_agree_on_timeseries(ts_dataset):
    d = ts_dataset.path / "timeseries"
    glob = str(d / "*.parquet")
    df_pl = pl.read_parquet(glob)
    df_pd = pd.read_parquet(d)
    df_dk = duckdb.sql(f"SELECT * FROM read_parquet('{glob}')").fetchnumpy()
    assert df_pl.columns == list(df_pd.columns) == list(df_dk) == [n for n, _, _ in TIMESERIES_COLUMNS]
    assert df_pl.schema["run_id"] == pl.UInt64 and df_pd["run_id"].dtype == np.uint64
    assert df_dk["run_id"].dtype == np.uint64
    for name in df_pl.columns:
        if name != "run_id":
            assert df_pl.schema[name] == pl.Float64 and df_pd[name].dtype == np.float64
        a = df_pl[name].to_numpy()
        assert np.array_equal(a, df_pd[name].to_numpy(), equal_nan=True), name
        assert np.array_equal(a, np.asarray(df_dk[name]), equal_nan=True), name


def test_timeseries_sampling(ts_dataset):
    runs = pl.read_parquet(str(ts_dataset.path / "runs/*.parquet"))
    ts = pl.read_parquet(str(ts_dataset.path / "timeseries/*.parquet"))
    dt = tomllib.loads(ts_dataset.spec_text)["output"]["sample_dt"]
    assert sorted(ts["run_id"].unique().to_list()) == runs["run_id"].to_list(), "a time series for every run"
    for r in runs.select("run_id", "t_end").iter_rows(named=True):
        t = ts.filter(pl.col("run_id") == r["run_id"])["t"].to_numpy()  # file order
        assert np.all(np.diff(t) > 0), f"run {r['run_id']}: t not increasing"
        expected = np.arange(round(r["t_end"] / dt) + 1) * dt
        assert len(t) == len(expected) and np.allclose(t, expected, rtol=0, atol=1e-9), f"run {r['run_id']}: t grid"


# --- physics the Python side recomputes -------------------------------------------------------

def test_linear_analysis_closed_form(dataset):
    r = pl.read_parquet(str(dataset.path / "runs/*.parquet"))
    m, D, d_rod = r["mass"].to_numpy(), r["bore"].to_numpy(), r["rod"].to_numpy()
    a_l, a_u = np.pi * D**2 / 4, np.pi * (D**2 - d_rod**2) / 4
    assert rel_close(r["area_lower"], a_l, 1e-12)
    assert rel_close(r["area_upper"], a_u, 1e-12)
    c = np.pi * r["density"].to_numpy() * r["viscosity_cst"].to_numpy() * 1e-6 * r["k_delta"].to_numpy() \
        * r["k_l"].to_numpy() * D
    assert rel_close(r["damping_c"], c, 1e-12)
    assert rel_close(r["r_b_lower"], c / a_l**2, 1e-12)
    assert rel_close(r["r_b_upper"], c / a_u**2, 1e-12)
    s = np.where(r["direction"].cast(pl.String).to_numpy() == "hoist", 1.0, -1.0)
    x_nom = r["H"].to_numpy() + s * r["speed"].to_numpy() * (r["t_move"].to_numpy() - r["t_ramp"].to_numpy())
    assert rel_close(r["x_nominal"], x_nom, 1e-12, atol=1e-12)
    L0, S, E = r["dead_length"].to_numpy(), r["stroke"].to_numpy(), r["bulk_modulus"].to_numpy()
    k_hyd = E * (a_l**2 / (a_l * (x_nom + L0)) + a_u**2 / (a_u * (S - x_nom + L0)))
    assert rel_close(r["k_hyd"], k_hyd, 1e-12)

    k, zeta = r["k_hyd"].to_numpy(), r["zeta_lin"].to_numpy()
    assert rel_close(zeta, c / (2 * np.sqrt(k * m)), 1e-9)
    assert rel_close(r["f_n_lin"], np.sqrt(k / m) / (2 * np.pi), 1e-9)
    assert rel_close(r["f_d_lin"], np.sqrt(k / m * (1 - zeta**2)) / (2 * np.pi), 1e-9)
    wd = np.sqrt(k / m * (1 - zeta**2))
    scale = np.sqrt(k / m)  # |lambda+-|
    assert np.all(np.abs(r["eig1_re"].to_numpy() + c / (2 * m)) <= 1e-9 * scale)
    assert np.all(np.abs(r["eig2_re"].to_numpy() + c / (2 * m)) <= 1e-9 * scale)
    assert np.all(np.abs(r["eig1_im"].to_numpy() - wd) <= 1e-9 * scale)
    assert np.all(np.abs(r["eig2_im"].to_numpy() + wd) <= 1e-9 * scale)
    assert np.all(np.hypot(r["eig3_re"].to_numpy(), r["eig3_im"].to_numpy()) <= 1e-9 * scale)


def test_oil_properties_from_table2(dataset):
    r = pl.read_parquet(str(dataset.path / "runs/*.parquet"))
    for row in r.select("oil", "density", "viscosity_cst", "bulk_modulus").iter_rows():
        assert tuple(row[1:]) == TABLE2[row[0]]


def test_cavitation_flag_matches_pressures(dataset):
    r = pl.read_parquet(str(dataset.path / "runs/*.parquet")).filter(pl.col("status") == "ok")
    expected = np.minimum(r["p_lower_min"].to_numpy(), r["p_upper_min"].to_numpy()) < r["p_cav"].to_numpy()
    assert np.array_equal(r["cavitation"].to_numpy(), expected)


def test_paper_cases(paper_dataset):
    r = pl.read_parquet(str(paper_dataset.path / "runs/*.parquet"))
    assert r.height == len(PAPER_CASES) * len(OILS)
    got = sorted((d, h, o) for d, h, o in r.select(pl.col("direction").cast(pl.String), "H",
                                                  pl.col("oil").cast(pl.String)).iter_rows())
    assert got == sorted((d, h, o) for d, h in PAPER_CASES for o in OILS)
    assert r["status"].cast(pl.String).to_list() == ["ok"] * r.height
    assert r["message"].to_list() == [""] * r.height
    for col in ("x_stop", "f_sim", "zeta_sim", "x_amplitude", "x_center", "position_error", "v_max",
                "p_lower_max", "p_lower_min", "p_upper_max", "p_upper_min"):
        assert np.all(np.isfinite(r[col].to_numpy())), f"non-finite {col} in a paper case"
    # The hold is only weakly nonlinear (swing of mm on oil columns of m): f_sim sits within
    # 5.2e-6 of f_d_lin on the bench workload; 1e-4 leaves a 20x margin and is 50x tighter than
    # the 0.5 % once used.
    rel = np.abs(r["f_sim"].to_numpy() / r["f_d_lin"].to_numpy() - 1)
    assert rel.max() < 1e-4, f"f_sim vs f_d_lin: worst {rel.max():.2e}"
    # The measured decay is the linear one: true ratio 1.00001-1.00005; 1e-2 is the accuracy
    # bound of zeta_sim itself (MODEL.md).
    zrel = np.abs(r["zeta_sim"].to_numpy() / r["zeta_lin"].to_numpy() - 1)
    assert zrel.max() < 1e-2, f"zeta_sim vs zeta_lin: worst {zrel.max():.2e}"
    assert np.all(r["n_steps"].to_numpy() > 0) and np.all(r["n_rhs"].to_numpy() >= r["n_steps"].to_numpy())


def test_timeseries_consistent_with_runs(ts_dataset):
    """Joined on run_id: the initial state (MODEL.md), x(t_move) = x_stop, and the recorded extremes."""
    runs = pl.read_parquet(str(ts_dataset.path / "runs/*.parquet"))
    ts = pl.read_parquet(str(ts_dataset.path / "timeseries/*.parquet"))
    j = ts.join(runs, on="run_id", how="inner")
    assert j.height == ts.height
    first = j.filter(pl.col("t") == 0.0)
    assert first.height == runs.height
    assert rel_close(first["x"], first["H"], 0, atol=1e-12)
    assert np.all(first["v"].to_numpy() == 0.0)
    assert rel_close(first["p_upper"], first["p_back"], 1e-12)
    p_l0 = (first["mass"] * first["g"] + first["p_back"] * first["area_upper"]) / first["area_lower"]
    assert rel_close(first["p_lower"], p_l0, 1e-9)
    at_stop = j.filter((pl.col("t") - pl.col("t_move")).abs() < 1e-9)
    assert at_stop.height == runs.height
    assert rel_close(at_stop["x"], at_stop["x_stop"], 0, atol=1e-7)
    # The recorded extremes against the samples, both ways. A sample never exceeds a recorded
    # extreme (1 Pa, 1e-9 m/s of rounding). And a recorded extreme exceeds the best sample by at
    # most the sampling miss: the true extreme lies within dt/2 of a sample, so it is missed by
    # at most |y''|max (dt/2)^2 / 2. Bound |y''| by the fastest oscillation of the record
    # (omega_max from k_hyd at both ends of the stroke travelled, k(x) being convex) acting on
    # the recorded peak rate: |p''| <= E/(x_lo + L0) * |v'|max with |v'| <= omega_max v_max,
    # and |v''| <= omega_max^2 v_max; a factor 2 covers the non-harmonic parts (start and stop
    # transients superposed, the valve steps).
    dt = tomllib.loads(ts_dataset.spec_text)["output"]["sample_dt"]
    ext = j.group_by("run_id").agg(
        pl.col("p_lower").max().alias("s_pl_max"), pl.col("p_lower").min().alias("s_pl_min"),
        pl.col("p_upper").max().alias("s_pu_max"), pl.col("p_upper").min().alias("s_pu_min"),
        pl.col("v").abs().max().alias("s_v"),
        pl.col("x").filter(pl.col("t") >= pl.col("t_move")).max().alias("s_x_max"),
        pl.col("x").filter(pl.col("t") >= pl.col("t_move")).min().alias("s_x_min"),
    ).join(runs, on="run_id").sort("run_id")
    g = {c: ext[c].to_numpy() for c in ext.columns if ext[c].dtype.is_numeric()}
    L0, S, E, m = g["dead_length"], g["stroke"], g["bulk_modulus"], g["mass"]
    a_l, a_u = g["area_lower"], g["area_upper"]
    k_at = lambda x: E * (a_l / (x + L0) + a_u / (S - x + L0))  # noqa: E731
    x_lo = np.minimum(g["H"], g["x_nominal"]) - g["x_amplitude"]
    x_hi = np.maximum(g["H"], g["x_nominal"]) + g["x_amplitude"]
    omega_max = np.sqrt(np.maximum(k_at(x_lo), k_at(x_hi)) / m)
    miss = lambda curvature: 2.0 * curvature * (dt / 2) ** 2 / 2  # noqa: E731
    acc = omega_max * g["v_max"]
    for side, chamber, ls in (("lower", "pl", x_lo + L0), ("upper", "pu", S - x_hi + L0)):
        bound = miss(E / ls * acc) + 1.0
        for which, sign in (("max", 1.0), ("min", -1.0)):
            gap = sign * (g[f"p_{side}_{which}"] - g[f"s_{chamber}_{which}"])
            assert gap.min() >= -1.0, f"a sample exceeds the recorded p_{side}_{which} by {-gap.min():.3g} Pa"
            worst = int(np.argmax(gap / bound))
            assert np.all(gap <= bound), (f"p_{side}_{which} exceeds every sample by {gap[worst]:.4g} Pa, more than "
                                          f"the sampling miss {bound[worst]:.4g} Pa (run {g['run_id'][worst]})")
    gap_v = g["v_max"] - g["s_v"]
    assert gap_v.min() >= -1e-9, "a sample exceeds the recorded v_max"
    assert np.all(gap_v <= miss(omega_max**2 * g["v_max"]) + 1e-9), "v_max exceeds every sample by more than the sampling miss"
    # x_amplitude: half the post-stop range; |x''| <= omega_max^2 x_amplitude.
    gap_x = g["x_amplitude"] - 0.5 * (g["s_x_max"] - g["s_x_min"])
    assert gap_x.min() >= -1e-12, "the post-stop samples span more than 2 x_amplitude"
    assert np.all(gap_x <= miss(omega_max**2 * g["x_amplitude"]) + 1e-12), "x_amplitude exceeds the samples' half-range"


def test_design_grid_has_both_regimes(design_dataset):
    r = pl.read_parquet(str(design_dataset.path / "runs/*.parquet"))
    assert r["H"].n_unique() == 7 and r["bore"].n_unique() == 3
    n_cav = int(r["cavitation"].sum())
    assert 0 < n_cav < r.height, "the small design grid should have cavitating and clean runs"


def test_batched_rows_carry_their_own_statistics(batched_dataset, batched_single_dataset):
    """MODEL.md, "Batched runs": each lane is a run of its own (its own step size, time and
    events), so n_steps, n_rejected and n_rhs of a batched row are that run's, equal to the same
    run's through the single-lane path (here: with time series), and the four rows of a batch
    (four different designs) do not share them."""
    r = pl.read_parquet(str(batched_dataset.path / "runs/*.parquet")).sort("run_id")
    s = pl.read_parquet(str(batched_single_dataset.path / "runs/*.parquet")).sort("run_id")
    assert r.height == 12 and r["status"].cast(pl.String).to_list() == ["ok"] * 12
    stats = list(r.select("n_steps", "n_rejected", "n_rhs").iter_rows())
    assert stats == list(s.select("n_steps", "n_rejected", "n_rhs").iter_rows())
    batches = [stats[i:i + 4] for i in range(0, 12, 4)]
    assert all(len(set(b)) > 1 for b in batches), f"a batch's rows share their statistics: {batches}"
    rel = np.abs(r["f_sim"].to_numpy() / r["f_d_lin"].to_numpy() - 1)
    assert rel.max() < 1e-4, f"f_sim vs f_d_lin: worst {rel.max():.2e}"


def test_batched_rows_match_the_single_lane_path(batched_dataset, batched_single_dataset):
    """Batched and single-lane rows of the same runs: inputs, derived and linear columns equal
    bit for bit; measured columns within twice the accuracy bounds of MODEL.md (each path is
    within the bound of the reference solution, so they are within twice it of each other)."""
    a = pl.read_parquet(str(batched_dataset.path / "runs/*.parquet")).sort("run_id")
    b = pl.read_parquet(str(batched_single_dataset.path / "runs/*.parquet")).sort("run_id")
    exact = [n for n, _, _ in RUN_COLUMNS[:RUN_COLUMNS.index(("x_stop", "m", "f64"))]]
    for name in exact:
        assert a[name].to_list() == b[name].to_list(), name
    assert a["status"].to_list() == b["status"].to_list() and a["cavitation"].to_list() == b["cavitation"].to_list()
    col = lambda df, c: df[c].to_numpy()  # noqa: E731
    rel = lambda c: np.abs(col(a, c) - col(b, c)) / np.abs(col(b, c))  # noqa: E731
    assert rel("f_sim").max() <= 2e-6, rel("f_sim").max()
    assert rel("zeta_sim").max() <= 2e-2, rel("zeta_sim").max()
    assert rel("x_amplitude").max() <= 2e-4, rel("x_amplitude").max()
    assert rel("v_max").max() <= 2e-4, rel("v_max").max()
    assert rel("x_stop").max() <= 2e-4, rel("x_stop").max()
    # x_center and position_error against the swing, not against x ~ 5 m.
    for c in ("x_center", "position_error"):
        d = np.abs(col(a, c) - col(b, c)) / col(b, "x_amplitude")
        assert d.max() <= 2e-4, (c, d.max())
    for side in ("lower", "upper"):
        scale = np.maximum(np.abs(col(b, f"p_{side}_max")), np.abs(col(b, f"p_{side}_min")))
        for which in ("max", "min"):
            d = np.abs(col(a, f"p_{side}_{which}") - col(b, f"p_{side}_{which}")) / scale
            assert d.max() <= 2e-4, (side, which, d.max())


# --- the figure scripts -----------------------------------------------------------------------

@pytest.fixture(scope="session")
def paper_figs(paper_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_figures")
    return run_script("paper_figures.py", paper_dataset.path, "--out", out), out


@pytest.fixture(scope="session")
def design_figs(design_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("design_maps")
    return run_script("design_maps.py", design_dataset.path, "--out", out), out


def test_paper_figures(paper_dataset, paper_figs):
    proc, out = paper_figs
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.glob("*.png")) == PAPER_FIGURES
    for name in PAPER_FIGURES:
        check_png(out / name)


def test_design_maps(design_dataset, design_figs):
    proc, out = design_figs
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.glob("*.png")) == sorted(DESIGN_FIGURES)
    for name in DESIGN_FIGURES:
        check_png(out / name)


def test_paper_figures_without_timeseries_exits_2(plain_dataset, tmp_path):
    proc = run_script("paper_figures.py", plain_dataset.path, "--out", tmp_path / "figs")
    assert proc.returncode == 2
    assert "time series" in proc.stderr and "timeseries = true" in proc.stderr
    assert not list(tmp_path.glob("figs/*.png"))


def test_paper_figures_missing_case(paper_dataset, tmp_path):
    """A copy of the paper dataset without "lower from H = 2 m": a clear error, exit 2."""
    src = parts(paper_dataset, "runs")
    table = pa.concat_tables([pq.read_table(f) for f in src])
    keep = pc.invert(pc.and_(pc.equal(table["direction"].cast(pa.string()), "lower"),
                                             pc.equal(table["H"], 2.0)))
    (tmp_path / "ds/runs").mkdir(parents=True)
    pq.write_table(table.filter(keep), tmp_path / "ds/runs/part-000000.parquet", compression="zstd")
    shutil.copytree(paper_dataset.path / "timeseries", tmp_path / "ds/timeseries")
    proc = run_script("paper_figures.py", tmp_path / "ds", "--out", tmp_path / "figs", "--strict")
    assert proc.returncode == 2, proc.stderr
    assert "lower from H = 2 m" in proc.stderr and "Fig. 10" in proc.stderr
    assert not list(tmp_path.glob("figs/*.png"))
    # Without --strict the five cases found are drawn and the missing one is named.
    proc = run_script("paper_figures.py", tmp_path / "ds", "--out", tmp_path / "figs")
    assert proc.returncode == 0, proc.stderr
    assert "lower from H = 2 m" in proc.stderr
    assert sorted(p.name for p in tmp_path.glob("figs/*.png")) == PAPER_FIGURES[:5]


def test_design_maps_on_missing_dataset_exits_2(tmp_path):
    proc = run_script("design_maps.py", tmp_path / "nothing", "--out", tmp_path / "figs")
    assert proc.returncode == 2
    assert "error:" in proc.stderr
