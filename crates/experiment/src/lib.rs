//! The paper's experiments as one resumable, shardable pipeline.
//!
//! The grid is a list of [`Cell`]s — (stage, agent, planner mode, budget, game) — each one
//! seeded game. `--shard i/n` plays the cells whose index is i mod n; every finished cell is
//! appended to `<stage>.partial.jsonl` at once, so an interrupted run loses at most the games
//! in flight, and a complete stage is written atomically to `<stage>.json` with a fingerprint
//! of its settings: a stage whose file exists with the same fingerprint is skipped, one whose
//! settings changed is played again. [`merge`] unions shard folders; [`finish`] turns
//! complete stages into CSV/JSON tables, PNG/SVG charts and `report.md`.

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod charts;
pub mod gif;
pub mod report;
pub mod stats;

use flappy::agents::Agent;
use flappy::arena::play_game;
use flappy::{Limits, Preset, Rules, game_seed};
use indicatif::{ProgressBar, ProgressStyle};

use planner::{Budget, Mode};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Everything that decides the numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Games per setting (the paper: 10).
    pub games: u64,
    /// Games end (truncated) after this many pipes.
    pub max_score: u32,
    /// ε values of Fig. 3(a), in ms.
    pub epsilons_ms: Vec<f64>,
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
}

fn default_humans() -> PathBuf {
    "results/humans.jsonl".into()
}

impl Settings {
    /// The full run's defaults.
    pub fn paper() -> Settings {
        Settings {
            games: 20,
            max_score: 20,
            epsilons_ms: vec![1.5, 5.0, 10.0, 20.0, 30.0, 40.0],
            sample_budgets: vec![16, 64, 256, 1024],
            seed: 0,
            preset: "dqn".into(),
            prior: "models/prior-default.safetensors".into(),
            a3c_model: "models/a3c-features.safetensors".into(),
            a3c_frames: 120_000_000,
            humans: default_humans(),
        }
    }

    /// A pipeline check that finishes in a few minutes: every stage, tiny budgets.
    pub fn quick() -> Settings {
        Settings {
            games: 2,
            max_score: 2,
            sample_budgets: vec![16, 64],
            a3c_frames: 200_000,
            ..Settings::paper()
        }
    }

    fn validate(&self) -> Result<(), String> {
        if self.games == 0 || self.max_score == 0 {
            return Err("--games and --max-score must be at least 1".into());
        }
        if self
            .epsilons_ms
            .iter()
            .any(|e| !(e.is_finite() && *e > 0.0))
        {
            return Err("every ε must be a positive number of ms".into());
        }
        if self.sample_budgets.contains(&0) {
            return Err("every sample budget must be at least 1".into());
        }
        Preset::from_name(&self.preset).map_err(|e| e.to_string())?;
        Ok(())
    }

    fn rules(&self) -> Rules {
        Preset::from_name(&self.preset)
            .map(|p| p.rules())
            .unwrap_or_else(|_| Preset::Dqn.rules())
    }
}

/// The stages, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Fig. 3(a): score against ε.
    Fig3a,
    /// Fig. 3(a′): score against N.
    Fig3aSamples,
    /// A3C's greedy games for Fig. 3(c).
    A3cEval,
}

impl Stage {
    /// Every stage with cells.
    pub const ALL: [Stage; 3] = [Stage::Fig3a, Stage::Fig3aSamples, Stage::A3cEval];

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
    /// The A3C baseline, greedy.
    A3c,
}

