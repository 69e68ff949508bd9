//! Result summaries and safe file writes.

use anyhow::{Context, Result};
use flappy::agents::AgentStats;
use flappy::arena::GameResult;
use serde::Serialize;
use std::path::Path;

/// Writes `bytes` to `path` atomically ([`prior::atomic_write`]), with the path in the error.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    prior::atomic_write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// One game in `eval --json`.
#[derive(Serialize)]
pub struct GameRow {
    /// The game's seed.
    pub seed: u64,
    /// Pipes passed.
    pub score: u32,
    /// `step` calls, the crashing one included.
    pub frames: u64,
}

/// `eval --json`'s object.
#[derive(Serialize)]
pub struct Summary {
    /// Agent name.
    pub agent: String,
    /// Planner mode, for PB agents.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// The budget, for PB agents (e.g. `1.5ms` or `256 samples`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<String>,
    /// Every game.
    pub games: Vec<GameRow>,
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

/// Two-sided 95% Student-t quantile for `df` degrees of freedom.
pub fn t95(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        31..=60 => 2.000 + (2.042 - 2.000) * (60 - df) as f64 / 30.0,
        _ => 1.96,
    }
}

/// Mean and 95% CI half-width.
pub fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, t95(n - 1) * (var / n as f64).sqrt())
}

/// Median.
pub fn median(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Summarises a set of games.
pub fn summarise(
    agent: String,
    mode: Option<String>,
    budget: Option<String>,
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
        games: results
            .iter()
            .map(|r| GameRow {
                seed: r.seed,
                score: r.score,
                frames: r.frames,
            })
            .collect(),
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

/// The human-readable table for one or more summaries.
pub fn print_table(rows: &[Summary]) {
    println!(
        "{:<14} {:<9} {:<12} {:>6} {:>16} {:>7} {:>6} {:>10} {:>9} {:>10} {:>9}",
        "agent",
        "mode",
        "budget",
        "games",
        "mean ± 95% CI",
        "median",
        "max",
        "ms/dec",
        "prior ms",
        "samples",
        "survive"
    );
    for s in rows {
        println!(
            "{:<14} {:<9} {:<12} {:>6} {:>16} {:>7.1} {:>6} {:>10.3} {:>9.3} {:>10.1} {:>8.1}%",
            s.agent,
            s.mode.as_deref().unwrap_or("-"),
            s.budget.as_deref().unwrap_or("-"),
            s.games.len(),
            format!("{:.1} ± {:.1}", s.mean_score, s.ci95),
            s.median_score,
            s.max_score,
            s.mean_decision_ms,
            s.mean_prior_ms,
            s.mean_samples_per_decision,
            100.0 * s.mean_survivor_rate
        );
    }
}
