//! Intuitive physics: a Newtonian model of Flappy Bird fitted online from what a player sees.
//!
//! The [`Observer`] is fed each [`Observation`](flappy::Observation) and the action the bot took; it never sees the
//! game's rules. From the bird's positions it recovers, by least squares on the per-frame
//! displacement `u_t = y_{t+1} − y_t`:
//! * gravity — the mean change of `u` on frames without a flap (`u_t = u_{t−1} + g`),
//! * the terminal (maximum fall) speed — the value at which `u` stops growing,
//! * each action's effect as a Gaussian γ_a ~ N(μ_a, σ_a), deciding from the residuals whether
//!   the action *sets* the velocity (`u_t = γ`) or *adds* to it (`u_t = u_{t−1} + γ`), or
//!   whether a flap is a stereotyped *path* of moves over its next k frames (`u = p_j`, no
//!   gravity), chosen frame by frame after a flap by which law predicts held-out flaps better,
//!   its end left open (plans draw it) until enough flaps went on past it,
//! * what the top of the screen does: clamp the bird (DQN), let it fly above, or kill it;
//!   until a bird was seen there it is assumed deadly ([`Ceiling::Unknown`]),
//!
//! and from the pipes: their speed, spacing (from pairs on screen, or from each new pipe and
//! where the previous one must be by now), gap size and the empirical distribution of gap
//! heights (used to imagine pipes not yet on screen). Until enough frames are seen, each
//! quantity falls back to a weak generic default and [`FittedModel::defaults_in_use`] says so.

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

mod model;
mod observer;
mod stats;

pub use model::{ActionEffect, Ceiling, EffectKind, Estimate, FittedModel};
pub use observer::Observer;
pub use stats::{erfc, normal_cdf};

/// Transitions kept for refitting (about 34 s of play); older ones are forgotten.
pub const HISTORY: usize = 1024;
/// Frames without a flap needed before gravity is trusted.
pub const MIN_IDLE: usize = 3;
/// Flaps needed before the flap effect is trusted.
pub const MIN_FLAPS: usize = 2;
/// Before "adds" can be tested, flaps are taken to set the velocity when their moves agree
/// this well (sd over |mean|).
pub(crate) const SET_AGREEMENT: f64 = 0.1;
/// Before the bird was seen to fall, the slowing of its rises is taken for gravity when the
/// slowings agree this well (robust sd over their mean).
pub(crate) const RISE_AGREEMENT: f64 = 0.5;
/// Longest path (frames) a flap is fitted as.
pub const MAX_PATH: usize = 32;
/// Flaps seen at a frame offset before that offset can join a path (two per held-out fold).
pub(crate) const MIN_PATH_SAMPLES: usize = 4;
/// Frames after a frame that gravity explains in which a path may show again and go on (see
/// the observer's path length).
pub(crate) const PATH_BRIDGE: usize = 3;