impl AgentKind {
    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            AgentKind::PbCnn => "pb-cnn",
            AgentKind::PbUniform => "pb-uniform",
            AgentKind::A3c => "a3c",
        }
    }

    /// The player in the agent vocabulary every caller shares.
    pub fn kind(self) -> agents::AgentKind {
        match self {
            AgentKind::PbCnn => agents::AgentKind::PbCnn,
            AgentKind::PbUniform => agents::AgentKind::PbUniform,
            AgentKind::A3c => agents::AgentKind::A3c,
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
            for &eps in &settings.epsilons_ms {
                push(Stage::Fig3a, agent, mode, BudgetKind::Millis, eps);
            }
        }
    }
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
    push(
        Stage::A3cEval,
        AgentKind::A3c,
        CellMode::NotPlanning,
        BudgetKind::NoBudget,
        0.0,
    );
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
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("bad shard `{s}`: expected i/n with 0 ≤ i < n, e.g. 0/4");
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

    fn owns(&self, position: usize) -> bool {
        position as u64 % self.count == self.index
    }
}

/// FNV-1a of bytes, as hex.
pub fn fingerprint_bytes(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn file_fingerprint(path: &Path) -> String {
    std::fs::read(path).map_or_else(|_| "missing".into(), |b| fingerprint_bytes(&b))
}

/// The fingerprint of what decides a stage's numbers: its grid, the game, and the model files
/// it reads (by content).
pub fn stage_fingerprint(stage: Stage, settings: &Settings) -> String {
    let cells: Vec<String> = grid(settings)
        .into_iter()
        .filter(|c| c.stage == stage)
        .map(|c| c.key())
        .collect();
    let model = match stage {
        Stage::Fig3a | Stage::Fig3aSamples => file_fingerprint(&settings.prior),
        Stage::A3cEval => file_fingerprint(&settings.a3c_model),
    };
    let inputs = serde_json::json!({
        "stage": stage.name(),
        "cells": cells,
        "max_score": settings.max_score,
        "seed": settings.seed,
        "preset": settings.preset,
        "model": model,
    });
    fingerprint_bytes(inputs.to_string().as_bytes())
}

/// A stage's saved results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageFile {
    /// Which stage.
    pub stage: Stage,
    /// [`stage_fingerprint`] of the settings it was played with.
    pub fingerprint: String,
    /// The slice it holds (`None` after a merge or for an unsharded run).
    pub shard: Option<Shard>,
    /// Its cells, in grid order.
    pub cells: Vec<CellResult>,
}

fn stage_path(dir: &Path, stage: Stage) -> PathBuf {
    dir.join(format!("{}.json", stage.name()))
}

fn partial_path(dir: &Path, stage: Stage) -> PathBuf {
    dir.join(format!("{}.partial.jsonl", stage.name()))
}

