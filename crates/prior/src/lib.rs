//! PB-CNN: the learned sampling prior.
//!
//! * [`dataset`]: recordings of play and the paper's (φ(s), α) pairs, α being the action
//!   counts over the next Δ frames, crashes left out.
//! * [`model`]: the paper's CNN, whose softplus outputs are Dirichlet parameters.
//! * [`train`]: MSE training (SGD as in the paper, or Adam) with a held-out split.
//! * [`checkpoint`]: safetensors weights plus a JSON sidecar, written atomically and checked
//!   on load.
//! * [`CnnPrior`]: the trained network as the planner's [`planner::agent::Prior`].

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod checkpoint;
pub mod dataset;
pub mod figure2;
pub mod model;
pub mod train;

use burn::prelude::*;
use flappy::Observation;
use flappy::render::{FRAME_LEN, FrameStack, STACK};
use planner::agent::Prior;
use std::path::Path;

/// The CNN as a planner prior: α ← CNN(φ(s)) each decision, batch of one.
#[derive(Clone, Debug)]
pub struct CnnPrior {
    net: model::PriorNet,
    device: Device,
    input: Vec<u8>,
}

impl CnnPrior {
    /// Loads a checkpoint (see [`checkpoint::load`]).
    pub fn load(path: &Path) -> Result<CnnPrior, checkpoint::CheckpointError> {
        let device = Device::flex();
        let (net, _meta) = checkpoint::load(path, &device)?;
        Ok(CnnPrior::from_net(net, device))
    }

    /// A freshly initialised (untrained) network on the CPU, e.g. for benchmarks.
    pub fn untrained() -> CnnPrior {
        let device = Device::flex();
        CnnPrior::from_net(model::PriorNet::new(flappy::Action::COUNT, &device), device)
    }

    /// Wraps a network already on `device`.
    pub fn from_net(net: model::PriorNet, device: Device) -> CnnPrior {
        CnnPrior {
            net,
            device,
            input: vec![0; STACK * FRAME_LEN],
        }
    }

    /// α for one stack of frames.
    pub fn alpha_of(&mut self, frames: &FrameStack) -> Vec<f32> {
        frames.write_to(&mut self.input);
        let x = model::input_tensor(&self.input, 1, &self.device);
        self.net
            .forward(x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default()
    }
}

impl Prior for CnnPrior {
    fn name(&self) -> String {
        "cnn".into()
    }
    fn needs_frames(&self) -> bool {
        true
    }
    fn alpha(&mut self, _obs: &Observation, frames: Option<&FrameStack>, alpha: &mut [f64]) {
        match frames {
            Some(f) => {
                let out = self.alpha_of(f);
                for (a, v) in alpha.iter_mut().zip(out) {
                    // The floor keeps α valid even if the weights produce a non-finite value.
                    *a = if v.is_finite() {
                        f64::from(v).max(model::ALPHA_FLOOR)
                    } else {
                        1.0
                    };
                }
            }
            None => alpha.fill(1.0),
        }
    }
}
