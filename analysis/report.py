#!/usr/bin/env python3
"""One self-contained HTML report for any hydrosweep dataset.

    python analysis/report.py DATASET_DIR --out report.html [--x rod --y bore --facet p_back]

When DATASET_DIR/envelope/envelope.parquet exists (written by `hydrosweep envelope DIR`), the page
opens with the verdict: the feasible designs, the nearest misses with the criterion that fails and
by how much, and a feasibility map over two design keys (`--x`, `--y`, `--facet`; by default the
envelope's design keys in order: y the first, x the second, facets the third) coloured by the
margin of the binding criterion, diverging and centred on 0 (blue passes, red fails).

The page has no external resources (plots are embedded as base64 PNG, the CSS is inline) so it can
be mailed or archived as one file. It holds: a summary; the study's provenance (spec text, its
sha256 checked against the text, versions, part files); the inputs that vary; the range of every
output; the worst designs (largest swing x_amplitude, lowest chamber pressure, and the designs with
the least resonance_margin when that column exists); below-vacuum designs with the pointer to the
air-in-oil extension term; the cavitating share overall and per varying input (binned beyond 6
values); design maps (--map-x/--map-y/--map-facet, else the envelope's design keys, else chosen
from the varying inputs; band contours on frequency maps, margins centred on 0, --no-hatch); the
worst runs' time series when the dataset has them; and the sensitivity ranking when
DATASET_DIR/sensitivity/indices.parquet exists (outputs: --outputs, else the criterion columns and
the headline outputs, constant ones left out; with distribution.parquet, the distribution and the
exceedance probabilities).

Exit code 2 with a message when DATASET_DIR is not a dataset.
"""

from __future__ import annotations

import argparse
import base64
import datetime as dt
import hashlib
import html
import io
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot  # noqa: E402
from hsdata import DatasetError, part_files  # noqa: E402
from plot import Study, fmt, label, load_study  # noqa: E402

MEANING = {
    "x_amplitude": "oscillation amplitude after the stop",
    "f_d_lin": "damped natural frequency of the linearised hold",
    "f_n_lin": "undamped natural frequency (linear)",
    "f_sim": "simulated oscillation frequency",
    "zeta_lin": "damping ratio (linear)",
    "zeta_sim": "damping ratio (simulated)",
    "k_hyd": "hydraulic stiffness at x_nominal",
    "x_stop": "position at the stop",
    "x_center": "centre of the hold oscillation",
    "x_nominal": "nominal stop position",
    "position_error": "x_center − x_nominal",
    "t_settle": "settling time after the stop (5 % band)",
    "v_max": "largest |velocity|",
    "p_lower_max": "highest lower-chamber pressure",
    "p_lower_min": "lowest lower-chamber pressure",
    "p_upper_max": "highest upper-chamber pressure",
    "p_upper_min": "lowest upper-chamber pressure",
    "damping_c": "viscous damping of the gap (Eq. 13)",
    "area_lower": "lower chamber area",
    "area_upper": "upper chamber area",
    "resonance_margin": "distance from the resonance band",
}
CSS = """
:root { --ink:#1d2733; --mute:#5b6878; --line:#dde3ea; --bg:#f6f8fa; --accent:#0b5cad; --bad:#b42318; --warn:#b54708; --good:#067647; }
* { box-sizing: border-box; }
body { margin:0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Liberation Sans", "DejaVu Sans", sans-serif; color:var(--ink); background:#fff; }
header { background: linear-gradient(90deg,#0b3d6e,#0b5cad); color:#fff; padding:28px 0 22px; }
.wrap { max-width: 1180px; margin: 0 auto; padding: 0 28px; }
header h1 { margin:0 0 4px; font-size:28px; font-weight:650; letter-spacing:.2px; }
header p { margin:2px 0; opacity:.92; }
header .meta { font-size:13px; opacity:.8; }
nav { background:var(--bg); border-bottom:1px solid var(--line); font-size:14px; }
nav a { color:var(--accent); text-decoration:none; margin-right:18px; line-height:40px; }
h2 { font-size:21px; margin:38px 0 10px; padding-bottom:6px; border-bottom:2px solid var(--line); }
h3 { font-size:16px; margin:22px 0 8px; }
p.note, .note { color:var(--mute); font-size:13.5px; }
.cards { display:grid; grid-template-columns: repeat(auto-fill, minmax(200px,1fr)); gap:12px; margin:22px 0 6px; }
.card { border:1px solid var(--line); border-radius:10px; padding:12px 14px; background:#fff; box-shadow:0 1px 2px rgba(16,24,40,.05); }
.card .k { font-size:12px; text-transform:uppercase; letter-spacing:.6px; color:var(--mute); }
.card .v { font-size:22px; font-weight:650; margin-top:2px; }
.card .s { font-size:12.5px; color:var(--mute); }
.card.bad .v { color:var(--bad); } .card.warn .v { color:var(--warn); } .card.good .v { color:var(--good); }
ul.findings { margin:10px 0 0; padding-left:20px; } ul.findings li { margin:3px 0; }
table { border-collapse:collapse; width:100%; font-size:13.5px; margin:8px 0 4px; }
th, td { padding:6px 10px; border-bottom:1px solid var(--line); text-align:left; vertical-align:top; }
th { background:var(--bg); font-weight:600; white-space:nowrap; }
tbody tr:nth-child(even) { background:#fbfcfd; }
td.n, th.n { text-align:right; font-variant-numeric: tabular-nums; white-space:nowrap; }
code, pre, .mono { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size:12.5px; }
pre { background:var(--bg); border:1px solid var(--line); border-radius:8px; padding:12px 14px; overflow:auto; max-height:420px; }
.tag { display:inline-block; white-space:nowrap; padding:0 7px; border-radius:9px; font-size:12px; font-weight:600; }
.tag.bad { background:#fee4e2; color:var(--bad); } .tag.ok { background:#dcfae6; color:var(--good); } .tag.warn { background:#fef0c7; color:var(--warn); }
.grid { display:grid; grid-template-columns: repeat(auto-fill, minmax(340px, 1fr)); gap: 4px 18px; }
.grid figure { margin:10px 0; }
figure { margin:14px 0 22px; } figure img { max-width:100%; border:1px solid var(--line); border-radius:8px; }
figcaption { color:var(--mute); font-size:13px; margin-top:4px; }
.bar { display:inline-block; height:10px; background:var(--accent); border-radius:3px; vertical-align:middle; }
footer { margin:40px 0 30px; color:var(--mute); font-size:12.5px; border-top:1px solid var(--line); padding-top:12px; }
details summary { cursor:pointer; color:var(--accent); }
"""


CAV_NOTE = """<p class="note">Cavitation: a chamber below p_cav. The model has no cavitation physics: such pressures are
computed as if the oil could take tension, and below −1 atm gauge they are not physical.</p>"""


def esc(s) -> str:
    return html.escape(str(s))


def png(fig, dpi: int = 80) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def figure(fig, caption: str, alt: str) -> str:
    return (f'<figure><img alt="{esc(alt)}" src="data:image/png;base64,{png(fig)}">'
            f"<figcaption>{caption}</figcaption></figure>")


def small_figures(figs: list[str]) -> str:
    """Single-panel figures side by side."""
    return f'<div class="grid">{"".join(figs)}</div>' if figs else ""


