//! Flags of `watch` and `humans`.

use clap::{Args, Subcommand};
use std::path::PathBuf;

/// Where human games go by default.
pub(super) const DEFAULT_HUMANS: &str = "results/humans.jsonl";

#[derive(Args)]
pub(crate) struct WatchArgs {
    /// The agent the page starts with: pb-cnn, pb-uniform, a3c or human.
    #[arg(long, default_value = "pb-cnn")]
    pub agent: String,
    /// Address to bind (127.0.0.1 keeps it local; 0.0.0.0 shares it on the network).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Port (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Rule preset.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
    /// PB-CNN's prior.
    #[arg(long, default_value = super::DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// The A3C model.
    #[arg(long, default_value = super::DEFAULT_A3C)]
    pub model: PathBuf,
    /// Human games are appended here (JSON lines).
    #[arg(long, default_value = DEFAULT_HUMANS)]
    pub humans: PathBuf,
    /// Log every request.
    #[arg(long)]
    pub verbose: bool,
}

#[derive(Args)]
pub(crate) struct HumansArgs {
    #[command(subcommand)]
    pub command: HumansCommand,
}

#[derive(Subcommand)]
pub(crate) enum HumansCommand {
    /// Mean ± 95% CI, median and best of the recorded human games.
    Summary(HumansSummaryArgs),
}

#[derive(Args)]
pub(crate) struct HumansSummaryArgs {
    /// The results file `pbbot watch` writes.
    #[arg(long, default_value = DEFAULT_HUMANS)]
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}
