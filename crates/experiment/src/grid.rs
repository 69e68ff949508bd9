//! The grid: the settings that decide the numbers, the stages, and the cells (one seeded
//! game each) with the shard that owns them.

use crate::Error;
use crate::error::invalid;
use flappy::{Preset, Rules};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Everything that decides the numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Games per setting (the paper: 10).
    pub games: u64,
    /// Games end (truncated) after this many pipes (every stage but the ε rows).
    pub max_score: u32,
    /// ε values of Fig. 3(a), in ms.
    pub epsilons_ms: Vec<f64>,
    /// The cap of each ε row, in the order of `epsilons_ms` (empty: `max_score` for all). A
    /// game at ε ms costs ~36·ε ms a pipe, so the long budgets get low caps to keep the run
    /// affordable; comparisons across rows are made at the lower cap.
    #[serde(default)]
    pub epsilon_caps: Vec<u32>,
    /// N values of Fig. 3(a′).
    pub sample_budgets: Vec<u64>,
    /// Run seed; game k of every setting uses `game_seed(seed, k)`, so settings are paired.
    pub seed: u64,
    /// Rule preset.
    pub preset: String,
    /// PB-CNN's prior.
    pub prior: PathBuf,
    /// The A3C model; trained (with `a3c_frames`) into the output folder if missing.
    pub a3c_model: PathBuf,
    /// Frames to train A3C for when its model is missing.
    pub a3c_frames: u64,
    /// Human games recorded by `pbbot watch` (JSON lines); used in Fig. 3(c) when present.
    #[serde(default = "default_humans")]
    pub humans: PathBuf,
    /// Plain-Python plans per ε (`bench/python_rollout.py`), which place the paper's ε on
    /// the N axis; the report skips that comparison when the file is absent.
    #[serde(default = "default_python_rollout")]
    pub python_rollout: PathBuf,
}

fn default_humans() -> PathBuf {
    "results/humans.jsonl".into()
}

fn default_python_rollout() -> PathBuf {
    "results/python-rollout.json".into()
}

impl Settings {
    /// The full run's defaults.
    pub fn paper() -> Settings {
        Settings {
            games: 20,
            max_score: 1000,
            epsilons_ms: vec![1.5, 5.0, 10.0, 20.0, 30.0, 40.0],
            // About 10 s of decisions per game at the cap on one core for every row.
            epsilon_caps: vec![200, 50, 25, 12, 8, 6],
            sample_budgets: vec![1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024],
            seed: 0,
            preset: "dqn".into(),
            prior: "models/prior-default.safetensors".into(),
            a3c_model: "models/a3c-features.safetensors".into(),
            a3c_frames: 120_000_000,
            humans: default_humans(),
            python_rollout: default_python_rollout(),
        }
    }

    /// A pipeline check that finishes in a few minutes: every stage, tiny budgets.
    pub fn quick() -> Settings {
        Settings {
            games: 2,
            max_score: 2,
            epsilon_caps: Vec::new(),
            sample_budgets: vec![16, 64],
            a3c_frames: 200_000,
            ..Settings::paper()
        }
    }

    pub(crate) fn validate(&self) -> Result<(), Error> {
        if self.games == 0 || self.max_score == 0 {
            return Err(invalid!("--games and --max-score must be at least 1"));
        }
        if self
            .epsilons_ms
            .iter()
            .any(|e| !(e.is_finite() && *e > 0.0))
        {
            return Err(invalid!("every ε must be a positive number of ms"));
        }
        if !self.epsilon_caps.is_empty() && self.epsilon_caps.len() != self.epsilons_ms.len() {
            return Err(invalid!(
                "{} ε caps for {} ε values: give one cap per ε",
                self.epsilon_caps.len(),
                self.epsilons_ms.len()
            ));
        }
        if self.epsilon_caps.contains(&0) {
            return Err(invalid!("every ε cap must be at least 1 pipe"));
        }
        if self.sample_budgets.contains(&0) {
            return Err(invalid!("every sample budget must be at least 1"));
        }
        Preset::from_name(&self.preset).map_err(|e| invalid!("{e}"))?;
        Ok(())
    }

    /// The pipe count at which `cell`'s game stops.
    pub fn cap(&self, cell: &Cell) -> u32 {
        if cell.stage == Stage::Fig3a && cell.budget_kind == BudgetKind::Millis {
            let row = self
                .epsilons_ms
                .iter()
                .position(|e| (e - cell.budget).abs() < 1e-12);
            if let Some(cap) = row.and_then(|i| self.epsilon_caps.get(i)) {
                return *cap;
            }
        }
        self.max_score
    }

    pub(crate) fn rules(&self) -> Rules {
        Preset::from_name(&self.preset)
            .map(|p| p.rules())
            .unwrap_or_else(|_| Preset::Dqn.rules())
    }
}

/// The stages, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Fig. 3(a′): survival against N, the machine-independent axis (played first).
    Fig3aSamples,
    /// Fig. 3(a): score against ε.
    Fig3a,
    /// A3C's games (greedy and sampling) for Fig. 3(c).
    A3cEval,
}

impl Stage {
    /// Every stage with cells, in the order they run.
    pub const ALL: [Stage; 3] = [Stage::Fig3aSamples, Stage::Fig3a, Stage::A3cEval];

    /// File stem.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Fig3a => "fig3a",
            Stage::Fig3aSamples => "fig3a_samples",
            Stage::A3cEval => "a3c_eval",
        }
    }
}

