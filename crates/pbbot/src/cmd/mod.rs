//! One module per command, each with `run(args)`; none imports another.

pub mod bench;
pub mod collect;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod fit;
pub mod humans;
pub mod play;
pub mod prior;
pub mod rules;
pub mod serve;
pub mod train_a3c;
pub mod train_prior;
pub mod watch;
