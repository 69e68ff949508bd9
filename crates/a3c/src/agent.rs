//! A trained A3C network as a player: greedy (argmax π) by default, or sampling a ~ π.

use crate::checkpoint::{self, Loaded};
use crate::conv::PixelNet;
use crate::features::Encoder;
use crate::mlp::Mlp;
use crate::{Network, ObsKind, softmax};
use flappy::agents::Agent;
use flappy::render::FrameStack;
use flappy::{Action, Observation};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;

/// A policy network behind the [`Agent`] interface.
#[derive(Clone)]
pub struct A3cAgent<N: Network> {
    net: N,
    encoder: Encoder,
    sample: bool,
    rng: Xoshiro256PlusPlus,
    input: Vec<f32>,
}

impl<N: Network> A3cAgent<N> {
    /// Plays `net` on observations of `kind`; `sample` draws actions instead of taking argmax.
    pub fn new(net: N, kind: ObsKind, sample: bool) -> A3cAgent<N> {
        A3cAgent {
            net,
            encoder: Encoder::new(kind),
            sample,
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
            input: Vec::new(),
        }
    }
}

impl<N: Network> Agent for A3cAgent<N> {
    fn name(&self) -> String {
        format!("a3c-{}", self.encoder.kind().name())
    }
    fn needs_frames(&self) -> bool {
        self.encoder.kind() == ObsKind::Pixels
    }
    fn reset(&mut self, seed: u64, _first: &Observation) {
        self.encoder.reset();
        self.rng = Xoshiro256PlusPlus::seed_from_u64(flappy::splitmix64(seed ^ 0xA3C));
    }
    fn act(&mut self, obs: &Observation, frames: Option<&FrameStack>) -> Action {
        self.input.clear();
        self.encoder.encode(obs, frames, &mut self.input);
        let (logits, _) = self.net.forward(&self.input);
        let p = softmax(&logits);
        let flap = if self.sample {
            let u = (self.rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
            u >= p[Action::Idle.index()]
        } else {
            p[Action::Flap.index()] > p[Action::Idle.index()]
        };
        if flap { Action::Flap } else { Action::Idle }
    }
}

/// Loads a checkpoint as an agent factory input: the loaded network, boxed per game.
#[derive(Clone)]
pub enum Policy {
    /// A feature MLP.
    Features(Mlp),
    /// A pixel CNN.
    Pixels(Box<PixelNet>),
}

impl Policy {
    /// Reads a checkpoint (see [`checkpoint::load`]).
    pub fn load(path: &Path) -> Result<Policy, crate::Error> {
        Ok(match checkpoint::load(path)? {
            Loaded::Features(l, _) => Policy::Features(l.net),
            Loaded::Pixels(l, _) => Policy::Pixels(Box::new(l.net)),
        })
    }

    /// A fresh agent playing this policy.
    pub fn agent(&self, sample: bool) -> Box<dyn Agent> {
        match self {
            Policy::Features(n) => Box::new(A3cAgent::new(n.clone(), ObsKind::Features, sample)),
            Policy::Pixels(n) => Box::new(A3cAgent::new((**n).clone(), ObsKind::Pixels, sample)),
        }
    }
}
