//! One file per subcommand.

pub mod bench_sim;
pub mod demo;
pub mod eval;
pub mod render;
pub mod score;