def table(head: list[str], rows: list[list], numeric: set[int] | None = None) -> str:
    numeric = numeric or set()
    h = "".join(f'<th class="n">{esc(c)}</th>' if i in numeric else f"<th>{esc(c)}</th>" for i, c in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td class="n">{c}</td>' if i in numeric else f"<td>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def card(k: str, v: str, s: str = "", cls: str = "") -> str:
    return f'<div class="card {cls}"><div class="k">{esc(k)}</div><div class="v">{v}</div><div class="s">{s}</div></div>'


def design_of(study: Study, row: dict, limit: int | None = None) -> str:
    keys = study.design_keys
    parts = [f"{k} = {esc(fmt(row[k], k, study.units))}" for k in keys[:limit]]
    if limit is not None and len(keys) > limit:
        parts.append("…")
    return ", ".join(parts) or "the base design"


OPERATING = ("H", "direction")  # operating conditions by default (the hold position, the way of travel)


def design_keys_of(study: Study) -> list[str]:
    """The design keys: the envelope's (`hydrosweep envelope`, `[envelope] design`), else every
    varying input other than the operating conditions H and direction."""
    env = (study.spec.get("envelope") or {}).get("design")
    p = study.path / "envelope" / "envelope.parquet"
    if p.is_file():
        import pyarrow.parquet as pq
        meta = pq.read_schema(p).metadata or {}
        env = json.loads(meta.get(b"hydrosweep.envelope", b"{}").decode()).get("design_keys") or env
    if env and all(k in study.runs.columns for k in env):
        return list(env)
    return [k for k in study.design_keys if k not in OPERATING]


def operating_keys_of(study: Study, keys: list[str]) -> list[str]:
    return [k for k in study.design_keys if k not in keys]


def design_of_keys(study: Study, row: dict, keys: list[str], limit: int | None = None) -> str:
    parts = [f"{k} = {esc(fmt(row[k], k, study.units))}" for k in keys[:limit]]
    if limit is not None and len(keys) > limit:
        parts.append("…")
    return ", ".join(parts) or "the base design"


def least_margin_designs(study: Study, keys: list[str]) -> pl.DataFrame:
    """Per design: the least resonance_margin over its ok runs, the run (and operating keys) where
    it occurs (the first run_id on a tie), runs inside a band (margin < 0) and runs; least first."""
    ok = study.ok().filter(pl.col("resonance_margin").is_not_nan() & pl.col("resonance_margin").is_not_null())
    ops = operating_keys_of(study, keys)
    by = keys or [pl.lit(0).alias("_all")]
    g = (ok.sort("run_id").group_by(by, maintain_order=True)
         .agg(pl.len().alias("n"), (pl.col("resonance_margin") < 0).sum().alias("inside"),
              pl.col("resonance_margin").min().alias("least"),
              pl.col("run_id").get(pl.col("resonance_margin").arg_min()).alias("run_id"),
              *[pl.col(k).get(pl.col("resonance_margin").arg_min()).alias(k + "_at") for k in ops]))
    return g.sort(["least", "run_id"])


# --- sections ---------------------------------------------------------------------------------

def audit_summary(path: Path) -> str:
    """The dataset's accuracy audit (docs/MODEL.md, "The accuracy audit"): runs re-run at
    reference settings, the worst ratio of error to bound, per output; a warning over 1."""
    files = sorted(path.glob("audit.parquet")) + sorted(path.glob("audit-shard-*-of-*.parquet"))
    if not files:
        return '<span class="tag bad">none</span> (off, written before model version 11, or not yet written)'
    a = pl.concat([pl.read_parquet(f) for f in files])
    # A reference that did not converge vouches for nothing: an infinite ratio.
    a = a.with_columns(pl.when(pl.col("reference_converged")).then(pl.col("ratio")).otherwise(float("inf")).alias("r"))
    worst = a["r"].max()
    per = a.group_by("output", maintain_order=True).agg(pl.col("r").max())
    detail = ", ".join(f"{o} {r:.2g}" for o, r in per.iter_rows())
    n = a["run_id"].n_unique()
    tag = ('<span class="tag ok">within every bound</span>' if worst <= 1.0
           else '<span class="tag bad">a run misses its bound: not vouched for</span>')
    return f"{n} runs re-run at reference settings, worst ratio to bound {worst:.3g} {tag} ({esc(detail)})"


def provenance(study: Study) -> tuple[str, dict]:
    meta = study.meta
    spec = meta.get("hydrosweep.spec_toml", "")
    stated = meta.get("hydrosweep.spec_sha256", "")
    computed = hashlib.sha256(spec.encode()).hexdigest()
    files = part_files(study.path, "runs")
    shas = set()
    for f in files:
        from hsdata import file_metadata
        shas.add(file_metadata(f).get("hydrosweep.spec_sha256"))
    manifest = {}
    mpath = study.path / "hydrosweep.json"
    if mpath.is_file():
        try:
            manifest = json.loads(mpath.read_text())
        except json.JSONDecodeError:
            manifest = {}
    ok_sha = stated == computed
    rows = [
        ["study", esc(study.name)],
        ["description", esc(study.spec.get("description", "–"))],
        ["spec file", f"<code>{esc(manifest.get('spec_file', '–'))}</code>"],
        ["spec sha256", f'<code>{esc(stated)}</code> ' + ('<span class="tag ok">matches the text</span>' if ok_sha
                                                           else f'<span class="tag bad">text hashes to {esc(computed[:16])}…</span>')],
        ["parts", f"{len(files)} part file(s) in runs/" + (", all from this spec" if len(shas) == 1 else
                                                        f' <span class="tag bad">{len(shas)} different spec hashes</span>')],
        ["hydrosweep", esc(meta.get("hydrosweep.version", "?"))],
        ["model version", esc(meta.get("hydrosweep.model_version", "?"))],
        ["time series", "yes" if study.has_timeseries else "no"],
        ["dataset", f"<code>{esc(study.path.resolve())}</code>"],
    ]
    if manifest.get("plan_sha256"):
        rows.insert(4, ["plan sha256", f"<code>{esc(manifest['plan_sha256'])}</code>"])
    rows.append(["Accuracy audit", audit_summary(study.path)])
    sa = study.spec.get("sensitivity")
    if sa:
        rows.insert(2, ["design", esc(f"sensitivity: {sa.get('method', '?')}"
                                      + "".join(f", {k} = {v}" for k, v in sa.items() if k != "method"))])
    out = table(["", ""], rows).replace("<thead><tr><th></th><th></th></tr></thead>", "")
    out += f"<details{' open' if len(spec.splitlines()) <= 30 else ''}><summary>spec text ({len(spec.splitlines())} lines)</summary><pre>{esc(spec)}</pre></details>"
    return out, {"sha_ok": ok_sha}


def inputs_section(study: Study) -> str:
    rows = []
    df = study.runs
    for k in study.inputs:
        n = df[k].n_unique()
        if k not in study.varying:
            continue
        if df.schema[k].is_numeric():
            vals = plot.values_of(df, k)
            shown = (", ".join(fmt(v, k, study.units) for v in vals) if n <= 6
                     else f"{fmt(vals[0], k, study.units)} … {fmt(vals[-1], k, study.units)}")
        else:
            shown = ", ".join(map(str, plot.values_of(df, k)))
        rows.append([f"<code>{esc(k)}</code>", esc(plot.display_unit(k, study.units.get(k, '-'))[0]), str(n), esc(shown)])
    at_default = [k for k in study.inputs if k not in study.varying and plot.EXTENSION_DEFAULTS.get(k, object()) == df[k][0]]
    fixed = [f"<code>{esc(k)}</code> = {esc(fmt(df[k][0], k, study.units))}" for k in study.inputs
             if k not in study.varying and k not in at_default]
    if at_default:
        fixed.append(f"the extension terms' keys at their defaults (every term off unless set): "
                     f"{', '.join(f'<code>{esc(k)}</code>' for k in at_default)}")
    out = table(["input", "unit", "values", "range"], rows, {2}) if rows else '<p class="note">No input varies.</p>'
    if fixed:
        out += f'<p class="note">Fixed: {"; ".join(fixed)}.</p>'
    return out


SIMULATED_FIRST = ("x_amplitude", "f_sim", "f_d_lin", "zeta_sim", "t_settle", "position_error", "x_stop", "x_center",
                   "v_max", "p_lower_max", "p_lower_min", "p_upper_max", "p_upper_min", "resonance_margin")


def outputs_section(study: Study) -> str:
    main = [c for c in SIMULATED_FIRST if c in study.outputs] + [c for c in study.outputs if c not in SIMULATED_FIRST
                                                                 and c not in plot.PARAM_KEYS and study.spec.get("model")]
    rest = [c for c in study.outputs if c not in main]
    if not main:
        main, rest = rest, []
    out = output_table(study, main, flags=True)
    if rest:
        out += (f"<details><summary>derived and linear columns ({len(rest)})</summary>"
                f"{output_table(study, rest, flags=False)}</details>")
    return out


def output_table(study: Study, cols: list[str], flags: bool) -> str:
    ok = study.ok()
    rows = []
    for c in cols:
        v = ok[c].cast(pl.Float64)
        nan = int(v.is_nan().sum() + v.is_null().sum())
        f = v.fill_nan(None).drop_nulls()
        if f.is_empty():
            rows.append([f"<code>{esc(c)}</code>", esc(MEANING.get(c, "")), "–", "–", "–", str(nan)])
            continue
        rows.append([f"<code>{esc(c)}</code>", esc(MEANING.get(c, "")), esc(fmt(f.min(), c, study.units)),
                     esc(fmt(f.median(), c, study.units)), esc(fmt(f.max(), c, study.units)), f"{nan:,}" if nan else ""])
    for c in ("cavitation", "resonant") if flags else ():
        if c in ok.columns and ok.schema[c] == pl.Boolean:
            share = float(ok[c].mean()) if ok.height else float("nan")
            rows.append([f"<code>{esc(c)}</code>", "share of ok runs flagged", "", esc(f"{100 * share:.1f} %"), "", ""])
    return table(["output", "meaning", "min", "median", "max", "NaN"], rows, {2, 3, 4, 5})


def worst_section(study: Study) -> tuple[str, list[str], list[str]]:
    """Tables of the worst designs; also summary cards and findings."""
    ok = study.ok()
    out, cards, findings = [], [], []
    if ok.is_empty():
        return '<p class="note">No ok run.</p>', cards, findings

    def top(df, col, desc, n=5, extra=()):
        s = df.filter(pl.col(col).is_not_nan()).sort(col, descending=desc).head(n)
        rows = []
        for r in s.iter_rows(named=True):
            cav = '<span class="tag bad">cavitation</span>' if r.get("cavitation") else ""
            rows.append([str(r["run_id"]), design_of(study, r), esc(fmt(r[col], col, study.units))]
                        + [esc(fmt(r[e], e, study.units)) for e in extra] + [cav])
        return s, rows

    if "x_amplitude" in ok.columns:
        s, rows = top(ok, "x_amplitude", True, extra=[c for c in ("f_d_lin",) if c in ok.columns])
        out.append("<h3>Largest swing after the stop (x_amplitude)</h3>" + table(
            ["run", "design", "x_amplitude"] + (["f_d_lin"] if "f_d_lin" in ok.columns else []) + [""], rows, {0, 2, 3}))
        w = s.row(0, named=True)
        cards.append(card("largest swing", esc(fmt(w["x_amplitude"], "x_amplitude", study.units)),
                          f"run {w['run_id']}: {design_of(study, w, 3)}", "warn"))
        findings.append(f"The largest swing after the stop is <b>{esc(fmt(w['x_amplitude'], 'x_amplitude', study.units))}</b> "
                        f"(run {w['run_id']}: {design_of(study, w)}); the median is "
                        f"{esc(fmt(ok['x_amplitude'].median(), 'x_amplitude', study.units))}.")
    if "p_lower_min" in ok.columns and "p_upper_min" in ok.columns:
        pm = ok.with_columns(pl.min_horizontal("p_lower_min", "p_upper_min").alias("p_min"),
                             pl.when(pl.col("p_lower_min") <= pl.col("p_upper_min")).then(pl.lit("lower"))
                             .otherwise(pl.lit("upper")).alias("chamber"))
        units = dict(study.units, p_min="Pa")
        s = pm.sort("p_min").head(5)
        rows = []
        for r in s.iter_rows(named=True):
            phys = ('<span class="tag bad">below vacuum: not physical</span>' if r["p_min"] < -plot.P_ATM
                    else '<span class="tag warn">cavitation</span>' if r.get("cavitation") else "")
            rows.append([str(r["run_id"]), design_of(study, r), esc(fmt(r["p_min"], "p_min", units)), r["chamber"], phys])
        out.append("<h3>Lowest chamber pressure (gauge)</h3>" + table(["run", "design", "lowest p", "chamber", ""], rows, {0, 2}))
        w = s.row(0, named=True)
        cards.append(card("lowest pressure", esc(fmt(w["p_min"], "p_min", units)),
                          f"{w['chamber']} chamber, run {w['run_id']}", "bad" if w["p_min"] < -plot.P_ATM else ""))
        n_vac = int((pm["p_min"] < -plot.P_ATM).sum())
        if n_vac:
            keys = design_keys_of(study)
            vac = (pm.filter(pl.col("p_min") < -plot.P_ATM).group_by(keys or [pl.lit(0).alias("_all")])
                   .agg(pl.col("p_min").min().alias("p")).sort("p"))
            listed = "; ".join(design_of_keys(study, r, keys) for r in vac.head(5).iter_rows(named=True))
            findings.append(f"<b>{n_vac:,}</b> of {ok.height:,} ok runs compute a chamber pressure below −1 atm gauge "
                            f"(absolute vacuum), in {vac.height:,} design(s): {listed}{' …' if vac.height > 5 else ''}. "
                            "The model has no cavitation physics, so those pressures are not physical: these designs would "
                            "cavitate. The extension terms keep pressures physical: undissolved air in the oil "
                            "(<code>air_fraction</code>, docs/MODEL.md, \"Model extensions\").")
    if "resonance_margin" in ok.columns:
        keys = design_keys_of(study)
        d = least_margin_designs(study, keys)
        rows = []
        for r in d.head(8).iter_rows(named=True):
            where = f"run {r['run_id']}" + "".join(f", {k} = {esc(fmt(r[k + '_at'], k, study.units))}" for k in operating_keys_of(study, keys))
            rows.append([design_of_keys(study, r, keys), esc(fmt(r["least"], "resonance_margin", study.units)), where,
                         f"{r['inside']:,} of {r['n']:,}",
                         '<span class="tag bad">in the band</span>' if r["least"] < 0 else ""])
        bands = ", ".join(f"{lo:g}–{hi:g} Hz" for lo, hi in study.bands) or "the spec's bands"
        out.append("<h3>Least resonance margin (designs)</h3>"
                   f'<p class="note">Per design ({", ".join(f"<code>{esc(k)}</code>" for k in keys) or "the base design"}): '
                   f"the smallest <code>resonance_margin</code> over its runs (negative: f_d_lin inside {esc(bands)}), where it "
                   f"occurs, and how many of its runs are inside a band. {d.height:,} designs; the 8 closest to or deepest in "
                   "a band are listed.</p>"
                   + table(["design", "least resonance_margin", "where", "runs in a band", ""], rows, {1, 3}))
        w = d.row(0, named=True)
        cards.append(card("least resonance margin", esc(fmt(w["least"], "resonance_margin", study.units)),
                          design_of_keys(study, w, keys, 3), "bad" if (w["least"] or 0) < 0 else "warn"))
    if "resonant" in ok.columns and ok.schema["resonant"] == pl.Boolean:
        n = int(ok["resonant"].sum())
        findings.append(f"{n:,} of {ok.height:,} ok runs are flagged <code>resonant</code>.")
    if not out:
        return '<p class="note">This dataset has none of the columns x_amplitude, p_*_min, resonance_margin.</p>', cards, findings
    return "".join(out), cards, findings


# --- the verdict (DIR/envelope/envelope.parquet) --------------------------------------------

def load_envelope(study: Study) -> tuple[pl.DataFrame, dict, bool] | None:
    """The envelope table, its hydrosweep.envelope metadata, and whether it is stale (written for
    another version of the spec than the runs'); None when there is none."""
    p = study.path / "envelope" / "envelope.parquet"
    if not p.is_file():
        return None
    import pyarrow.parquet as pq
    t = pq.read_table(p)
    meta = {k.decode(): v.decode() for k, v in (t.schema.metadata or {}).items()}
    env = pl.from_arrow(t)
    info = json.loads(meta.get("hydrosweep.envelope", "{}"))
    units = dict(study.units)
    for f in t.schema:
        if f.metadata and b"unit" in f.metadata:
            units.setdefault(f.name, f.metadata[b"unit"].decode())
    info["units"] = units
    # The dataset's spec is the manifest's (a `run --resume` with edited criteria updates it; the
    # part files keep the spec that wrote them).
    try:
        current = json.loads((study.path / "hydrosweep.json").read_text()).get("spec_sha256")
    except (OSError, ValueError):
        current = study.meta.get("hydrosweep.spec_sha256")
    stale = meta.get("hydrosweep.spec_sha256") != current
    return env, info, stale


def verdict_axes(keys: list[str], x: str | None, y: str | None, facet: str | None) -> tuple[str, str | None, str | None, list[str]]:
    """(x, y, facet, aggregated) over the design keys; a name that is not one is a usage error."""
    for name, flag in ((x, "--x"), (y, "--y"), (facet, "--facet")):
        if name is not None and name not in keys:
            raise plot.UsageError(f"{flag} {name}: not a design key of the envelope; its design keys: {', '.join(keys)}")
    rest = [k for k in keys if k not in (x, y, facet)]
    if y is None and rest:
        y = rest.pop(0)
    if x is None and rest:
        x = rest.pop(0)
    if facet is None and rest:
        facet = rest.pop(0)
    if x is None:  # one design key: it is the x axis
        x, y = y, None
    if len({x, y, facet} - {None}) != len([k for k in (x, y, facet) if k is not None]):
        raise plot.UsageError("--x, --y and --facet must name different design keys")
    return x, y, facet, rest


def feasibility_figure(env: pl.DataFrame, x: str, y: str | None, facet: str | None, agg: list[str], units: dict):
    """Cells over x × y (one panel per facet value): colour = binding_margin (the worst over the
    aggregated keys), a diverging map centred on 0; feasible cells marked with a dot."""
    from matplotlib.colors import TwoSlopeNorm
    keys = [k for k in (x, y, facet) if k is not None]
    cells = env.group_by(keys).agg(pl.col("binding_margin").fill_nan(-np.inf).min().alias("m"),
                                   pl.col("feasible").all().alias("ok"))
    cells = cells.with_columns(pl.when(pl.col("m").is_infinite()).then(None).otherwise(pl.col("m")).alias("m"))
    m = cells["m"].drop_nulls().to_numpy()
    lo, hi = (float(m.min()), float(m.max())) if len(m) else (-1.0, 1.0)
    # Below −1 (fails by the whole threshold or more) the colour saturates: near misses stay visible.
    extend = "min" if lo < -1.0 else "neither"
    lo, hi = min(max(lo, -1.0), -1e-12), max(hi, 1e-12)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    panels = sorted(cells[facet].unique().to_list()) if facet else [None]
    fig, axes = plt.subplots(1, len(panels), figsize=(min(4.6 * len(panels), 16) + 1.4, 4.4), squeeze=False, layout="constrained")
    _, fx = plot.display_unit(x, units.get(x, "-"))
    _, fy = plot.display_unit(y, units.get(y, "-")) if y else ("", 1.0)
    xs = sorted(cells[x].unique().to_list())
    ys = sorted(cells[y].unique().to_list()) if y else [0.0]
    mesh = None
    for ax, pv in zip(axes[0], panels):
        sub = cells if pv is None else cells.filter(pl.col(facet) == pv)
        grid = np.full((len(ys), len(xs)), np.nan)
        ok = np.zeros_like(grid, dtype=bool)
        for r in sub.iter_rows(named=True):
            i = ys.index(r[y]) if y else 0
            j = xs.index(r[x])
            grid[i, j] = np.nan if r["m"] is None else r["m"]
            ok[i, j] = r["ok"]
        ax.set_facecolor("0.85")
        mesh = ax.pcolormesh(plot.edges(np.array(xs, dtype=float) * fx), plot.edges(np.array(ys, dtype=float) * fy),
                             np.ma.masked_invalid(grid), cmap="RdBu", norm=norm, shading="flat")
        ii, jj = np.nonzero(ok)
        if len(ii):
            ax.scatter(np.array(xs, dtype=float)[jj] * fx, np.array(ys, dtype=float)[ii] * fy, marker="o", s=22,
                       facecolors="white", edgecolors="black", linewidths=0.8, zorder=3, label="feasible")
            ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
        ax.set_xlabel(label(x, units))
        ax.set_ylabel(label(y, units) if y else "")
        if not y:
            ax.set_yticks([])
        if pv is not None:
            ax.set_title(f"{facet} = {fmt(pv, facet, units)}", fontsize=10)
    cb = fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.9, extend=extend)
    cb.set_label("margin of the binding criterion (relative; 0 = on the limit)")
    fig.suptitle("Feasibility" + (f" (worst over {', '.join(agg)})" if agg else ""), fontsize=11)
    return fig


