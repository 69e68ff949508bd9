//! One module per command, each with `run(args)`; none imports another.

pub(crate) mod bench;
pub(crate) mod collect;
pub(crate) mod demo;
pub(crate) mod eval;
pub(crate) mod experiment;
pub(crate) mod fit;
pub(crate) mod humans;
pub(crate) mod play;
pub(crate) mod prior;
pub(crate) mod room;
pub(crate) mod rules;
pub(crate) mod serve;
pub(crate) mod train_a3c;
pub(crate) mod train_prior;
pub(crate) mod watch;
