"""Fixtures for the Python interop tests: small datasets written by `hydrosweep run`.

Run from the repository root:

    HYDROSWEEP_BIN=target/release/hydrosweep .venv/bin/python -m pytest analysis/tests -q

HYDROSWEEP_BIN defaults to target/release/hydrosweep (relative to the repository root).

TEMPORARY: while the binary has no `run` subcommand, the datasets are built by
`build_synthetic_dataset` (below) from `hydrosweep case` outputs instead, and every test that
used such a dataset is listed under "SYNTHETIC FALLBACK" at the end of the pytest output
(and `test_dataset_written_by_hydrosweep_run` xfails). Set HYDROSWEEP_NO_FALLBACK=1 to make a
missing `run` subcommand an error instead.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from contract import OILS  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
ANALYSIS = REPO / "analysis"


def hydrosweep_bin() -> Path:
    p = Path(os.environ.get("HYDROSWEEP_BIN", "target/release/hydrosweep"))
    return p if p.is_absolute() else REPO / p


def _oils_toml() -> str:
    return "[" + ", ".join(f'"{o}"' for o in OILS) + "]"


# The paper's six cases x the three oils, with time series (Figs. 5-10).
PAPER_SPEC = f"""\
# interop test: the paper's six cases (Figs. 5-10) for the three oils of Table 2
name = "interop-paper"

[base]
t_end = 15.0

[[grid]]
direction = ["hoist"]
H = [0.0, 5.0, 8.0]
oil = {_oils_toml()}

[[grid]]
direction = ["lower"]
H = [10.0, 5.0, 2.0]
oil = {_oils_toml()}

[output]
timeseries = true
sample_dt = 0.01
"""

# A small H x bore grid (both directions, so design_maps.py has to average 2 runs per cell).
# 126 runs with time series: more than one chunk of the runner, so several part files.
DESIGN_SPEC = f"""\
# interop test: a small design map, H x bore x direction x oil
name = "interop-design"

[base]
t_end = 15.0

[[grid]]
H = {{ linspace = [0.5, 9.5, 7] }}
bore = [0.25, 0.3, 0.35]
direction = ["hoist", "lower"]
oil = {_oils_toml()}

[output]
timeseries = true
sample_dt = 0.01
"""

# Two runs without time series.
PLAIN_SPEC = """\
# interop test: no time series
name = "interop-plain"

[base]
t_end = 15.0
oil = "ISO VG32"

[[grid]]
direction = ["hoist"]
H = [1.0, 9.0]

