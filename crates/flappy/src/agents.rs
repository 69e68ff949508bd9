//! The agent interface and the simple agents (idle, random, flap every N frames).

use crate::game::{Action, Observation};
use crate::render::FrameStack;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Counters an agent accumulates over a game (planner agents fill the decision fields).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentStats {
    /// Decisions taken.
    pub decisions: u64,
    /// Wall time spent deciding (sampling and simulating), in nanoseconds.
    pub decision_ns: u64,
    /// Wall time spent computing the prior α (the CNN), in nanoseconds.
    pub prior_ns: u64,
    /// Plans sampled.
    pub samples: u64,
    /// Plans that survived their horizon.
    pub survivors: u64,
}

impl AgentStats {
    /// Adds another game's counters.
    pub fn add(&mut self, other: &AgentStats) {
        self.decisions += other.decisions;
        self.decision_ns += other.decision_ns;
        self.prior_ns += other.prior_ns;
        self.samples += other.samples;
        self.survivors += other.survivors;
    }

    /// Mean milliseconds per decision.
    pub fn mean_decision_ms(&self) -> f64 {
        per(self.decision_ns as f64 / 1e6, self.decisions)
    }

    /// Mean milliseconds of prior evaluation per decision.
    pub fn mean_prior_ms(&self) -> f64 {
        per(self.prior_ns as f64 / 1e6, self.decisions)
    }

    /// Mean plans sampled per decision.
    pub fn mean_samples(&self) -> f64 {
        per(self.samples as f64, self.decisions)
    }

    /// Fraction of sampled plans that survived.
    pub fn survivor_rate(&self) -> f64 {
        per(self.survivors as f64, self.samples)
    }
}

fn per(total: f64, n: u64) -> f64 {
    if n == 0 { 0.0 } else { total / n as f64 }
}

/// Something that plays: sees what a player sees, returns an action each frame.
pub trait Agent: Send {
    /// A short name for tables (`idle`, `pb-uniform`, …).
    fn name(&self) -> String;
    /// Whether [`Agent::act`] wants the stacked frames (rendering costs time otherwise saved).
    fn needs_frames(&self) -> bool {
        false
    }
    /// Called at the start of each game with that game's seed, before the first `act`.
    fn reset(&mut self, seed: u64, first: &Observation);
    /// Chooses the action for the frame that follows `obs`.
    fn act(&mut self, obs: &Observation, frames: Option<&FrameStack>) -> Action;
    /// Counters for the game so far.
    fn stats(&self) -> AgentStats {
        AgentStats::default()
    }
}

/// Never flaps: the bird falls to the ground.
#[derive(Clone, Debug, Default)]
pub struct Idle;

impl Agent for Idle {
    fn name(&self) -> String {
        "idle".into()
    }
    fn reset(&mut self, _seed: u64, _first: &Observation) {}
    fn act(&mut self, _obs: &Observation, _frames: Option<&FrameStack>) -> Action {
        Action::Idle
    }
}

/// Flaps with probability `p` each frame.
#[derive(Clone, Debug)]
pub struct RandomAgent {
    p: f64,
    rng: Xoshiro256PlusPlus,
}

impl RandomAgent {
    /// A random agent that flaps with probability `p` (clamped to [0, 1]).
    pub fn new(p: f64) -> RandomAgent {
        RandomAgent {
            p: p.clamp(0.0, 1.0),
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
        }
    }
}

impl Agent for RandomAgent {
    fn name(&self) -> String {
        format!("random-{}", self.p)
    }
    fn reset(&mut self, seed: u64, _first: &Observation) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xA5A5_5A5A);
    }
    fn act(&mut self, _obs: &Observation, _frames: Option<&FrameStack>) -> Action {
        if self.rng.random_bool(self.p) {
            Action::Flap
        } else {
            Action::Idle
        }
    }
}

/// Flaps on every `n`-th frame, starting with the first.
#[derive(Clone, Debug)]
pub struct FlapEvery {
    n: u64,
    t: u64,
}

impl FlapEvery {
    /// Flap once every `n` frames (`n` ≥ 1).
    pub fn new(n: u64) -> FlapEvery {
        FlapEvery { n: n.max(1), t: 0 }
    }
}

impl Agent for FlapEvery {
    fn name(&self) -> String {
        format!("flap-every-{}", self.n)
    }
    fn reset(&mut self, _seed: u64, _first: &Observation) {
        self.t = 0;
    }
    fn act(&mut self, _obs: &Observation, _frames: Option<&FrameStack>) -> Action {
        let a = if self.t.is_multiple_of(self.n) {
            Action::Flap
        } else {
            Action::Idle
        };
        self.t += 1;
        a
    }
}

/// A hand-written rule, not a bot: flap whenever the bird's top edge is below a point 14 px
/// above where its bottom would touch the next gap's lower pipe. Good enough to pass pipes
/// for many frames on the default rules, so benchmarks and tests can watch pipes move.
pub fn hover(obs: &Observation) -> Action {
    let next = obs.pipes().iter().find(|p| p.x + p.width > obs.bird.x);
    let target = next.map_or(250.0, |p| p.gap_bottom - obs.bird.h - 14.0);
    if obs.bird.y > target {
        Action::Flap
    } else {
        Action::Idle
    }
}
