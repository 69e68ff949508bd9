//! Fits the prior network by MSE on (φ(s), α) pairs, readable top to bottom.

use crate::checkpoint::{self, CheckpointError, Meta};
use crate::dataset::{Dataset, PREPROCESSING, Target};
use crate::model::{ARCHITECTURE, PriorNet, input_tensor};
use burn::optim::{AdamConfig, GradientsParams, SgdConfig};
use burn::prelude::*;
use flappy::render::{FRAME_LEN, STACK};
use flappy::{Action, Env, Limits};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Which optimiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// Plain stochastic gradient descent (the paper).
    Sgd,
    /// Adam.
    Adam,
}

/// Every training hyper-parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Δ: α counts actions over the next Δ frames.
    pub delta: usize,
    /// Passes over the training split.
    pub epochs: usize,
    /// Examples per gradient step.
    pub batch_size: usize,
    /// Step size.
    pub learning_rate: f64,
    /// SGD (the paper) or Adam.
    pub optimizer: OptimizerKind,
    /// Fraction of pairs held out for validation (chosen by game, so frames of one game never
    /// straddle the split).
    pub heldout_fraction: f64,
    /// Seeds initialisation order, the split and the shuffles.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            delta: 20,
            epochs: 8,
            batch_size: 32,
            learning_rate: 3e-4,
            optimizer: OptimizerKind::Adam,
            heldout_fraction: 0.1,
            seed: 0,
        }
    }
}

/// One row of the loss curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LossPoint {
    /// Epoch (1-based).
    pub epoch: usize,
    /// Mean training loss over the epoch.
    pub train_loss: f64,
    /// Held-out loss after the epoch.
    pub heldout_loss: f64,
    /// Training pairs seen so far.
    pub samples: usize,
    /// Seconds since training started.
    pub wall_s: f64,
}

/// Progress reports to the caller (progress bars, CSV).
pub trait Progress {
    /// After each batch: epoch, batch index, batches per epoch, batch loss.
    fn batch(&mut self, epoch: usize, batch: usize, batches: usize, loss: f64);
    /// After each epoch (the checkpoint is already written).
    fn epoch(&mut self, point: &LossPoint);
}

/// Why training stopped early.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Unusable settings or data.
    #[error("{0}")]
    Invalid(String),
    /// Checkpoint I/O.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
}

/// Splits the pairs by game into (train, held out).
fn split(ds: &Dataset, targets: &[Target], fraction: f64, seed: u64) -> (Vec<Target>, Vec<Target>) {
    let games = ds.frames.last().map_or(0, |f| f.game as usize + 1);
    let mut order: Vec<usize> = (0..games).collect();
    order.shuffle(&mut Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5EED));
    // At least one game held out whenever there are two and anything is to be held out.
    let held = ((games as f64 * fraction).round() as usize)
        .max(usize::from(fraction > 0.0))
        .min(games.saturating_sub(1));
    let heldout_games: std::collections::HashSet<usize> = order[..held].iter().copied().collect();
    targets
        .iter()
        .partition(|t| !heldout_games.contains(&(ds.frames[t.frame].game as usize)))
}

/// Renders a batch's stacks and targets.
fn batch_tensors(
    ds: &Dataset,
    env: &mut Env,
    batch: &[Target],
    device: &Device,
) -> (Tensor<4>, Tensor<2>) {
    let mut stacks = vec![0u8; batch.len() * STACK * FRAME_LEN];
    let mut alphas = Vec::with_capacity(batch.len() * Action::COUNT);
    for (i, t) in batch.iter().enumerate() {
        ds.stack(
            t.frame,
            env,
            &mut stacks[i * STACK * FRAME_LEN..(i + 1) * STACK * FRAME_LEN],
        );
        alphas.extend_from_slice(&t.alpha);
    }
    let x = input_tensor(&stacks, batch.len(), device);
    let y = Tensor::from_data(
        TensorData::new(alphas, [batch.len(), Action::COUNT]),
        device,
    );
    (x, y)
}

fn mse(pred: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    (pred - target).powf_scalar(2.0).mean()
}

/// Mean loss over `pairs` without gradients.
pub fn evaluate(
    net: &PriorNet,
    ds: &Dataset,
    pairs: &[Target],
    batch_size: usize,
    device: &Device,
) -> f64 {
    let mut env = Env::new(ds.rules.clone(), Limits::default());
    let (mut total, mut n) = (0.0, 0usize);
    for chunk in pairs.chunks(batch_size.max(1)) {
        let (x, y) = batch_tensors(ds, &mut env, chunk, device);
        let loss: f32 = mse(net.forward(x), y).into_scalar::<f32>();
        total += f64::from(loss) * chunk.len() as f64;
        n += chunk.len();
    }
    if n == 0 { f64::NAN } else { total / n as f64 }
}

