//! A3C, the asynchronous advantage actor-critic of Mnih et al. (2016), on the pbbot Flappy
//! Bird env: the paper's learned baseline.
//!
//! * [`Config`]: every hyper-parameter in one struct, one doc line each (also the CLI flags).
//! * [`train`](mod@train): the algorithm, top to bottom in one file: K worker threads, n-step
//!   returns, gradients applied to a shared network under a short lock.
//! * [`features`]: what the network sees — positions (`features`) or the prior's 80×80×4
//!   frames (`pixels`).
//! * [`mlp`]: the feature network, a small MLP with hand-written backpropagation (fast on a
//!   CPU, deterministic); [`conv`]: the pixel network on burn, with the prior CNN's trunk.
//! * [`checkpoint`]: safetensors files with our metadata, written atomically.
//! * [`agent`]: a trained network as a [`flappy::agents::Agent`] (greedy or sampling).

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod agent;
pub mod checkpoint;
pub mod conv;
pub mod features;
pub mod mlp;
pub mod train;

use serde::{Deserialize, Serialize};

/// What can go wrong in this crate; every message is one line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A hyper-parameter out of range; the message names its flag.
    #[error("{0}")]
    Config(String),
    /// A model file that cannot be read.
    #[error("cannot read model file {path}: {error}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        error: std::io::Error,
    },
    /// A model file (or its sidecar) that cannot be written.
    #[error("cannot write {path}: {error}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        error: std::io::Error,
    },
    /// Not a pbbot A3C model, or a damaged one.
    #[error("model file {path} is corrupt or not a pbbot A3C model: {reason}")]
    Corrupt {
        /// The file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A pbbot A3C model that this build cannot use.
    #[error("model file {path} does not match this build: {reason}")]
    Mismatch {
        /// The file.
        path: String,
        /// What differs.
        reason: String,
    },
    /// Weights that do not fit the network, or a checkpoint that cannot be encoded.
    #[error("{0}")]
    Model(String),
    /// A training hook (a caller's checkpoint writer) failed.
    #[error("{0}")]
    Hook(String),
}

/// Number of actions (idle, flap).
pub const ACTIONS: usize = flappy::Action::COUNT;

/// What the network observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ObsKind {
    /// Positions of the bird and the next two pipes, now and one frame ago (an MLP).
    Features,
    /// The stacked 80×80 grayscale frames the prior sees (the prior CNN's trunk).
    Pixels,
}

impl ObsKind {
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            ObsKind::Features => "features",
            ObsKind::Pixels => "pixels",
        }
    }
}

/// Which optimiser updates the shared network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// RMSProp with statistics shared by all workers (the A3C paper's choice).
    Rmsprop,
    /// Adam.
    Adam,
}

/// Every A3C hyper-parameter. The defaults are the A3C paper's where it gives one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, clap::Args)]
pub struct Config {
    /// Observation: `features` (positions, MLP) or `pixels` (80×80×4 frames, CNN).
    #[arg(long, value_enum, default_value = "features")]
    pub obs: ObsKind,
    /// Total environment frames to train for, summed over workers.
    #[arg(long, default_value_t = 20_000_000)]
    pub frames: u64,
    /// Worker threads, each with its own env and seed (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub workers: usize,
    /// t_max: steps per worker between updates (n of the n-step return).
    #[arg(long, default_value_t = 20)]
    pub t_max: usize,
    /// γ: discount factor.
    #[arg(long, default_value_t = 0.99)]
    pub gamma: f64,
    /// Initial learning rate; decays linearly to 0 at `frames`.
    #[arg(long, default_value_t = 2e-4)]
    pub learning_rate: f64,
    /// Optimiser of the shared network.
    #[arg(long, value_enum, default_value = "rmsprop")]
    pub optimizer: OptimizerKind,
    /// RMSProp decay of the squared-gradient average (Adam: β₂).
    #[arg(long, default_value_t = 0.99)]
    pub rms_decay: f64,
    /// ε added to the RMSProp / Adam denominator.
    #[arg(long, default_value_t = 1e-5)]
    pub rms_epsilon: f64,
    /// β: weight of the entropy bonus.
    #[arg(long, default_value_t = 0.01)]
    pub entropy_beta: f64,
    /// Weight of the value loss ½(R − V)².
    #[arg(long, default_value_t = 0.5)]
    pub value_coef: f64,
    /// Clip each update's gradient to this global L2 norm.
    #[arg(long, default_value_t = 40.0)]
    pub max_grad_norm: f64,
    /// The untrained policy's probability of flapping (sets the policy head's bias).
    #[arg(long, default_value_t = 0.1)]
    pub initial_flap_prob: f64,
    /// Hidden units of each of the MLP's two layers (features only).
    #[arg(long, default_value_t = 64)]
    pub hidden: usize,
    /// Training games end (truncated, bootstrapped) after this many pipes.
    #[arg(long, default_value_t = 1000)]
    pub episode_max_score: u32,
    /// Seeds initialisation, every worker's games and its action sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl Default for Config {
    /// The defaults written on the fields above (the one place they are written).
    fn default() -> Self {
        #[derive(clap::Parser)]
        struct Defaults {
            #[command(flatten)]
            config: Config,
        }
        <Defaults as clap::Parser>::try_parse_from(["a3c"])
            .expect("every field has a default")
            .config
    }
}

