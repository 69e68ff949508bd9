//! The `features` network: input → tanh(hidden) → tanh(hidden) → [logits, value], with the
//! backward pass written out by hand. At this size (≈5k multiply-adds a step) a tensor
//! framework's per-call overhead would dwarf the arithmetic; plain loops also make a
//! single-worker run bit-for-bit reproducible.

use crate::{
    ACTIONS, Batch, Config, LossCoefs, LossTerms, Network, OptimizerKind, initial_policy_bias,
    softmax,
};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Outputs of the last layer: the logits, then V(s).
const OUT: usize = ACTIONS + 1;

/// The MLP's weights, one flat vector (layer by layer: W₁, b₁, W₂, b₂, W₃, b₃; W row-major,
/// one row per output unit).
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    input: usize,
    hidden: usize,
    params: Vec<f32>,
}

/// Where each layer's weights and biases start in the flat vector.
#[derive(Clone, Copy)]
struct Layout {
    w1: usize,
    b1: usize,
    w2: usize,
    b2: usize,
    w3: usize,
    b3: usize,
    len: usize,
}

fn layout(input: usize, hidden: usize) -> Layout {
    let w1 = 0;
    let b1 = w1 + hidden * input;
    let w2 = b1 + hidden;
    let b2 = w2 + hidden * hidden;
    let w3 = b2 + hidden;
    let b3 = w3 + OUT * hidden;
    Layout {
        w1,
        b1,
        w2,
        b2,
        w3,
        b3,
        len: b3 + OUT,
    }
}

/// out = W·x + b for a row-major W with `out.len()` rows.
fn affine(w: &[f32], b: &[f32], x: &[f32], out: &mut [f32]) {
    for (o, (row, bias)) in out.iter_mut().zip(w.chunks_exact(x.len()).zip(b)) {
        *o = bias + row.iter().zip(x).map(|(w, x)| w * x).sum::<f32>();
    }
}

/// Activations of one forward pass (kept for the backward pass).
struct Trace {
    a1: Vec<f32>,
    a2: Vec<f32>,
    out: [f32; OUT],
}

impl Mlp {
    /// Xavier-uniform weights from `seed`; the policy rows are scaled by 0.01 so the first
    /// policy barely depends on the input, the policy biases give `flap_prob`, the others 0.
    pub fn new(input: usize, hidden: usize, flap_prob: f64, seed: u64) -> Mlp {
        let l = layout(input, hidden);
        let mut params = vec![0.0f32; l.len];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xA3C0_0001);
        let mut fill = |slice: &mut [f32], fan_in: usize, fan_out: usize, scale: f32| {
            let bound = (6.0 / (fan_in + fan_out) as f32).sqrt() * scale;
            for w in slice {
                let u = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
                *w = (2.0 * u - 1.0) * bound;
            }
        };
        fill(&mut params[l.w1..l.b1], input, hidden, 1.0);
        fill(&mut params[l.w2..l.b2], hidden, hidden, 1.0);
        fill(
            &mut params[l.w3..l.w3 + ACTIONS * hidden],
            hidden,
            ACTIONS,
            0.01,
        );
        fill(&mut params[l.w3 + ACTIONS * hidden..l.b3], hidden, 1, 1.0);
        params[l.b3..l.b3 + ACTIONS].copy_from_slice(&initial_policy_bias(flap_prob));
        Mlp {
            input,
            hidden,
            params,
        }
    }

    /// Rebuilds a network from its flat weights (as [`Mlp::params`] returns them).
    pub fn from_params(input: usize, hidden: usize, params: Vec<f32>) -> Result<Mlp, crate::Error> {
        let want = layout(input, hidden).len;
        if params.len() != want {
            return Err(crate::Error::Model(format!(
                "{} weights for a {input}→{hidden}→{hidden}→{OUT} MLP, which has {want}",
                params.len()
            )));
        }
        if params.iter().any(|p| !p.is_finite()) {
            return Err(crate::Error::Model("non-finite weights".into()));
        }
        Ok(Mlp {
            input,
            hidden,
            params,
        })
    }

    /// Input width.
    pub fn input(&self) -> usize {
        self.input
    }

    /// Hidden width.
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// The flat weights.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The layers as (name, shape, values), for checkpoints.
    pub fn layers(&self) -> Vec<(&'static str, Vec<usize>, &[f32])> {
        let l = layout(self.input, self.hidden);
        let (i, h, p) = (self.input, self.hidden, &self.params);
        vec![
            ("fc1.weight", vec![h, i], &p[l.w1..l.b1]),
            ("fc1.bias", vec![h], &p[l.b1..l.w2]),
            ("fc2.weight", vec![h, h], &p[l.w2..l.b2]),
            ("fc2.bias", vec![h], &p[l.b2..l.w3]),
            ("head.weight", vec![OUT, h], &p[l.w3..l.b3]),
            ("head.bias", vec![OUT], &p[l.b3..l.len]),
        ]
    }

    fn trace(&self, x: &[f32]) -> Trace {
        let l = layout(self.input, self.hidden);
        let p = &self.params;
        let mut a1 = vec![0.0; self.hidden];
        affine(&p[l.w1..l.b1], &p[l.b1..l.w2], x, &mut a1);
        a1.iter_mut().for_each(|a| *a = a.tanh());
        let mut a2 = vec![0.0; self.hidden];
        affine(&p[l.w2..l.b2], &p[l.b2..l.w3], &a1, &mut a2);
        a2.iter_mut().for_each(|a| *a = a.tanh());
        let mut out = [0.0; OUT];
        affine(&p[l.w3..l.b3], &p[l.b3..l.len], &a2, &mut out);
        Trace { a1, a2, out }
    }
}

