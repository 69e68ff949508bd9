//! Every command's flags and their validation; the commands themselves are in `crate::cmd`.

mod agent;
mod experiment;
mod game;
mod learn;
mod play;
mod serve;
mod watch;

pub(crate) use agent::AgentArgs;
pub(crate) use experiment::{ExperimentArgs, ExperimentCommand, MergeArgs, OracleArgs, PaperArgs};
pub(crate) use game::{GameArgs, WorldArgs};
pub(crate) use learn::{CollectArgs, OptimizerArg, PriorArgs, TrainA3cArgs, TrainPriorArgs};
pub(crate) use play::{BenchArgs, DemoArgs, EvalArgs, FitArgs, PlayArgs, RoomArgs, RulesArgs};
pub(crate) use serve::ServeArgs;
pub(crate) use watch::{HumansArgs, HumansCommand, WatchArgs};

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The shipped prior, relative to the repository root.
pub(crate) const DEFAULT_PRIOR: &str = "models/prior-default.safetensors";
/// The shipped A3C model, relative to the repository root.
pub(crate) const DEFAULT_A3C: &str = "models/a3c-features.safetensors";

/// Longest ε a decision may think.
pub(crate) const MAX_BUDGET_MS: f64 = planner::Budget::MAX_MILLIS;
/// Most plans a decision may sample.
pub(crate) const MAX_BUDGET_SAMPLES: u64 = planner::Budget::MAX_SAMPLES;
/// Most games one command may play.
pub(crate) const MAX_GAMES: u64 = 1_000_000;
/// Most worker threads (`--threads`).
pub(crate) const MAX_THREADS: usize = 1024;

/// Checks a count flag against its bounds (an error naming the flag otherwise).
pub(crate) fn check_count(flag: &str, n: u64, max: u64) -> Result<()> {
    if n == 0 || n > max {
        bail!("{flag} must be between 1 and {max}, got {n}");
    }
    Ok(())
}

/// Where a shipped model is: `path` as given if it exists (or is not one of the shipped
/// defaults); otherwise, for a default path, the copy beside the running binary
/// (`target/<profile>/pbbot` → the repository root), else the one in the repository the
/// binary was built from, so the defaults work from any directory and from a copy of the
/// binary (`cargo install --path crates/pbbot`, a copy in `~/bin`) while that checkout exists.
pub(crate) fn shipped(path: &std::path::Path) -> PathBuf {
    let is_default =
        path == std::path::Path::new(DEFAULT_PRIOR) || path == std::path::Path::new(DEFAULT_A3C);
    if path.exists() || !is_default {
        return path.to_path_buf();
    }
    let build_root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let beside_binary = std::env::current_exe().ok().and_then(|exe| {
        exe.ancestors()
            .skip(1)
            .take(4)
            .map(|dir| dir.join(path))
            .find(|candidate| candidate.exists())
    });
    beside_binary
        .or_else(|| Some(build_root.join(path)).filter(|p| p.exists()))
        .unwrap_or_else(|| path.to_path_buf())
}

/// Bots that think about physics: probabilistic-programming agents for Flappy Bird.
#[derive(Parser)]
#[command(name = "pbbot", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// The demo: PB-CNN and PB-Uniform in both planner modes at ε = 1.5 ms, as a table.
    Demo(DemoArgs),
    /// Play one game and print what happened.
    Play(PlayArgs),
    /// Play many seeded games in parallel and summarise the scores.
    Eval(EvalArgs),
    /// Watch an agent play and print the physics model fitted from what it saw.
    Fit(FitArgs),
    /// Print a preset's rules as TOML (a starting point for `--physics FILE`).
    Rules(RulesArgs),
    /// How much room the rules leave a perfect player, noise aside (none: no one can pass).
    Room(RoomArgs),
    /// Measure env, renderer, rollout and prior throughput.
    Bench(BenchArgs),
    /// Record play for training the CNN prior.
    Collect(CollectArgs),
    /// Train the CNN prior on a recording (MSE on next-Δ action counts).
    TrainPrior(TrainPriorArgs),
    /// Show the prior's α on a must-climb and a must-fall frame (the paper's Figure 2).
    Prior(PriorArgs),
    /// Train the A3C baseline (features: an MLP on positions; pixels: the prior's CNN trunk).
    TrainA3c(TrainA3cArgs),
    /// Reproduce the paper's experiments: tables, charts and report.md.
    Experiment(ExperimentArgs),
    /// Watch the bot think in your browser, or play yourself (a local web page).
    Watch(WatchArgs),
    /// The human baseline recorded by `pbbot watch`.
    Humans(HumansArgs),
    /// Play games nobody here wrote: the JSON-lines agent protocol (docs/protocol.md).
    Serve(ServeArgs),
}
