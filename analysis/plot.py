#!/usr/bin/env python3
"""Plots for any hydrosweep dataset: time series, design maps and scatter plots.

    python analysis/plot.py timeseries DIR --runs 3,17 [--zoom SECONDS] [--out F.png]
    python analysis/plot.py map DIR --x H --y bore --color x_amplitude [--facet direction,oil]
                                [--where "rod == 0.2"] [--agg mean|median|min|max] [--scale auto|linear|log]
    python analysis/plot.py scatter DIR --x H --y x_amplitude [--color oil] [--where ...] [--facet ...]

Axes are shown in engineering units (mm, MPa, Hz, ...), converted from the unit metadata stored in
the dataset (`hydrosweep.units`, else each field's `unit`). Pressures below p_cav (cavitation,
flagged by the model) and below -1 atm gauge (absolute vacuum: not physical, the model has no
cavitation physics) are drawn as hatched regions, never as plain physics.

`map` never averages silently: every input that varies inside a cell must be faceted (--facet),
filtered (--where) or explicitly aggregated (--agg); otherwise it exits 2 and lists the varying
keys. Unknown columns exit 2 with the nearest names. `--where` takes clauses joined by `and`:
`KEY OP VALUE` with OP one of == != < <= > >=, or `KEY in [v1, v2]`; numbers are in the dataset's
stored (SI) units and compared to 1e-9 relative; strings may be bare words or quoted.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hsdata import DatasetError, file_metadata, has_table, part_files, units as read_units  # noqa: E402

P_ATM = 101325.0  # Pa; a gauge pressure below -P_ATM is below absolute vacuum
PAPER_KEYS = ("mass", "stroke", "bore", "rod", "speed", "H", "direction", "oil", "k_delta", "k_l", "t_move",
              "t_end", "t_ramp", "dead_length", "p_back", "bulk_modulus", "density", "viscosity_cst", "p_cav", "g")
# The extension terms' keys and their defaults (docs/MODEL.md, "Model extensions"; src/model/params.rs):
# inputs, every term off by default.
EXTENSION_DEFAULTS = {
    "air_fraction": 0.0, "polytropic_index": 1.0, "p_atm": 101325.0, "wall_compliance": 0.0,
    "leak_internal": 0.0, "leak_external_lower": 0.0, "leak_external_upper": 0.0,
    "friction_coulomb": 0.0, "friction_pressure": 0.0, "friction_breakaway_ratio": 1.0,
    "friction_v_breakaway": 0.005, "friction_viscous": 0.0, "stop_stiffness": 0.0, "stop_damping": 0.0,
    "hold": "locked", "vent_conductance": 1e-8, "p_tank": 0.0,
}
EXTENSION_KEYS = tuple(EXTENSION_DEFAULTS)
PARAM_KEYS = PAPER_KEYS + EXTENSION_KEYS
OIL_PROPERTIES = ("bulk_modulus", "density", "viscosity_cst")  # filled from the oil unless overridden
DIAGNOSTICS = ("n_steps", "n_rejected", "n_rhs")
NOT_OUTPUTS = ("run_id", "status", "message", *DIAGNOSTICS)
BUILTIN_OILS = ("ISO VG32", "Skydrol LD-4", "Skydrol 500B-4")
# Lengths that are metres in engineering practice; every other "m" column is shown in mm.
METRE_COLUMNS = {"H", "stroke", "x", "x_stop", "x_center", "x_nominal"}
AGGS = ("mean", "median", "min", "max")


class UsageError(DatasetError):
    """A bad command line for this dataset (unknown column, unfaceted varying key): exit 2."""


# --- units ------------------------------------------------------------------------------------

def display_unit(col: str, unit: str) -> tuple[str, float]:
    """(engineering unit, factor) for a column stored in `unit`: shown value = stored * factor."""
    if unit == "m":
        return ("m", 1.0) if col in METRE_COLUMNS else ("mm", 1e3)
    if unit == "Pa":
        return ("GPa", 1e-9) if col == "bulk_modulus" else ("MPa", 1e-6)
    if unit == "m/s":
        return "mm/s", 1e3
    if unit == "N/m":
        return "MN/m", 1e-6
    if unit == "N*s/m":
        return "kN·s/m", 1e-3
    if unit == "m^2":
        return "cm²", 1e4
    if unit == "m^3":
        return "L", 1e3
    if unit == "Pa*s/m^3":
        return "Pa·s/m³", 1.0
    if unit == "kg/m^3":
        return "kg/m³", 1.0
    if unit == "m/s^2":
        return "m/s²", 1.0
    return unit, 1.0


def label(col: str, units: dict[str, str]) -> str:
    u, _ = display_unit(col, units.get(col, "-"))
    return col if u in ("", "-", "?") else f"{col} [{u}]"


def fmt(v, col: str | None = None, units: dict[str, str] | None = None, digits: int = 4) -> str:
    """A value in engineering units, e.g. 0.00123 m -> '1.23 mm'."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and math.isnan(v):
        return "NaN"
    u, f = display_unit(col, (units or {}).get(col, "-")) if col else ("-", 1.0)
    x = v * f
    if isinstance(v, int) and f == 1.0:
        s = f"{x:,}"
    elif x == 0:
        s = "0"
    elif 1e3 <= abs(x) < 1e6:
        s = f"{x:,.0f}"
    elif abs(x) >= 1e6 or abs(x) < 1e-3:
        s = f"{x:.{digits - 1}e}"
    else:
        s = f"{x:.{digits}g}"
    return s if u in ("", "-", "?") else f"{s} {u}"


# --- the dataset ------------------------------------------------------------------------------

@dataclass
class Study:
    path: Path
    runs: pl.DataFrame
    units: dict[str, str]
    meta: dict[str, str]
    spec: dict
    inputs: list[str]          # input keys present as columns (parameters and spec factors)
    varying: list[str]         # inputs with more than one value
    outputs: list[str]         # numeric result columns (derived, linear, simulated, extra)
    categorical: set[str] = field(default_factory=set)
    ts_units: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.spec.get("name") or self.meta.get("hydrosweep.spec_name") or self.path.name)

    @property
    def design_keys(self) -> list[str]:
        """The varying inputs, without the oil's properties when they only follow the oil."""
        if "oil" not in self.varying:
            return list(self.varying)
        per = self.runs.group_by("oil").agg(pl.col(k).n_unique() for k in OIL_PROPERTIES if k in self.varying)
        return [k for k in self.varying if not (k in OIL_PROPERTIES and int(per[k].max()) == 1)]

    @property
    def bands(self) -> list[tuple[float, float]]:
        """The spec's resonance bands in Hz (`[resonance] bands = [[lo, hi], ...]`), [] without."""
        out = []
        for b in ((self.spec.get("resonance") or {}).get("bands") or []):
            try:
                lo, hi = float(b[0]), float(b[1])
            except (TypeError, ValueError, IndexError):
                continue
            out.append((min(lo, hi), max(lo, hi)))
        return out

    @property
    def has_timeseries(self) -> bool:
        return has_table(self.path, "timeseries")

    def ok(self) -> pl.DataFrame:
        if "status" not in self.runs.columns:
            return self.runs
        return self.runs.filter(pl.col("status") == "ok")


