//! The accuracy audit of one run (docs/MODEL.md, "The accuracy audit"): the run again at
//! reference settings, and each default output's error in units of its MODEL.md bound.
//!
//! The reference is DOP853 at rtol 1e-12 with the absolute tolerances scaled with it
//! ([`SolverSettings::at_rtol`]), whatever the run's method (so that a Taylor run is checked
//! by a different method; [`reference_levels`] for end stops and nearly undamped holds), and it
//! is itself checked: a second level at rtol 1e-13 must agree
//! with it within [`REFERENCE_AGREEMENT`] of every bound, else the check says the reference
//! did not converge (and counts as a miss: nothing is vouched for).
//!
//! ```
//! use hydrosweep::model::{Direction, OilCatalog, Params};
//! use hydrosweep::simulate::{audit, SolverSettings};
//! let cyl = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
//! let a = audit::audit(&cyl, &SolverSettings::default());
//! assert!(a.converged && a.worst() <= 1.0, "{:?}", a.checks);
//! ```

use super::{simulate_with, MethodKind, RunOutput, SolverSettings, Workspace};
use crate::model::Cylinder;

/// The reference's relative tolerance.
pub const REFERENCE_RTOL: f64 = 1e-12;
/// The second, tighter level that checks the reference.
pub const CHECK_RTOL: f64 = 1e-13;
/// The reference is converged when the second level agrees with it within this fraction of
/// every bound.
pub const REFERENCE_AGREEMENT: f64 = 0.1;

/// The outputs the audit checks, with their MODEL.md bounds (see [`check`] for the scales).
pub const OUTPUTS: [(&str, f64); 9] = [
    ("f_sim", 1e-6),
    ("zeta_sim", 1e-2),
    ("x_amplitude", 1e-4),
    ("x_center", 1e-4),
    ("v_max", 1e-4),
    ("p_lower_max", 1e-4),
    ("p_lower_min", 1e-4),
    ("p_upper_max", 1e-4),
    ("p_upper_min", 1e-4),
];

/// DOP853 at `rtol`, atol scaled with it, the max-steps guard raised to 5e7 (the reference's
/// settings at the levels of [`reference_levels`]).
fn at(rtol: f64) -> SolverSettings {
    SolverSettings { method: MethodKind::Dop853, max_steps: 50_000_000, ..SolverSettings::at_rtol(rtol) }
}

/// One output of one run against its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The output column.
    pub output: &'static str,
    /// The run's value.
    pub value: f64,
    /// The reference's value.
    pub reference: f64,
    /// The error, in the output's scale (relative; x_center relative to the reference's
    /// x_amplitude; a pressure extreme relative to that chamber's largest |p|): 0 when both are
    /// NaN (both say "not measurable"), infinite when one is.
    pub error: f64,
    /// The MODEL.md bound on `error`.
    pub bound: f64,
    /// error / bound: at most 1 meets the bound.
    pub ratio: f64,
}

/// The audit of one run.
#[derive(Debug, Clone)]
pub struct Audit {
    /// The run at its own settings.
    pub run: RunOutput,
    /// The run at the reference settings ([`reference_levels`]).
    pub reference: RunOutput,
    /// The reference's method ([`reference_method`]) and its and its check's rtol.
    pub reference_method: &'static str,
    /// The reference's rtol.
    pub reference_rtol: f64,
    /// The check's rtol.
    pub check_rtol: f64,
    /// Each output of [`OUTPUTS`].
    pub checks: Vec<Check>,
    /// The second level ([`CHECK_RTOL`]) agreed with the reference within
    /// [`REFERENCE_AGREEMENT`] of every bound.
    pub converged: bool,
}

impl Audit {
    /// The largest ratio; infinite when the reference did not converge.
    pub fn worst(&self) -> f64 {
        if !self.converged {
            return f64::INFINITY;
        }
        self.checks.iter().map(|c| c.ratio).fold(0.0, f64::max)
    }
}