/// Which player of the grid (the paper's three; sorted, and written in shard files).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgentKind {
    /// The planner with the CNN prior.
    PbCnn,
    /// The planner with α = 1.
    PbUniform,
    /// The A3C baseline, greedy (argmax π).
    A3c,
    /// The A3C baseline sampling its actions from π, as it trained.
    A3cSampling,
}

impl AgentKind {
    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            AgentKind::PbCnn => "pb-cnn",
            AgentKind::PbUniform => "pb-uniform",
            AgentKind::A3c => "a3c",
            AgentKind::A3cSampling => "a3c-sampling",
        }
    }

    /// The player in the agent vocabulary every caller shares.
    pub fn kind(self) -> agents::AgentKind {
        match self {
            AgentKind::PbCnn => agents::AgentKind::PbCnn,
            AgentKind::PbUniform => agents::AgentKind::PbUniform,
            AgentKind::A3c | AgentKind::A3cSampling => agents::AgentKind::A3c,
        }
    }
}

/// A cell's planner mode, as it is written in shard files (`""` for a player that does not
/// plan); anything else in a file is an error, never a silent default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum CellMode {
    /// Algorithm 1 as printed.
    #[serde(rename = "paper")]
    Paper,
    /// The improved planner.
    #[serde(rename = "improved")]
    Improved,
    /// Not a planner (A3C).
    #[serde(rename = "")]
    NotPlanning,
}

impl CellMode {
    /// The name in keys, rows and reports.
    pub fn name(self) -> &'static str {
        match self {
            CellMode::Paper => "paper",
            CellMode::Improved => "improved",
            CellMode::NotPlanning => "",
        }
    }
}

/// How a cell's budget is counted, as written in shard files (`""` for a player without one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum BudgetKind {
    /// ε, milliseconds per decision.
    #[serde(rename = "eps")]
    Millis,
    /// N, plans per decision.
    #[serde(rename = "samples")]
    Samples,
    /// No budget (A3C).
    #[serde(rename = "")]
    NoBudget,
}

impl BudgetKind {
    /// The name in keys, rows and reports.
    pub fn name(self) -> &'static str {
        match self {
            BudgetKind::Millis => "eps",
            BudgetKind::Samples => "samples",
            BudgetKind::NoBudget => "",
        }
    }
}

/// One seeded game of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Its stage.
    pub stage: Stage,
    /// The player.
    pub agent: AgentKind,
    /// Planner mode.
    pub mode: CellMode,
    /// How `budget` counts.
    pub budget_kind: BudgetKind,
    /// ε in ms or N.
    pub budget: f64,
    /// Game index; its seed is `game_seed(settings.seed, game)`.
    pub game: u64,
}

impl Cell {
    /// A unique key.
    pub fn key(&self) -> String {
        format!(
            "{}/{}/{}/{}{}/{}",
            self.stage.name(),
            self.agent.name(),
            self.mode.name(),
            self.budget_kind.name(),
            self.budget,
            self.game
        )
    }

    /// The key of its setting (all games).
    pub fn setting(&self) -> String {
        format!(
            "{}/{}/{}{}",
            self.agent.name(),
            self.mode.name(),
            self.budget_kind.name(),
            self.budget
        )
    }
}

/// A played cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// What was played.
    pub cell: Cell,
    /// The game's seed.
    pub seed: u64,
    /// Pipes passed.
    pub score: u32,
    /// Frames played.
    pub frames: u64,
    /// Crashed (false: reached `max_score`).
    pub crashed: bool,
    /// Mean ms per decision (planners).
    pub decision_ms: f64,
    /// Mean plans per decision (planners).
    pub samples_per_decision: f64,
}

/// The whole grid, in a fixed order.
pub fn grid(settings: &Settings) -> Vec<Cell> {
    let mut cells = Vec::new();
    let planners = [AgentKind::PbCnn, AgentKind::PbUniform];
    let modes = [CellMode::Paper, CellMode::Improved];
    let mut push = |stage, agent, mode, budget_kind, budget: f64| {
        for game in 0..settings.games {
            cells.push(Cell {
                stage,
                agent,
                mode,
                budget_kind,
                budget,
                game,
            });
        }
    };
    for agent in planners {
        for mode in modes {
            for &n in &settings.sample_budgets {
                push(
                    Stage::Fig3aSamples,
                    agent,
                    mode,
                    BudgetKind::Samples,
                    n as f64,
                );
            }
        }
    }
    for agent in planners {
        for mode in modes {
            for &eps in &settings.epsilons_ms {
                push(Stage::Fig3a, agent, mode, BudgetKind::Millis, eps);
            }
        }
    }
    for agent in [AgentKind::A3c, AgentKind::A3cSampling] {
        push(
            Stage::A3cEval,
            agent,
            CellMode::NotPlanning,
            BudgetKind::NoBudget,
            0.0,
        );
    }
    cells
}

/// A slice `i/n` of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This slice, 0-based.
    pub index: u64,
    /// Number of slices.
    pub count: u64,
}

impl Shard {
    /// Parses `i/n` with 0 ≤ i < n.
    pub fn parse(s: &str) -> Result<Shard, Error> {
        let bad = || invalid!("bad shard `{s}`: expected i/n with 0 ≤ i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u64>().map_err(|_| bad())?,
            n.trim().parse::<u64>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The whole grid.
    pub fn all() -> Shard {
        Shard { index: 0, count: 1 }
    }

    pub(crate) fn owns(&self, position: usize) -> bool {
        position as u64 % self.count == self.index
    }
}