impl Config {
    /// Checks every field; the message names the flag.
    pub fn validate(&self) -> Result<(), Error> {
        self.check().map_err(Error::Config)
    }

    fn check(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "--{name} must be a positive number, got {}",
                    flappy::shown_number(v)
                ))
            }
        };
        let unit = |name: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(format!(
                    "--{name} must be in [0, 1], got {}",
                    flappy::shown_number(v)
                ))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "--{name} must be a number ≥ 0, got {}",
                    flappy::shown_number(v)
                ))
            }
        };
        if self.frames == 0 {
            return Err("--frames must be at least 1".into());
        }
        if self.t_max == 0 || self.t_max > 1000 {
            return Err(format!("--t-max must be in 1..=1000, got {}", self.t_max));
        }
        if self.hidden == 0 || self.hidden > 4096 {
            return Err(format!("--hidden must be in 1..=4096, got {}", self.hidden));
        }
        if self.workers > 256 {
            return Err(format!(
                "--workers must be at most 256, got {}",
                self.workers
            ));
        }
        if self.episode_max_score == 0 {
            return Err("--episode-max-score must be at least 1".into());
        }
        if !(self.initial_flap_prob > 0.0 && self.initial_flap_prob < 1.0) {
            return Err(format!(
                "--initial-flap-prob must be strictly between 0 and 1, got {}",
                self.initial_flap_prob
            ));
        }
        unit("gamma", self.gamma)?;
        unit("rms-decay", self.rms_decay)?;
        positive("learning-rate", self.learning_rate)?;
        positive("rms-epsilon", self.rms_epsilon)?;
        positive("max-grad-norm", self.max_grad_norm)?;
        non_negative("entropy-beta", self.entropy_beta)?;
        non_negative("value-coef", self.value_coef)?;
        Ok(())
    }

    /// Worker threads actually used (`workers`, or the core count for 0).
    pub fn worker_count(&self) -> usize {
        if self.workers > 0 {
            self.workers
        } else {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        }
    }
}

/// The terms of the A3C loss for one update (summed over its steps), for logs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LossTerms {
    /// −Σ log π(a|s)·A.
    pub policy: f64,
    /// Σ ½(R − V)².
    pub value: f64,
    /// Σ H(π(·|s)).
    pub entropy: f64,
    /// Steps in the update.
    pub steps: usize,
}

/// One update's worth of experience: T encoded observations, the actions taken, and the
/// n-step returns to regress on.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// T observations, each `obs_len` floats, concatenated.
    pub obs: Vec<f32>,
    /// The action taken after each observation.
    pub actions: Vec<usize>,
    /// The n-step return R_t of each step.
    pub returns: Vec<f32>,
}

impl Batch {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.actions.len()
    }
    /// True when it holds no steps.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
    /// Empties it, keeping the allocations.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.returns.clear();
    }
}

/// The weights of the A3C loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossCoefs {
    /// β.
    pub entropy_beta: f64,
    /// Weight of the value loss.
    pub value_coef: f64,
}

/// An actor-critic network the algorithm can train: a policy head (logits) and a value head
/// over one encoded observation, and the gradients of the A3C loss on a [`Batch`].
pub trait Network: Clone + Send + Sync + 'static {
    /// Gradients of the loss, in whatever form [`Network::apply`] takes.
    type Grads: Send;
    /// The shared optimiser's state.
    type Optimizer: Send + Clone;
    /// The action logits and the value V(s) of one observation.
    fn forward(&self, obs: &[f32]) -> ([f32; ACTIONS], f32);
    /// ∇ of Σ_t [−log π(a_t|s_t)·A_t + c_v·½(R_t − V(s_t))² − β·H(π(·|s_t))], with
    /// A_t = R_t − V(s_t) held constant, and the loss terms.
    fn gradients(&self, batch: &Batch, coefs: LossCoefs) -> (Self::Grads, LossTerms);
    /// A fresh optimiser for this network.
    fn optimizer(&self, config: &Config) -> Self::Optimizer;
    /// One optimiser step with learning rate `lr` (the gradient clipped to `max_grad_norm`).
    fn apply(&mut self, optimizer: &mut Self::Optimizer, grads: Self::Grads, lr: f64);
}

/// The policy-head biases (idle, flap) that give `flap_prob` on a zero input.
pub fn initial_policy_bias(flap_prob: f64) -> [f32; ACTIONS] {
    let mut b = [0.0; ACTIONS];
    b[flappy::Action::Flap.index()] = (flap_prob / (1.0 - flap_prob)).ln() as f32;
    b
}

/// Softmax of logits, numerically stable.
pub fn softmax(logits: &[f32; ACTIONS]) -> [f32; ACTIONS] {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut p = [0.0; ACTIONS];
    let mut total = 0.0;
    for (pi, &z) in p.iter_mut().zip(logits) {
        *pi = (z - max).exp();
        total += *pi;
    }
    for pi in &mut p {
        *pi /= total;
    }
    p
}
