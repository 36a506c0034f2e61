//! Solver settings of a run: the method and its tolerances.

use crate::model::N_STATE;
use crate::ode::{Options, SolverOptionError};

/// The integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodKind {
    /// Dormand–Prince 5(4).
    Dopri5,
    /// Dormand–Prince 8(5,3).
    Dop853,
    /// The Taylor series of order 22 ([`crate::ode::taylor`]) for the paper model; a case with
    /// any extension term on (which has no expansion) is integrated by DOP853.
    Taylor,
}

impl MethodKind {
    /// The method named `s` (`dopri5` or `dop853`); `None` for any other name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "dopri5" => Some(MethodKind::Dopri5),
            "dop853" => Some(MethodKind::Dop853),
            "taylor" => Some(MethodKind::Taylor),
            _ => None,
        }
    }
    /// The method's name, as `[solver] method` spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            MethodKind::Dopri5 => "dopri5",
            MethodKind::Dop853 => "dop853",
            MethodKind::Taylor => "taylor",
        }
    }
    /// Every method name [`MethodKind::parse`] accepts.
    pub const ALL: &'static [&'static str] = &["dopri5", "dop853", "taylor"];
}

/// Solver settings of a run: the method and its tolerances.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SolverSettings {
    /// The method.
    pub method: MethodKind,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance on x, m.
    pub atol_x: f64,
    /// Absolute tolerance on v, m/s.
    pub atol_v: f64,
    /// Absolute tolerance on both pressures, Pa.
    pub atol_p: f64,
    /// The max-steps guard.
    pub max_steps: u64,
}

impl Default for SolverSettings {
    /// The Taylor series of order 22 ([`crate::ode::taylor`]) for the paper model, DOP853 for a
    /// case with extension terms, at rtol 2e-8 with atol = rtol × (0.1 m, 0.01 m/s, 1e6 Pa).
    ///
    /// The tolerances were chosen for DOP853 as the fastest that meet the accuracy bounds of
    /// issue #2 on the bench workload with a margin ≥ 2× (examples/tune.rs; tests/accuracy.rs).
    /// DOPRI5 needs rtol ≤ 1e-9 for the zeta_sim bound and then takes about 6× the steps. With
    /// friction and air on (DOP853, no step cap) rtol 4e-8 would take the pressure extremes out
    /// of their bound (1.2e-4 against 6.2e-5 at 2e-8), so they stay. The Taylor series at the
    /// same tolerances (its step from the last two terms, capped at ω·h ≤ 2.8,
    /// [`crate::model::MAX_OMEGA_H_TAYLOR`]) is 10–100× more accurate than DOP853 on every
    /// metric with a quarter of the steps (examples/taylor_study.rs).
    fn default() -> Self {
        SolverSettings { method: MethodKind::Taylor, rtol: DEFAULT_RTOL, atol_x: 2e-9, atol_v: 2e-10, atol_p: 2e-2, max_steps: 1_000_000 }
    }
}

/// The factor on the tolerances of a case with end stops ([`SolverSettings::options_for`]).
pub const STOP_TOL_SCALE: f64 = 0.02;

/// The factor on the tolerances of a case with seal friction (and no end stops)
/// ([`SolverSettings::options_for`]): the turning points of x sit where the friction force
/// turns over within v_Coul = v_brk/10 of v = 0, a stiff stretch whose timing the default
/// tolerances resolve to about 1e-5 of f_sim over a short swing (issue 29's friction example:
/// 11× the bound at rtol 2e-8, within it from 2e-9 on; `tests/hard_regimes.rs`).
pub const FRICTION_TOL_SCALE: f64 = 0.1;

/// The tightest rtol [`STOP_TOL_SCALE`] and [`FRICTION_TOL_SCALE`] scale down to: DOP853 at rtol 1e-12 underflows its
/// step on an end-stop contact (issue 19), so the scaling stops at 1e-10; a tighter rtol asked
/// for is kept as it is.
pub const STOP_RTOL_FLOOR: f64 = 1e-10;

/// The default relative tolerance.
pub const DEFAULT_RTOL: f64 = 2e-8;

impl SolverSettings {
    /// The default settings at relative tolerance `rtol`, with the absolute tolerances scaled
    /// with it (docs/MODEL.md, Solver: the tolerance rule): atol = default atol × rtol / 2e-8,
    /// that is rtol × (0.1 m, 0.01 m/s, 1e6 Pa). This is what a spec or the flags get when they
    /// set `rtol` and leave an `atol_*` unset, so that tightening rtol alone converges (with
    /// the absolute tolerances held at their defaults the error stalls once rtol·|y| falls
    /// below them). At rtol = 2e-8 the factor is exactly 1: the defaults, bit for bit.
    pub fn at_rtol(rtol: f64) -> Self {
        let d = SolverSettings::default();
        let k = rtol / DEFAULT_RTOL;
        SolverSettings { rtol, atol_x: d.atol_x * k, atol_v: d.atol_v * k, atol_p: d.atol_p * k, ..d }
    }

    /// The same method at tight tolerances (a reference solution). The reference of the Taylor
    /// method is DOP853's, so that the accuracy tests compare two different methods.
    pub fn reference(method: MethodKind) -> Self {
        let method = if method == MethodKind::Taylor { MethodKind::Dop853 } else { method };
        SolverSettings { method, rtol: 1e-12, atol_x: 1e-14, atol_v: 1e-14, atol_p: 1e-6, max_steps: 50_000_000 }
    }

    /// These settings as integrator [`Options`]: tolerances on (x, v, p_L, p_U), no step-size cap.
    pub fn options(&self) -> Options<N_STATE> {
        Options { rtol: self.rtol, atol: [self.atol_x, self.atol_v, self.atol_p, self.atol_p], max_steps: self.max_steps, h_max: f64::INFINITY }
    }

    /// The Runge–Kutta methods' [`Options`] for case `cyl`: these settings, except that with end
    /// stops on the tolerances are scaled by [`STOP_TOL_SCALE`], with seal friction (and no
    /// stops) by [`FRICTION_TOL_SCALE`] (never below rtol
    /// [`STOP_RTOL_FLOOR`], nor below rtol itself when that is tighter): every contact and release is a switch of the
    /// force law located as a state event, and the error left at each of hundreds of contacts
    /// adds up in the frequency (docs/MODEL.md, Solver: the tolerance rule; f_sim 10-34× its
    /// bound at rtol 2e-8 on cases that bounce on a stop every cycle, within it at 4e-10).
    pub fn options_for(&self, cyl: &crate::model::Cylinder) -> Options<N_STATE> {
        let mut o = self.options();
        let terms = cyl.coeffs.terms;
        let scale = if terms.stops {
            STOP_TOL_SCALE
        } else if terms.friction {
            FRICTION_TOL_SCALE
        } else {
            1.0
        };
        if scale < 1.0 {
            let rtol = (self.rtol * scale).max(self.rtol.min(STOP_RTOL_FLOOR));
            let k = rtol / self.rtol;
            o.rtol = rtol;
            for a in &mut o.atol {
                *a *= k;
            }
        }
        o
    }

    /// Check that the tolerances and the max-steps guard are usable.
    pub fn validate(&self) -> Result<(), SolverOptionError> {
        self.options().validate()
    }
}