def verdict_section(study: Study, x: str | None = None, y: str | None = None, facet: str | None = None) -> tuple[str, str | None, str | None]:
    """The verdict from the envelope: (html, card, finding); ("", None, None) without an envelope."""
    loaded = load_envelope(study)
    if loaded is None:
        if x or y or facet:
            raise plot.UsageError(f"--x/--y/--facet draw the feasibility map of {study.path / 'envelope' / 'envelope.parquet'}, "
                                  f"which does not exist: run `hydrosweep envelope {study.path}` first")
        return "", None, None
    env, info, stale = loaded
    units = info["units"]
    keys = info.get("design_keys", [])
    criteria = info.get("criteria", [])
    out = []
    if stale:
        out.append('<p><span class="tag warn">stale</span> envelope.parquet was computed for another version of the spec than '
                   f'the runs: run <code>hydrosweep envelope {esc(study.path)}</code> again.</p>')

    def design(r):
        return ", ".join(f"{k} = {esc(fmt(r[k], k, units))}" for k in keys)

    def where(r, c):
        rid = r.get(f"worst_{c}_run_id")
        ops = [f"{k} = {esc(fmt(r.get(f'worst_{c}_{k}'), k, units))}" for k in info.get("operating_keys", [])]
        return f"run {rid}" + (f": {', '.join(ops)}" if ops else "")

    if not criteria:
        out.append('<p class="note">The spec has no <code>[criteria]</code>: the envelope holds the worst of the standard outputs '
                   'per design, and no design can be called feasible. Add criteria (sweeps/README.md) and run '
                   '<code>hydrosweep envelope</code> again for a verdict.</p>')
        cols = [t["column"] for t in info.get("targets", [])]
        rows = [[design(r)] + [esc(fmt(r[f"worst_{c}"], c, units)) for c in cols] + [f"{100 * r['cavitating_share']:.0f} %"]
                for r in env.head(30).iter_rows(named=True)]
        out.append(table(["design"] + [f"worst {c}" for c in cols] + ["cavitating"], rows, set(range(1, len(cols) + 2))))
        return "".join(out), None, None
    feas = env.filter(pl.col("feasible"))
    out.append(f'<p>Criteria (inclusive: a value on a limit passes): {", ".join(f"<code>{esc(c)}</code>" for c in criteria)}. '
               f'Design keys: {", ".join(f"<code>{esc(k)}</code>" for k in keys)}; every other varying input is an operating '
               f'condition ({", ".join(f"<code>{esc(k)}</code>" for k in info.get("operating_keys", [])) or "none"}), '
               f'{int(env["n_conditions"].max()):,} per design.</p>')
    out.append(f"<h3>Feasible designs: {feas.height} of {env.height}</h3>")
    if feas.height:
        rows = []
        for r in feas.sort("binding_margin", descending=True).iter_rows(named=True):
            b = r["binding"]
            rows.append([design(r), f"<code>{esc(b)}</code>", esc(fmt(r[f"worst_{b}"], b, units)),
                         esc(fmt(r[f"margin_{b}"], b, units)), where(r, b)])
        out.append(table(["design", "least margin in", "worst value", "margin", "where"], rows, {2, 3}))
    else:
        out.append('<p><span class="tag bad">none</span> No design meets every criterion at every operating condition; '
                   'the nearest misses follow.</p>')
    miss = env.filter(~pl.col("feasible")).with_columns(pl.col("binding_margin").fill_nan(-np.inf).alias("_k"))
    miss = miss.sort([pl.col("n_failed") > 0, pl.col("_k")], descending=[False, True]).head(10)
    if miss.height:
        rows = []
        for r in miss.iter_rows(named=True):
            why = [f"{r['n_failed']} of {r['n_conditions']} runs failed"] if r["n_failed"] else []
            for t in info.get("targets", []):
                c = t["column"]
                if not r.get(f"pass_{c}", True):
                    why.append(f"<code>{esc(c)}</code> = {esc(fmt(r[f'worst_{c}'], c, units))} at {where(r, c)}, "
                               f"short by {esc(fmt(-r[f'margin_{c}'], c, units))}")
            rows.append([design(r), "; ".join(why)])
        out.append(f"<h3>Nearest misses ({miss.height} of {env.height - feas.height})</h3>")
        out.append(table(["design", "fails"], rows))
    if len(keys) >= 1:
        xa, ya, fa, agg = verdict_axes(keys, x, y, facet)
        fig = feasibility_figure(env, xa, ya, fa, agg, units)
        cap = (f"Margin of the binding criterion per design over {esc(xa)}" + (f" × {esc(ya)}" if ya else "")
               + (f", one panel per {esc(fa)}" if fa else "") + (f"; the worst over {', '.join(agg)}" if agg else "")
               + ". Diverging colour centred on 0: blue passes, red fails, white is on the limit (below −1, a failure by the "
               "whole threshold or more, the red saturates); dots mark feasible designs. The margin is relative to the "
               "threshold (margin / |threshold|; the plain margin for a threshold of 0).")
        out.append(figure(fig, cap, "feasibility map"))
    # Pressures below vacuum: which designs, and what keeps pressures physical.
    ok = study.ok()
    if {"p_lower_min", "p_upper_min"} <= set(ok.columns) and keys and all(k in ok.columns for k in keys):
        vac = (ok.with_columns(pl.min_horizontal("p_lower_min", "p_upper_min").alias("_p"))
               .group_by(keys).agg(pl.col("_p").min().alias("p"), (pl.col("_p") < -plot.P_ATM).sum().alias("n"))
               .filter(pl.col("n") > 0).sort("p"))
        if vac.height:
            units_p = dict(units, p="Pa")
            listed = "; ".join(f"{design(r)} (down to {esc(fmt(r['p'], 'p', units_p))} in {r['n']} runs)" for r in vac.head(8).iter_rows(named=True))
            out.append(f'<p><span class="tag bad">below vacuum</span> {vac.height} of {env.height} designs compute a chamber '
                       f'pressure below −1 atm gauge: {listed}{" …" if vac.height > 8 else ""}. The paper model has no cavitation '
                       'physics; the extension terms keep pressures physical: undissolved air in the oil (<code>air_fraction</code>, '
                       'docs/MODEL.md, "Model extensions"), e.g. <code>air_fraction = 0.005</code> in <code>[base]</code>.</p>')
    card_html = card("feasible designs", f"{feas.height} of {env.height}",
                     ", ".join(design(r) for r in feas.head(2).iter_rows(named=True)) or "none meets every criterion",
                     "good" if feas.height else "bad")
    finding = (f"<b>{feas.height}</b> of {env.height} designs meet every criterion at every operating condition"
               + (f": {'; '.join(design(r) for r in feas.head(5).iter_rows(named=True))}" if feas.height else "")
               + '; see <a href="#verdict">Verdict</a>.')
    return "".join(out), card_html, finding


