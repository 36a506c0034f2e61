//! The simulated and derived output of one run.

use crate::model::linear::{self, Linear};
use crate::model::Cylinder;
use crate::ode::Stats;

/// `ok` or `failed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// The run reached t_end.
    Ok,
    /// The integration or the eigen analysis failed; `message` says why, and the measured columns are NaN.
    Failed,
}

impl Status {
    /// The value stored in the `status` column.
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
    /// The linear columns: k_hyd, f_n_lin, f_d_lin, zeta_lin and the eigenvalues.
    pub linear: Linear,
    /// x(T), the position when the valve closes, m.
    pub x_stop: f64,
    /// Frequency of the post-stop oscillation, from the maxima of x, Hz; NaN with fewer than 3 maxima.
    pub f_sim: f64,
    /// Damping ratio from the logarithmic decrement of the post-stop swings; NaN with fewer than 3 pairs.
    pub zeta_sim: f64,
    /// ½ (largest maximum − smallest minimum) of x after the stop, m; 0 without extrema.
    pub x_amplitude: f64,
    /// (last maximum + last minimum) / 2 of x, m; x(t_end) without extrema.
    pub x_center: f64,
    /// x_center − x_nom: the steady-state position error caused by oil compressibility, m.
    pub position_error: f64,
    /// Settling time after T into a 5 % band around `x_center`, s; NaN when the last extremum is still outside.
    pub t_settle: f64,
    /// Largest |v| over [0, t_end], m/s.
    pub v_max: f64,
    /// Largest lower-chamber pressure p_L over [0, t_end] (gauge), Pa.
    pub p_lower_max: f64,
    /// Smallest lower-chamber pressure p_L over [0, t_end] (gauge), Pa.
    pub p_lower_min: f64,
    /// Largest upper-chamber pressure p_U over [0, t_end] (gauge), Pa.
    pub p_upper_max: f64,
    /// Smallest upper-chamber pressure p_U over [0, t_end] (gauge), Pa.
    pub p_upper_min: f64,
    /// Whether a chamber pressure went below `p_cav`.
    pub cavitation: bool,
    /// `ok` or `failed`.
    pub status: Status,
    /// Why the run failed; empty when it did not.
    pub message: String,
    /// Solver statistics of the run.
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