/// The value of output `name` of `o`.
pub fn value(o: &RunOutput, name: &str) -> f64 {
    match name {
        "f_sim" => o.f_sim,
        "zeta_sim" => o.zeta_sim,
        "x_amplitude" => o.x_amplitude,
        "x_center" => o.x_center,
        "v_max" => o.v_max,
        "p_lower_max" => o.p_lower_max,
        "p_lower_min" => o.p_lower_min,
        "p_upper_max" => o.p_upper_max,
        "p_upper_min" => o.p_upper_min,
        _ => f64::NAN,
    }
}

/// Every output of [`OUTPUTS`] of run `a` against reference `r` (MODEL.md, the bounds).
pub fn check(a: &RunOutput, r: &RunOutput) -> Vec<Check> {
    let lower = r.p_lower_max.abs().max(r.p_lower_min.abs());
    let upper = r.p_upper_max.abs().max(r.p_upper_min.abs());
    OUTPUTS
        .iter()
        .map(|&(output, bound)| {
            let (value, reference) = (value(a, output), value(r, output));
            let scale = match output {
                "x_center" => r.x_amplitude.abs(),
                "p_lower_max" | "p_lower_min" => lower,
                "p_upper_max" | "p_upper_min" => upper,
                _ => reference.abs(),
            };
            // Both NaN ("not measurable" in both) or equal: no error.
            let error = if (value.is_nan() && reference.is_nan()) || value == reference {
                0.0
            } else {
                let e = (value - reference).abs() / scale;
                if e.is_nan() { f64::INFINITY } else { e }
            };
            Check { output, value, reference, error, bound, ratio: error / bound }
        })
        .collect()
}

/// Run `cyl` at `settings` and at the reference (checked by the second level), and compare.
pub fn audit(cyl: &Cylinder, settings: &SolverSettings) -> Audit {
    let mut ws = Workspace::default();
    let run = simulate_with(cyl, settings, &mut ws, None);
    audit_of(cyl, run, &mut ws)
}

/// The reference method: DOP853 for every case (a Taylor run is checked by another method).
pub fn reference_method(_cyl: &Cylinder) -> &'static str {
    "dop853"
}

/// The reference's and its check's rtol for case `cyl`: [`REFERENCE_RTOL`] and [`CHECK_RTOL`],
/// one decade tighter each for a hold damped below ζ 1e-8 (`Cylinder::taylor_atol_scaled`):
/// there DOP853's own numerical damping at rtol 1e-12 is a share of ζ (at ζ_lin 2.4e-12 its
/// zeta_sim is 0.6 % off at 1e-12, 0.07 % at 1e-13, converged at 1e-14).
pub fn reference_levels(cyl: &Cylinder) -> (f64, f64) {
    if cyl.terms().stops {
        // DOP853 underflows its step on a contact at rtol 1e-12 (issue 19): 1e-10 checked at
        // 1e-11. (The Taylor series of the one right-hand side, tried first, was wrong on a
        // piston resting on its stop with leakage: f_sim 34.028 against the RK4 reference's
        // 34.144, which DOP853 at 1e-10 and 1e-11 both give.)
        (1e-10, 1e-11)
    } else if cyl.taylor_atol_scaled && !cyl.terms().any() {
        (REFERENCE_RTOL / 10.0, CHECK_RTOL / 10.0)
    } else {
        (REFERENCE_RTOL, CHECK_RTOL)
    }
}

fn reference_run(cyl: &Cylinder, rtol: f64, ws: &mut Workspace) -> RunOutput {
    simulate_with(cyl, &at(rtol), ws, None)
}

/// [`audit`] of a run already made (`run`, at the dataset's settings).
pub fn audit_of(cyl: &Cylinder, run: RunOutput, ws: &mut Workspace) -> Audit {
    let (r_ref, r_check) = reference_levels(cyl);
    let reference = reference_run(cyl, r_ref, ws);
    let second = reference_run(cyl, r_check, ws);
    let converged = reference.status == super::Status::Ok
        && check(&second, &reference).iter().all(|c| c.ratio <= REFERENCE_AGREEMENT);
    let checks = check(&run, &reference);
    Audit { run, reference, reference_method: reference_method(cyl), reference_rtol: r_ref, check_rtol: r_check, checks, converged }
}