def load_study(path: Path | str) -> Study:
    path = Path(path)
    files = part_files(path, "runs")
    runs = pl.read_parquet([str(f) for f in files])
    if runs.is_empty():
        raise DatasetError(f"{path} has no runs")
    # Dictionary-encoded strings come back as categoricals: plain strings are simpler to filter.
    runs = runs.with_columns(pl.col(c).cast(pl.String) for c, t in runs.schema.items() if t == pl.Categorical)
    units = read_units(files)
    meta = file_metadata(files[0])
    try:
        spec = tomllib.loads(meta.get("hydrosweep.spec_toml", ""))
    except tomllib.TOMLDecodeError:
        spec = {}
    spec_keys: list[str] = []
    for block in spec.get("grid", []) or []:
        spec_keys += list(block)
    spec_keys += list((spec.get("factors") or {}))
    spec_keys += list((spec.get("base") or {}))
    inputs = [c for c in runs.columns if (c in PARAM_KEYS or c in spec_keys) and not c.startswith("sa_")]
    categorical = {c for c, t in runs.schema.items() if t in (pl.String, pl.Boolean)}
    varying = [c for c in inputs if runs[c].n_unique() > 1]
    outputs = [c for c, t in runs.schema.items()
               if c not in inputs and c not in NOT_OUTPUTS and not c.startswith("sa_") and t.is_numeric()]
    ts_units = read_units(part_files(path, "timeseries")) if has_table(path, "timeseries") else {}
    return Study(path, runs, units, meta, spec, inputs, varying, outputs, categorical, ts_units)


def check_columns(study: Study, cols, what: str = "column") -> None:
    """Exit-2 error for names that are not columns of the runs table, with the nearest names."""
    for c in cols:
        if c not in study.runs.columns:
            near = difflib.get_close_matches(c, study.runs.columns, n=3, cutoff=0.5)
            near += [k for k in study.runs.columns if c.lower() in k.lower() and k not in near][:3]
            hint = f" (did you mean {', '.join(f'`{n}`' for n in near)}?)" if near else ""
            raise UsageError(f"{what} `{c}` is not a column of {study.path / 'runs'}{hint}; "
                             f"its inputs: {', '.join(study.inputs) or '-'}; outputs: {', '.join(study.outputs)}")


def ensure_numeric(study: Study, col: str, what: str) -> None:
    if not study.runs.schema[col].is_numeric():
        raise UsageError(f"{what} `{col}` is not numeric ({study.runs.schema[col]}); use it as a --facet "
                         "or in --where instead")


# --- --where ----------------------------------------------------------------------------------

_TOKEN = re.compile(r"\s*(?:(?P<op>==|!=|<=|>=|<|>|=)|(?P<lb>\[)|(?P<rb>\])|(?P<comma>,)"
                    r"|(?P<str>'[^']*'|\"[^\"]*\")|(?P<word>[^\s\[\],=!<>'\"]+))")


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise UsageError(f"--where {text!r}: cannot read from {text[pos:]!r}")
        kind = m.lastgroup
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


def _value(kind: str, tok: str):
    if kind == "str":
        return tok[1:-1]
    if tok.lower() in ("true", "false"):
        return tok.lower() == "true"
    try:
        return float(tok)
    except ValueError:
        return tok


def _clause_expr(study: Study, key: str, op: str, values: list, text: str) -> pl.Expr:
    check_columns(study, [key], "--where key")
    dtype = study.runs.schema[key]
    col = pl.col(key)
    if dtype == pl.Boolean:
        if not all(isinstance(v, bool) for v in values):
            raise UsageError(f"--where {text!r}: `{key}` is true/false")
    elif dtype.is_numeric():
        if not all(isinstance(v, float) for v in values):
            raise UsageError(f"--where {text!r}: `{key}` is numeric (stored in {study.units.get(key, '-')})")
        if op in ("==", "=", "in"):
            for v in values:
                no_value_hint(study, key, v, text)
    else:
        values = [v if isinstance(v, str) else (f"{v:g}" if isinstance(v, float) else str(v)) for v in values]
        col = col.cast(pl.String)
        known = study.runs[key].cast(pl.String).unique().to_list()
        bad = [v for v in values if v not in known]
        if bad and op in ("==", "=", "in"):
            raise UsageError(f"--where {text!r}: `{key}` has no value {bad[0]!r}; its values: "
                             + ", ".join(sorted(map(str, known))))

    def eq(v):
        if isinstance(v, float):
            return (col - v).abs() <= 1e-9 * max(1.0, abs(v))
        return col == v

    if op in ("==", "="):
        return eq(values[0])
    if op == "!=":
        return ~eq(values[0])
    if op == "in":
        e = eq(values[0])
        for v in values[1:]:
            e = e | eq(v)
        return e
    if not dtype.is_numeric():
        raise UsageError(f"--where {text!r}: `{op}` needs a numeric column")
    v = values[0]
    return {"<": col < v, "<=": col <= v, ">": col > v, ">=": col >= v}[op]


def no_value_hint(study: Study, key: str, v: float, text: str) -> None:
    """Exit 2 when `key == v` matches no run: name the stored unit (the axes show engineering units),
    the nearest values, and the value in the stored unit when `v` was typed in the shown unit."""
    known = np.array(sorted(set(study.runs[key].drop_nulls().cast(pl.Float64).to_list())))
    if known.size == 0 or np.any(np.abs(known - v) <= 1e-9 * max(1.0, abs(v))):
        return
    unit = study.units.get(key, "-")
    shown, f = display_unit(key, unit)
    near = known[np.argsort(np.abs(known - v), kind="stable")[:3]]
    near.sort()

    def both(x):
        s = f"{x:g}" + ("" if unit in ("-", "") else f" {unit}")
        return s + (f" ({x * f:g} {shown})" if f != 1.0 else "")

    msg = (f"--where {text!r}: no run has {key} = {v:g}; --where numbers are in the stored unit"
           + (f" ({unit}; the axes show {shown})" if f != 1.0 else f" ({unit})" if unit not in ("-", "") else "")
           + f"; the nearest values: {', '.join(both(x) for x in near)}")
    if f != 1.0:
        typed = known[np.abs(known * f - v) <= 1e-9 * max(1.0, abs(v))]
        if typed.size:
            msg += f"; did you mean `{key} == {typed[0]:g}` ({v:g} {shown} = {typed[0]:g} {unit})?"
    raise UsageError(msg)


