//! Flappy Bird as a [`Simulator`]: the fitted model plus where the pipes will be.
//!
//! Pipes do not depend on the bird, so one decision precomputes, for every future frame t,
//! the band of y the bird's top edge may occupy (from the visible pipes and the ground).
//! Pipes not on screen yet are imagined per rollout: each draws their gap tops from the
//! empirical distribution of gaps seen so far. A rollout step is then a velocity update, a
//! move and two comparisons.

use crate::Simulator;
use crate::sampling::{FastRng, gaussian};
use flappy::Observation;
use physics::{EffectKind, FittedModel};
use rand::Rng;

/// Most imagined (off-screen) pipes one rollout can reach.
pub const MAX_UNSEEN: usize = 6;

/// A rollout's state.
#[derive(Clone, Copy, Debug)]
pub struct BirdState {
    /// Bird's top edge.
    pub y: f64,
    /// Velocity (down positive).
    pub v: f64,
    /// Gap tops drawn for the pipes not yet seen.
    unseen_gap_top: [f64; MAX_UNSEEN],
}

/// The constraint at one future step: collide if y < lo or y > hi, or, when an imagined pipe
/// overlaps the bird then (`unseen >= 0`), if y leaves that pipe's gap.
#[derive(Clone, Copy, Debug)]
struct Band {
    lo: f64,
    hi: f64,
    unseen: i64,
}

/// The imagined Flappy Bird world for one decision.
#[derive(Clone, Debug)]
pub struct FlappySim {
    y0: f64,
    v0: f64,
    /// What the bird may touch at each future step (index t), in one flat array.
    bands: Vec<Band>,
    unseen_count: usize,
    gap_support: Vec<f64>,
    gap_span: f64,
    idle_mean: f64,
    idle_std: f64,
    max_fall: f64,
    flap_sets: bool,
    flap_mean: f64,
    flap_std: f64,
    ceiling_clamp: bool,
}

impl FlappySim {
    /// The world seen in `obs`, with the bird moving at `velocity`, as the fitted `model`
    /// predicts it for the next `horizon_cap` frames.
    pub fn new(
        model: &FittedModel,
        obs: &Observation,
        velocity: f64,
        horizon_cap: usize,
    ) -> FlappySim {
        let n = horizon_cap + 1;
        let (bird_w, bird_h) = (obs.bird.w, obs.bird.h);
        let bird_x = obs.bird.x;
        // The replicas end the game when the bird's bottom is within 1 px of the ground.
        let ground_hi = obs.ground_y - 1.0 - bird_h - 1e-6;
        let mut bands = vec![
            Band {
                lo: f64::NEG_INFINITY,
                hi: ground_hi,
                unseen: -1
            };
            n
        ];
        let speed = model.pipe_speed.mean;
        let width = model.pipe_width;
        let overlaps = |x0: f64, t: usize| {
            let x = x0 - speed * t as f64;
            bird_x < x + width && bird_x + bird_w > x
        };
        for p in obs.pipes() {
            for (t, band) in bands.iter_mut().enumerate().skip(1) {
                if overlaps(p.x, t) {
                    band.lo = band.lo.max(p.gap_top);
                    band.hi = band.hi.min(p.gap_bottom - bird_h);
                }
            }
        }
        let spacing = model.pipe_spacing.mean.max(width);
        let last_x = obs
            .pipes()
            .last()
            .map_or(obs.screen_width, |p| p.x)
            .max(obs.screen_width - spacing);
        let mut unseen_count = 0;
        for j in 0..MAX_UNSEEN {
            let x0 = last_x + (j + 1) as f64 * spacing;
            let mut used = false;
            for (t, band) in bands.iter_mut().enumerate().skip(1) {
                if overlaps(x0, t) {
                    band.unseen = j as i64;
                    used = true;
                }
            }
            if used {
                unseen_count = j + 1;
            }
        }
        FlappySim {
            y0: obs.bird.y,
            v0: velocity,
            bands,
            unseen_count,
            gap_support: model.gap_top_support(),
            gap_span: model.gap_size - bird_h,
            idle_mean: model.idle.gamma.mean,
            idle_std: model.idle.gamma.std,
            max_fall: model
                .max_fall
                .unwrap_or(model.fastest_fall.max(velocity).max(model.idle.gamma.mean)),
            flap_sets: model.flap.kind == EffectKind::Set,
            flap_mean: model.flap.gamma.mean,
            flap_std: model.flap.gamma.std,
            ceiling_clamp: model.ceiling_clamp,
        }
    }

    /// Longest horizon this world was prepared for.
    pub fn horizon_cap(&self) -> usize {
        self.bands.len() - 1
    }
}

impl Simulator for FlappySim {
    type State = BirdState;

    fn num_actions(&self) -> usize {
        2
    }

    fn start(&self, rng: &mut FastRng) -> BirdState {
        let mut unseen_gap_top = [0.0; MAX_UNSEEN];
        let m = self.gap_support.len() as u64;
        for g in unseen_gap_top.iter_mut().take(self.unseen_count) {
            *g = self.gap_support[(rng.next_u64() % m) as usize];
        }
        BirdState {
            y: self.y0,
            v: self.v0,
            unseen_gap_top,
        }
    }

    #[inline(always)]
    fn step(&self, s: &mut BirdState, t: usize, action: usize, rng: &mut FastRng) -> bool {
        if action == 0 {
            s.v = (s.v + gaussian(rng, self.idle_mean, self.idle_std)).min(self.max_fall);
        } else {
            let gamma = gaussian(rng, self.flap_mean, self.flap_std);
            s.v = if self.flap_sets { gamma } else { s.v + gamma };
        }
        s.y += s.v;
        if self.ceiling_clamp && s.y < 0.0 {
            s.y = 0.0;
        }
        // Past the prepared horizon the last band holds (the planner never goes there).
        let band = self.bands[t.min(self.bands.len() - 1)];
        if s.y < band.lo || s.y > band.hi {
            return true;
        }
        let slot = band.unseen;
        if slot >= 0 {
            let top = s.unseen_gap_top[slot as usize];
            return s.y < top || s.y > top + self.gap_span;
        }
        false
    }
}
