//! The simulated and derived output of one run.

use crate::model::linear::{self, Linear};
use crate::model::Cylinder;
use crate::ode::Stats;

/// `ok` or `failed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    Failed,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
        }
    }
}

/// The simulated and derived output columns of one run (MODEL.md, "Output columns").
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    pub linear: Linear,
    pub x_stop: f64,
    pub f_sim: f64,
    pub zeta_sim: f64,
    pub x_amplitude: f64,
    pub x_center: f64,
    pub position_error: f64,
    pub t_settle: f64,
    pub v_max: f64,
    pub p_lower_max: f64,
    pub p_lower_min: f64,
    pub p_upper_max: f64,
    pub p_upper_min: f64,
    pub cavitation: bool,
    pub status: Status,
    /// Why the run failed; empty when it did not.
    pub message: String,
    pub stats: Stats,
}

/// The linear columns of a run whose eigen analysis failed: k_hyd, NaN elsewhere.
pub(crate) fn nan_linear(cyl: &Cylinder) -> Linear {
    let nan = f64::NAN;
    Linear { k_hyd: linear::hydraulic_stiffness(cyl), f_n_lin: nan, f_d_lin: nan, zeta_lin: nan, eig: [faer::c64::new(nan, nan); 3] }
}

/// A failed run: `message` says why; the measured columns are NaN.
pub(crate) fn failed(message: String, stats: Stats, linear: Linear) -> RunOutput {
    let nan = f64::NAN;
    RunOutput {
        linear,
        x_stop: nan,
        f_sim: nan,
        zeta_sim: nan,
        x_amplitude: nan,
        x_center: nan,
        position_error: nan,
        t_settle: nan,
        v_max: nan,
        p_lower_max: nan,
        p_lower_min: nan,
        p_upper_max: nan,
        p_upper_min: nan,
        cavitation: false,
        status: Status::Failed,
        message,
        stats,
    }
}

