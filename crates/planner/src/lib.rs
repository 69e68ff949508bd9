//! The probabilistic program of the paper (Algorithm 1), one call per decision.
//!
//! ```text
//! h ← c; α ← prior(φ(s))
//! while budget remains:
//!     θ ~ Dirichlet(α); a_t … a_{t+h−1} ~ Categorical(θ); γ ~ N(μ_a, σ_a) per step
//!     simulate the plan in the fitted physics model
//!     if it survives h steps: store it in m; α_i += #{j : a_j = i}; h ← h + δ
//! act: argmax_x #{plans in m with a_t = x}
//! ```
//!
//! [`decide`] is that loop; [`Mode::Paper`] runs it as printed, with one addition the paper
//! leaves open: h stops growing at a cap of 90 frames (3 s of play), so a long run of
//! survivors cannot make a decision unboundedly slow. [`Mode::Improved`]
//! (the default) switches on named changes, each an option of [`Options`] and measured in the
//! ablation table (docs/results.md): common random numbers across first actions, plans carried over
//! from the previous decision, an honest decision rule under noise ([`DecisionRule::Quantile`]),
//! impulses at their mean with a clearance margin of z·σ instead of one noise draw per plan,
//! and plans that hand over to a closed-loop pilot after a short sampled prefix
//! ([`Options::pilot`]), so a first action is judged by what sensible play can make of
//! it rather than by how often a blind action sequence survives.
//!
//! The planner only knows the small [`Simulator`] trait; [`flappy_sim`] implements it for
//! Flappy Bird with a [`physics::FittedModel`], and [`agent`] wraps everything as a
//! [`flappy::agents::Agent`].

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod agent;
pub mod flappy_sim;
mod options;
mod plan;
pub mod record;
pub mod sampling;
mod search;
pub mod survival;
mod tally;
mod viable;

pub use options::{
    AlphaUpdate, Budget, DecisionRule, Fallback, Impulses, MAX_WORLD_HORIZON, Mode,
    NOISE_CHECKED_PLANS, Options, SURVIVAL_MARGIN, UnseenPipes, Viability,
};
pub use tally::argmax;

use sampling::FastRng;
use search::{Clock, Search};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// What an imagined step leads to, as the bird's clearance to the nearest obstacle in units
/// of the clearance margin: `>= 1` clear, `[0, 1)` close (alive, but only if the noise is
/// kind), negative a crash. A clear step may say how clear, as 1 + what it has to spare
/// beyond the margins (the Flappy world: in px), which [`Options::prefer_room`] ranks plans
/// by. [`CLEAR`] and [`CRASH`] serve worlds without margins.
pub type Contact = f64;

/// Nothing near.
pub const CLEAR: Contact = f64::INFINITY;

/// A collision: the plan ends.
pub const CRASH: Contact = -1.0;

/// [`CRASH`] if `crashed`, else [`CLEAR`].
pub fn contact(crashed: bool) -> Contact {
    if crashed { CRASH } else { CLEAR }
}

/// A world the planner can imagine: a state, actions, one step of the fitted dynamics and a
/// collision test. Implementations precompute whatever a decision shares (e.g. where the
/// obstacles will be) so a rollout step is a few arithmetic operations.
pub trait Simulator: Sync {
    /// The imagined state (copied per rollout).
    type State: Copy;
    /// Number of actions.
    fn num_actions(&self) -> usize;
    /// The state a rollout starts from; may draw the unseen parts of the world (e.g. pipes
    /// not yet on screen) from `rng`.
    fn start(&self, rng: &mut FastRng) -> Self::State;
    /// Applies `action` at future step `t` (1-based), drawing its impulse γ from `rng`, and
    /// says whether the state then collides, is close to an obstacle, or is clear.
    fn step(&self, state: &mut Self::State, t: usize, action: usize, rng: &mut FastRng) -> Contact;
    /// A rule-of-thumb pilot: the action it takes in `state` before future step `t`, or None
    /// if this world has none. The planner hands plans to it after their sampled prefix, so a
    /// plan is judged by "this start, then sensible play" rather than by a blind sequence
    /// ([`Options::pilot`]). Any aim the pilot has is drawn per rollout by
    /// [`Simulator::start`].
    fn pilot(&self, _state: &Self::State, _t: usize) -> Option<usize> {
        None
    }
}