/// Optimiser state over the flat weights.
#[derive(Clone, Debug, PartialEq)]
pub struct MlpOptimizer {
    kind: OptimizerKind,
    decay: f32,
    epsilon: f32,
    max_grad_norm: f32,
    /// RMSProp: running mean of g²; Adam: second moment.
    square: Vec<f32>,
    /// Adam's first moment (empty for RMSProp).
    mean: Vec<f32>,
    /// Steps taken (Adam's bias correction).
    steps: u64,
}

impl MlpOptimizer {
    /// The state vectors as (name, values), for checkpoints, and the step count.
    pub fn state(&self) -> (Vec<(&'static str, &[f32])>, u64) {
        let mut v = vec![("optimizer.square", self.square.as_slice())];
        if !self.mean.is_empty() {
            v.push(("optimizer.mean", self.mean.as_slice()));
        }
        (v, self.steps)
    }

    /// Restores state saved by [`MlpOptimizer::state`]; refuses vectors of the wrong length.
    pub fn restore(&mut self, square: Vec<f32>, mean: Option<Vec<f32>>, steps: u64) -> bool {
        if square.len() != self.square.len() {
            return false;
        }
        if let Some(m) = mean {
            if m.len() != self.square.len() {
                return false;
            }
            self.mean = m;
        }
        self.square = square;
        self.steps = steps;
        true
    }
}

impl Network for Mlp {
    type Grads = Vec<f32>;
    type Optimizer = MlpOptimizer;

    fn forward(&self, obs: &[f32]) -> ([f32; ACTIONS], f32) {
        let t = self.trace(obs);
        let mut logits = [0.0; ACTIONS];
        logits.copy_from_slice(&t.out[..ACTIONS]);
        (logits, t.out[ACTIONS])
    }

