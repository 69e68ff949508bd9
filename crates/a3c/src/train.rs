//! The A3C algorithm (Mnih et al. 2016, Algorithm S3), top to bottom.
//!
//! K workers run in parallel, each with its own env, seed and copy of the network. A worker
//! repeatedly: copies the shared weights; plays up to t_max steps sampling a ~ π(·|s);
//! computes n-step returns R_t = r_t + γ r_{t+1} + … + γ^{n} V(s_{t+n}) (0 after a crash);
//! computes the gradient of the actor-critic loss on its local copy; and applies it to the
//! shared network under a short lock (the optimiser's statistics are shared too). The
//! learning rate decays linearly to 0 over the frame budget. The calling thread only watches:
//! it reports progress, writes learning-curve rows and takes checkpoints.

use crate::features::{Encoder, obs_len};
use crate::{ACTIONS, Batch, Config, LossCoefs, LossTerms, Network, ObsKind, softmax};
use flappy::render::{FRAME_LEN, Frame80, FrameStack, render80};
use flappy::{Action, Env, Limits, Rules, game_seed, splitmix64};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Episodes the "recent mean score" averages over.
pub const RECENT_EPISODES: usize = 100;

/// n-step returns of one rollout: R_T = `bootstrap`, R_t = r_t + γ·R_{t+1}.
pub fn n_step_returns(rewards: &[f64], bootstrap: f64, gamma: f64) -> Vec<f32> {
    let mut returns = vec![0.0; rewards.len()];
    let mut acc = bootstrap;
    for (ret, r) in returns.iter_mut().zip(rewards).rev() {
        acc = r + gamma * acc;
        *ret = acc as f32;
    }
    returns
}

/// Advantages A_t = R_t − V(s_t).
pub fn advantages(returns: &[f32], values: &[f32]) -> Vec<f32> {
    returns.iter().zip(values).map(|(r, v)| r - v).collect()
}

/// Counters that survive checkpoints.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Env frames played, summed over workers.
    pub frames: u64,
    /// Updates applied to the shared network.
    pub updates: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Scores of the last [`RECENT_EPISODES`] episodes, oldest first.
    pub recent_scores: Vec<u32>,
    /// Best episode score so far.
    pub best_score: u32,
    /// Seconds of training so far (summed over resumed runs).
    pub wall_s: f64,
}

impl TrainState {
    /// Mean of the recent scores (None before the first episode ends).
    pub fn recent_mean(&self) -> Option<f64> {
        (!self.recent_scores.is_empty()).then(|| {
            self.recent_scores
                .iter()
                .map(|&s| f64::from(s))
                .sum::<f64>()
                / self.recent_scores.len() as f64
        })
    }
}

/// The shared network, its optimiser and the counters: what a checkpoint holds.
#[derive(Clone, Debug)]
pub struct Learner<N: Network> {
    /// The shared weights.
    pub net: N,
    /// The shared optimiser state.
    pub optimizer: N::Optimizer,
    /// Counters.
    pub state: TrainState,
}

impl<N: Network> Learner<N> {
    /// A fresh learner for `net`.
    pub fn new(net: N, config: &Config) -> Learner<N> {
        Learner {
            optimizer: net.optimizer(config),
            net,
            state: TrainState::default(),
        }
    }
}

/// One row of the learning curve (one "epoch" of `log_every` frames).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Frames played so far.
    pub frames: u64,
    /// Seconds of training so far.
    pub wall_s: f64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Mean score of the last 100 episodes (NaN before the first one ends).
    pub mean_score_100: f64,
    /// Best score so far.
    pub best_score: u32,
    /// Mean per-step policy loss since the previous row.
    pub policy_loss: f64,
    /// Mean per-step value loss since the previous row.
    pub value_loss: f64,
    /// Mean per-step policy entropy (nats) since the previous row.
    pub entropy: f64,
    /// The learning rate now.
    pub learning_rate: f64,
}

/// The CSV header of [`CurvePoint`] rows.
pub const CURVE_HEADER: &str =
    "frames,wall_s,episodes,mean_score_100,best_score,policy_loss,value_loss,entropy,learning_rate";

