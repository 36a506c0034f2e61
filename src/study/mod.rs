//! A study: the spec (TOML), the value generators, and the design behind the plan.
//!
//! - [`spec`]: the spec file, strictly validated (errors with file:line:key);
//! - [`values`]: linspace, logspace and range;
//! - [`design`]: the [`Design`] trait, a lazily decoded run list;
//! - [`grid`]: the grid design of `[[grid]]` blocks;
//! - [`sensitivity`]: the Sobol', Morris, local and PCE designs of a `[sensitivity]` table
//!   ([`pce`]: the PCE sample);
//! - [`criteria`]: the `[criteria]` grammar (limits on output columns);
//! - [`plan`]: a spec with its design, what the runner executes.

pub mod criteria;
pub mod design;
pub mod grid;
pub mod pce;
pub mod plan;
pub mod sensitivity;
pub mod spec;
pub mod values;

pub use design::Design;
pub use grid::thousands;
pub use plan::Plan;
pub use spec::{Spec, SpecError};
