//! Playing the grid: stage files and their fingerprints, the agents of each cell, progress
//! reports, A3C's learning curve, [`run`](crate::run) and [`merge`](crate::merge).

use crate::Error;
use crate::error::{invalid, io_error};
use crate::grid::{BudgetKind, Cell, CellMode, CellResult, Settings, Shard, Stage, grid};
use flappy::agents::Agent;
use flappy::arena::play_game;
use flappy::{Limits, Rules, game_seed};
use planner::{Budget, Mode};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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
    files::read_bounded(path, files::MODEL_LIMIT)
        .map_or_else(|_| "missing".into(), |b| fingerprint_bytes(&b))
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
    let caps: Vec<u32> = grid(settings)
        .iter()
        .filter(|c| c.stage == stage)
        .map(|c| settings.cap(c))
        .collect();
    let inputs = serde_json::json!({
        "stage": stage.name(),
        "cells": cells,
        "caps": caps,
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
pub fn read_stage(dir: &Path, stage: Stage) -> Result<Option<StageFile>, Error> {
    let path = stage_path(dir, stage);
    match files::read_bounded(&path, files::TEXT_LIMIT) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_error!("cannot read {}: {e}", path.display())),
        Ok(bytes) => serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| invalid!("{} is not a stage file: {e}", path.display())),
    }
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| invalid!("{e}"))?;
    files::atomic_write(path, &bytes).map_err(|e| io_error!("cannot write {}: {e}", path.display()))
}

/// What playing needs: the models, loaded once.
struct Players {
    rules: Rules,
    models: agents::Models,
}

impl Players {
    fn agent(&self, cell: &Cell) -> Result<Box<dyn Agent>, Error> {
        let mut spec = agents::AgentSpec::new(cell.agent.kind());
        spec.sample = cell.agent == crate::grid::AgentKind::A3cSampling;
        if spec.kind.is_planner() {
            let mode = match cell.mode {
                CellMode::Paper => Mode::Paper,
                CellMode::Improved => Mode::Improved,
                CellMode::NotPlanning => {
                    return Err(invalid!("{}: a planner needs a mode", cell.key()));
                }
            };
            let budget = match cell.budget_kind {
                BudgetKind::Millis => Budget::Millis(cell.budget),
                BudgetKind::Samples => Budget::Samples(cell.budget as u64),
                BudgetKind::NoBudget => {
                    return Err(invalid!("{}: a planner needs a budget", cell.key()));
                }
            };
            spec = spec.with_mode(mode).with_budget(budget);
        }
        Ok(spec.build(&self.models)?)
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

/// Plays one cell.
fn play_cell(players: &Players, settings: &Settings, cell: &Cell) -> Result<CellResult, Error> {
    let mut agent = players.agent(cell)?;
    let limits = Limits {
        max_score: Some(settings.cap(cell)),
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
fn ensure_a3c(settings: &Settings, out: &Path, reporter: &dyn Reporter) -> Result<PathBuf, Error> {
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
    let mut hooks = a3c::train::CurveWriter::new(
        format!("{}\n", a3c::train::CURVE_HEADER),
        path.with_extension("curve.csv"),
        path.clone(),
        config.clone(),
        a3c::checkpoint::save_features,
    );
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
    )?;
    Ok(path)
}

/// Plays this shard's cells of every stage, skipping stages already done with the same
/// settings and cells already in a stage's partial log. Returns the settings used (the A3C
/// path resolved).
pub fn run(
    settings: &Settings,
    out: &Path,
    shard: Shard,
    reporter: &dyn Reporter,
) -> Result<Settings, Error> {
    settings.validate()?;
    std::fs::create_dir_all(out).map_err(|e| io_error!("cannot create {}: {e}", out.display()))?;
    if !settings.prior.exists() {
        return Err(invalid!(
            "the prior {} is missing (train one with pbbot train-prior)",
            settings.prior.display()
        ));
    }
    if shard.count > 1 && !settings.a3c_model.exists() {
        return Err(invalid!(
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
            cnn: Some(agents::load_prior(&settings.prior)?),
            a3c: Some(agents::load_a3c(&a3c_path)?),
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
                .map_err(|e| io_error!("cannot write {}: {e}", partial.display()))?,
        );
        let played: Vec<CellResult> = todo
            .par_iter()
            .map(|cell| {
                let r = play_cell(&players, &settings, cell)?;
                let line = format!(
                    "{fingerprint}\t{}\n",
                    serde_json::to_string(&r).map_err(|e| invalid!("{e}"))?
                );
                let mut f = log.lock().unwrap_or_else(|e| e.into_inner());
                f.write_all(line.as_bytes())
                    .and_then(|_| f.flush())
                    .map_err(|e| io_error!("cannot write {}: {e}", partial.display()))?;
                reporter.cell();
                Ok(r)
            })
            .collect::<Result<_, Error>>()?;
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
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Settings, Error> {
    let first = dirs
        .first()
        .ok_or_else(|| invalid!("no folders to merge"))?;
    let read_settings = |d: &Path| -> Result<Settings, Error> {
        let p = d.join("settings.json");
        let bytes = files::read_bounded(&p, files::TEXT_LIMIT)
            .map_err(|e| io_error!("cannot read {}: {e}", p.display()))?;
        serde_json::from_slice(&bytes).map_err(|e| invalid!("{} is not valid: {e}", p.display()))
    };
    let settings = read_settings(first)?;
    for d in &dirs[1..] {
        if read_settings(d)? != settings {
            return Err(invalid!(
                "{} and {} were run with different settings",
                first.display(),
                d.display()
            ));
        }
    }
    std::fs::create_dir_all(out).map_err(|e| io_error!("cannot create {}: {e}", out.display()))?;
    for stage in Stage::ALL {
        let fingerprint = stage_fingerprint(stage, &settings);
        let mut cells: BTreeMap<String, CellResult> = BTreeMap::new();
        for d in dirs {
            let file = read_stage(d, stage)?
                .ok_or_else(|| invalid!("{} has no {} stage yet", d.display(), stage.name()))?;
            if file.fingerprint != fingerprint {
                return Err(invalid!(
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
            return Err(invalid!(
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
