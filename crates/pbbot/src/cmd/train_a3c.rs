//! `pbbot train-a3c`: the A3C baseline's training run (progress bar, learning-curve CSV,
//! periodic atomic checkpoints, resume).

use crate::args::TrainA3cArgs;
use crate::ui::{bar, check_writable};
use a3c::checkpoint::{self, Loaded};
use a3c::conv::PixelNet;
use a3c::mlp::Mlp;
use a3c::train::{
    CURVE_HEADER, CurvePoint, CurveWriter, Hooks, Learner, SaveFn, Schedule, TrainState, train,
};
use a3c::{Network, ObsKind, features::obs_len};
use anyhow::{Result, bail};
use flappy::Rules;
use indicatif::ProgressBar;
use std::path::Path;

/// Progress bar, CSV rows and checkpoints for one run.
struct Watcher<N: Network> {
    bar: ProgressBar,
    quiet: bool,
    files: CurveWriter<N>,
}

impl<N: Network> Hooks<N> for Watcher<N> {
    fn tick(&mut self, state: &TrainState, frames_per_s: f64) {
        self.bar.set_position(state.frames);
        let mean = state
            .recent_mean()
            .map_or("-".to_string(), |m| format!("{m:.1}"));
        self.bar.set_message(format!(
            "{:.0} frames/s, {} episodes, mean score (last 100) {mean}, best {}",
            frames_per_s, state.episodes, state.best_score
        ));
    }
    fn row(&mut self, p: &CurvePoint) {
        if self.quiet {
            eprintln!("{CURVE_HEADER}\n{}", p.csv());
        }
        if let Err(e) = self.files.push(p) {
            self.bar.println(format!(
                "warning: cannot write {}: {e}",
                self.files.csv_path.display()
            ));
        }
    }
    fn checkpoint(&mut self, learner: &Learner<N>) -> Result<(), a3c::Error> {
        self.files.checkpoint(learner)
    }
}

/// Keeps the rows of an old curve up to `frames` (a resumed run rewrites what follows). A
/// curve that is not there starts afresh; one that cannot be read is an error, since
/// rewriting it would lose the rows it holds.
fn old_curve(path: &Path, frames: u64) -> Result<String> {
    let mut csv = format!("{CURVE_HEADER}\n");
    let old = match files::read_existing_text(path, files::TEXT_LIMIT) {
        Ok(Some(old)) => old,
        Ok(None) => return Ok(csv),
        Err(e) => bail!("cannot resume the curve {}: {e}", path.display()),
    };
    for line in old.lines().skip(1) {
        let f = line.split(',').next().and_then(|f| f.parse::<u64>().ok());
        if f.is_some_and(|f| f <= frames) {
            csv.push_str(line);
            csv.push('\n');
        }
    }
    Ok(csv)
}

fn train_with<N: Network>(
    a: &TrainA3cArgs,
    rules: &Rules,
    learner: Learner<N>,
    save: SaveFn<N>,
) -> Result<TrainState> {
    let csv_path = a
        .curve
        .clone()
        .unwrap_or_else(|| a.out.with_extension("curve.csv"));
    check_writable([a.out.as_path(), csv_path.as_path()])?;
    let csv = if a.resume {
        old_curve(&csv_path, learner.state.frames)?
    } else {
        format!("{CURVE_HEADER}\n")
    };
    let progress = if a.quiet {
        ProgressBar::hidden()
    } else {
        bar(
            a.config.frames,
            "a3c [{bar:30}] {human_pos}/{human_len} frames {elapsed} (eta {eta}) {msg}",
        )
    };
    progress.set_position(learner.state.frames);
    let mut watcher = Watcher {
        bar: progress,
        quiet: a.quiet,
        files: CurveWriter::new(csv, csv_path, a.out.clone(), a.config.clone(), save),
    };
    let schedule = Schedule {
        log_every: a.log_every,
        checkpoint_every: a.checkpoint_every,
    };
    let learner = train(learner, rules, &a.config, schedule, &mut watcher)?;
    watcher.bar.finish_and_clear();
    println!("curve in {}", watcher.files.csv_path.display());
    Ok(learner.state)
}

pub(crate) fn run(a: TrainA3cArgs) -> Result<()> {
    a.config.validate()?;
    if a.log_every == 0 || a.checkpoint_every == 0 {
        bail!("--log-every and --checkpoint-every must be at least 1");
    }
    let rules = a.world.rules()?;
    let loaded = if a.resume && a.out.exists() {
        let loaded = checkpoint::load(&a.out)?;
        let meta = loaded.meta();
        if meta.obs != a.config.obs || meta.config.hidden != a.config.hidden {
            bail!(
                "cannot resume {}: it is a {} network with {} hidden units, the flags ask for {} with {}",
                a.out.display(),
                meta.obs.name(),
                meta.config.hidden,
                a.config.obs.name(),
                a.config.hidden
            );
        }
        if meta.state.frames >= a.config.frames {
            bail!(
                "{} has already trained for {} frames; raise --frames to continue",
                a.out.display(),
                meta.state.frames
            );
        }
        Some(loaded)
    } else {
        None
    };
    println!(
        "training A3C on {} observations with {} workers for {} frames → {}",
        a.config.obs.name(),
        a.config.worker_count(),
        a.config.frames,
        a.out.display()
    );
    let state = match (a.config.obs, loaded) {
        (_, Some(Loaded::Features(l, _))) => train_with(&a, &rules, l, checkpoint::save_features)?,
        (_, Some(Loaded::Pixels(l, _))) => train_with(&a, &rules, *l, checkpoint::save_pixels)?,
        (ObsKind::Features, None) => {
            let net = Mlp::new(
                obs_len(ObsKind::Features),
                a.config.hidden,
                a.config.initial_flap_prob,
                a.config.seed,
            );
            train_with(
                &a,
                &rules,
                Learner::new(net, &a.config),
                checkpoint::save_features,
            )?
        }
        (ObsKind::Pixels, None) => {
            let net = PixelNet::new(a.config.initial_flap_prob, a.config.seed);
            train_with(
                &a,
                &rules,
                Learner::new(net, &a.config),
                checkpoint::save_pixels,
            )?
        }
    };
    println!(
        "wrote {} after {} frames, {} episodes in {:.0} s: mean score of the last {} episodes {}, best {}",
        a.out.display(),
        state.frames,
        state.episodes,
        state.wall_s,
        state.recent_scores.len(),
        state
            .recent_mean()
            .map_or("-".into(), |m| format!("{m:.2}")),
        state.best_score
    );
    Ok(())
}
