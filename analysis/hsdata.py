"""Reading a hydrosweep dataset directory (shared by paper_figures.py and design_maps.py).

A dataset is what `hydrosweep run SPEC --out DIR` writes:

    DIR/runs/part-000000.parquet, part-000001.parquet, ...        one row per run, ordered by run_id
    DIR/timeseries/part-000000.parquet, ...                       only with `[output] timeseries = true`

Every part file carries the file-level key-value metadata `hydrosweep.version`,
`hydrosweep.model_version`, `hydrosweep.units` (JSON: column -> unit), `hydrosweep.spec_toml` and
`hydrosweep.spec_sha256`, and every field a `unit` metadata entry.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import polars as pl
import pyarrow.parquet as pq


class DatasetError(Exception):
    """The dataset is missing, incomplete or not what the script needs (the scripts exit 2)."""


def part_files(dataset_dir: Path | str, table: str) -> list[Path]:
    """The part files of `table` ("runs" or "timeseries"), in name order (= run_id order).

    Temporary files of an unfinished write (`.part-*.tmp`) do not match and are never read.
    """
    d = Path(dataset_dir) / table
    if not d.is_dir():
        raise DatasetError(f"{d} does not exist")
    files = sorted(d.glob("part-*.parquet"))
    if not files:
        raise DatasetError(f"{d} holds no part-*.parquet files")
    return files


def has_table(dataset_dir: Path | str, table: str) -> bool:
    d = Path(dataset_dir) / table
    return d.is_dir() and any(d.glob("part-*.parquet"))


def file_metadata(path: Path) -> dict[str, str]:
    """The file-level key-value metadata of one part file, decoded (Arrow's own key dropped)."""
    raw = pq.read_metadata(path).metadata or {}
    return {k.decode(): v.decode() for k, v in raw.items() if k != b"ARROW:schema"}


def units(files: list[Path]) -> dict[str, str]:
    """Column -> unit, from `hydrosweep.units` of the first part, else from the field metadata."""
    meta = file_metadata(files[0])
    if "hydrosweep.units" in meta:
        return json.loads(meta["hydrosweep.units"])
    schema = pq.read_schema(files[0])
    return {f.name: (f.metadata or {}).get(b"unit", b"?").decode() for f in schema}


def load_runs(dataset_dir: Path | str, required: tuple[str, ...] = ()) -> tuple[pl.DataFrame, dict[str, str]]:
    """The runs table (eager; it is one row per run) and its units."""
    files = part_files(dataset_dir, "runs")
    runs = pl.read_parquet([str(f) for f in files])
    missing = [c for c in required if c not in runs.columns]
    if missing:
        raise DatasetError(f"{Path(dataset_dir) / 'runs'} lacks the column(s) {', '.join(missing)}")
    return runs, units(files)


def scan_timeseries(dataset_dir: Path | str) -> tuple[pl.LazyFrame, dict[str, str]]:
    """The time series table, lazily (it can be large), and its units."""
    if not has_table(dataset_dir, "timeseries"):
        raise DatasetError(
            f"{dataset_dir} has no time series ({Path(dataset_dir) / 'timeseries'}/part-*.parquet): "
            "run the sweep with `[output] timeseries = true` in its spec"
        )
    files = part_files(dataset_dir, "timeseries")
    return pl.scan_parquet([str(f) for f in files]), units(files)


def axis_label(name: str, units_map: dict[str, str], unit: str | None = None) -> str:
    u = unit if unit is not None else units_map.get(name, "?")
    return f"{name} [{u}]" if u not in ("", "-") else name


def run_main(main) -> None:
    """Run a script's main(); a DatasetError is a clear message on stderr and exit code 2."""
    try:
        main()
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