/// Reads a stage file (None if absent; an error if unreadable).
pub fn read_stage(dir: &Path, stage: Stage) -> Result<Option<StageFile>, String> {
    let path = stage_path(dir, stage);
    match std::fs::read(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("cannot read {}: {e}", path.display())),
        Ok(bytes) => serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| format!("{} is not a stage file: {e}", path.display())),
    }
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| e.to_string())?;
    prior::atomic_write(path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// What playing needs: the models, loaded once.
struct Players {
    rules: Rules,
    models: agents::Models,
}

impl Players {
    fn agent(&self, cell: &Cell) -> Result<Box<dyn Agent>, String> {
        let mut spec = agents::AgentSpec::new(cell.agent.kind());
        if spec.kind.is_planner() {
            let mode = match cell.mode {
                CellMode::Paper => Mode::Paper,
                CellMode::Improved => Mode::Improved,
                CellMode::NotPlanning => {
                    return Err(format!("{}: a planner needs a mode", cell.key()));
                }
            };
            let budget = match cell.budget_kind {
                BudgetKind::Millis => Budget::Millis(cell.budget),
                BudgetKind::Samples => Budget::Samples(cell.budget as u64),
                BudgetKind::NoBudget => {
                    return Err(format!("{}: a planner needs a budget", cell.key()));
                }
            };
            spec = spec.with_mode(mode).with_budget(budget);
        }
        spec.build(&self.models).map_err(|e| e.to_string())
    }
}

/// Reports what a run is doing (progress bars in the CLI, nothing in tests).
pub trait Reporter: Sync {
    /// A stage starts with `todo` cells to play (`skipped`: already done).
    fn stage(&self, stage: &str, todo: u64, skipped: bool);
    /// A cell finished.
    fn cell(&self);
    /// The stage ended.
    fn stage_done(&self);
    /// A line for the user.
    fn say(&self, line: &str);
}

/// Progress bars on stderr.
pub struct Bars {
    bar: Mutex<ProgressBar>,
    quiet: bool,
}

impl Bars {
    /// Visible bars unless `quiet`.
    pub fn new(quiet: bool) -> Bars {
        Bars {
            bar: Mutex::new(ProgressBar::hidden()),
            quiet,
        }
    }
}

impl Reporter for Bars {
    fn stage(&self, stage: &str, todo: u64, skipped: bool) {
        if skipped {
            self.say(&format!("{stage}: up to date, skipped"));
            return;
        }
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(todo)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{msg:>14} [{bar:30}] {pos}/{len} games {elapsed} (eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(stage.to_string());
        *self.bar.lock().unwrap_or_else(|e| e.into_inner()) = bar;
    }
    fn cell(&self) {
        self.bar.lock().unwrap_or_else(|e| e.into_inner()).inc(1);
    }
    fn stage_done(&self) {
        self.bar
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .finish_and_clear();
    }
    fn say(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }
}

/// Plays one cell.
fn play_cell(players: &Players, settings: &Settings, cell: &Cell) -> Result<CellResult, String> {
    let mut agent = players.agent(cell)?;
    let limits = Limits {
        max_score: Some(settings.max_score),
        max_frames: None,
    };
    let seed = game_seed(settings.seed, cell.game);
    let r = play_game(agent.as_mut(), &players.rules, limits, seed, |_, _, _| {});
    Ok(CellResult {
        cell: cell.clone(),
        seed,
        score: r.score,
        frames: r.frames,
        crashed: r.crashed,
        decision_ms: r.stats.mean_decision_ms(),
        samples_per_decision: r.stats.mean_samples(),
    })
}

/// Ensures an A3C model exists: trains one into `out` when `settings.a3c_model` is missing,
/// and returns the path to use.
fn ensure_a3c(settings: &Settings, out: &Path, reporter: &dyn Reporter) -> Result<PathBuf, String> {
    if settings.a3c_model.exists() {
        return Ok(settings.a3c_model.clone());
    }
    let path = out.join("a3c-features.safetensors");
    if path.exists()
        && let Ok(a3c::checkpoint::Loaded::Features(l, _)) = a3c::checkpoint::load(&path)
        && l.state.frames >= settings.a3c_frames
    {
        return Ok(path);
    }
    reporter.say(&format!(
        "{} is missing: training A3C (features) for {} frames into {}",
        settings.a3c_model.display(),
        settings.a3c_frames,
        path.display()
    ));
    let config = a3c::Config {
        frames: settings.a3c_frames,
        seed: settings.seed,
        ..a3c::Config::default()
    };
    let net = a3c::mlp::Mlp::new(
        a3c::features::FEATURES_LEN,
        config.hidden,
        config.initial_flap_prob,
        config.seed,
    );
    let mut hooks = CurveHooks {
        csv: format!("{}\n", a3c::train::CURVE_HEADER),
        csv_path: path.with_extension("curve.csv"),
        out: path.clone(),
        config: config.clone(),
    };
    let schedule = a3c::train::Schedule {
        log_every: (settings.a3c_frames / 100).max(1),
        checkpoint_every: (settings.a3c_frames / 10).max(1),
    };
    a3c::train::train(
        a3c::train::Learner::new(net, &config),
        &settings.rules(),
        &config,
        schedule,
        &mut hooks,
    )
    .map_err(|e| e.to_string())?;
    Ok(path)
}

struct CurveHooks {
    csv: String,
    csv_path: PathBuf,
    out: PathBuf,
    config: a3c::Config,
}

impl a3c::train::Hooks<a3c::mlp::Mlp> for CurveHooks {
    fn row(&mut self, p: &a3c::train::CurvePoint) {
        self.csv.push_str(&p.csv());
        self.csv.push('\n');
        let _ = prior::atomic_write(&self.csv_path, self.csv.as_bytes());
    }
    fn checkpoint(&mut self, l: &a3c::train::Learner<a3c::mlp::Mlp>) -> Result<(), a3c::Error> {
        a3c::checkpoint::save_features(l, &self.config, &self.out)
    }
}

/// Plays this shard's cells of every stage, skipping stages already done with the same
/// settings and cells already in a stage's partial log. Returns the settings used (the A3C
/// path resolved).
pub fn run(
    settings: &Settings,
    out: &Path,
    shard: Shard,
    reporter: &dyn Reporter,
) -> Result<Settings, String> {
    settings.validate()?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    if !settings.prior.exists() {
        return Err(format!(
            "the prior {} is missing (train one with pbbot train-prior)",
            settings.prior.display()
        ));
    }
    if shard.count > 1 && !settings.a3c_model.exists() {
        return Err(format!(
            "{} is missing: train A3C before sharding (pbbot train-a3c --out {0}), so every shard plays the same model",
            settings.a3c_model.display()
        ));
    }
    let a3c_path = ensure_a3c(settings, out, reporter)?;
    let settings = Settings {
        a3c_model: a3c_path.clone(),
        ..settings.clone()
    };
    write_json(&out.join("settings.json"), &settings)?;
    let players = Players {
        rules: settings.rules(),
        models: agents::Models {
            cnn: Some(agents::load_prior(&settings.prior).map_err(|e| e.to_string())?),
            a3c: Some(agents::load_a3c(&a3c_path).map_err(|e| e.to_string())?),
        },
    };
    let all = grid(&settings);
    let shard_field = (shard.count > 1).then_some(shard);
    for stage in Stage::ALL {
        let fingerprint = stage_fingerprint(stage, &settings);
        if let Ok(Some(done)) = read_stage(out, stage)
            && done.fingerprint == fingerprint
            && done.shard == shard_field
        {
            reporter.stage(stage.name(), 0, true);
            continue;
        }
        let mine: Vec<&Cell> = all
            .iter()
            .enumerate()
            .filter(|(i, c)| c.stage == stage && shard.owns(*i))
            .map(|(_, c)| c)
            .collect();
        // Cells already played with these settings (a torn last line is ignored).
        let partial = partial_path(out, stage);
        let mut done: BTreeMap<String, CellResult> = BTreeMap::new();
        if let Ok(text) = std::fs::read_to_string(&partial) {
            for line in text.lines() {
                if let Some((fp, json)) = line.split_once('\t')
                    && fp == fingerprint
                    && let Ok(r) = serde_json::from_str::<CellResult>(json)
                {
                    done.insert(r.cell.key(), r);
                }
            }
        }
        let todo: Vec<&Cell> = mine
            .iter()
            .copied()
            .filter(|c| !done.contains_key(&c.key()))
            .collect();
        reporter.stage(stage.name(), todo.len() as u64, false);
        let log = Mutex::new(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&partial)
                .map_err(|e| format!("cannot write {}: {e}", partial.display()))?,
        );
        let played: Vec<CellResult> = todo
            .par_iter()
            .map(|cell| {
                let r = play_cell(&players, &settings, cell)?;
                let line = format!(
                    "{fingerprint}\t{}\n",
                    serde_json::to_string(&r).map_err(|e| e.to_string())?
                );
                let mut f = log.lock().unwrap_or_else(|e| e.into_inner());
                f.write_all(line.as_bytes())
                    .and_then(|_| f.flush())
                    .map_err(|e| format!("cannot write {}: {e}", partial.display()))?;
                reporter.cell();
                Ok(r)
            })
            .collect::<Result<_, String>>()?;
        reporter.stage_done();
        for r in played {
            done.insert(r.cell.key(), r);
        }
        let cells: Vec<CellResult> = mine.iter().filter_map(|c| done.remove(&c.key())).collect();
        write_json(
            &stage_path(out, stage),
            &StageFile {
                stage,
                fingerprint,
                shard: shard_field,
                cells,
            },
        )?;
        let _ = std::fs::remove_file(&partial);
    }
    Ok(settings)
}

/// Unions the stage files of shard folders into `out` (the settings must agree).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Settings, String> {
    let first = dirs.first().ok_or("no folders to merge")?;
    let read_settings = |d: &Path| -> Result<Settings, String> {
        let p = d.join("settings.json");
        let bytes = std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        serde_json::from_slice(&bytes).map_err(|e| format!("{} is not valid: {e}", p.display()))
    };
    let settings = read_settings(first)?;
    for d in &dirs[1..] {
        if read_settings(d)? != settings {
            return Err(format!(
                "{} and {} were run with different settings",
                first.display(),
                d.display()
            ));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for stage in Stage::ALL {
        let fingerprint = stage_fingerprint(stage, &settings);
        let mut cells: BTreeMap<String, CellResult> = BTreeMap::new();
        for d in dirs {
            let file = read_stage(d, stage)?
                .ok_or_else(|| format!("{} has no {} stage yet", d.display(), stage.name()))?;
            if file.fingerprint != fingerprint {
                return Err(format!(
                    "{}/{}.json was played with other settings or models",
                    d.display(),
                    stage.name()
                ));
            }
            for c in file.cells {
                cells.insert(c.cell.key(), c);
            }
        }
        let order: Vec<String> = grid(&settings)
            .into_iter()
            .filter(|c| c.stage == stage)
            .map(|c| c.key())
            .collect();
        let missing = order.iter().filter(|k| !cells.contains_key(*k)).count();
        if missing > 0 {
            return Err(format!(
                "{}: {missing} games are in none of the folders (a shard is missing?)",
                stage.name()
            ));
        }
        let merged = order.iter().filter_map(|k| cells.remove(k)).collect();
        write_json(
            &stage_path(out, stage),
            &StageFile {
                stage,
                fingerprint,
                shard: None,
                cells: merged,
            },
        )?;
    }
    write_json(&out.join("settings.json"), &settings)?;
    Ok(settings)
}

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
}

/// Groups cells by setting (grid order) and summarises each.
pub fn summarise(cells: &[CellResult]) -> Vec<SettingSummary> {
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
            SettingSummary {
                stage: first.stage,
                agent: first.agent.name().into(),
                mode: first.mode.name().to_string(),
                budget_kind: first.budget_kind.name().to_string(),
                budget: first.budget,
                games: v.len(),
                mean,
                ci95,
                median: stats::median(&scores),
                max: v.iter().map(|c| c.score).max().unwrap_or(0),
                capped: v.iter().filter(|c| !c.crashed).count(),
                decision_ms: v.iter().map(|c| c.decision_ms).sum::<f64>() / n,
                samples_per_decision: v.iter().map(|c| c.samples_per_decision).sum::<f64>() / n,
            }
        })
        .collect()
}

/// Writes tables, charts and `report.md` from the complete stages in `out`. Returns the
/// paths written.
pub fn finish(settings: &Settings, out: &Path) -> Result<Vec<PathBuf>, String> {
    let mut summaries = Vec::new();
    for stage in Stage::ALL {
        let file = read_stage(out, stage)?
            .ok_or_else(|| format!("{} has no {} stage", out.display(), stage.name()))?;
        if file.shard.is_some() {
            return Err(format!(
                "{} holds shard {}/{} only: merge the shards first (pbbot experiment merge)",
                out.display(),
                file.shard.map_or(0, |s| s.index),
                file.shard.map_or(1, |s| s.count)
            ));
        }
        summaries.extend(summarise(&file.cells));
    }
    report::write_all(settings, &summaries, out)
}
