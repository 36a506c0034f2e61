//! One case (`hydrosweep case`): a run of the model with its checks, an optional time series
//! written to a Parquet file, and its resonance against the structure's bands.

use super::study::MAX_SAMPLES_PER_RUN;
use super::limits;
use crate::dataset::parquet::{self as sink, TimeSeries};
use crate::dataset::Record;
use crate::error::Error;
use crate::model::{OilCatalog, Params};
use crate::simulate::resonance::{self, Band};
use crate::simulate::{simulate_with, Sampler, SolverSettings, Workspace};
use crate::study::spec::BAND_PLAUSIBLE_HZ;
use std::path::PathBuf;

/// What to run.
#[derive(Debug, Clone)]
pub struct CaseOptions {
    /// The parameters (H, direction and any others over the defaults).
    pub params: Params,
    /// The solver settings.
    pub settings: SolverSettings,
    /// The structure's natural-frequency bands, Hz (`--band`); empty for none.
    pub bands: Vec<Band>,
    /// Accept values outside a key's plausible range, and bands outside
    /// [`BAND_PLAUSIBLE_HZ`] (`--allow-implausible`).
    pub allow_implausible: bool,
    /// Write the sampled time series to this Parquet file (`--timeseries`), sampled every
    /// `sample_dt` s (`--sample-dt`).
    pub timeseries: Option<(PathBuf, f64)>,
}

/// The resonance of a run against the bands.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResonance {
    /// The smallest relative distance of `f_d_lin` (and of `f_sim` where it exists) to any
    /// band; negative inside one.
    pub margin: f64,
    /// The band it is measured to (`resonance::band_name`), when there is one.
    pub band: Option<String>,
    /// margin ≤ 0.
    pub resonant: bool,
}

/// One run's result.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The case and its outputs.
    pub record: Record,
    /// Its resonance, when bands were given.
    pub resonance: Option<CaseResonance>,
}

/// Run one case: check the bands' plausibility, resolve and check the parameters, check the
/// sampling step against the record's length, simulate, write the time series (atomically) and
/// measure the resonance. Refusals name the flag (`--band`, `--sample-dt`) or the key.
pub fn run_case(opts: &CaseOptions) -> Result<CaseResult, Error> {
    let bands = &opts.bands;
    check_bands(bands, opts.allow_implausible)?;
    let cylinder = opts.params.resolve(&OilCatalog::default())?;
    if !opts.allow_implausible {
        cylinder.inputs.check_plausible()?;
    }
    let settings = &opts.settings;
    let mut ts = TimeSeries::default();
    let output = if let Some((_, dt)) = &opts.timeseries {
        let dt = *dt;
        let n = cylinder.inputs.t_end / dt;
        if !(dt.is_finite() && dt > 0.0) || n + 1.0 > MAX_SAMPLES_PER_RUN {
            return Err(Error::flag(
                "--sample-dt",
                format!(
                    "{dt} is outside the allowed range [{}, inf) s (at most {} samples per run of t_end = {} s)",
                    limits::min_sample_dt(cylinder.inputs.t_end, MAX_SAMPLES_PER_RUN),
                    MAX_SAMPLES_PER_RUN as u64,
                    cylinder.inputs.t_end
                ),
            ));
        }
        let mut sink = |t: f64, y: &[f64; 4]| ts.push(0, t, y);
        simulate_with(&cylinder, settings, &mut Workspace::default(), Some(Sampler { dt, sink: &mut sink }))
    } else {
        simulate_with(&cylinder, settings, &mut Workspace::default(), None)
    };
    let record = Record { run_id: 0, cylinder, output };
    if let Some((path, _)) = &opts.timeseries {
        let meta = sink::file_metadata(None, None, TimeSeries::units_json());
        sink::write_parquet_atomic(path, TimeSeries::schema(), &[ts.batch()], meta)?;
    }
    let resonance = (!bands.is_empty()).then(|| {
        let (margin, i) = resonance::margin(record.output.linear.f_d_lin, record.output.f_sim, bands);
        CaseResonance { margin, band: i.map(|i| resonance::band_name(bands[i])), resonant: margin <= 0.0 }
    });
    Ok(CaseResult { record, resonance })
}

/// Refuse a band outside [`BAND_PLAUSIBLE_HZ`] (unless `allow_implausible`), with a hint when it
/// looks like mHz typed for Hz; the error names `--band`.
pub fn check_bands(bands: &[Band], allow_implausible: bool) -> Result<(), Error> {
    let (lo, hi) = BAND_PLAUSIBLE_HZ;
    if let Some((a, b)) = bands.iter().find(|(a, b)| !(allow_implausible || *a >= lo && *b <= hi)) {
        let hint = if *b > hi && b * 1e-3 <= hi && a * 1e-3 >= lo { format!(": did you mean mHz? (give Hz: --band {}:{})", a * 1e-3, b * 1e-3) } else { String::new() };
        return Err(Error::flag("--band", format!("{a}:{b} Hz is outside the plausible range [{lo}, {hi}] Hz{hint}; if it is intended, pass --allow-implausible")));
    }
    Ok(())
}
