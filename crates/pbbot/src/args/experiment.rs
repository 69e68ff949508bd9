//! Flags of `experiment paper` and `experiment merge`.

use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct ExperimentArgs {
    #[command(subcommand)]
    pub command: ExperimentCommand,
}

#[derive(Subcommand)]
pub(crate) enum ExperimentCommand {
    /// Run the paper's experiments (Fig. 2, 3(a), 3(a′), 3(b), 3(c)) and write report.md.
    Paper(PaperArgs),
    /// Combine the folders of `--shard` runs and write the tables, charts and report.
    Merge(MergeArgs),
    /// Decision accuracy against an exact oracle: record mid-game states, search every future
    /// of each first action, and count each planner variant's wrong and fatal decisions per N
    /// (oracle.json; the next `paper` or `merge` adds it to the report).
    Oracle(OracleArgs),
}

#[derive(Args)]
pub(crate) struct OracleArgs {
    /// A pipeline check in seconds: 24 states, N = 4 and 64.
    #[arg(long)]
    pub quick: bool,
    /// Output folder (the experiment's, so its report includes the study).
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
    /// Decision states to record [default: 1000, quick: 24].
    #[arg(long)]
    pub states: Option<usize>,
    /// Frames the oracle looks ahead (a decision is fatal if its action cannot last them).
    #[arg(long, default_value_t = 90)]
    pub horizon: usize,
    /// N values, comma-separated [default: 1,2,4,…,1024; quick: 4,64].
    #[arg(long, value_delimiter = ',')]
    pub samples: Option<Vec<u64>>,
    /// Run seed (game k of the recording has seed game_seed(seed, k)).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PB-CNN's prior (the variants with the CNN's α).
    #[arg(long, default_value = super::DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// Worker threads (default: all cores; the numbers do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args)]
pub(crate) struct PaperArgs {
    /// A pipeline check in a few minutes: 2 games per setting, games capped at 2 pipes.
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
    /// Games per setting [default: 20, quick: 2].
    #[arg(long)]
    pub games: Option<u64>,
    /// Games end after this many pipes, in every stage but the ε rows [default: 1000, quick: 2].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_score: Option<u32>,
    /// ε values in ms, comma-separated [default: 1.5,5,10,20,30,40].
    #[arg(long, value_delimiter = ',')]
    pub epsilons: Option<Vec<f64>>,
    /// The cap of each ε row, one per ε, comma-separated [default: 200,50,25,12,8,6 (about 10 s
    /// of decisions per game); with --epsilons or --max-score or quick: --max-score for all].
    #[arg(long, value_delimiter = ',')]
    pub epsilon_caps: Option<Vec<u32>>,
    /// N values, comma-separated [default: 1,2,4,…,1024 (powers of two); quick: 16,64].
    #[arg(long, value_delimiter = ',')]
    pub samples: Option<Vec<u64>>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PB-CNN's prior.
    #[arg(long, default_value = super::DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// The A3C model (trained into the output folder if missing).
    #[arg(long, default_value = super::DEFAULT_A3C)]
    pub a3c_model: PathBuf,
    /// Frames to train A3C for if its model is missing [default: 120M, quick: 200k].
    #[arg(long)]
    pub a3c_frames: Option<u64>,
    /// Play only slice i of n of the (setting, game) grid, e.g. 0/4; merge the folders after.
    #[arg(long)]
    pub shard: Option<String>,
    /// Worker threads (default: all cores; each plays one game at a time).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args)]
pub(crate) struct MergeArgs {
    /// Shard output folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged results, charts and report go.
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
}
