//! Flags of the learning commands: `collect`, `train-prior`, `prior` and `train-a3c`.

use super::{AgentArgs, GameArgs, WorldArgs};
use a3c::Config;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct CollectArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Frames to record (whole games are kept, so slightly more may be written).
    #[arg(long, default_value_t = 10_000)]
    pub frames: usize,
    /// Output dataset (JSON, see `prior::dataset`).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum OptimizerArg {
    Sgd,
    Adam,
}

#[derive(Args)]
pub(crate) struct TrainPriorArgs {
    /// Dataset from `pbbot collect`.
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,
    /// Checkpoint to write (safetensors; a `.json` sidecar is written beside it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Δ: α counts the actions of the next Δ frames.
    #[arg(long, default_value_t = 20)]
    pub delta: usize,
    /// Epochs.
    #[arg(long, default_value_t = 8)]
    pub epochs: usize,
    /// Mini-batch size.
    #[arg(long, default_value_t = 32)]
    pub batch_size: usize,
    /// Learning rate.
    #[arg(long, default_value_t = 3e-4)]
    pub lr: f64,
    /// sgd (the paper) or adam.
    #[arg(long, value_enum, default_value = "adam")]
    pub optimizer: OptimizerArg,
    /// Fraction of games held out.
    #[arg(long, default_value_t = 0.1)]
    pub heldout: f64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue from the checkpoint at --out.
    #[arg(long)]
    pub resume: bool,
    /// Loss curve CSV [default: OUT with extension .loss.csv].
    #[arg(long, value_name = "FILE")]
    pub loss_csv: Option<PathBuf>,
}

#[derive(Args)]
pub(crate) struct PriorArgs {
    /// The checkpoint.
    #[arg(long, value_name = "FILE", default_value = super::DEFAULT_PRIOR)]
    pub prior: PathBuf,
}

#[derive(Args)]
pub(crate) struct TrainA3cArgs {
    #[command(flatten)]
    pub config: Config,
    #[command(flatten)]
    pub world: WorldArgs,
    /// Checkpoint to write (safetensors; a `.json` sidecar is written beside it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Continue from the checkpoint at --out (its frames count towards --frames).
    #[arg(long)]
    pub resume: bool,
    /// Learning-curve CSV [default: OUT with extension .curve.csv].
    #[arg(long, value_name = "FILE")]
    pub curve: Option<PathBuf>,
    /// Frames per learning-curve row (one "epoch" of Figure 3(b)).
    #[arg(long, default_value_t = 100_000)]
    pub log_every: u64,
    /// Frames between checkpoints.
    #[arg(long, default_value_t = 1_000_000)]
    pub checkpoint_every: u64,
    /// No progress bar (rows go to stderr instead).
    #[arg(long)]
    pub quiet: bool,
}