/// Trains on `ds` and writes a checkpoint to `out` after every epoch. With `resume`, starts
/// from the checkpoint already at `out` (its epochs count towards `config.epochs`; the
/// optimiser's moments restart).
pub fn train(
    ds: &Dataset,
    config: &TrainConfig,
    out: &Path,
    resume: bool,
    progress: &mut dyn Progress,
) -> Result<(PriorNet, Meta), TrainError> {
    if config.delta == 0 || config.batch_size == 0 || config.epochs == 0 {
        return Err(TrainError::Invalid(
            "delta, batch size and epochs must be at least 1".into(),
        ));
    }
    if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
        return Err(TrainError::Invalid(
            "the learning rate must be a positive number".into(),
        ));
    }
    // 0 holds nothing out (benchmarks); the checkpoint then records a NaN loss, which loads.
    if !(0.0..1.0).contains(&config.heldout_fraction) {
        return Err(TrainError::Invalid(
            "the held-out fraction must be in [0, 1)".into(),
        ));
    }
    let targets = ds.targets(config.delta);
    let (train_pairs, heldout) = split(ds, &targets, config.heldout_fraction, config.seed);
    if config.heldout_fraction > 0.0 && heldout.is_empty() {
        return Err(TrainError::Invalid(format!(
            "no held-out pairs: the recording has {} game(s); record at least 2 (more frames, or an agent that dies)",
            ds.frames.last().map_or(0, |f| f.game as usize + 1)
        )));
    }
    if train_pairs.is_empty() {
        return Err(TrainError::Invalid(format!(
            "no training pairs: every window of Δ = {} frames ends in a crash or the data is too short",
            config.delta
        )));
    }
    let device = Device::flex().autodiff();
    // burn's initialisers draw from the device's RNG.
    device.seed(config.seed);
    let data_hash = ds.content_hash();
    let (mut net, mut epochs_done) = if resume && out.exists() {
        let (net, meta) = checkpoint::load(out, &device)?;
        if meta.data_hash != data_hash || meta.delta != config.delta {
            return Err(TrainError::Invalid(format!(
                "cannot resume {}: it was trained on other data or another Δ",
                out.display()
            )));
        }
        (net, meta.epochs_done)
    } else {
        (PriorNet::new(Action::COUNT, &device), 0)
    };
    let mut optim = match config.optimizer {
        OptimizerKind::Sgd => SgdConfig::new().init(),
        OptimizerKind::Adam => AdamConfig::new().init(),
    };
    let mut env = Env::new(ds.rules.clone(), Limits::default());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(config.seed.wrapping_add(epochs_done as u64));
    let start = Instant::now();
    let mut order = train_pairs.clone();
    let mut meta = None;
    let batches = order.len().div_ceil(config.batch_size);
    let mut samples = epochs_done * order.len();
    while epochs_done < config.epochs {
        let epoch = epochs_done + 1;
        order.shuffle(&mut rng);
        let mut epoch_loss = 0.0;
        for (b, chunk) in order.chunks(config.batch_size).enumerate() {
            let (x, y) = batch_tensors(ds, &mut env, chunk, &device);
            let loss = mse(net.forward(x), y);
            let value: f32 = loss.clone().into_scalar::<f32>();
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(config.learning_rate, net, grads);
            epoch_loss += f64::from(value) * chunk.len() as f64;
            samples += chunk.len();
            progress.batch(epoch, b + 1, batches, f64::from(value));
        }
        let train_loss = epoch_loss / order.len() as f64;
        let heldout_loss = evaluate(&net, ds, &heldout, 64, &device);
        epochs_done = epoch;
        let m = Meta {
            format: checkpoint::FORMAT.into(),
            version: checkpoint::VERSION,
            architecture: ARCHITECTURE.into(),
            preprocessing: PREPROCESSING.into(),
            actions: Action::COUNT,
            delta: config.delta,
            data_hash: data_hash.clone(),
            training: serde_json::to_value(config).unwrap_or_default(),
            epochs_done,
            train_loss,
            heldout_loss,
            git_revision: files::git_revision(),
        };
        checkpoint::save(&net, &m, out)?;
        progress.epoch(&LossPoint {
            epoch,
            train_loss,
            heldout_loss,
            samples,
            wall_s: start.elapsed().as_secs_f64(),
        });
        meta = Some(m);
    }
    let meta = match meta {
        Some(m) => m,
        // Resumed a checkpoint that had already finished: report it as it is.
        None => checkpoint::load(out, &device)?.1,
    };
    Ok((net, meta))
}
