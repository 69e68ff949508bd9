//! The summary of a set of games (`eval --json`, the demo table).

use flappy::Crash;
use flappy::agents::AgentStats;
use flappy::arena::GameResult;
use serde::Serialize;
use std::collections::BTreeMap;

/// One game in `eval --json`.
#[derive(Serialize)]
pub(crate) struct GameRow {
    /// The game's seed.
    pub seed: u64,
    /// Pipes passed.
    pub score: u32,
    /// `step` calls, the crashing one included.
    pub frames: u64,
    /// What the bird crashed into (absent when a limit ended the game).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crash: Option<Crash>,
}

/// `eval --json`'s object.
#[derive(Serialize)]
pub(crate) struct Summary {
    /// Agent name.
    pub agent: String,
    /// Planner mode, for PB agents.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// The budget, for PB agents (e.g. `1.5ms` or `256 samples`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<String>,
    /// Every planner option the games were played with, for PB agents, as the mode and the
    /// flags set them (a world may stretch the horizon: `horizon_pipes`), so a result says
    /// which planner made it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub options: Option<planner::Options>,
    /// Every game.
    pub games: Vec<GameRow>,
    /// Games that ended in a crash, by what the bird hit (the rest reached a limit).
    pub crashes: BTreeMap<Crash, u64>,
    /// Mean score.
    pub mean_score: f64,
    /// 95% confidence half-width of the mean (Student t).
    pub ci95: f64,
    /// Median score.
    pub median_score: f64,
    /// Best score.
    pub max_score: u32,
    /// Mean milliseconds per decision (planner agents).
    pub mean_decision_ms: f64,
    /// Mean milliseconds per decision spent on the prior.
    pub mean_prior_ms: f64,
    /// Mean plans sampled per decision.
    pub mean_samples_per_decision: f64,
    /// Fraction of sampled plans that survived.
    pub mean_survivor_rate: f64,
}

pub(crate) use experiment::stats::{mean_ci, median};

/// What names a planner's games: its mode, its budget and its options (all None for other
/// agents).
pub(crate) type Labels = (Option<String>, Option<String>, Option<planner::Options>);

/// Summarises a set of games.
pub(crate) fn summarise(
    agent: String,
    (mode, budget, options): Labels,
    results: &[GameResult],
) -> Summary {
    let scores: Vec<f64> = results.iter().map(|r| f64::from(r.score)).collect();
    let (mean, ci) = mean_ci(&scores);
    let mut stats = AgentStats::default();
    for r in results {
        stats.add(&r.stats);
    }
    Summary {
        agent,
        mode,
        budget,
        options,
        games: results
            .iter()
            .map(|r| GameRow {
                seed: r.seed,
                score: r.score,
                frames: r.frames,
                crash: r.crash,
            })
            .collect(),
        crashes: results
            .iter()
            .filter_map(|r| r.crash)
            .fold(BTreeMap::new(), |mut m, c| {
                *m.entry(c).or_default() += 1;
                m
            }),
        mean_score: mean,
        ci95: ci,
        median_score: median(&scores),
        max_score: results.iter().map(|r| r.score).max().unwrap_or(0),
        mean_decision_ms: stats.mean_decision_ms(),
        mean_prior_ms: stats.mean_prior_ms(),
        mean_samples_per_decision: stats.mean_samples(),
        mean_survivor_rate: stats.survivor_rate(),
    }
}
