"""Cross-check of the sensitivity math core (src/sensitivity) against SALib.

`examples/sa_dump.rs` writes Saltelli and Morris designs, the Ishigami function's outputs on
them and hydrosweep's indices; SALib recomputes the indices from the same rows. Point
estimates must agree to 1e-10 (bootstrap intervals differ by construction: other RNG).

Skipped unless SALib is importable (analysis/requirements.txt pins SALib==1.6.*). The example
binary is target/release/examples/sa_dump, built by `cargo test --release --all-targets`
(or set SA_DUMP_BIN); when missing it is built with cargo.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

np = pytest.importorskip("numpy")
pytest.importorskip("SALib")
from SALib.analyze import morris as morris_analyze  # noqa: E402
from SALib.analyze import sobol as sobol_analyze  # noqa: E402
from SALib.sample import sobol as sobol_sample  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
TOL = 1e-10


@pytest.fixture(scope="module")
def dump(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sa_dump")
    exe = Path(os.environ.get("SA_DUMP_BIN", REPO / "target/release/examples/sa_dump"))
    if exe.exists():
        cmd = [str(exe), str(out)]
    else:
        cmd = ["cargo", "run", "--quiet", "--release", "--example", "sa_dump", "--", str(out)]
    subprocess.run(cmd, cwd=REPO, check=True)
    return out


def load(dump: Path, name: str) -> dict:
    return json.loads((dump / name).read_text())


def problem(d: int, lo: float = 0.0, hi: float = 1.0) -> dict:
    return {"num_vars": d, "names": [f"x{i + 1}" for i in range(d)], "bounds": [[lo, hi]] * d}


def test_saltelli_layout_matches_salib_sampler(dump):
    """Our rows have SALib's block structure: A, AB_1..AB_D, BA_1..BA_D, B per base point."""
    doc = load(dump, "sobol.json")
    d, n = doc["d"], doc["n"]
    u = np.array(doc["unit"])
    step = 2 * d + 2
    assert u.shape == (n * step, d)
    blocks = u.reshape(n, step, d)
    a, b = blocks[:, 0, :], blocks[:, -1, :]
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        ba = b.copy()
        ba[:, i] = a[:, i]
        assert np.array_equal(blocks[:, 1 + i, :], ab)
        assert np.array_equal(blocks[:, 1 + d + i, :], ba)
    # SALib's own sampler builds the same pattern from its A|B Sobol' matrix.
    x = sobol_sample.sample(problem(d), 8, calc_second_order=True, seed=3).reshape(8, step, d)
    for i in range(d):
        assert np.array_equal(x[:, 1 + i, i], x[:, -1, i])
        assert np.array_equal(np.delete(x[:, 1 + i, :], i, 1), np.delete(x[:, 0, :], i, 1))
        assert np.array_equal(x[:, 1 + d + i, i], x[:, 0, i])
    # Provenance columns.
    meta = doc["meta"]
    assert meta[0] == [0, "A", None] and meta[step - 1] == [0, "B", None]
    assert meta[step + 2] == [1, "AB", 1] and meta[step + d + 1] == [1, "BA", 0]


def _compare_sobol(ours: dict, si, d: int) -> None:
    np.testing.assert_allclose(ours["S1"], si["S1"], rtol=0, atol=TOL)
    np.testing.assert_allclose(ours["ST"], si["ST"], rtol=0, atol=TOL)
    for i, j, v in ours["S2"]:
        assert abs(v - si["S2"][i, j]) < TOL, (i, j, v, si["S2"][i, j])
    assert len(ours["S2"]) == d * (d - 1) // 2


def test_sobol_indices_equal_salib(dump):
    doc = load(dump, "sobol.json")
    y = np.array(doc["Y"])
    si = sobol_analyze.analyze(problem(doc["d"]), y, calc_second_order=True, num_resamples=10, seed=1)
    _compare_sobol(doc["ours"], si, doc["d"])
    # Same confidence convention (Z * sd of bootstrap estimates): same order of magnitude.
    ratio = np.array(doc["ours"]["S1_conf"]) / si["S1_conf"]
    assert np.all((ratio > 0.3) & (ratio < 3)), ratio


def test_sobol_nan_base_points_dropped_like_salib_on_rest(dump):
    doc = load(dump, "sobol_nan.json")
    d = doc["d"]
    step = 2 * d + 2
    y = np.array([np.nan if v is None else v for v in doc["Y"]]).reshape(-1, step)
    keep = np.all(np.isfinite(y), axis=1)
    assert doc["ours"]["n_used"] == keep.sum() == y.shape[0] - 4
    si = sobol_analyze.analyze(problem(d), y[keep].ravel(), calc_second_order=True, num_resamples=10, seed=1)
    _compare_sobol(doc["ours"], si, d)


def test_morris_equal_salib(dump):
    doc = load(dump, "morris.json")
    x = np.array(doc["unit"])
    y = np.array(doc["Y"])
    mi = morris_analyze.analyze(problem(doc["d"]), x, y, num_levels=doc["levels"], num_resamples=10, seed=1)
    ours = doc["ours"]
    np.testing.assert_allclose(ours["mu"], mi["mu"], rtol=0, atol=TOL)
    np.testing.assert_allclose(ours["mu_star"], mi["mu_star"], rtol=0, atol=TOL)
    np.testing.assert_allclose(ours["sigma"], mi["sigma"], rtol=0, atol=TOL)
