//! `pbbot bench`: throughput of the env, the renderer and the planner's rollouts, as medians
//! of repeated runs.

use crate::args::BenchArgs;
use crate::summary::median;
use anyhow::{Result, bail};
use flappy::render::{FRAME_LEN, render80};
use flappy::{Action, Env, Limits, Preset};
use planner::flappy_sim::{FlappySim, NoiseSpread, mid_game, mid_game_view, noisy_mid_game_view};
use planner::survival::REPASS_FRAMES;
use planner::{Budget, Options, Viability, decide};
use rayon::prelude::*;
use serde::Serialize;
use std::hint::black_box;
use std::time::Instant;

#[derive(Serialize)]
struct Report {
    env_steps_per_s: f64,
    render80_frames_per_s: f64,
    /// Plan-steps per second of one mid-game decision (improved mode without the viability
    /// pass: the decision the figure has always timed), one core.
    rollout_steps_per_s: f64,
    /// The same decision with every plan open-loop (`pilot` 0, the planner before the
    /// pilot): a baseline measured in the same run.
    rollout_steps_per_s_open: f64,
    rollout_steps_per_s_all_cores: f64,
    /// Whole decisions per second at N = 256 (improved mode), one core.
    decisions_per_s_n256: f64,
    /// Plans drawn per millisecond within an ε = 1.5 ms decision, one core.
    plans_per_ms_eps1_5: f64,
    /// Worlds built per second for that decision (bands and the pilot's aims), one core.
    world_builds_per_s: f64,
    /// The same with the viability pass (`--viability on`, and the default `auto` on this
    /// noiseless fit), measured in the same run.
    world_builds_per_s_viability: f64,
    /// Plan-steps per second of the decision with the viability pass steering the pilot.
    rollout_steps_per_s_viability: f64,
    /// Plans drawn per millisecond within an ε = 1.5 ms decision with the viability pass
    /// (what the default plans at on noiseless rules), one core.
    plans_per_ms_eps1_5_viability: f64,
    /// Survival passes per second (`--survival-grid true`) over the mid-game world with
    /// gravity's noise, with the unseen pipes as the span of the gaps seen
    /// (`--expect-unseen-gap false`), one core; one pass serves up to 40 decisions.
    survival_passes_per_s: f64,
    /// The same passes taking the chance over the next unseen pipe's gap
    /// (`--expect-unseen-gap true`: a sweep per gap seen, up to 8), measured in the same run.
    survival_passes_per_s_expecting: f64,
    /// Median of single-stack CNN forward passes (batch 1), milliseconds.
    prior_forward_ms: f64,
    /// Training throughput of the CNN (batch 32, Adam), pairs per second.
    prior_train_samples_per_s: f64,
    cores: usize,
    repeats: usize,
}

/// Runs `f` (which returns how many units it did) `repeats` times; median units per second.
fn rate(repeats: usize, mut f: impl FnMut() -> u64) -> f64 {
    let rates: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            let n = f();
            n as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    median(&rates)
}

/// A keep-alive policy so the env runs long games without crashing early.
use flappy::agents::hover;

fn env_steps(n: u64) -> u64 {
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    let (mut obs, _) = env.reset(1);
    let mut seed = 1;
    for _ in 0..n {
        let s = env.step(hover(&obs));
        obs = s.obs;
        if s.terminated {
            seed += 1;
            obs = env.reset(seed).0;
        }
    }
    black_box(obs);
    n
}

fn render_frames(n: u64) -> u64 {
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    env.reset(3);
    for _ in 0..30 {
        env.step(Action::Idle);
    }
    let mut frame = [0u8; FRAME_LEN];
    for _ in 0..n {
        render80(black_box(&env), &mut frame);
        black_box(&frame);
    }
    n
}

fn rollout_steps(sim: &FlappySim, opts: &Options, samples: u64, seed: u64) -> u64 {
    decide(sim, &[1.0, 1.0], Budget::Samples(samples), opts, seed, &[]).plan_steps
}

/// Most repetitions of each measurement `--repeats` may ask for.
const MAX_REPEATS: usize = 1000;
/// Largest `--scale` (each repetition 100 times the default's work).
const MAX_SCALE: f64 = 100.0;

