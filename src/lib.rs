//! # hydrosweep
//!
//! Design-space studies of large hydraulic hoist cylinders (dam-gate hoists). When such a
//! cylinder stops after hoisting or lowering a heavy load, the compressible oil in its two
//! chambers acts as a spring and the load oscillates. `hydrosweep` simulates that transient
//! (Eq. 1-3 of the model), analyses the linearized hold (eigenvalues with faer), measures the
//! oscillation (amplitude, frequency, decay, pressure extremes), and runs whole sweeps of designs
//! into a Parquet dataset.
//!
//! The pipeline, one module per stage: [`model`] (parameters, oils, Eq. 1-3) → [`integrate`]
//! (our adaptive Runge–Kutta) → [`linear`] (3-state eigen analysis) → [`metrics`] (one run's
//! output columns).
//!
//! ```
//! use hydrosweep::{model::{Direction, OilCatalog, Params}, simulate, SolverSettings};
//!
//! let cylinder = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
//! let out = simulate(&cylinder, &SolverSettings::default());
//! assert_eq!(out.status, hydrosweep::Status::Ok);
//! // The hold oscillation runs at the linear prediction, about 3.72 Hz at H = 5 m.
//! assert!((out.f_sim / out.linear.f_d_lin - 1.0).abs() < 5e-3);
//! ```

pub mod error;
pub mod integrate;
pub mod lanes;
pub mod linear;
pub mod metrics;
pub mod model;
pub mod plan;
pub mod spec;

pub use error::{EigenError, IntegrateError, ParamError};
pub use metrics::{simulate, RunOutput, SolverSettings, Status};
pub mod bench;
pub mod cli;
pub mod columns;
pub mod commands;
pub mod sink;
pub mod runner;
pub mod sensitivity;