[output]
timeseries = false
"""


@dataclass
class Dataset:
    path: Path
    spec_path: Path
    spec_text: str
    synthetic: bool  # True: built by the fallback, not by `hydrosweep run`


def _make_dataset(tmp_path_factory, name: str, spec_text: str) -> Dataset:
    exe = hydrosweep_bin()
    if not exe.is_file():
        pytest.fail(f"hydrosweep binary not found at {exe} (set HYDROSWEEP_BIN or build it: cargo build --release)")
    root = tmp_path_factory.mktemp(name)
    spec = root / f"{name}.toml"
    spec.write_text(spec_text)
    out = root / "dataset"
    proc = subprocess.run([str(exe), "run", str(spec), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode == 2 and "unrecognized subcommand" in proc.stderr:
        if os.environ.get("HYDROSWEEP_NO_FALLBACK"):
            pytest.fail(f"{exe} has no `run` subcommand (HYDROSWEEP_NO_FALLBACK is set):\n{proc.stderr}")
        build_synthetic_dataset(exe, spec, out)  # TEMPORARY fallback, see below
        return Dataset(out, spec, spec_text, synthetic=True)
    assert proc.returncode == 0, f"`hydrosweep run {spec}` failed ({proc.returncode}):\n{proc.stderr}"
    return Dataset(out, spec, spec_text, synthetic=False)


@pytest.fixture(scope="session")
def paper_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "paper", PAPER_SPEC)


@pytest.fixture(scope="session")
def design_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "design", DESIGN_SPEC)


@pytest.fixture(scope="session")
def plain_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "plain", PLAIN_SPEC)


# --- reporting which tests ran on the synthetic fallback -------------------------------------

_SYNTHETIC_TESTS: list[str] = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == "call":
        used = [k for k, v in getattr(item, "funcargs", {}).items() if isinstance(v, Dataset) and v.synthetic]
        if used:
            report.user_properties.append(("synthetic_fallback", ",".join(used)))
            _SYNTHETIC_TESTS.append(f"{item.nodeid}  [{', '.join(used)}]")


def pytest_terminal_summary(terminalreporter):
    if _SYNTHETIC_TESTS:
        tr = terminalreporter
        tr.section("SYNTHETIC FALLBACK", sep="=", yellow=True, bold=True)
        tr.write_line("`hydrosweep run` is not available in this binary: these tests ran on a dataset built by")
        tr.write_line("analysis/tests/conftest.py::build_synthetic_dataset from `hydrosweep case` outputs,")
        tr.write_line("so they check the Python side and the contract as transcribed, NOT the Rust `run` writer:")
        for t in _SYNTHETIC_TESTS:
            tr.write_line(f"  {t}")


# =============================================================================================
# TEMPORARY FALLBACK: remove this function (and its one call in _make_dataset) once
# `hydrosweep run` exists. It builds a dataset that follows the contract from `hydrosweep case
# --json` (the run rows) and `case --timeseries` (the samples), expanding the spec as
# base + each [[grid]] block's cartesian product (blocks concatenated, last key fastest).
# =============================================================================================
def build_synthetic_dataset(exe: Path, spec_path: Path, out: Path) -> None:
    import hashlib
    import itertools
    import json
    import math
    import tempfile
    import tomllib

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from contract import RUN_COLUMNS, TIMESERIES_COLUMNS

    spec_text = spec_path.read_text()
    spec = tomllib.loads(spec_text)
    base = dict(spec.get("base", {}))
    output = spec.get("output", {})
    want_ts = bool(output.get("timeseries", False))
    sample_dt = float(output.get("sample_dt", 0.001))

    def values(v):
        if isinstance(v, dict) and "linspace" in v:
            a, b, n = v["linspace"]
            return [float(x) for x in np.linspace(a, b, int(n))]
        return list(v) if isinstance(v, list) else [v]

    cases = []
    for block in spec.get("grid", []) or [{}]:
        keys = list(block)
        for combo in itertools.product(*(values(block[k]) for k in keys)):
            cases.append({**base, **dict(zip(keys, combo))})

    rows, ts_tables, file_meta = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        for run_id, case in enumerate(cases):
            p = dict(case)
            cmd = [str(exe), "case", "--H", repr(float(p.pop("H"))), "--direction", str(p.pop("direction")), "--json"]
            if "oil" in p:
                cmd += ["--oil", str(p.pop("oil"))]
            for k, v in p.items():
                cmd += ["--set", f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}"]
            ts_file = Path(tmp) / f"ts{run_id}.parquet"
            cmd += ["--timeseries", str(ts_file), "--sample-dt", repr(sample_dt)]
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise RuntimeError(f"synthetic fallback: {' '.join(cmd)} failed:\n{proc.stderr}")
            rec = json.loads(proc.stdout)
            rec["run_id"] = run_id
            rows.append(rec)
            t = pq.read_table(ts_file)
            if file_meta is None:
                # file-level key-value metadata (arrow-rs leaves the Arrow schema's own empty)
                file_meta = {k.decode(): v.decode() for k, v in (pq.read_metadata(ts_file).metadata or {}).items()
                             if k.startswith(b"hydrosweep.")}
            if want_ts:
                ts_tables.append(t.set_column(0, "run_id", pa.array(np.full(t.num_rows, run_id, np.uint64))))

    sha = hashlib.sha256(spec_text.encode()).hexdigest()
    chunk = 32 if want_ts else 4096  # runs per part, as src/runner.rs (CHUNK_RUNS*)

    def meta(cols):
        return {
            "hydrosweep.version": file_meta["hydrosweep.version"],
            "hydrosweep.model_version": file_meta["hydrosweep.model_version"],
            "hydrosweep.units": json.dumps({n: u for n, u, _ in cols}, separators=(",", ":")),
            "hydrosweep.spec_toml": spec_text,
            "hydrosweep.spec_sha256": sha,
        }

    arrow_type = {"f64": pa.float64(), "u64": pa.uint64(), "bool": pa.bool_(),
                  "dict": pa.dictionary(pa.int32(), pa.string()), "str": pa.string()}

    def schema(cols):
        return pa.schema([pa.field(n, arrow_type[k], nullable=False, metadata={"unit": u}) for n, u, k in cols],
                         metadata=meta(cols))

    def write_parts(directory: Path, tables: list[pa.Table]):
        directory.mkdir(parents=True, exist_ok=True)
        for i, t in enumerate(tables):
            pq.write_table(t, directory / f"part-{i:06d}.parquet", compression="zstd")

    runs_schema = schema(RUN_COLUMNS)

    def runs_table(chunk_rows):  # each part its own dictionaries, as a per-batch writer makes them
        arrays = []
        for name, _, kind in RUN_COLUMNS:
            col = [r[name] for r in chunk_rows]
            if kind == "f64":
                arrays.append(pa.array([math.nan if v is None else float(v) for v in col], pa.float64()))
            elif kind == "dict":
                arrays.append(pa.array(col, pa.string()).dictionary_encode())
            else:
                arrays.append(pa.array(col, arrow_type[kind]))
        return pa.Table.from_arrays(arrays, schema=runs_schema)

    write_parts(out / "runs", [runs_table(rows[i:i + chunk]) for i in range(0, len(rows), chunk)])
    if want_ts:
        ts_schema = schema(TIMESERIES_COLUMNS)
        parts = [pa.concat_tables(ts_tables[i:i + chunk]).cast(ts_schema) for i in range(0, len(ts_tables), chunk)]
        write_parts(out / "timeseries", [p.replace_schema_metadata(ts_schema.metadata) for p in parts])
# ============================= end of TEMPORARY FALLBACK =====================================