def cavitation_section(study: Study) -> tuple[str, str | None, str | None]:
    ok = study.ok()
    if "cavitation" not in ok.columns or ok.is_empty():
        return '<p class="note">No <code>cavitation</code> column.</p>', None, None
    share = float(ok["cavitation"].mean())
    rows = [["all ok runs", f"{ok.height:,}", f"{int(ok['cavitation'].sum()):,}", f"{100 * share:.1f} %", bar(share)]]
    flat, binned = [], []
    for k in study.design_keys:
        g, labels = cavitation_by(ok, k, study.units)
        shares = (g["c"] / g["n"]).to_numpy()
        if shares.max() - shares.min() <= 0.01:
            flat.append(k)
            continue
        if labels is not None:
            binned.append(k)
        for r, lab in zip(g.iter_rows(named=True), labels or [f"{k} = {fmt(v, k, study.units)}" for v in g[k].to_list()]):
            rows.append([esc(lab), f"{r['n']:,}", f"{r['c']:,}", f"{100 * r['c'] / r['n']:.1f} %", bar(r["c"] / r["n"])])
    note = (f'<p class="note">No effect on the share (within 1 point): {", ".join(f"<code>{esc(k)}</code>" for k in flat)}.</p>'
            if flat else "")
    if binned:
        note += (f'<p class="note">Binned ({CAV_BINS} equal-width bins, more than {CAV_BINS} values): '
                 f'{", ".join(f"<code>{esc(k)}</code>" for k in binned)}.</p>')
    card_html = card("cavitating share", f"{100 * share:.1f} %", f"{int(ok['cavitation'].sum()):,} of {ok.height:,} ok runs "
                     f"go below p_cav", "bad" if share > 0 else "good")
    finding = (f"<b>{100 * share:.1f} %</b> of the ok runs take a chamber below p_cav (cavitation flagged)."
               if share > 0 else "No run takes a chamber below p_cav.")
    return table(["runs", "n", "cavitating", "share", ""], rows, {1, 2, 3}) + note, card_html, finding


