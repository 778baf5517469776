//! Grids of runs — methods × scenarios × seeds — and the report written
//! from their run directories (`selfi grid`, `selfi report`; issue 13).
//!
//! - [`grid_spec`]: the grid file, its cells and where each run lives;
//! - [`run_result`]: what a report reads from one run directory;
//! - [`grid_report`]: the paper's tables with intervals, the training
//!   curves, contacts by kind and a verdict per paper claim;
//! - [`paper_numbers`]: the paper's own Table I and Table II.

pub mod grid_error;
pub mod grid_report;
pub mod grid_spec;
pub mod paper_numbers;
pub mod run_result;

pub use grid_error::GridError;
pub use grid_report::{CLAIMS, Claim, ClaimVerdict, GridResults, Outcome};
pub use grid_spec::{Cell, CellKind, GridMethod, GridSpec, cell_finished};
pub use run_result::{CONTACT_KINDS, RunResult};