pub(crate) fn run(a: BenchArgs) -> Result<()> {
    // Bounded so that a typo cannot start a bench of days (--scale 1 is about 0.2 s a
    // repetition, so the largest run is some hours).
    let scale_ok = a.scale.is_finite() && a.scale > 0.0 && a.scale <= MAX_SCALE;
    if !(scale_ok && (1..=MAX_REPEATS).contains(&a.repeats)) {
        bail!(
            "--repeats must be 1 to {MAX_REPEATS} and --scale a positive number up to {MAX_SCALE}, got {} and {}",
            a.repeats,
            flappy::shown_number(a.scale)
        );
    }
    let scaled = |n: f64| ((n * a.scale) as u64).max(1);
    let env_steps_per_s = rate(a.repeats, || env_steps(scaled(2e6)));
    let render80_frames_per_s = rate(a.repeats, || render_frames(scaled(5e4)));
    // The pass off: the workload these figures have timed since before it existed (the
    // default turns it on where the fit is noiseless, as here: its figures are the
    // `_viability` ones).
    let improved = Options {
        parallel: false,
        viability: Viability::Off,
        ..Options::improved()
    };
    let open = Options {
        pilot: 0.0,
        ..improved
    };
    let sim = mid_game(&improved);
    let sim_open = mid_game(&open);
    let rollout_steps_per_s = rate(a.repeats, || rollout_steps(&sim, &improved, scaled(2e4), 1));
    let rollout_steps_per_s_open = rate(a.repeats, || {
        rollout_steps(&sim_open, &open, scaled(2e4), 1)
    });
    let cores = rayon::current_num_threads();
    let rollout_steps_per_s_all_cores = rate(a.repeats, || {
        (0..cores as u64 * 4)
            .into_par_iter()
            .map(|i| rollout_steps(&sim, &improved, scaled(2e4) / 4, i))
            .sum()
    });
    let decisions = scaled(200.0);
    let decisions_per_s_n256 = rate(a.repeats, || {
        for i in 0..decisions {
            black_box(decide(
                &sim,
                &[1.0, 1.0],
                Budget::Samples(256),
                &improved,
                i,
                &[],
            ));
        }
        decisions
    });
    let plans_per_ms = |sim: &FlappySim, opts: &Options| {
        median(
            &(0..scaled(50.0) * a.repeats as u64)
                .map(|i| {
                    let d = decide(sim, &[1.0, 1.0], Budget::Millis(1.5), opts, i, &[]);
                    d.samples as f64 / (d.elapsed_ns as f64 / 1e6)
                })
                .collect::<Vec<_>>(),
        )
    };
    let plans_per_ms_eps1_5 = plans_per_ms(&sim, &improved);
    let (observer, obs) = mid_game_view();
    let builds = scaled(2000.0);
    let world_builds = |opts: &Options| {
        rate(a.repeats, || {
            for _ in 0..builds {
                black_box(FlappySim::new(&observer, &obs, opts));
            }
            builds
        })
    };
    let viability = Options {
        viability: Viability::On,
        ..improved
    };
    let world_builds_per_s = world_builds(&improved);
    let world_builds_per_s_viability = world_builds(&viability);
    let sim_viability = FlappySim::new(&observer, &obs, &viability);
    let rollout_steps_per_s_viability = rate(a.repeats, || {
        rollout_steps(&sim_viability, &viability, scaled(2e4), 1)
    });
    let plans_per_ms_eps1_5_viability = plans_per_ms(&sim_viability, &viability);
    let (noisy_observer, noisy_obs) = noisy_mid_game_view();
    // The agent's pass: the decision's horizon and the frames it serves.
    let longer = Options {
        horizon_cap: improved.horizon_cap + REPASS_FRAMES,
        ..improved
    };
    let passes = scaled(20.0);
    let pass_rate = |opts: &Options| {
        let world = FlappySim::new(&noisy_observer, &noisy_obs, opts);
        rate(a.repeats, || {
            for _ in 0..passes {
                black_box(world.survival_grid(
                    noisy_observer.model(),
                    REPASS_FRAMES + 1,
                    NoiseSpread::Bound,
                ));
            }
            passes
        })
    };
    let survival_passes_per_s = pass_rate(&Options {
        expect_unseen_gap: false,
        ..longer
    });
    let survival_passes_per_s_expecting = pass_rate(&Options {
        expect_unseen_gap: true,
        ..longer
    });
    let (prior_forward_ms, prior_train_samples_per_s) = prior_speed(a.repeats, a.scale);
    let report = Report {
        env_steps_per_s,
        render80_frames_per_s,
        rollout_steps_per_s,
        rollout_steps_per_s_open,
        rollout_steps_per_s_all_cores,
        decisions_per_s_n256,
        plans_per_ms_eps1_5,
        world_builds_per_s,
        world_builds_per_s_viability,
        rollout_steps_per_s_viability,
        plans_per_ms_eps1_5_viability,
        survival_passes_per_s,
        survival_passes_per_s_expecting,
        prior_forward_ms,
        prior_train_samples_per_s,
        cores,
        repeats: a.repeats,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "env steps/s (1 core, no rendering)   {:>14.0}",
            report.env_steps_per_s
        );
        println!(
            "80x80 frames/s (1 core)              {:>14.0}",
            report.render80_frames_per_s
        );
        println!(
            "rollout plan-steps/s (1 core)        {:>14.0}",
            report.rollout_steps_per_s
        );
        println!(
            "  the same, open-loop plans           {:>14.0}",
            report.rollout_steps_per_s_open
        );
        println!(
            "rollout plan-steps/s ({} cores)       {:>14.0}",
            report.cores, report.rollout_steps_per_s_all_cores
        );
        println!(
            "decisions/s at N = 256 (1 core)      {:>14.1}",
            report.decisions_per_s_n256
        );
        println!(
            "plans/ms at ε = 1.5 ms (1 core)      {:>14.1}",
            report.plans_per_ms_eps1_5
        );
        println!(
            "worlds built/s (1 core)              {:>14.0}",
            report.world_builds_per_s
        );
        println!(
            "  the same, with the viability pass   {:>14.0}",
            report.world_builds_per_s_viability
        );
        println!(
            "rollout plan-steps/s, viability pass {:>14.0}",
            report.rollout_steps_per_s_viability
        );
        println!(
            "plans/ms at ε = 1.5 ms, viability    {:>14.1}",
            report.plans_per_ms_eps1_5_viability
        );
        println!(
            "survival passes/s (1 core)           {:>14.1}",
            report.survival_passes_per_s
        );
        println!(
            "  the same, expecting the unseen gap  {:>14.1}",
            report.survival_passes_per_s_expecting
        );
        println!(
            "CNN prior forward (batch 1), ms       {:>14.3}",
            report.prior_forward_ms
        );
        println!(
            "CNN prior training, pairs/s           {:>14.0}",
            report.prior_train_samples_per_s
        );
    }
    Ok(())
}