CAV_BINS = 6


def cavitation_by(ok: pl.DataFrame, k: str, units: dict) -> tuple[pl.DataFrame, list[str] | None]:
    """Runs `n` and cavitating runs `c` per value of input `k`: one row per value when it has at most
    CAV_BINS values (or is not numeric), else per equal-width bin with its labels (in engineering units)."""
    if not ok.schema[k].is_numeric() or ok[k].n_unique() <= CAV_BINS:
        return ok.group_by(k).agg(pl.len().alias("n"), pl.col("cavitation").sum().alias("c")).sort(k), None
    v = ok[k].cast(pl.Float64).to_numpy()
    lo, hi = float(v.min()), float(v.max())
    edges_ = np.linspace(lo, hi, CAV_BINS + 1)
    idx = np.clip(np.searchsorted(edges_, v, side="right") - 1, 0, CAV_BINS - 1)  # the last bin is closed
    g = (ok.with_columns(pl.Series("_bin", idx)).group_by("_bin")
         .agg(pl.len().alias("n"), pl.col("cavitation").sum().alias("c")).sort("_bin"))
    labels = [f"{k} in [{fmt(edges_[b], k, units)}, {fmt(edges_[b + 1], k, units)}{']' if b == CAV_BINS - 1 else ')'}"
              for b in g["_bin"].to_list()]
    return g, labels