def where_expr(study: Study, wheres: list[str] | None) -> pl.Expr | None:
    exprs = []
    for text in wheres or []:
        toks = _tokens(text)
        # split on the word `and`
        clauses, cur = [], []
        for t in toks:
            if t == ("word", "and") or t == ("word", "&&"):
                clauses.append(cur)
                cur = []
            else:
                cur.append(t)
        clauses.append(cur)
        for c in clauses:
            if len(c) == 3 and c[0][0] == "word" and c[1][0] == "op":
                exprs.append(_clause_expr(study, c[0][1], c[1][1], [_value(*c[2])], text))
            elif len(c) >= 4 and c[0][0] == "word" and c[1] == ("word", "in") and c[2][0] == "lb" and c[-1][0] == "rb":
                vals = [_value(k, t) for k, t in c[3:-1] if k != "comma"]
                if not vals:
                    raise UsageError(f"--where {text!r}: empty list")
                exprs.append(_clause_expr(study, c[0][1], "in", vals, text))
            else:
                raise UsageError(f"--where {text!r}: expected `KEY OP VALUE` or `KEY in [V, ...]` "
                                 "(OP: == != < <= > >=), clauses joined by `and`")
    if not exprs:
        return None
    e = exprs[0]
    for x in exprs[1:]:
        e = e & x
    return e


def apply_where(study: Study, df: pl.DataFrame, wheres: list[str] | None) -> pl.DataFrame:
    e = where_expr(study, wheres)
    if e is None:
        return df
    out = df.filter(e)
    if out.is_empty():
        raise UsageError(f"--where {' and '.join(wheres)} selects no run of {study.path}")
    return out


# --- shared drawing helpers -------------------------------------------------------------------

def version_line(study: Study) -> str:
    m = study.meta
    return (f"{study.name} · hydrosweep {m.get('hydrosweep.version', '?')}, model {m.get('hydrosweep.model_version', '?')}"
            f" · spec sha256 {m.get('hydrosweep.spec_sha256', '?')[:12]}")


def values_of(df: pl.DataFrame, col: str) -> list:
    vals = df[col].unique().to_list()
    if col == "oil":
        return [o for o in BUILTIN_OILS if o in vals] + sorted(o for o in vals if o not in BUILTIN_OILS)
    try:
        return sorted(vals)
    except TypeError:
        return vals


def facet_panels(df: pl.DataFrame, facets: list[str], rows: bool = False,
                 units: dict[str, str] | None = None) -> tuple[list[list[tuple[str, pl.DataFrame]]], int, int]:
    """Rows x columns of (title, subset): rows = values of facets[0], columns = the rest (product)."""
    if not facets:
        return [[("", df)]], 1, 1

    def combos(keys):
        if not keys:
            return [()]
        return [(v, *rest) for v in values_of(df, keys[0]) for rest in combos(keys[1:])]

    def sub(keys, vals):
        e = pl.lit(True)
        for k, v in zip(keys, vals):
            e = e & (pl.col(k) == v)
        return df.filter(e)

    def title(keys, vals):
        return ", ".join(f"{k} = {v}" if not isinstance(v, float) else f"{k} = {fmt(v, k, units) if units else f'{v:g}'}"
                         for k, v in zip(keys, vals))

    if len(facets) == 1:
        vals = values_of(df, facets[0])
        ncols = 1 if rows else min(len(vals), 3)
        nrows = math.ceil(len(vals) / ncols)
        flat = [(title(facets, (v,)), sub(facets, (v,))) for v in vals]
        grid = [flat[i * ncols:(i + 1) * ncols] for i in range(nrows)]
        return grid, nrows, ncols
    rows = values_of(df, facets[0])
    cols = combos(facets[1:])
    grid = [[(title(facets, (r, *c)), sub(facets, (r, *c))) for c in cols] for r in rows]
    return grid, len(rows), len(cols)


def edges(centres: np.ndarray) -> np.ndarray:
    if len(centres) == 1:
        half = 0.05 * abs(centres[0]) or 0.5
        return np.array([centres[0] - half, centres[0] + half])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def choose_norm(values: np.ndarray, scale: str, unit: str = "-"):
    """The colour scale: log for positive frequencies spanning > 3x (a few stiff cells, e.g. H near 0,
    would flatten a linear scale), else linear over the 1st-99th percentile (outliers saturate and the
    colorbar shows an arrow). Returns (norm, kind, extend)."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return Normalize(0, 1), "linear", "neither"
    lo, hi = float(v.min()), float(v.max())
    if lo == hi:
        return Normalize(lo - (abs(lo) or 1) * 0.01, hi + (abs(hi) or 1) * 0.01), "linear", "neither"
    if scale == "log" or (scale == "auto" and lo > 0 and hi / lo > 3 and unit == "Hz"):
        if lo <= 0:
            raise UsageError("--scale log needs positive values")
        return LogNorm(lo, hi), "log", "neither"
    if scale == "auto" and v.size >= 50:
        plo, phi = (float(q) for q in np.percentile(v, [1, 99]))
        if phi > plo:
            ext = {(True, True): "both", (True, False): "min", (False, True): "max", (False, False): "neither"}
            return Normalize(plo, phi), "linear", ext[(plo > lo, phi < hi)]
    return Normalize(lo, hi), "linear", "neither"


def plain_ticks(cb) -> None:
    from matplotlib.ticker import FuncFormatter
    f = FuncFormatter(lambda v, _: f"{v:g}")
    cb.ax.yaxis.set_major_formatter(f)
    cb.ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}"[0] in "1235" else ""))


# The cavitation hatch: one sparse, thin, half-transparent diagonal, so that the cell's colour stays
# readable even when every cell cavitates (`--no-hatch` leaves it out; the legend still counts the cells).
HATCH = "//"
HATCH_COLOR = (0.15, 0.15, 0.15, 0.45)


def hatch_cells(ax, rects, label=None):
    if rects:
        with plt.rc_context({"hatch.linewidth": 0.5, "hatch.color": HATCH_COLOR}):
            ax.add_collection(PatchCollection(rects, facecolor="none", edgecolor=HATCH_COLOR, hatch=HATCH, linewidth=0.0,
                                              zorder=3, label="cavitation hatch"))


CAV_HANDLE = Patch(facecolor="0.75", edgecolor=HATCH_COLOR, hatch=HATCH, linewidth=0.0)


def is_margin(col: str) -> bool:
    """A signed distance to a limit (resonance_margin, the envelope's margin_*): 0 is the edge."""
    return col == "resonance_margin" or col.startswith("margin_") or col == "binding_margin"


def is_frequency(col: str, units: dict[str, str]) -> bool:
    return units.get(col) == "Hz"


def centred_norm(vmin: float, vmax: float):
    """A diverging scale with 0 at its centre (white in RdBu): negative red, positive blue."""
    from matplotlib.colors import TwoSlopeNorm
    lo, hi = min(vmin, -1e-12), max(vmax, 1e-12)
    return TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)


