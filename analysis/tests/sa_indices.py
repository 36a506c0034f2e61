"""Sobol' indices of a Saltelli dataset, computed in Python, written in the long format of
`DIR/sensitivity/indices.parquet` (output, method, index, factor, factor2, value, conf, conf_low,
conf_high, n_used), so the report's sensitivity section can be tested before the Rust side writes
that file. Estimators: Saltelli 2010 (S1) and Jansen (ST); conf is a 95 % bootstrap half-width.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl


def sobol_indices(runs: pl.DataFrame, outputs: list[str], factors: list[str], n_boot: int = 200,
                  seed: int = 1) -> pl.DataFrame:
    runs = runs.with_columns(pl.col("sa_matrix").cast(pl.String), pl.col("sa_factor").cast(pl.String))
    a = runs.filter(pl.col("sa_matrix") == "A").sort("sa_sample")
    b = runs.filter(pl.col("sa_matrix") == "B").sort("sa_sample")
    rng = np.random.default_rng(seed)
    rows = []
    for out in outputs:
        fa, fb = a[out].to_numpy(), b[out].to_numpy()
        n = len(fa)
        for f in factors:
            fab = runs.filter((pl.col("sa_matrix") == "AB") & (pl.col("sa_factor") == f)).sort("sa_sample")[out].to_numpy()

            def est(ix):
                var = np.var(np.concatenate([fa[ix], fb[ix]]))
                return (np.mean(fb[ix] * (fab[ix] - fa[ix])) / var, 0.5 * np.mean((fa[ix] - fab[ix]) ** 2) / var)

            s1, st = est(np.arange(n))
            boots = np.array([est(rng.integers(0, n, n)) for _ in range(n_boot)])
            for name, v, col in (("S1", s1, 0), ("ST", st, 1)):
                lo, hi = np.percentile(boots[:, col], [2.5, 97.5])
                rows.append(dict(output=out, method="sobol", index=name, factor=f, factor2=None, value=float(v),
                                 conf=float((hi - lo) / 2), conf_low=float(lo), conf_high=float(hi), n_used=n))
    return pl.DataFrame(rows, schema={"output": pl.String, "method": pl.String, "index": pl.String, "factor": pl.String,
                                      "factor2": pl.String, "value": pl.Float64, "conf": pl.Float64,
                                      "conf_low": pl.Float64, "conf_high": pl.Float64, "n_used": pl.UInt64})


def write_indices(dataset: Path, outputs: list[str], factors: list[str]) -> Path:
    runs = pl.read_parquet(str(Path(dataset) / "runs" / "*.parquet"))
    d = Path(dataset) / "sensitivity"
    d.mkdir(exist_ok=True)
    p = d / "indices.parquet"
    sobol_indices(runs, outputs, factors).write_parquet(p)
    return p