def bar(frac: float) -> str:
    return f'<span class="bar" style="width:{max(1, round(120 * frac))}px"></span>' if frac > 0 else ""


def map_axes(study: Study) -> tuple[str | None, str | None, list[str], list[str]]:
    """(x, y, facets, aggregated): the two numeric varying inputs with the most values (H and bore
    first), the categorical varying inputs as facets (at most 6 panels), the rest aggregated."""
    df = study.runs
    num = [k for k in study.varying if df.schema[k].is_numeric() and not (k in plot.OIL_PROPERTIES and "oil" in study.varying)]
    cat = [k for k in study.varying if not df.schema[k].is_numeric()]
    pref = {"H": 0, "bore": 1}
    num.sort(key=lambda k: (pref.get(k, 2), -df[k].n_unique()))
    if len(num) < 2:
        return (num[0] if num else None), None, cat, []
    x, y = num[0], num[1]
    facets, panels = [], 1
    for k in sorted(cat, key=lambda k: ({"direction": 0, "oil": 1}.get(k, 2))):
        if panels * df[k].n_unique() <= 6:
            facets.append(k)
            panels *= df[k].n_unique()
    agg = [k for k in plot.varying_in_cells(study, df, [x, y, *facets])]
    return x, y, facets, agg


def chosen_map_axes(study: Study, x: str | None, y: str | None, facet: list[str]) -> tuple[str | None, str | None, list[str], list[str]]:
    """The design maps' axes: --map-x/--map-y/--map-facet (any inputs), else with an envelope its
    design keys (x the second, y the first, facets the rest; the operating conditions at their
    worst), else map_axes."""
    df = study.runs
    if not (x or y or facet):
        keys = design_keys_of(study) if (study.path / "envelope" / "envelope.parquet").is_file() else []
        num = [k for k in keys if df.schema[k].is_numeric()]
        if len(num) < 2:
            return map_axes(study)
        y, x = num[0], num[1]
        facet = [k for k in keys if k not in (x, y)][:1]
    for name, flag in ((x, "--map-x"), (y, "--map-y"), *((f, "--map-facet") for f in facet)):
        if name is not None and name not in study.varying:
            raise plot.UsageError(f"{flag} {name}: not a varying input of {study.path}; its varying inputs: "
                                  + ", ".join(study.varying))
    if x is None or y is None:
        raise plot.UsageError("--map-x and --map-y go together (the two axes of the design maps)")
    agg = plot.varying_in_cells(study, df, [x, y, *facet])
    return x, y, list(facet), agg


def maps_section(study: Study, x: str | None = None, y: str | None = None, facet: list[str] | None = None,
                 hatch: bool = True) -> str:
    x, y, facets, agg = chosen_map_axes(study, x, y, list(facet or []))
    if x is None:
        return '<p class="note">No numeric input varies: no map.</p>'
    out = []
    if y is None:
        for col in [c for c in ("x_amplitude", "f_d_lin", "p_upper_min") if c in study.outputs][:3] or study.outputs[:2]:
            fig = plot.scatter_figure(study, x, col, color=facets[0] if facets else None)
            out.append(figure(fig, f"{esc(col)} against {esc(x)}, one marker per run.", f"scatter {col} vs {x}"))
        return small_figures(out)
    note = ""
    if agg:
        note = (f"Other inputs vary inside each cell ({', '.join(f'<code>{esc(k)}</code>' for k in agg)}): "
                "each map states how they are aggregated (the worst case of each quantity).")
    specs = [("x_amplitude", "max", "largest swing over the aggregated inputs"),
             ("f_d_lin", "min", "lowest natural frequency over the aggregated inputs"),
             ("resonance_margin", "min", "least margin from the resonance band over the aggregated inputs"),
             ("cavitation", "mean", "share of cavitating runs per cell")]
    specs = [s for s in specs if s[0] in study.runs.columns]
    if plot.is_scattered(study.runs, x, y):  # sampled points: the flag is already marked on every map
        specs = [s for s in specs if s[0] != "cavitation"]
    if not specs:
        specs = [(c, "mean", "") for c in study.outputs[:2]]
    for col, how, what in specs:
        try:
            fig = plot.map_figure(study, x, y, col, facets, None, how if agg else None,
                                  title=f"{col} over {x} × {y}", hatch=hatch)
        except plot.UsageError as e:
            out.append(f'<p class="note">{esc(col)}: {esc(e)}</p>')
            continue
        cap = f"<code>{esc(col)}</code> over {esc(x)} × {esc(y)}" + (f", faceted by {', '.join(facets)}" if facets else "")
        cap += (f"; {how} over {', '.join(agg)}" + (f" ({what})." if what else ".")) if agg else " (one run per cell)."
        if "cavitation" in study.runs.columns and col != "cavitation":
            cap += (" Lightly hatched: cavitation (a chamber below p_cav; <code>--no-hatch</code> leaves it out)." if hatch
                    else " Cavitation not hatched (<code>--no-hatch</code>).")
        if study.bands and col.startswith("f_"):
            cap += " Black contours: the resonance band edges (" + ", ".join(f"{lo:g}–{hi:g} Hz" for lo, hi in study.bands) + "), also marked on the colour bar."
        if col == "resonance_margin":
            cap += " Diverging colour centred on 0 (white: on a band edge; red: inside a band)."
        out.append(figure(fig, cap, f"map of {col}"))
    one_panel = not facets
    return (f'<p class="note">{note}</p>' if note else "") + (small_figures(out) if one_panel else "".join(out))


def timeseries_section(study: Study) -> str:
    if not study.has_timeseries:
        return ""
    ok = study.ok()
    ids = []
    if "x_amplitude" in ok.columns:
        ids.append(int(ok.sort("x_amplitude", descending=True)["run_id"][0]))
    if "p_upper_min" in ok.columns:
        pm = ok.with_columns(pl.min_horizontal("p_lower_min", "p_upper_min").alias("_p")).sort("_p")
        ids.append(int(pm["run_id"][0]))
    ids = list(dict.fromkeys(ids)) or [int(ok["run_id"][0])]
    try:
        fig = plot.timeseries_figure(study, ids, title="Worst runs: largest swing and lowest pressure")
    except DatasetError as e:
        return f'<p class="note">{esc(e)}</p>'
    return "<h2 id=\"ts\">Time series of the worst runs</h2>" + figure(
        fig, f"Runs {', '.join(map(str, ids))}: the whole record as a min–max envelope (left) and the first periods after "
        "the stop (right). Hatched: below p_cav (cavitation flagged) and below −1 atm gauge (not physical).",
        "time series of the worst runs")


HEADLINE = ("x_amplitude", "f_d_lin", "p_upper_min", "p_lower_min")


def criteria_columns(study: Study) -> list[str]:
    return list((study.spec.get("criteria") or {}))


def constant_outputs(study: Study, cols) -> list[str]:
    """Outputs that take one value (or none) over the ok runs: they have no sensitivity to show."""
    ok = study.ok()
    out = []
    for c in cols:
        if c in ok.columns and ok.schema[c].is_numeric():
            v = ok[c].cast(pl.Float64).fill_nan(None).drop_nulls()
            if v.n_unique() <= 1:
                out.append(c)
    return out