impl CurvePoint {
    /// The row as CSV (no newline).
    pub fn csv(&self) -> String {
        format!(
            "{},{:.2},{},{:.3},{},{:.6},{:.6},{:.6},{:.3e}",
            self.frames,
            self.wall_s,
            self.episodes,
            self.mean_score_100,
            self.best_score,
            self.policy_loss,
            self.value_loss,
            self.entropy,
            self.learning_rate
        )
    }
}

/// What the watching thread is told.
pub trait Hooks<N: Network> {
    /// A few times a second: the counters now and frames per second since the start.
    fn tick(&mut self, _state: &TrainState, _frames_per_s: f64) {}
    /// Every `log_every` frames.
    fn row(&mut self, _point: &CurvePoint) {}
    /// Every `checkpoint_every` frames and at the end; an error stops training.
    fn checkpoint(&mut self, _learner: &Learner<N>) -> Result<(), crate::Error> {
        Ok(())
    }
}

/// Hooks that do nothing (tests).
pub struct NoHooks;
impl<N: Network> Hooks<N> for NoHooks {}

/// Saves a learner's checkpoint (e.g. [`crate::checkpoint::save_features`]).
pub type SaveFn<N> = fn(&Learner<N>, &Config, &std::path::Path) -> Result<(), crate::Error>;

/// The files a training run keeps up to date: the learning curve, rewritten whole after each
/// row (so a crash never leaves a torn file), and the checkpoint. As [`Hooks`] it drops a
/// failed curve write; callers that report one use [`CurveWriter::push`].
pub struct CurveWriter<N: Network> {
    csv: String,
    /// Where the curve goes.
    pub csv_path: std::path::PathBuf,
    out: std::path::PathBuf,
    config: Config,
    save: SaveFn<N>,
}

impl<N: Network> CurveWriter<N> {
    /// A writer of `csv` (the header and any rows kept from before) to `csv_path`, and of
    /// checkpoints of `config`'s run to `out` with `save`.
    pub fn new(
        csv: String,
        csv_path: std::path::PathBuf,
        out: std::path::PathBuf,
        config: Config,
        save: SaveFn<N>,
    ) -> CurveWriter<N> {
        CurveWriter {
            csv,
            csv_path,
            out,
            config,
            save,
        }
    }

    /// Adds a row and rewrites the curve.
    pub fn push(&mut self, point: &CurvePoint) -> std::io::Result<()> {
        self.csv.push_str(&point.csv());
        self.csv.push('\n');
        files::atomic_write(&self.csv_path, self.csv.as_bytes())
    }
}

impl<N: Network> Hooks<N> for CurveWriter<N> {
    fn row(&mut self, point: &CurvePoint) {
        let _ = self.push(point);
    }
    fn checkpoint(&mut self, learner: &Learner<N>) -> Result<(), crate::Error> {
        (self.save)(learner, &self.config, &self.out)
    }
}

/// How often the watcher logs and saves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// Frames per learning-curve row.
    pub log_every: u64,
    /// Frames between checkpoints.
    pub checkpoint_every: u64,
}

/// Learning-curve bookkeeping, kept under the learner's lock so each row is taken by the
/// update that crosses its frame boundary (rows do not depend on when the watcher looks).
#[derive(Default)]
struct Book {
    /// Loss terms since the last row.
    losses: LossTerms,
    /// Rows not yet handed to the hooks.
    rows: Vec<CurvePoint>,
    /// Frames of the next row.
    next_row: u64,
    /// Frames of the last row taken.
    last_row: u64,
}

/// Everything the workers share.
struct Shared<N: Network> {
    learner: Mutex<(Learner<N>, Book)>,
    frames: AtomicU64,
    stop: AtomicBool,
    finished: AtomicUsize,
    log_every: u64,
    started: Instant,
    start_wall: f64,
}

