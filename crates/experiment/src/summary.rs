//! Per-setting summaries of finished stages and [`finish`](crate::finish), which writes the
//! tables, charts and report.

use crate::grid::{CellResult, Settings, Stage};
use crate::stats;
use crate::survival::{self, Lifetime};
use serde::{Deserialize, Serialize};

/// Summary of one setting's games.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingSummary {
    /// Stage.
    pub stage: Stage,
    /// Agent name.
    pub agent: String,
    /// Planner mode.
    pub mode: String,
    /// "eps" / "samples" / "".
    pub budget_kind: String,
    /// ε (ms) or N.
    pub budget: f64,
    /// Games.
    pub games: usize,
    /// The pipe count its games stopped at.
    #[serde(default)]
    pub cap: u32,
    /// Mean score.
    pub mean: f64,
    /// 95% CI half-width.
    pub ci95: f64,
    /// Median score.
    pub median: f64,
    /// Best score.
    pub max: u32,
    /// Games that reached the score cap.
    pub capped: usize,
    /// Mean ms per decision.
    pub decision_ms: f64,
    /// Mean plans per decision.
    pub samples_per_decision: f64,
    /// Frames played, all games together.
    #[serde(default)]
    pub frames: u64,
    /// Seconds the planner spent deciding, all games together (frames × ms per decision; the
    /// prior's CNN, the online fit and the env come on top): what the setting cost.
    #[serde(default)]
    pub planning_s: f64,
    /// Restricted mean survival, in pipes, up to the cap (the highest score of a game the cap
    /// stopped; the best score where none was): the mean a capped run estimates without
    /// counting capped games as dead.
    #[serde(default)]
    pub rmst: f64,
    /// Kaplan–Meier median survival in pipes (None: more than half the games reached the cap).
    #[serde(default)]
    pub median_survival: Option<f64>,
    /// 95% interval of the median survival, low end.
    #[serde(default)]
    pub median_low: Option<f64>,
    /// 95% interval of the median survival, high end (None: beyond the cap).
    #[serde(default)]
    pub median_high: Option<f64>,
    /// Each game as a survival time, in game order (game k has the same seed in every
    /// setting, so two settings pair seed by seed).
    #[serde(default)]
    pub lifetimes: Vec<Lifetime>,
}

/// Groups cells by setting (grid order) and summarises each.
pub fn summarise(settings: &Settings, cells: &[CellResult]) -> Vec<SettingSummary> {
    let mut groups: Vec<(String, Vec<&CellResult>)> = Vec::new();
    for c in cells {
        let key = format!("{}/{}", c.cell.stage.name(), c.cell.setting());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(c),
            None => groups.push((key, vec![c])),
        }
    }
    groups
        .into_iter()
        .map(|(_, v)| {
            let scores: Vec<f64> = v.iter().map(|c| f64::from(c.score)).collect();
            let (mean, ci95) = stats::mean_ci(&scores);
            let n = v.len() as f64;
            let first = &v[0].cell;
            let mut by_game = v.clone();
            by_game.sort_by_key(|c| c.cell.game);
            let lives: Vec<Lifetime> = by_game
                .iter()
                .map(|c| Lifetime {
                    time: f64::from(c.score),
                    died: c.crashed,
                })
                .collect();
            let curve = survival::kaplan_meier(&lives);
            let cap = settings.cap(first);
            let m = survival::median(&curve);
            SettingSummary {
                stage: first.stage,
                agent: first.agent.name().into(),
                mode: first.mode.name().to_string(),
                budget_kind: first.budget_kind.name().to_string(),
                budget: first.budget,
                games: v.len(),
                cap,
                mean,
                ci95,
                median: stats::median(&scores),
                max: v.iter().map(|c| c.score).max().unwrap_or(0),
                capped: v.iter().filter(|c| !c.crashed).count(),
                decision_ms: v.iter().map(|c| c.decision_ms).sum::<f64>() / n,
                samples_per_decision: v.iter().map(|c| c.samples_per_decision).sum::<f64>() / n,
                frames: v.iter().map(|c| c.frames).sum(),
                planning_s: v
                    .iter()
                    .map(|c| c.frames as f64 * c.decision_ms / 1000.0)
                    .sum(),
                rmst: survival::restricted_mean(&curve, f64::from(cap)),
                median_survival: m.median,
                median_low: m.lower,
                median_high: m.upper,
                lifetimes: lives,
            }
        })
        .collect()
}