def sensitivity_outputs(study: Study, present: list[str], chosen: list[str] | None) -> tuple[list[str], list[str], list[str]]:
    """(shown, constant left out, others not shown): `chosen` (--outputs) or the criterion columns
    and the headline outputs, without the constant ones."""
    if chosen:
        bad = [c for c in chosen if c not in present]
        if bad:
            raise plot.UsageError(f"--outputs {bad[0]}: not an output of {study.path / 'sensitivity'}; its outputs: "
                                  + ", ".join(present))
        want = list(chosen)
    else:
        want = [c for c in criteria_columns(study) + list(HEADLINE) if c in present]
        want = list(dict.fromkeys(want)) or list(present)
    const = constant_outputs(study, present)
    shown = [c for c in want if c not in const]
    others = [c for c in present if c not in shown and c not in const]
    return shown, [c for c in const if c in present], others


def distribution_section(study: Study, outs: list[str]) -> str:
    """The outputs' distribution and exceedance probabilities (DIR/sensitivity/distribution.parquet)."""
    p = study.path / "sensitivity" / "distribution.parquet"
    if not p.is_file():
        return ""
    d = pl.read_parquet(p).with_columns(pl.col("output").cast(pl.String), pl.col("statistic").cast(pl.String))
    rows, ex = [], []
    stats = [s for s in ("mean", "sd", "q05", "q50", "q95") if s in d["statistic"].unique().to_list()]
    for o in outs:
        sub = d.filter(pl.col("output") == o)
        if sub.is_empty():
            continue
        val = {r["statistic"]: r for r in sub.iter_rows(named=True) if r["statistic"] != "p_exceed"}
        rows.append([f"<code>{esc(o)}</code>"] + [esc(fmt(val[s]["value"], o, study.units)) if s in val else "–" for s in stats]
                    + [f"{int(next(iter(val.values()))['n_used']):,}" if val else "–"])
        for r in sub.filter(pl.col("statistic") == "p_exceed").iter_rows(named=True):
            sym = ">" if r["side"] == "above" else "<"
            ci = ("" if r["conf_low"] is None or not math.isfinite(r["conf_low"])
                  else f"{100 * r['conf_low']:.2g}–{100 * r['conf_high']:.2g} %")
            ex.append([f"<code>{esc(o)}</code>", f"P[{esc(o)} {esc(sym)} {esc(fmt(r['threshold'], o, study.units))}]",
                       f"{100 * r['value']:.3g} %", ci, f"{int(r['n_used']):,}"])
    if not rows and not ex:
        return ""
    out = (f'<h3>Distribution of the outputs</h3><p class="note">From <code>{esc(p.relative_to(study.path))}</code>: '
           "the outputs over the sample of the factor distribution.</p>")
    if rows:
        out += table(["output"] + stats + ["n"], rows, set(range(1, len(stats) + 2)))
    if ex:
        out += ("<h3>Exceedance probabilities (the spec's criteria)</h3>"
                + table(["output", "event", "probability", "interval", "n"], ex, {2, 3, 4}))
    return out


def sensitivity_section(study: Study, chosen: list[str] | None = None) -> tuple[str, str | None, str | None]:
    p = study.path / "sensitivity" / "indices.parquet"
    if not p.is_file():
        if chosen:
            raise plot.UsageError(f"--outputs chooses the outputs of the sensitivity report, and {p} does not exist: "
                                  f"run `hydrosweep analyze {study.path}` first")
        return "", None, None
    idx = pl.read_parquet(p)
    idx = idx.with_columns(pl.col(c).cast(pl.String) for c in ("output", "method", "index", "factor", "factor2") if c in idx.columns)
    need = {"output", "index", "factor", "value"}
    if not need <= set(idx.columns):
        return (f'<h2 id="sa">Sensitivity</h2><p class="note">{esc(p)} lacks the column(s) '
                f'{esc(", ".join(sorted(need - set(idx.columns))))}.</p>'), None, None
    order = [("ST", "S1"), ("mu_star", "sigma"), ("elasticity", "derivative")]
    present = set(idx["index"].unique().to_list())
    main, second = next(((a, b) for a, b in order if a in present), (sorted(present)[0], None))
    present = list(dict.fromkeys(idx["output"].to_list()))
    outs, const, others = sensitivity_outputs(study, present, chosen)
    left = ""
    if const:
        left += f" Left out, constant over the runs: {', '.join(f'<code>{esc(c)}</code>' for c in const)}."
    if others:
        left += (f" Not shown (choose with <code>--outputs</code>): {', '.join(f'<code>{esc(c)}</code>' for c in others)}.")
    html_out = [f'<h2 id="sa">Sensitivity ranking</h2><p class="note">From <code>{esc(p.relative_to(study.path))}</code>; '
                f"method {esc(', '.join(sorted(set(idx['method'].to_list())))) if 'method' in idx.columns else '?'}; "
                f"factors ranked by {esc(main)}{' (with ' + esc(second) + ')' if second else ''}. "
                f"Intervals are the stored confidence bounds. Outputs: {', '.join(f'<code>{esc(c)}</code>' for c in outs) or 'none'}"
                f"{' (--outputs)' if chosen else ' (the criterion columns and the headline outputs)'}.{left}</p>"]
    top_card = top_find = None
    chart_rows = []
    for o in outs:
        d = idx.filter((pl.col("output") == o) & (pl.col("factor2").is_null() if "factor2" in idx.columns else pl.lit(True)))
        m = d.filter(pl.col("index") == main).select("factor", pl.col("value").alias("main"),
                                                     *([pl.col("conf").alias("conf")] if "conf" in d.columns else []))
        if m.is_empty():
            continue
        if second:
            s2 = d.filter(pl.col("index") == second).select("factor", pl.col("value").alias("second"))
            m = m.join(s2, on="factor", how="left")
        m = m.with_columns(pl.col("main").abs().alias("_r")).sort("_r", descending=True, nulls_last=True)
        vmax = float(m["_r"].max() or 1) or 1
        rows = []
        for i, r in enumerate(m.iter_rows(named=True)):
            v = r["main"]
            rows.append([str(i + 1), f"<code>{esc(r['factor'])}</code>", esc(f"{v:.3g}") if v is not None else "–",
                         esc(f"± {r['conf']:.2g}") if r.get("conf") is not None and not math.isnan(r["conf"]) else "",
                         esc(f"{r['second']:.3g}") if second and r.get("second") is not None else "",
                         bar(abs(v) / vmax if v is not None and math.isfinite(v) else 0)])
            chart_rows.append((o, r["factor"], v, r.get("second"), r.get("conf")))
        html_out.append(f"<h3>{esc(o)}</h3>" + table(["#", "factor", main, "conf", second or "", ""], rows, {0, 2, 3, 4}))
        if top_card is None:
            f0 = m.row(0, named=True)
            top_card = card(f"top factor for {o}", f"<code>{esc(f0['factor'])}</code>", f"{main} = {f0['main']:.2f}")
            top_find = (f"<b>{esc(f0['factor'])}</b> dominates <code>{esc(o)}</code> ({main} = {f0['main']:.2f}).")
        s2rows = idx.filter((pl.col("output") == o) & (pl.col("index") == "S2")) if "factor2" in idx.columns else None
        if s2rows is not None and not s2rows.is_empty():
            s2rows = s2rows.sort(pl.col("value").abs(), descending=True).head(3)
            html_out.append('<p class="note">Largest second-order interactions: ' + "; ".join(
                f"{esc(r['factor'])} × {esc(r['factor2'])}: S2 = {r['value']:.3g}" for r in s2rows.iter_rows(named=True)) + "</p>")
    if chart_rows:
        fig = sensitivity_chart(chart_rows, main, second)
        html_out.insert(1, figure(fig, f"{esc(main)}{' and ' + esc(second) if second else ''} per factor and output "
                                       "(error bars: the stored confidence interval of the first).", "sensitivity indices"))
    html_out.append(distribution_section(study, outs))
    return "".join(html_out), top_card, top_find