impl Book {
    /// Takes a row of `state` now.
    fn take_row(&mut self, state: &TrainState, config: &Config, wall_s: f64) -> CurvePoint {
        let terms = std::mem::take(&mut self.losses);
        let per = |x: f64| x / terms.steps.max(1) as f64;
        self.last_row = state.frames;
        CurvePoint {
            frames: state.frames,
            wall_s,
            episodes: state.episodes,
            mean_score_100: state.recent_mean().unwrap_or(f64::NAN),
            best_score: state.best_score,
            policy_loss: per(terms.policy),
            value_loss: per(terms.value),
            entropy: per(terms.entropy),
            learning_rate: learning_rate(config, state.frames),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A worker that panicked leaves consistent data (updates are applied whole), so keep going.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The learning rate after `frames` of `total`.
pub fn learning_rate(config: &Config, frames: u64) -> f64 {
    config.learning_rate * (1.0 - frames as f64 / config.frames as f64).max(0.0)
}

/// Draws an action index from `probs` with one uniform draw.
fn sample_action(probs: &[f32; ACTIONS], rng: &mut Xoshiro256PlusPlus) -> usize {
    let u = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
    let mut acc = 0.0;
    for (i, p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    ACTIONS - 1
}

/// A worker's env and the encoding of its current observation.
struct WorkerEnv {
    env: Env,
    encoder: Encoder,
    stack: FrameStack,
    frame: Frame80,
    /// The encoded current observation.
    current: Vec<f32>,
    seed: u64,
    episode: u64,
}

impl WorkerEnv {
    fn new(rules: &Rules, config: &Config, worker: usize) -> WorkerEnv {
        let limits = Limits {
            max_score: Some(config.episode_max_score),
            max_frames: None,
        };
        let mut w = WorkerEnv {
            env: Env::new(rules.clone(), limits),
            encoder: Encoder::new(config.obs),
            stack: FrameStack::default(),
            frame: [0; FRAME_LEN],
            current: Vec::with_capacity(obs_len(config.obs)),
            seed: splitmix64(config.seed ^ (worker as u64 + 1).wrapping_mul(0xA3C5_EED5)),
            episode: 0,
        };
        w.reset();
        w
    }

    fn pixels(&self) -> bool {
        self.encoder.kind() == ObsKind::Pixels
    }

    fn reset(&mut self) {
        let (obs, _) = self.env.reset(game_seed(self.seed, self.episode));
        self.episode += 1;
        self.encoder.reset();
        if self.pixels() {
            render80(&self.env, &mut self.frame);
            self.stack.reset(&self.frame);
        }
        self.current.clear();
        let frames = self.pixels().then_some(&self.stack);
        self.encoder.encode(&obs, frames, &mut self.current);
    }

    /// Steps with `action`; returns (reward, terminated, truncated, score).
    fn step(&mut self, action: Action) -> (f64, bool, bool, u32) {
        let step = self.env.step(action);
        if !(step.terminated || step.truncated) {
            if self.pixels() {
                render80(&self.env, &mut self.frame);
                self.stack.push(&self.frame);
            }
            self.current.clear();
            let frames = self.pixels().then_some(&self.stack);
            self.encoder.encode(&step.obs, frames, &mut self.current);
        }
        (
            step.reward,
            step.terminated,
            step.truncated,
            step.info.score,
        )
    }
}

/// One worker: rollouts and updates until the shared frame budget is spent or `stop`.
fn worker<N: Network>(shared: &Shared<N>, rules: &Rules, config: &Config, index: usize) {
    let mut env = WorkerEnv::new(rules, config, index);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(
        config.seed.wrapping_add(0x5A3C) ^ (index as u64 + 1).wrapping_mul(0x9E37_79B9),
    ));
    let coefs = LossCoefs {
        entropy_beta: config.entropy_beta,
        value_coef: config.value_coef,
    };
    let mut batch = Batch::default();
    let mut rewards = Vec::with_capacity(config.t_max);
    while !shared.stop.load(Ordering::Relaxed)
        && shared.frames.load(Ordering::Relaxed) < config.frames
    {
        let local = lock(&shared.learner).0.net.clone();
        batch.clear();
        rewards.clear();
        let mut ended = None;
        for _ in 0..config.t_max {
            let (logits, _) = local.forward(&env.current);
            let a = sample_action(&softmax(&logits), &mut rng);
            batch.obs.extend_from_slice(&env.current);
            batch.actions.push(a);
            let (reward, terminated, truncated, score) = env.step(Action::from_index(a));
            rewards.push(reward);
            if terminated || truncated {
                ended = Some((terminated, score));
                break;
            }
        }
        // A crash ends the return; a truncated game or a cut rollout bootstraps from V.
        let bootstrap = match ended {
            Some((true, _)) => 0.0,
            _ => f64::from(local.forward(&env.current).1),
        };
        batch.returns = n_step_returns(&rewards, bootstrap, config.gamma);
        let (grads, terms) = local.gradients(&batch, coefs);
        let steps = batch.len() as u64;
        {
            let mut guard = lock(&shared.learner);
            let (learner, book) = &mut *guard;
            let lr = learning_rate(config, learner.state.frames);
            learner.net.apply(&mut learner.optimizer, grads, lr);
            let state = &mut learner.state;
            state.frames += steps;
            state.updates += 1;
            if let Some((_, score)) = ended {
                state.episodes += 1;
                state.best_score = state.best_score.max(score);
                if state.recent_scores.len() == RECENT_EPISODES {
                    state.recent_scores.remove(0);
                }
                state.recent_scores.push(score);
            }
            shared.frames.store(state.frames, Ordering::Relaxed);
            book.losses.policy += terms.policy;
            book.losses.value += terms.value;
            book.losses.entropy += terms.entropy;
            book.losses.steps += terms.steps;
            if state.frames >= book.next_row {
                let wall = shared.start_wall + shared.started.elapsed().as_secs_f64();
                let row = book.take_row(state, config, wall);
                book.rows.push(row);
                book.next_row = (state.frames / shared.log_every + 1) * shared.log_every;
            }
        }
        if ended.is_some() {
            env.reset();
        }
    }
}

/// Trains `learner` on `rules` until `config.frames` frames in total (counting those it had
/// already played, so a resumed run continues where it stopped). Returns the final learner,
/// or the first checkpoint error.
pub fn train<N: Network>(
    learner: Learner<N>,
    rules: &Rules,
    config: &Config,
    schedule: Schedule,
    hooks: &mut dyn Hooks<N>,
) -> Result<Learner<N>, crate::Error> {
    config.validate()?;
    let workers = config.worker_count();
    let start_frames = learner.state.frames;
    let start_wall = learner.state.wall_s;
    let log_every = schedule.log_every.max(1);
    let checkpoint_every = schedule.checkpoint_every.max(1);
    let book = Book {
        next_row: (start_frames / log_every + 1) * log_every,
        last_row: start_frames,
        ..Book::default()
    };
    let started = Instant::now();
    let shared = Shared {
        frames: AtomicU64::new(start_frames),
        learner: Mutex::new((learner, book)),
        stop: AtomicBool::new(false),
        finished: AtomicUsize::new(0),
        log_every,
        started,
        start_wall,
    };
    let mut next_checkpoint = (start_frames / checkpoint_every + 1) * checkpoint_every;
    let mut error = None;
    std::thread::scope(|scope| {
        for w in 0..workers {
            let shared = &shared;
            scope.spawn(move || {
                worker(shared, rules, config, w);
                shared.finished.fetch_add(1, Ordering::Release);
            });
        }
        loop {
            let done = shared.finished.load(Ordering::Acquire) == workers;
            std::thread::sleep(Duration::from_millis(if done { 0 } else { 100 }));
            let elapsed = started.elapsed().as_secs_f64();
            let (mut state, rows) = {
                let mut guard = lock(&shared.learner);
                let (learner, book) = &mut *guard;
                let mut rows = std::mem::take(&mut book.rows);
                // The last stretch, if it did not end on a row boundary.
                if done && learner.state.frames > book.last_row {
                    let wall = start_wall + started.elapsed().as_secs_f64();
                    rows.push(book.take_row(&learner.state, config, wall));
                }
                (learner.state.clone(), rows)
            };
            state.wall_s = start_wall + elapsed;
            let fps = (state.frames - start_frames) as f64 / elapsed.max(1e-9);
            hooks.tick(&state, fps);
            for row in &rows {
                hooks.row(row);
            }
            if state.frames >= next_checkpoint || done {
                let mut snapshot = lock(&shared.learner).0.clone();
                snapshot.state.wall_s = start_wall + started.elapsed().as_secs_f64();
                if let Err(e) = hooks.checkpoint(&snapshot) {
                    error = Some(e);
                    shared.stop.store(true, Ordering::Relaxed);
                }
                next_checkpoint = (state.frames / checkpoint_every + 1) * checkpoint_every;
            }
            if done {
                break;
            }
        }
    });
    if let Some(e) = error {
        return Err(e);
    }
    let (mut learner, _) = shared
        .learner
        .into_inner()
        .unwrap_or_else(|e| e.into_inner());
    learner.state.wall_s = start_wall + started.elapsed().as_secs_f64();
    Ok(learner)
}