def draw_bands_on_colorbar(cb, bands, f: float = 1.0) -> None:
    """The resonance bands as shaded spans on a frequency colour bar."""
    for lo, hi in bands:
        cb.ax.axhspan(lo * f, hi * f, facecolor="none", edgecolor="black", hatch="..", linewidth=1.0, zorder=5,
                      label="resonance band")


def draw_bands_on_axis(ax, bands, axis: str, f: float = 1.0) -> None:
    """The resonance bands as shaded spans on a frequency axis ('x' or 'y')."""
    span = ax.axhspan if axis == "y" else ax.axvspan
    for k, (lo, hi) in enumerate(bands):
        span(lo * f, hi * f, facecolor="#f4a261", alpha=0.25, edgecolor="#b5651d", linewidth=0.8, zorder=0.5,
             label="resonance band" if k == 0 else None)


# --- map --------------------------------------------------------------------------------------

def varying_in_cells(study: Study, df: pl.DataFrame, keys: list[str]) -> list[str]:
    """Inputs other than `keys` that take several values inside one group of `keys`."""
    others = [k for k in study.inputs if k not in keys]
    if not others:
        return []
    counts = df.group_by(keys).agg(pl.col(k).n_unique().alias(k) for k in others)
    vary = [k for k in others if int(counts[k].max()) > 1]
    if "oil" in vary:  # the oil's properties follow the oil: name the oil only
        per_oil = df.group_by([*keys, "oil"]).agg(pl.col(k).n_unique() for k in OIL_PROPERTIES if k in df.columns)
        vary = [k for k in vary if not (k in OIL_PROPERTIES and int(per_oil[k].max()) == 1)]
    return vary


def flag_label(color: str, agg: str | None) -> str:
    """The colour-bar label of a true/false column: what the aggregate of a cell means."""
    return {None: f"{color} (1 = yes)", "mean": f"share of the cell's runs with {color}",
            "median": f"median of {color} over the cell's runs (1 = yes)",
            "max": f"{color} in any run of the cell (1 = yes)",
            "min": f"{color} in every run of the cell (1 = yes)"}[agg]


def map_cells(df: pl.DataFrame, x: str, y: str, color: str, agg: str | None) -> pl.DataFrame:
    ok = pl.col("status") == "ok" if "status" in df.columns else pl.lit(True)
    val = pl.col(color).cast(pl.Float64).filter(ok).fill_nan(None)
    a = {"mean": val.mean(), "median": val.median(), "min": val.min(), "max": val.max(), None: val.first()}[agg]
    cav = pl.col("cavitation").any() if "cavitation" in df.columns else pl.lit(False)
    return (df.with_columns(pl.col(x).cast(pl.Float64).round(12).alias("_x"), pl.col(y).cast(pl.Float64).round(12).alias("_y"))
            .group_by("_x", "_y").agg(pl.len().alias("n"), ok.sum().alias("n_ok"), cav.alias("cav"), a.alias("v"))
            .sort("_x", "_y"))


def is_scattered(df: pl.DataFrame, x: str, y: str) -> bool:
    """Sampled (not gridded) points: far more (x, y) lattice cells than points."""
    nx, ny = df[x].n_unique(), df[y].n_unique()
    return nx * ny > 4 * df.select(x, y).unique().height and nx > 12


