//! The `pixels` network: the prior CNN's trunk (conv 32@8×8/4, 64@4×4/2, 64@2×2/1, fc 512)
//! with a policy head and a value head, on burn's CPU backend.

use crate::features::PIXELS_LEN;
use crate::{
    ACTIONS, Batch, Config, LossCoefs, LossTerms, Network, OptimizerKind, initial_policy_bias,
};
use burn::nn::conv::Conv2d;
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, RmsPropConfig};
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, softmax};
use prior::model::{TRUNK_WIDTH, trunk_forward, trunk_layers};

/// Names the architecture in checkpoints.
pub const ARCHITECTURE: &str = "a3c-mnih2015-trunk-fc512-policy2-value1-v1";

/// The module: trunk, then two linear heads.
#[derive(Module, Debug)]
pub struct ConvNet {
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
    fc1: Linear,
    policy: Linear,
    value: Linear,
}

impl ConvNet {
    /// Fresh weights on `device`.
    pub fn new(device: &Device) -> ConvNet {
        let (conv1, conv2, conv3, fc1) = trunk_layers(device);
        ConvNet {
            conv1,
            conv2,
            conv3,
            fc1,
            policy: LinearConfig::new(TRUNK_WIDTH, ACTIONS).init(device),
            value: LinearConfig::new(TRUNK_WIDTH, 1).init(device),
        }
    }

    /// Logits `[batch, ACTIONS]` and values `[batch, 1]`.
    pub fn forward(&self, x: Tensor<4>) -> (Tensor<2>, Tensor<2>) {
        let h = trunk_forward([&self.conv1, &self.conv2, &self.conv3], &self.fc1, x);
        (self.policy.forward(h.clone()), self.value.forward(h))
    }
}

/// The trainable copy (autodiff device) and an inference copy for acting without building
/// a graph.
#[derive(Clone, Debug)]
pub struct PixelNet {
    train: ConvNet,
    infer: ConvNet,
    device: Device,
}

impl PixelNet {
    /// Fresh weights (burn's initialisers draw from the device RNG, seeded here), the policy
    /// bias set so the untrained net flaps with probability about `flap_prob`.
    pub fn new(flap_prob: f64, seed: u64) -> PixelNet {
        let device = Device::flex().autodiff();
        device.seed(seed);
        let mut module = ConvNet::new(&device);
        let bias = initial_policy_bias(flap_prob).to_vec();
        module.policy.bias = module.policy.bias.map(|param| {
            param.map(|b| {
                Tensor::from_data(TensorData::new(bias, [ACTIONS]), &b.device()).require_grad()
            })
        });
        PixelNet::from_module(module)
    }

    /// Wraps a module loaded on the autodiff CPU device.
    pub fn from_module(train: ConvNet) -> PixelNet {
        let device = Device::flex().autodiff();
        PixelNet {
            infer: train.valid(),
            train,
            device,
        }
    }

    /// The trainable module.
    pub fn module(&self) -> &ConvNet {
        &self.train
    }

    /// The CPU device it trains on.
    pub fn device() -> Device {
        Device::flex().autodiff()
    }
}

fn input(obs: &[f32], batch: usize, device: &Device) -> Tensor<4> {
    Tensor::from_data(TensorData::new(obs.to_vec(), [batch, 4, 80, 80]), device)
}

impl Network for PixelNet {
    type Grads = GradientsParams;
    type Optimizer = ModuleOptimizer;

    fn forward(&self, obs: &[f32]) -> ([f32; ACTIONS], f32) {
        let device = self.device.clone().inner();
        let (logits, value) = self.infer.forward(input(obs, 1, &device));
        let l: Vec<f32> = logits.into_data().try_to_vec().unwrap_or_default();
        let v: Vec<f32> = value.into_data().try_to_vec().unwrap_or_default();
        let mut out = [0.0; ACTIONS];
        for (o, x) in out.iter_mut().zip(l) {
            *o = x;
        }
        (out, v.first().copied().unwrap_or(0.0))
    }

    fn gradients(&self, batch: &Batch, coefs: LossCoefs) -> (GradientsParams, LossTerms) {
        let t = batch.len();
        debug_assert_eq!(batch.obs.len(), t * PIXELS_LEN);
        let (logits, values) = self.train.forward(input(&batch.obs, t, &self.device));
        let values = values.reshape([t]);
        let returns =
            Tensor::<1>::from_data(TensorData::new(batch.returns.clone(), [t]), &self.device);
        let advantage = returns - values.clone();
        let mut onehot = vec![0.0f32; t * ACTIONS];
        for (k, &a) in batch.actions.iter().enumerate() {
            onehot[k * ACTIONS + a] = 1.0;
        }
        let onehot = Tensor::<2>::from_data(TensorData::new(onehot, [t, ACTIONS]), &self.device);
        let log_p = log_softmax(logits.clone(), 1);
        let p = softmax(logits, 1);
        let log_p_taken = (log_p.clone() * onehot).sum_dim(1).reshape([t]);
        let policy = -(log_p_taken * advantage.clone().detach()).sum();
        let value = (advantage.clone() * advantage).sum().mul_scalar(0.5);
        let entropy = -(p * log_p).sum();
        let loss = policy.clone() + value.clone().mul_scalar(coefs.value_coef)
            - entropy.clone().mul_scalar(coefs.entropy_beta);
        let scalar = |x: Tensor<1>| f64::from(x.into_scalar::<f32>());
        let terms = LossTerms {
            policy: scalar(policy.detach()),
            value: scalar(value.detach()),
            entropy: scalar(entropy.detach()),
            steps: t,
        };
        let grads = GradientsParams::from_grads(loss.backward(), &self.train);
        (grads, terms)
    }

    /// Burn clips each parameter tensor's norm separately (the MLP clips the global norm).
    fn optimizer(&self, config: &Config) -> ModuleOptimizer {
        let clip = Some(burn::optim::grad_clipping::GradientClippingConfig::Norm(
            config.max_grad_norm as f32,
        ));
        match config.optimizer {
            OptimizerKind::Rmsprop => RmsPropConfig::new()
                .with_alpha(config.rms_decay as f32)
                .with_momentum(0.0)
                .with_epsilon(config.rms_epsilon as f32)
                .with_grad_clipping(clip)
                .init(),
            OptimizerKind::Adam => AdamConfig::new()
                .with_beta_2(config.rms_decay as f32)
                .with_epsilon(config.rms_epsilon as f32)
                .with_grad_clipping(clip)
                .init(),
        }
    }

    fn apply(&mut self, optimizer: &mut ModuleOptimizer, grads: GradientsParams, lr: f64) {
        self.train = optimizer.step(lr, self.train.clone(), grads);
        self.infer = self.train.valid();
    }
}