def sensitivity_chart(rows, main, second):
    outs = list(dict.fromkeys(r[0] for r in rows))
    factors = list(dict.fromkeys(r[1] for r in rows))
    fig, axes = plt.subplots(1, len(outs), figsize=(min(4.2 * len(outs), 16), 0.5 * len(factors) + 1.8),
                             layout="constrained", squeeze=False, sharey=True)
    for ax, o in zip(axes[0], outs):
        rs = {r[1]: r for r in rows if r[0] == o}
        y = np.arange(len(factors))
        mv = [rs[f][2] if f in rs and rs[f][2] is not None else np.nan for f in factors]
        cf = [rs[f][4] if f in rs and rs[f][4] is not None else 0 for f in factors]
        ax.barh(y + (0.18 if second else 0), mv, height=0.36 if second else 0.6, xerr=cf, color="#0b5cad", label=main, capsize=2)
        if second:
            sv = [rs[f][3] if f in rs and rs[f][3] is not None else np.nan for f in factors]
            ax.barh(y - 0.18, sv, height=0.36, color="#9bbbe0", label=second)
        ax.set_yticks(y, factors)
        ax.invert_yaxis()
        ax.set_title(o, fontsize=10)
        ax.grid(True, axis="x", alpha=0.3)
        ax.axvline(0, color="k", lw=0.6)
    axes[0][0].legend(fontsize=8, loc="lower right")
    return fig


def failed_section(study: Study) -> str:
    if "status" not in study.runs.columns:
        return ""
    f = study.runs.filter(pl.col("status") != "ok")
    if f.is_empty():
        return ""
    rows = [[str(r["run_id"]), design_of(study, r), esc(r.get("message", ""))] for r in f.head(20).iter_rows(named=True)]
    return (f'<h2 id="failed">Failed runs ({f.height:,})</h2>' + table(["run", "design", "message"], rows, {0})
            + (f'<p class="note">… and {f.height - 20:,} more.</p>' if f.height > 20 else ""))


# --- the page ---------------------------------------------------------------------------------

def build(path: Path, x: str | None = None, y: str | None = None, facet: str | None = None,
          outputs: list[str] | None = None, map_x: str | None = None, map_y: str | None = None,
          map_facet: list[str] | None = None, hatch: bool = True) -> str:
    study = load_study(path)
    verdict, v_card, v_find = verdict_section(study, x, y, facet)
    runs = study.runs
    n_ok = study.ok().height
    n_failed = runs.height - n_ok
    prov, _ = provenance(study)
    worst, wcards, findings = worst_section(study)
    cav, cav_card, cav_find = cavitation_section(study)
    sa, sa_card, sa_find = sensitivity_section(study, outputs)
    maps = maps_section(study, map_x, map_y, map_facet, hatch)
    ts = timeseries_section(study)
    cards = [card("runs", f"{runs.height:,}", f"{n_ok:,} ok, {n_failed:,} failed", "bad" if n_failed else "good"),
             card("varying inputs", str(len(study.design_keys)),
                  esc(", ".join(study.design_keys[:6]) + (" …" if len(study.design_keys) > 6 else "")))]
    cards = ([v_card] if v_card else []) + cards
    cards += wcards[:2] + ([cav_card] if cav_card else []) + wcards[2:] + ([sa_card] if sa_card else [])
    finds = ([v_find] if v_find else []) + findings[:1] + ([cav_find] if cav_find else []) + findings[1:] + ([sa_find] if sa_find else [])
    if n_failed:
        finds.append(f'<b>{n_failed:,}</b> run(s) failed; see <a href="#failed">Failed runs</a>.')
    m = study.meta
    now = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    desc = study.spec.get("description", "")
    nav = [("summary", "Summary")] + ([("verdict", "Verdict")] if verdict else []) + [("worst", "Worst designs"), ("cavitation", "Cavitation"), ("maps", "Design maps")]
    if sa:
        nav.append(("sa", "Sensitivity"))
    if ts:
        nav.append(("ts", "Time series"))
    nav += [("outputs", "Output ranges"), ("inputs", "Inputs"), ("provenance", "Provenance")]
    body = f"""
<header><div class="wrap">
<h1>{esc(study.name)}</h1>
{f'<p>{esc(desc)}</p>' if desc else ''}
<p class="meta">hydrosweep {esc(m.get('hydrosweep.version', '?'))} · model {esc(m.get('hydrosweep.model_version', '?'))} ·
spec sha256 <span class="mono">{esc(m.get('hydrosweep.spec_sha256', '?')[:16])}…</span> · {runs.height:,} runs · report generated {now}</p>
</div></header>
<nav><div class="wrap">{''.join(f'<a href="#{a}">{t}</a>' for a, t in nav)}</div></nav>
<main class="wrap">
<section id="summary"><div class="cards">{''.join(cards)}</div>
<ul class="findings">{''.join(f'<li>{f}</li>' for f in finds)}</ul></section>
{f'<h2 id="verdict">Verdict</h2>{verdict}' if verdict else ''}
<h2 id="worst">Worst designs</h2>{worst}
<h2 id="cavitation">Cavitation</h2>{cav}
{CAV_NOTE if "cavitation" in runs.columns else ""}
<h2 id="maps">Design maps</h2>{maps}
{sa}
{ts}
<h2 id="outputs">Output ranges (ok runs)</h2>{outputs_section(study)}
<p class="note">Engineering units (mm, MPa, Hz …) converted from the units stored with the dataset. Pressures are gauge.</p>
<h2 id="inputs">Inputs that vary</h2>{inputs_section(study)}
<h2 id="provenance">Provenance</h2>{prov}
{failed_section(study)}
<footer>Generated by <code>analysis/report.py</code> from <code>{esc(study.path)}</code>. Self-contained: every figure is embedded.</footer>
</main>"""
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{esc(study.name)} — hydrosweep report</title><style>{CSS}</style></head><body>{body}</body></html>\n")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", type=Path, help="dataset directory written by `hydrosweep run`")
    ap.add_argument("--out", type=Path, default=Path("report.html"), help="HTML file to write (default report.html)")
    ap.add_argument("--x", help="design key on the x axis of the feasibility map (default: the envelope's second design key)")
    ap.add_argument("--y", help="design key on the y axis of the feasibility map (default: the first)")
    ap.add_argument("--facet", help="design key with one panel per value (default: the third, if any)")
    ap.add_argument("--outputs", help="comma-separated outputs of the sensitivity report (default: the criterion columns "
                                      "and x_amplitude, f_d_lin, p_upper_min, p_lower_min; constant outputs are left out)")
    ap.add_argument("--map-x", help="input on the x axis of the design maps (any varying input; with --map-y)")
    ap.add_argument("--map-y", help="input on the y axis of the design maps")
    ap.add_argument("--map-facet", help="comma-separated inputs with one panel per value in the design maps")
    ap.add_argument("--no-hatch", action="store_true", help="leave the cavitation hatch out of the design maps")
    a = ap.parse_args(argv)
    page = build(a.dataset, a.x, a.y, a.facet, plot._list(a.outputs) or None, a.map_x, a.map_y,
                 plot._list(a.map_facet), not a.no_hatch)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_name(a.out.name + ".tmp")
    tmp.write_text(page, encoding="utf-8")
    tmp.replace(a.out)
    print(a.out)


if __name__ == "__main__":
    plot.run_cli(main)