    fn gradients(&self, batch: &Batch, coefs: LossCoefs) -> (Vec<f32>, LossTerms) {
        let l = layout(self.input, self.hidden);
        let (h, p) = (self.hidden, &self.params);
        let mut g = vec![0.0f32; l.len];
        let mut terms = LossTerms {
            steps: batch.len(),
            ..LossTerms::default()
        };
        let (beta, cv) = (coefs.entropy_beta as f32, coefs.value_coef as f32);
        let mut dz2 = vec![0.0f32; h];
        let mut dz1 = vec![0.0f32; h];
        for (k, (&action, &ret)) in batch.actions.iter().zip(&batch.returns).enumerate() {
            let x = &batch.obs[k * self.input..(k + 1) * self.input];
            let t = self.trace(x);
            let mut logits = [0.0; ACTIONS];
            logits.copy_from_slice(&t.out[..ACTIONS]);
            let probs = softmax(&logits);
            let value = t.out[ACTIONS];
            let advantage = ret - value;
            let log_p: Vec<f32> = probs.iter().map(|q| q.max(1e-12).ln()).collect();
            let entropy: f32 = -probs.iter().zip(&log_p).map(|(q, lq)| q * lq).sum::<f32>();
            terms.policy -= f64::from(log_p[action] * advantage);
            terms.value += f64::from(0.5 * advantage * advantage);
            terms.entropy += f64::from(entropy);
            // ∂loss/∂output: policy gradient, entropy bonus, value regression.
            let mut d_out = [0.0f32; OUT];
            for j in 0..ACTIONS {
                let onehot = if j == action { 1.0 } else { 0.0 };
                d_out[j] = (probs[j] - onehot) * advantage + beta * probs[j] * (log_p[j] + entropy);
            }
            d_out[ACTIONS] = -cv * advantage;
            // Head.
            for (o, d) in d_out.iter().enumerate() {
                g[l.b3 + o] += d;
                for (gw, a) in g[l.w3 + o * h..l.w3 + (o + 1) * h].iter_mut().zip(&t.a2) {
                    *gw += d * a;
                }
            }
            // Second hidden layer.
            for (u, dz) in dz2.iter_mut().enumerate() {
                let back: f32 = (0..OUT).map(|o| p[l.w3 + o * h + u] * d_out[o]).sum();
                *dz = back * (1.0 - t.a2[u] * t.a2[u]);
            }
            for (u, dz) in dz2.iter().enumerate() {
                g[l.b2 + u] += dz;
                for (gw, a) in g[l.w2 + u * h..l.w2 + (u + 1) * h].iter_mut().zip(&t.a1) {
                    *gw += dz * a;
                }
            }
            // First hidden layer.
            dz1.fill(0.0);
            for (u, dz) in dz2.iter().enumerate() {
                for (acc, w) in dz1.iter_mut().zip(&p[l.w2 + u * h..l.w2 + (u + 1) * h]) {
                    *acc += w * dz;
                }
            }
            for (u, dz) in dz1.iter_mut().enumerate() {
                *dz *= 1.0 - t.a1[u] * t.a1[u];
                g[l.b1 + u] += *dz;
                let row = &mut g[l.w1 + u * self.input..l.w1 + (u + 1) * self.input];
                for (gw, xi) in row.iter_mut().zip(x) {
                    *gw += *dz * xi;
                }
            }
        }
        (g, terms)
    }

    fn optimizer(&self, config: &Config) -> MlpOptimizer {
        let n = self.params.len();
        MlpOptimizer {
            kind: config.optimizer,
            decay: config.rms_decay as f32,
            epsilon: config.rms_epsilon as f32,
            max_grad_norm: config.max_grad_norm as f32,
            square: vec![0.0; n],
            mean: match config.optimizer {
                OptimizerKind::Adam => vec![0.0; n],
                OptimizerKind::Rmsprop => Vec::new(),
            },
            steps: 0,
        }
    }

    fn apply(&mut self, opt: &mut MlpOptimizer, mut grads: Vec<f32>, lr: f64) {
        let norm = grads.iter().map(|g| g * g).sum::<f32>().sqrt();
        if !norm.is_finite() {
            // A diverged update would poison every worker's weights: drop it.
            return;
        }
        if norm > opt.max_grad_norm {
            let scale = opt.max_grad_norm / norm;
            grads.iter_mut().for_each(|g| *g *= scale);
        }
        opt.steps += 1;
        let lr = lr as f32;
        match opt.kind {
            OptimizerKind::Rmsprop => {
                let rho = opt.decay;
                for ((w, g), s) in self.params.iter_mut().zip(&grads).zip(&mut opt.square) {
                    *s = rho * *s + (1.0 - rho) * g * g;
                    *w -= lr * g / (*s + opt.epsilon).sqrt();
                }
            }
            OptimizerKind::Adam => {
                let (b1, b2) = (0.9f32, opt.decay);
                let c1 = 1.0 - b1.powi(opt.steps.min(i32::MAX as u64) as i32);
                let c2 = 1.0 - b2.powi(opt.steps.min(i32::MAX as u64) as i32);
                for (((w, g), v), m) in self
                    .params
                    .iter_mut()
                    .zip(&grads)
                    .zip(&mut opt.square)
                    .zip(&mut opt.mean)
                {
                    *m = b1 * *m + (1.0 - b1) * g;
                    *v = b2 * *v + (1.0 - b2) * g * g;
                    *w -= lr * (*m / c1) / ((*v / c2).sqrt() + opt.epsilon);
                }
            }
        }
    }
}
