"""Fixtures for the Python interop tests: small datasets written by `hydrosweep run`.

Run from the repository root:

    HYDROSWEEP_BIN=target/release/hydrosweep .venv/bin/python -m pytest analysis/tests -q

HYDROSWEEP_BIN defaults to target/release/hydrosweep (relative to the repository root).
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

# Twelve runs with one valve schedule and no time series: the runner integrates them four at a
# time through the SIMD-lane batches (MODEL.md, "Batched runs"), the path of every large sweep.
# The other datasets all go through the single-lane path (time series on, or only two runs).
BATCHED_SPEC = """\
# interop test: batched runs (no time series, one schedule, 3 batches of 4)
name = "interop-batched"

[base]
t_end = 12.0

[[grid]]
H = { linspace = [1.0, 9.0, 3] }
direction = ["hoist", "lower"]
oil = ["ISO VG32", "Skydrol 500B-4"]

[output]
timeseries = false
"""


@dataclass
class Dataset:
    path: Path
    spec_path: Path
    spec_text: str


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
    assert proc.returncode == 0, f"`hydrosweep run {spec}` failed ({proc.returncode}):\n{proc.stderr}"
    return Dataset(out, spec, spec_text)


@pytest.fixture(scope="session")
def paper_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "paper", PAPER_SPEC)


@pytest.fixture(scope="session")
def design_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "design", DESIGN_SPEC)


@pytest.fixture(scope="session")
def plain_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "plain", PLAIN_SPEC)


@pytest.fixture(scope="session")
def batched_dataset(tmp_path_factory) -> Dataset:
    return _make_dataset(tmp_path_factory, "batched", BATCHED_SPEC)


@pytest.fixture(scope="session")
def batched_single_dataset(tmp_path_factory) -> Dataset:
    """BATCHED_SPEC with time series on: the same runs through the single-lane path."""
    return _make_dataset(tmp_path_factory, "batched_single",
                         BATCHED_SPEC.replace("timeseries = false", "timeseries = true\nsample_dt = 0.05"))