def map_figure(study: Study, x: str, y: str, color: str, facet: list[str] | None = None,
               where: list[str] | None = None, agg: str | None = None, scale: str = "auto",
               cmap: str | None = None, title: str | None = None, fig=None, df: pl.DataFrame | None = None,
               subtitle: bool = True, facet_rows: bool = False, hatch: bool = True):
    """The map figure; with `fig` (a Figure or SubFigure) it draws into it. `df` replaces the runs
    table (a pre-selected subset); the varying-key check applies to it. A margin colour
    (resonance_margin) is diverging and centred on 0; a frequency colour has the spec's resonance
    bands drawn (contours on the panels, shaded on the colour bar); `hatch=False` leaves the
    cavitation hatch out."""
    facet = list(facet or [])
    check_columns(study, [x, y, color, *facet], "column")
    for c, w in ((x, "--x"), (y, "--y"), (color, "--color")):
        if c != color or study.runs.schema[c] != pl.Boolean:
            ensure_numeric(study, c, w)
    if len({x, y, *facet}) != 2 + len(facet):
        raise UsageError("--x, --y and --facet must name different columns")
    if agg is not None and agg not in AGGS:
        raise UsageError(f"--agg {agg}: one of {', '.join(AGGS)}")
    df = apply_where(study, study.runs if df is None else df, where)
    vary = varying_in_cells(study, df, [x, y, *facet])
    if vary and agg is None:
        desc = "; ".join(f"{k} ({df[k].n_unique()} values: {', '.join(fmt(v, k, study.units) for v in values_of(df, k)[:4])}"
                         f"{', …' if df[k].n_unique() > 4 else ''})" for k in vary)
        raise UsageError(
            f"map {x} × {y}: these inputs vary inside a cell and would be averaged: {desc}. "
            f"Facet them (--facet {','.join(facet + vary[:2])}), filter them (--where \"{vary[0]} == "
            f"{values_of(df, vary[0])[0]!r}\"), or aggregate explicitly (--agg mean|median|min|max)"
            .replace("'", "" if study.runs.schema[vary[0]].is_numeric() else "'"))
    grid, nrows, ncols = facet_panels(df, facet, rows=facet_rows, units=study.units)
    scattered = is_scattered(df, x, y)
    cells = {}
    allv = []
    for row in grid:
        for t, sub in row:
            if sub.is_empty():
                continue
            c = map_cells(sub, x, y, color, agg if vary else None)
            cells[t] = c
            allv.append(c["v"].cast(pl.Float64).fill_null(np.nan).to_numpy())
    allv = np.concatenate(allv) if allv else np.array([np.nan])
    norm, used, extend = choose_norm(allv, scale, study.units.get(color, "-"))
    share = df.schema[color] == pl.Boolean  # a flag: the map shows the share of flagged runs per cell
    cmap = cmap or ("Reds" if share else "viridis" if color.startswith("f_") else "magma" if "ampl" in color else "cividis")
    if share:
        norm, used, extend = Normalize(0, 1), "linear", "neither"
    _, fx = display_unit(x, study.units.get(x, "-"))
    _, fy = display_unit(y, study.units.get(y, "-"))
    _, fc = display_unit(color, study.units.get(color, "-"))
    if fc != 1.0:
        norm = type(norm)(norm.vmin * fc, norm.vmax * fc)
    margin = is_margin(color) and not share
    if margin:
        fin = allv[np.isfinite(allv)] * fc
        norm = centred_norm(float(fin.min()) if fin.size else -1.0, float(fin.max()) if fin.size else 1.0)
        used, extend = "linear", "neither"
        cmap = "RdBu" if cmap in ("cividis", None) else cmap
    bands = study.bands if is_frequency(color, study.units) else []
    n_band_cells = 0
    w, h = min(5.2 * ncols, 18), min(4.2 * nrows, 16)
    if fig is None:
        fig = plt.figure(figsize=(w + 1.4, h + 1.2), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    mappable = None
    n_cav = n_cells = n_failed = n_nan = 0
    for i, row in enumerate(grid):
        for j in range(ncols):
            ax = axes[i][j]
            if j >= len(row):
                ax.set_visible(False)
                continue
            t, sub = row[j]
            ax.set_title(t, fontsize=10)
            ax.set_xlabel(label(x, study.units))
            ax.set_ylabel(label(y, study.units))
            if t not in cells:
                ax.text(0.5, 0.5, "no runs", ha="center", va="center", transform=ax.transAxes, color="0.4")
                continue
            c = cells[t]
            n_failed += int(c["n"].sum() - c["n_ok"].sum())
            xs = c["_x"].to_numpy() * fx
            ys = c["_y"].to_numpy() * fy
            v = c["v"].cast(pl.Float64).fill_null(np.nan).to_numpy() * fc
            cav = c["cav"].to_numpy() & (not share)
            n_cav += int(cav.sum())
            cav = cav & hatch
            n_cells += len(c)
            n_nan += int((~np.isfinite(v)).sum())
            ax.set_facecolor("0.88")
            if scattered:
                mappable = ax.scatter(xs, ys, c=v, cmap=cmap, norm=norm, s=30, edgecolors="none", zorder=2)
                if cav.any():
                    ax.scatter(xs[cav], ys[cav], s=70, facecolors="none", edgecolors="black", marker="s",
                               linewidths=0.9, zorder=3, hatch="////")
                bad = ~np.isfinite(v)
                if bad.any():
                    ax.scatter(xs[bad], ys[bad], marker="x", color="0.3", s=25, zorder=3)
            else:
                ux, uy = np.unique(xs), np.unique(ys)
                ix = {val: k for k, val in enumerate(ux)}
                iy = {val: k for k, val in enumerate(uy)}
                g = np.full((len(uy), len(ux)), np.nan)
                cg = np.zeros_like(g, dtype=bool)
                for a, b, val, cv in zip(xs, ys, v, cav):
                    g[iy[b], ix[a]] = val
                    cg[iy[b], ix[a]] = cv
                ex, ey = edges(ux), edges(uy)
                mappable = ax.pcolormesh(ex, ey, np.ma.masked_invalid(g), cmap=cmap, norm=norm, shading="flat")
                for lo, hi in bands:
                    inside = (g >= lo * fc) & (g <= hi * fc)
                    n_band_cells += int(inside.sum())
                    if len(ux) >= 2 and len(uy) >= 2 and np.isfinite(g).sum() >= 4:
                        ax.contour(ux, uy, np.ma.masked_invalid(g), levels=sorted({lo * fc, hi * fc}), colors="black",
                                   linewidths=1.2, linestyles=["--", "-"][:len({lo, hi})], zorder=4)
                hatch_cells(ax, [Rectangle((ex[a], ey[b]), ex[a + 1] - ex[a], ey[b + 1] - ey[b])
                                 for b, a in zip(*np.nonzero(cg))])
                ax.set_xlim(ex[0], ex[-1])
                ax.set_ylim(ey[0], ey[-1])
                if len(ux) <= 10:
                    ax.set_xticks(ux, [f"{v:.4g}" for v in ux])
                if len(uy) <= 10:
                    ax.set_yticks(uy, [f"{v:.4g}" for v in uy])
                ax.tick_params(axis="x", labelrotation=0)
    if mappable is not None:
        cb = fig.colorbar(mappable, ax=axes, shrink=0.9, aspect=30, extend=extend)
        if used == "log":
            plain_ticks(cb)
        if bands:
            draw_bands_on_colorbar(cb, bands, fc)
        agg_word = f"{agg} of " if (vary and agg) else ""
        if share:
            cb.set_label(flag_label(color, agg if vary else None))
        elif margin:
            cb.set_label(agg_word + label(color, study.units) + " (0 = on the edge: red inside, blue outside)")
        else:
            cb.set_label(agg_word + label(color, study.units) + (" (log scale)" if used == "log" else ""))
    handles, labels = [], []
    if bands:
        handles.append(plt.Line2D([], [], color="black", lw=1.2))
        labels.append("resonance band " + ", ".join(f"{lo:g}–{hi:g} Hz" for lo, hi in bands)
                      + f" (contours; {n_band_cells} cell(s) inside)")
    if n_cav:
        handles.append(Patch(facecolor="none", edgecolor="none") if not hatch else CAV_HANDLE if not scattered
                       else plt.Line2D([], [], marker="s", ls="", mfc="none", mec="k"))
        labels.append(f"cavitation (p < p_cav in {'any run of ' if vary and agg else ''}the cell): {n_cav} of {n_cells}"
                      + ("" if hatch else " (not hatched)"))
    if n_nan or n_failed:
        handles.append(Patch(facecolor="0.88", edgecolor="0.6"))
        labels.append(f"no ok run / NaN: {n_nan} cell(s)" + (f" ({n_failed} failed run(s) left out)" if n_failed else ""))
    fig.legend(handles, labels, loc="outside lower center", ncol=2, frameon=False, fontsize=9)
    how = []
    if where:
        how.append("where " + " and ".join(where))
    if vary and agg:
        how.append(f"{agg} over {', '.join(vary)}")
    if scattered:
        how.append("each marker one run")
    fig.suptitle((title or f"{color} over {x} × {y}") + (f"  ({'; '.join(how)})" if how else "")
                 + (f"\n{version_line(study)}" if subtitle else ""), fontsize=11)
    return fig


# --- scatter ----------------------------------------------------------------------------------

def scatter_figure(study: Study, x: str, y: str, color: str | None = None, facet: list[str] | None = None,
                   where: list[str] | None = None, logx: bool = False, logy: bool = False, title: str | None = None):
    facet = list(facet or [])
    check_columns(study, [x, y, *([color] if color else []), *facet], "column")
    ensure_numeric(study, x, "--x")
    ensure_numeric(study, y, "--y")
    df = apply_where(study, study.runs, where)
    ok = df.filter(pl.col("status") == "ok") if "status" in df.columns else df
    n_failed = df.height - ok.height
    grid, nrows, ncols = facet_panels(ok, facet, units=study.units)
    _, fx = display_unit(x, study.units.get(x, "-"))
    _, fy = display_unit(y, study.units.get(y, "-"))
    fig, axes = plt.subplots(nrows, ncols, figsize=(min(5.4 * ncols, 18) + 1.2, min(4.2 * nrows, 16) + 1.2),
                             layout="constrained", squeeze=False)
    cat = color is not None and not ok.schema[color].is_numeric()
    cats = values_of(ok, color) if cat else []
    palette = plt.get_cmap("tab10")
    norm = None
    if color and not cat:
        _, fc = display_unit(color, study.units.get(color, "-"))
        cv = ok[color].cast(pl.Float64).to_numpy() * fc
        norm, _, _ = choose_norm(cv, "auto", study.units.get(color, "-"))
        if is_margin(color):
            fin = cv[np.isfinite(cv)]
            norm = centred_norm(float(fin.min()) if fin.size else -1.0, float(fin.max()) if fin.size else 1.0)
    scmap = "RdBu" if color and is_margin(color) else "viridis"
    mappable = None
    n_cav = 0
    for i, row in enumerate(grid):
        for j in range(ncols):
            ax = axes[i][j]
            if j >= len(row):
                ax.set_visible(False)
                continue
            t, sub = row[j]
            ax.set_title(t, fontsize=10)
            xs = sub[x].cast(pl.Float64).to_numpy() * fx
            ys = sub[y].cast(pl.Float64).to_numpy() * fy
            size = 22 if sub.height < 2000 else 6
            if cat:
                for k, cval in enumerate(cats):
                    m = (sub[color] == cval).to_numpy()
                    ax.scatter(xs[m], ys[m], s=size, color=palette(k % 10), label=str(cval), alpha=0.8, edgecolors="none")
            elif color:
                mappable = ax.scatter(xs, ys, s=size, c=sub[color].cast(pl.Float64).to_numpy() * fc, cmap=scmap,
                                      norm=norm, edgecolors="none")
            else:
                ax.scatter(xs, ys, s=size, color="#1f77b4", alpha=0.8, edgecolors="none")
            if "cavitation" in sub.columns:
                cm = sub["cavitation"].to_numpy()
                n_cav += int(cm.sum())
                if cm.any():
                    ax.scatter(xs[cm], ys[cm], s=size * 2.6, marker="o", facecolors="none", edgecolors="black",
                               linewidths=0.7, hatch="//////", zorder=3)
            if y.startswith("p_") and study.units.get(y) == "Pa":
                shade_pressure(ax, fy, ok)
            if is_frequency(y, study.units):
                draw_bands_on_axis(ax, study.bands, "y", fy)
            if is_frequency(x, study.units):
                draw_bands_on_axis(ax, study.bands, "x", fx)
            if is_margin(y):
                ax.axhline(0.0, color="black", lw=0.8, zorder=1)
            ax.set_xlabel(label(x, study.units))
            ax.set_ylabel(label(y, study.units))
            if logx:
                ax.set_xscale("log")
            if logy:
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
    handles, labels = [], []
    if cat:
        handles += [plt.Line2D([], [], marker="o", ls="", color=palette(k % 10)) for k in range(len(cats))]
        labels += [f"{color} = {c}" for c in cats]
    if n_cav:
        handles.append(plt.Line2D([], [], marker="o", ls="", mfc="none", mec="black"))
        labels.append(f"cavitation flagged: {n_cav} run(s)")
    if study.bands and (is_frequency(x, study.units) or is_frequency(y, study.units)):
        handles.append(Patch(facecolor="#f4a261", alpha=0.25, edgecolor="#b5651d"))
        labels.append("resonance band " + ", ".join(f"{lo:g}–{hi:g} Hz" for lo, hi in study.bands))
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=min(len(handles), 4), frameon=False, fontsize=9)
    if mappable is not None:
        fig.colorbar(mappable, ax=axes, shrink=0.9, aspect=30).set_label(label(color, study.units))
    how = [f"{ok.height:,} ok runs"]
    if n_failed:
        how.append(f"{n_failed} failed left out")
    if where:
        how.append("where " + " and ".join(where))
    fig.suptitle((title or f"{y} against {x}") + f"  ({'; '.join(how)})\n{version_line(study)}", fontsize=11)
    return fig


