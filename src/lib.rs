//! # hydrosweep
//!
//! Design-space studies of large hydraulic hoist cylinders (dam-gate hoists). When such a
//! cylinder stops after hoisting or lowering a heavy load, the compressible oil in its two
//! chambers acts as a spring and the load oscillates. `hydrosweep` simulates that transient
//! (Eq. 1-3 of the model), analyses the linearized hold (eigenvalues with faer), measures the
//! oscillation (amplitude, frequency, decay, pressure extremes), and runs whole studies of
//! designs into a Parquet dataset.
//!
//! The layers, each depending only on those before it (`docs/ARCHITECTURE.md`):
//! [`ode`] (our adaptive Runge–Kutta, independent of the rest) and [`sensitivity`] (sampling
//! designs and estimators of global sensitivity, also independent) → [`model`] (parameters, oils,
//! the physics of Eq. 1-3 written once, the linearized hold) → [`simulate`](mod@simulate) (one run or a batch
//! in SIMD lanes: events and metrics) → [`dataset`] (columns, layout, Parquet) and [`study`]
//! (spec, designs, plan) → [`runner`] ([`Study`], the entry point of a run: rayon, chunks, resume,
//! shards), [`analyze`] (sensitivity
//! indices of a dataset), [`envelope`] (the feasible designs of a grid dataset) and [`bench`](mod@bench). The
//! binary's `cli` and `commands` sit on top.
//!
//! ```
//! use hydrosweep::{model::{Direction, OilCatalog, Params}, simulate, SolverSettings};
//!
//! let cylinder = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
//! let out = simulate(&cylinder, &SolverSettings::default());
//! assert_eq!(out.status, hydrosweep::Status::Ok);
//! // The hold oscillation runs at the linear prediction, about 3.72 Hz at H = 5 m.
//! assert!((out.f_sim / out.linear.f_d_lin - 1.0).abs() < 1e-4);
//! ```
//!
//! A whole study runs through one entry point, [`Study`] (`runner::study`): a spec (a file, or
//! TOML text as here) planned, options set, run into a dataset directory, and read back.
//!
//! ```
//! use hydrosweep::{runner::Progress, Study};
//!
//! let spec = r#"
//! name = "two hoists"
//! [[grid]]
//! direction = ["hoist"]
//! H = [2, 5]
//! "#;
//! let dir = tempfile::tempdir().unwrap();
//! let summary = Study::from_spec_text(spec, "two.toml")?.threads(1).progress(Progress::Quiet).run(dir.path())?;
//! assert_eq!((summary.runs_done, summary.failures), (2, 0));
//! // The runs table, in run_id order, through the verified reader.
//! let runs = hydrosweep::analyze::load::read_runs(dir.path(), &["f_d_lin".to_string()])?;
//! let f = runs.output("f_d_lin").unwrap();
//! // The oil spring is softest at mid-stroke: about 3.72 Hz at H = 5 m, more at H = 2 m.
//! assert!((f[1] - 3.72).abs() < 0.01 && f[0] > f[1], "{f:?}");
//! # Ok::<(), hydrosweep::Error>(())
//! ```

#![warn(missing_docs)]

pub mod analyze;
pub mod bench;
pub mod dataset;
pub mod envelope;
pub mod error;
pub mod model;
/// The integrators (DOP853, DOPRI5, the Taylor-series step, events): the workspace crate
/// `hydrosweep-ode` (`crates/ode`), which imports nothing of the engine.
pub use hydrosweep_ode as ode;
pub mod runner;
/// Sensitivity math (designs, estimators, distributions, PCE): the workspace crate
/// `hydrosweep-sensitivity` (`crates/sensitivity`), which imports nothing of the engine.
pub use hydrosweep_sensitivity as sensitivity;
pub mod simulate;
pub mod stored;
pub mod study;

pub use error::Error;
pub use runner::{Study, Summary};
pub use model::{EigenError, ParamError};
pub use ode::IntegrateError;
pub use simulate::{simulate, RunOutput, SolverSettings, Status};