/// What one decision did, for traces and the viewer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The chosen action.
    pub action: usize,
    /// The actions of the plan that lived longest (viewer overlay).
    pub plan: Vec<u8>,
    /// The longest-lived plans that begin with the chosen action, best first (at most
    /// [`Options::carry`]): what the next decision carries over.
    pub kept: Vec<Vec<u8>>,
    /// Plans simulated (a paired sample counts once per first action simulated).
    pub samples: u64,
    /// Plans that survived their horizon.
    pub survivors: u64,
    /// The horizon h at the end.
    pub horizon: usize,
    /// α at the start (the prior).
    pub alpha_prior: Vec<f64>,
    /// α at the end.
    pub alpha: Vec<f64>,
    /// Survivors per first action.
    pub survivors_by_first: Vec<u64>,
    /// Plans simulated per first action.
    pub trials_by_first: Vec<u64>,
    /// Per first action, its best plan's value (steps survived, plus steps before it first
    /// came inside a clearance margin, plus half its closest approach in margins): what the
    /// longest-survival rule and its fallback compare. 0 where none was simulated.
    #[serde(default)]
    pub value_by_first: Vec<f64>,
    /// Per first action, the actions of its best plan (empty where none was simulated): what
    /// the chosen action was weighed against, for reading a trace.
    #[serde(default)]
    pub best_by_first: Vec<Vec<u8>>,
    /// Per first action, the most of [`Options::noise_draws`] noisy flights one of its best
    /// plans survived (empty where the check did not run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub noisy_by_first: Vec<u64>,
    /// Per first action, its chance to survive the horizon under the fitted noise, from the
    /// survival pass ([`Options::survival_grid`]; empty where it did not run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub chances: Vec<f64>,
    /// Per first action, its chance by a second pass with the noise as measured, where the
    /// first would have overruled the sampled choice
    /// ([`Options::measured_noise_check`]; empty where it did not run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub measured_chances: Vec<f64>,
    /// Frames since the survival pass that judged this decision ran (0: it ran for this one;
    /// `None` where no pass judged it), so a trace shows which pass each chance came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pass_age: Option<usize>,
    /// True if the survival pass overruled the sampled choice.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub overruled: bool,
    /// True if no plan survived (the fallback chose, except under the quantile rule).
    pub fell_back: bool,
    /// Simulated plan-steps (for throughput figures).
    pub plan_steps: u64,
    /// Wall time of the decision in nanoseconds.
    pub elapsed_ns: u64,
}

/// Runs Algorithm 1 once and returns the decision. `alpha_prior` has one positive entry per
/// action (all ones for PB-Uniform); `seed` makes a sample budget reproducible; `carried` are
/// plans kept from the previous decision (already shifted to start now), simulated before
/// sampling when [`Options::carry`] is on.
pub fn decide<S: Simulator>(
    sim: &S,
    alpha_prior: &[f64],
    budget: Budget,
    opts: &Options,
    seed: u64,
    carried: &[Vec<u8>],
) -> Decision {
    decide_checked(sim, None, alpha_prior, budget, opts, seed, carried)
}

/// [`decide`], and where [`Options::noise_draws`] asks for it and `noisy` is given (the same
/// world with its noise drawn per step and no margins), each first action's best plans flown
/// again in it to break ties between first actions. Under a sample budget the check comes on
/// top of the N samples (its plan-steps count in [`Decision::plan_steps`], its plans not in
/// [`Decision::samples`]); under a wall-clock budget sampling stops early enough for it to fit
/// in ε, at the time a plan has taken so far.
pub fn decide_checked<S: Simulator>(
    sim: &S,
    noisy: Option<&S>,
    alpha_prior: &[f64],
    budget: Budget,
    opts: &Options,
    seed: u64,
    carried: &[Vec<u8>],
) -> Decision {
    let start = Instant::now();
    let mut search = Search::new(sim, alpha_prior, opts, seed, carried); // h ← c; α ← prior
    if opts.carry > 0 {
        search.recheck();
    }
    let mut clock = Clock::new(budget, start, opts.round);
    let noisy = noisy.filter(|_| opts.noise_draws > 0);
    let reserve = if noisy.is_some() {
        search.noise_check_plans()
    } else {
        0
    };
    while let Some(n) = clock.next_round() {
        // θ ~ Dir(α); plans ~ Cat(θ); simulate; survivors update α and h.
        search.round(n);
        // Under a wall-clock budget the noise check's flights come out of ε: stop sampling
        // when they would no longer fit, at the time a plan has taken so far.
        if reserve > 0 && search.plans() > 0 {
            let per_plan = start.elapsed().as_secs_f64() / search.plans() as f64;
            if clock.would_overrun(Duration::from_secs_f64(per_plan * reserve as f64)) {
                break;
            }
        }
    }
    if let Some(noisy) = noisy {
        search.check_noise(noisy);
    }
    search.into_decision(start)
}