def shade_pressure(ax, f: float, df: pl.DataFrame | None = None, p_cav: float | None = None, legend: bool = False):
    """Hatch p < p_cav (cavitation flagged) and p < -1 atm (below vacuum, not physical) on a pressure axis."""
    if p_cav is None:
        p_cav = float(df["p_cav"].max()) if df is not None and "p_cav" in df.columns else -1e5
    lo, hi = ax.get_ylim()
    floor = min(lo, -P_ATM * f * 1.5)
    if lo < p_cav * f:
        ax.axhspan(floor, p_cav * f, facecolor="#fdd", edgecolor="#c55", hatch="///", linewidth=0, alpha=0.45, zorder=0,
                   label=f"p < p_cav = {p_cav * f:g} {'MPa' if f == 1e-6 else ''}: cavitation flagged" if legend else None)
    if lo < -P_ATM * f:
        ax.axhspan(floor, -P_ATM * f, facecolor="none", edgecolor="#a00", hatch="xx", linewidth=0, alpha=0.6, zorder=0,
                   label="p < −1 atm gauge: below vacuum, not physical" if legend else None)
    ax.set_ylim(lo, hi)


# --- timeseries -------------------------------------------------------------------------------

def envelope(t: np.ndarray, y: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin centres, min, max) of y over bins of `width` seconds."""
    idx = np.floor((t - t[0]) / width).astype(np.int64)
    nb = int(idx[-1]) + 1
    lo = np.full(nb, np.inf)
    hi = np.full(nb, -np.inf)
    np.minimum.at(lo, idx, y)
    np.maximum.at(hi, idx, y)
    c = t[0] + (np.arange(nb) + 0.5) * width
    n = np.bincount(idx, minlength=nb)
    keep = np.isfinite(lo) & (n >= 0.5 * np.median(n[n > 0]))
    return c[keep], lo[keep], hi[keep]


def parse_runs(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise UsageError(f"--runs {text!r}: expected run ids like 3,17 or 0-5")
        a = int(m.group(1))
        b = int(m.group(2) or a)
        out += list(range(a, b + 1))
    if not out:
        raise UsageError("--runs: no run id given")
    return out


LINESTYLES = ("-", "--", "-.", ":")


def timeseries_figure(study: Study, run_ids: list[int], zoom: float | None = None, title: str | None = None,
                      max_runs: int = 8, colors: dict[int, str] | None = None):
    if not study.has_timeseries:
        raise UsageError(f"{study.path} has no time series ({study.path / 'timeseries'}/part-*.parquet): "
                         "run the sweep with `[output] timeseries = true` in its spec")
    if len(run_ids) > max_runs:
        raise UsageError(f"--runs: at most {max_runs} runs in one figure ({len(run_ids)} given)")
    known = set(study.runs["run_id"].to_list())
    bad = [r for r in run_ids if r not in known]
    if bad:
        ids = study.runs["run_id"]
        raise UsageError(f"--runs: run {bad[0]} is not in {study.path} (run_id {ids.min()}–{ids.max()}, {len(ids):,} runs)")
    ts_files = part_files(study.path, "timeseries")
    ts = pl.scan_parquet([str(f) for f in ts_files]).filter(pl.col("run_id").is_in(run_ids)).collect().sort("run_id", "t")
    missing = [r for r in run_ids if r not in set(ts["run_id"].unique().to_list())]
    if missing:
        raise UsageError(f"--runs: run {missing[0]} has no time series in {study.path / 'timeseries'}")
    tu = study.ts_units
    for c in ("p_lower", "p_upper", "x", "t"):
        if c not in ts.columns:
            raise DatasetError(f"time series lacks the column {c}")
    fp = display_unit("p_lower", tu.get("p_lower", "Pa"))[1]
    runs = {r["run_id"]: r for r in study.runs.filter(pl.col("run_id").is_in(run_ids)).iter_rows(named=True)}
    palette = plt.get_cmap("tab10")
    colors = colors or {rid: palette(k % 10) for k, rid in enumerate(run_ids)}

    fig, axes = plt.subplots(3, 2, figsize=(14, 10.5), layout="constrained", width_ratios=(1.35, 1))
    (ax_x, ax_dx), (ax_pl, ax_pl_z), (ax_pu, ax_pu_z) = axes
    t_moves = sorted({float(runs[r].get("t_move", np.nan)) for r in run_ids})
    t_stop = t_moves[0]
    f_max = max((runs[r].get("f_d_lin") or np.nan) for r in run_ids)
    t_all = ts["t"].to_numpy()
    dur = float(t_all.max() - t_all.min())
    def bin_width(rid):  # 1.5 periods of the run's own frequency (a full swing in every bin)
        f = runs[rid].get("f_d_lin")
        return max(dur / 600, 1.5 / f) if f is not None and np.isfinite(f) and f > 0 else dur / 300

    widths = {rid: bin_width(rid) for rid in run_ids}
    width = min(widths.values())
    use_env = (ts.height / len(run_ids)) > 1200 and dur / width < 0.5 * ts.height / len(run_ids)
    if zoom is None:  # about ten periods of the fastest run, 0.5-3 s
        zoom = float(np.clip(10 / f_max, 0.5, 3.0)) if np.isfinite(f_max) and f_max > 0 else 2.0
        zoom = float(f"{zoom:.1g}")
    zlo, zhi = t_stop - 0.1 * zoom, t_stop + zoom
    dx_lim = 0.0
    pmins = []
    p_cav = min(float(runs[r].get("p_cav", -1e5)) for r in run_ids)
    handles, labels = [], []
    for k, rid in enumerate(run_ids):
        run = runs[rid]
        d = ts.filter(pl.col("run_id") == rid)
        t = d["t"].to_numpy()
        c = colors[rid]
        ls = LINESTYLES[k % len(LINESTYLES)]
        for ax, col, f in ((ax_x, "x", 1.0), (ax_pl, "p_lower", fp), (ax_pu, "p_upper", fp)):
            y = d[col].to_numpy() * f
            if use_env:
                tc, lo, hi = envelope(t, y, widths[rid])
                ax.fill_between(tc, lo, hi, color=c, alpha=0.16, lw=0, zorder=1 + k * 0.01)
                for edge in (lo, hi):
                    ax.plot(tc, edge, color=c, lw=0.9, ls=ls, zorder=3 + k * 0.01)
            else:
                ax.plot(t, y, color=c, lw=0.9, ls=ls, zorder=3 + k * 0.01)
            if col != "x":
                pmins.append(float(y.min()))
        z = d.filter((pl.col("t") >= zlo) & (pl.col("t") <= zhi))
        tz = z["t"].to_numpy()
        xn = run.get("x_nominal", float(d["x"][-1]))
        dx = (z["x"].to_numpy() - xn) * 1e3
        ax_dx.plot(tz, dx, color=c, lw=1.1, ls=ls, zorder=3 + k)
        post = dx[tz >= t_stop]
        if post.size:
            dx_lim = max(dx_lim, float(np.abs(post).max()))
        for ax, col in ((ax_pl_z, "p_lower"), (ax_pu_z, "p_upper")):
            ax.plot(tz, z[col].to_numpy() * fp, color=c, lw=1.1, ls=ls, zorder=3 + k)
        shown = [k for k in study.design_keys if k in run]
        desc = [f"run {rid}"] + [f"{key} = {fmt(run[key], key, study.units)}" for key in shown]
        metrics = []
        for key in ("f_d_lin", "f_sim", "x_amplitude"):
            if key in run and run[key] is not None:
                metrics.append(f"{key} {fmt(run[key], key, study.units)}")
        if run.get("cavitation"):
            metrics.append("CAVITATION")
        if run.get("status", "ok") != "ok":
            metrics.append("FAILED")
        handles.append(plt.Line2D([], [], color=c, ls=ls, lw=1.6))
        labels.append(", ".join(desc) + ("  —  " + ", ".join(metrics) if metrics else ""))

    for ax in axes.flat:
        for tm in t_moves:
            ax.axvline(tm, color="k", lw=1.0, ls="--", zorder=4)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(label("t", tu))
    for ax in (ax_x, ax_pl, ax_pu):
        ax.set_xlim(float(t_all.min()), float(t_all.max()))
    for ax in (ax_dx, ax_pl_z, ax_pu_z):
        ax.set_xlim(zlo, zhi)
    if dx_lim > 0:
        ax_dx.set_ylim(-1.3 * dx_lim, 1.3 * dx_lim)
    for ax in (ax_pl, ax_pu, ax_pl_z, ax_pu_z):
        lo, hi = ax.get_ylim()
        # Keep the physical range readable: far below vacuum only the hatch shows (min in the legend).
        floor = -P_ATM * fp - 0.3 * (hi + P_ATM * fp)
        if lo < floor:
            ax.set_ylim(floor, hi)
        shade_pressure(ax, fp, p_cav=p_cav, legend=(ax is ax_pl or ax is ax_pu))
    env = ((f" (envelope: min–max per {width:.2g} s)" if len(set(widths.values())) == 1 else
            " (envelope: min–max per 1.5 periods)") if use_env else "")
    ax_x.set_title("piston position x(t), whole record" + env, fontsize=10)
    ax_x.set_ylabel(label("x", tu))
    ax_dx.set_title(f"x − x_nominal after the stop, first {zoom:g} s", fontsize=10)
    ax_dx.set_ylabel("x − x_nominal [mm]")
    ax_pl.set_title("lower (cap-side) chamber pressure" + env, fontsize=10)
    ax_pu.set_title("upper (rod-side) chamber pressure" + env, fontsize=10)
    ax_pl_z.set_title(f"p_lower after the stop, first {zoom:g} s", fontsize=10)
    ax_pu_z.set_title(f"p_upper after the stop, first {zoom:g} s", fontsize=10)
    for ax in (ax_pl, ax_pl_z):
        ax.set_ylabel(label("p_lower", tu))
    for ax in (ax_pu, ax_pu_z):
        ax.set_ylabel(label("p_upper", tu))
    ph, pl_ = [], []
    for ax in (ax_pl, ax_pu):
        h_, l_ = ax.get_legend_handles_labels()
        for hh, ll in zip(h_, l_):
            if ll not in pl_:
                ph.append(hh)
                pl_.append(ll)
    if pmins and min(pmins) < -P_ATM * fp:
        ph.append(Patch(facecolor="none", edgecolor="none"))
        pl_.append(f"lowest model pressure {min(pmins):.3g} MPa (drawn as computed; no cavitation physics)")
    handles += [plt.Line2D([], [], color="k", ls="--")] + ph
    labels += [f"stop: t = t_move = {', '.join(f'{t:g}' for t in t_moves)} s"] + pl_
    fig.legend(handles, labels, loc="outside lower center", ncol=1, fontsize=9, frameon=False)
    fig.suptitle((title or f"Time series of run{'s' if len(run_ids) > 1 else ''} {', '.join(map(str, run_ids))}")
                 + f"\n{version_line(study)}", fontsize=11)
    return fig


# --- command line -----------------------------------------------------------------------------

def _list(s: str | None) -> list[str]:
    return [p.strip() for p in (s or "").split(",") if p.strip()]


def save(fig, out: Path, dpi: int = 110) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 2)[2])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("timeseries", help="x(t), x - x_nominal after the stop and both pressures of some runs")
    t.add_argument("dataset", type=Path, help="dataset directory written with `[output] timeseries = true`")
    t.add_argument("--runs", required=True, help="run ids, e.g. 3,17 or 0-2")
    t.add_argument("--zoom", type=float, help="seconds after the stop in the zoom panels (default: about 10 periods)")
    t.add_argument("--out", type=Path, help="PNG file to write (default out/figures/timeseries_IDS.png)")
    m = sub.add_parser("map", help="a colour map of one column over two inputs, faceted")
    m.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    m.add_argument("--x", required=True, help="numeric input on the x axis, e.g. H")
    m.add_argument("--y", required=True, help="numeric input on the y axis, e.g. bore")
    m.add_argument("--color", required=True,
                   help="output (or true/false flag) shown as colour, e.g. x_amplitude, f_d_lin, resonance_margin, cavitation")
    m.add_argument("--facet", help="comma-separated keys: rows = the first, columns = the others")
    m.add_argument("--where", action="append", help='filter, e.g. "rod == 0.2 and k_l >= 1" (repeatable)')
    m.add_argument("--agg", choices=AGGS, help="aggregate the runs of a cell over the unfaceted varying inputs")
    m.add_argument("--scale", choices=("auto", "linear", "log"), default="auto",
                   help="colour scale (auto: log for a frequency spanning > 3x, else linear over the 1st-99th percentile)")
    m.add_argument("--no-hatch", action="store_true", help="leave the cavitation hatch out (the legend still counts the cells)")
    m.add_argument("--out", type=Path, help="PNG file to write (default out/figures/map_COLOR_X_Y.png)")
    s = sub.add_parser("scatter", help="one marker per run")
    s.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    s.add_argument("--x", required=True, help="numeric column on the x axis, e.g. H")
    s.add_argument("--y", required=True, help="numeric column on the y axis, e.g. x_amplitude")
    s.add_argument("--color", help="column shown as colour (categorical: one colour per value)")
    s.add_argument("--facet", help="comma-separated keys: rows = the first, columns = the others")
    s.add_argument("--where", action="append", help='filter, e.g. "rod == 0.2 and k_l >= 1" (repeatable)')
    s.add_argument("--logx", action="store_true", help="logarithmic x axis")
    s.add_argument("--logy", action="store_true", help="logarithmic y axis")
    s.add_argument("--out", type=Path, help="PNG file to write (default out/figures/scatter_Y_X.png)")
    return ap


def main(argv: list[str] | None = None) -> None:
    a = parser().parse_args(argv)

    study = load_study(a.dataset)
    default_dir = Path("out/figures")
    if a.cmd == "timeseries":
        ids = parse_runs(a.runs)
        fig = timeseries_figure(study, ids, zoom=a.zoom)
        out = a.out or default_dir / f"timeseries_{'_'.join(map(str, ids))}.png"
    elif a.cmd == "map":
        fig = map_figure(study, a.x, a.y, a.color, _list(a.facet), a.where, a.agg, a.scale, hatch=not a.no_hatch)
        out = a.out or default_dir / f"map_{a.color}_{a.x}_{a.y}.png"
    else:
        fig = scatter_figure(study, a.x, a.y, a.color, _list(a.facet), a.where, a.logx, a.logy)
        out = a.out or default_dir / f"scatter_{a.y}_{a.x}.png"
    print(save(fig, out))


def run_cli(fn, *args) -> None:
    try:
        fn(*args)
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    run_cli(main)
