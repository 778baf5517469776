//! One file per subcommand.

pub mod bench_sim;
pub mod collect;
pub mod demo;
pub mod eval;
pub mod export;
pub mod grid;
pub mod learner;
pub mod network;
pub mod pretrain;
pub mod probe;
pub mod render;
pub mod report;
pub mod robot;
pub mod score;
pub mod train;
pub mod train_over_zenoh;