/// CNN forward latency (a fresh, untrained network: the weights do not change the cost) and
/// training throughput on a small recording.
fn prior_speed(repeats: usize, scale: f64) -> (f64, f64) {
    use flappy::render::FrameStack;
    let mut cnn = prior::CnnPrior::untrained();
    let mut stack = FrameStack::default();
    stack.reset(&[90u8; FRAME_LEN]);
    cnn.alpha_of(&stack); // warm-up
    let times: Vec<f64> = (0..(200.0 * scale).max(5.0) as usize * repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            black_box(cnn.alpha_of(&stack));
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let make =
        || Box::new(flappy::agents::RandomAgent::new(0.15)) as Box<dyn flappy::agents::Agent>;
    let limits = Limits {
        max_score: None,
        max_frames: Some(80),
    };
    let ds = prior::dataset::Dataset::collect(
        &make,
        &Preset::Dqn.rules(),
        limits,
        (640.0 * scale) as usize + 64,
        1,
        |_| {},
    );
    let config = prior::train::TrainConfig {
        delta: 10,
        epochs: 1,
        heldout_fraction: 0.0,
        ..Default::default()
    };
    struct Silent;
    impl prior::train::Progress for Silent {
        fn batch(&mut self, _: usize, _: usize, _: usize, _: f64) {}
        fn epoch(&mut self, _: &prior::train::LossPoint) {}
    }
    let dir = std::env::temp_dir().join(format!("pbbot-bench-{}", std::process::id()));
    let out = dir.join("bench.safetensors");
    let pairs = ds.targets(config.delta).len() as u64;
    let rate_train = rate(repeats.min(3), || {
        prior::train::train(&ds, &config, &out, false, &mut Silent).expect("bench training runs");
        pairs
    });
    let _ = std::fs::remove_dir_all(&dir);
    (median(&times), rate_train)
}
