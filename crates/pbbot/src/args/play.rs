//! Flags of the commands that play games: `eval`, `demo`, `play`, `fit`, `rules`, `room`,
//! `bench`.

use super::{AgentArgs, GameArgs, WorldArgs};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct EvalArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// Number of games.
    #[arg(long, default_value_t = 20)]
    pub games: u64,
    /// Run seed; game k uses a seed derived from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Index of the first game: plays games k..k+games of the run seed's sequence, so long
    /// runs can be split into shards that together equal one run.
    #[arg(long, default_value_t = 0, value_name = "K")]
    pub first_game: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON summary to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Worker threads for games (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args)]
pub(crate) struct DemoArgs {
    /// Games per row.
    #[arg(long, default_value_t = 5)]
    pub games: u64,
    /// Score cap per game, to keep the demo short (at least 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_score: u32,
    /// ε in milliseconds.
    #[arg(long, default_value_t = 1.5)]
    pub budget_ms: f64,
    /// Where the chart and the GIF go.
    #[arg(long, default_value = "results/demo")]
    pub out: PathBuf,
    /// Seconds of the best game the GIF shows.
    #[arg(long, default_value_t = 20.0)]
    pub gif_seconds: f64,
}

#[derive(Args)]
pub(crate) struct PlayArgs {
    #[command(flatten)]
    pub game: GameArgs,
    #[command(flatten)]
    pub agent: AgentArgs,
    /// The game's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write every decision as a JSON line to this file (planner agents).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Print the fitted physics model at the end (planner agents).
    #[arg(long)]
    pub show_model: bool,
    /// Record the game as an animated GIF, with the plans a planner imagined drawn on it.
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// Keep every K-th frame in the GIF (the game runs at 30 fps).
    #[arg(long, default_value_t = 2)]
    pub gif_every: usize,
    /// Longest stretch of the game the GIF shows, in seconds from the start (at most 600).
    #[arg(long, default_value_t = 20.0)]
    pub gif_seconds: f64,
}

#[derive(Args)]
pub(crate) struct FitArgs {
    #[command(flatten)]
    pub game: GameArgs,
    /// Frames to watch.
    #[arg(long, default_value_t = 300)]
    pub frames: u64,
    /// The game's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Args)]
pub(crate) struct RulesArgs {
    /// Preset to print.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
}

#[derive(Args)]
pub(crate) struct RoomArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Scale of each measurement (1 ≈ 0.2 s per repetition).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
}
