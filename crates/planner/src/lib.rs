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
//! [`Mode::Paper`] does exactly that. [`Mode::Improved`] (the default) switches on named
//! changes, each an option of [`Options`], measured in the README's ablation table.
//!
//! The planner only knows the small [`Simulator`] trait; [`flappy_sim`] implements it for
//! Flappy Bird with a [`physics::FittedModel`], and [`agent`] wraps everything as a
//! [`flappy::agents::Agent`].

pub mod agent;
pub mod flappy_sim;
pub mod record;
pub mod sampling;

use rayon::prelude::*;
use sampling::{FastRng, MAX_ACTIONS, categorical, cumulative, dirichlet, sample_rng};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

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
    /// returns true if the state then collides.
    fn step(&self, state: &mut Self::State, t: usize, action: usize, rng: &mut FastRng) -> bool;
}

/// Which variant of the algorithm to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Algorithm 1 as printed.
    Paper,
    /// Our improvements (see [`Options::improved`]).
    Improved,
}

/// How a surviving plan updates α.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlphaUpdate {
    /// α_i += count of action i in the plan (the paper).
    Raw,
    /// α_i += count / h: each survivor adds a total weight of one, so α does not collapse
    /// after one long plan.
    Normalized,
    /// α stays at the prior.
    Frozen,
}

/// How the first action is chosen from the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DecisionRule {
    /// argmax of survivor counts per first action (the paper).
    Count,
    /// argmax of survivors / trials per first action: unbiased by how often the prior
    /// proposes each action.
    Rate,
    /// argmax of the longest survival per first action (ties: the survival rate): "how long
    /// can I last if I do this and then play well", which still ranks actions when few or no
    /// plans reach the horizon.
    Longest,
}

/// What to do when no plan survived.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fallback {
    /// Action 0 ("do nothing").
    Idle,
    /// The first action of the plan that survived longest (ties: the longer mean survival).
    Longest,
}

/// Every knob of the planner, with the paper's names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Options {
    /// c: the initial simulation horizon in frames.
    pub initial_horizon: usize,
    /// δ: frames added to the horizon after each surviving plan.
    pub horizon_step: usize,
    /// Upper bound on the horizon (the paper has none; without it h grows without limit).
    pub horizon_cap: usize,
    /// α update rule.
    pub alpha_update: AlphaUpdate,
    /// Decision rule.
    pub decision: DecisionRule,
    /// No-survivor fallback.
    pub fallback: Fallback,
    /// Common random numbers: each sampled plan is simulated once per first action, with the
    /// same θ, later actions and impulses, so first actions are compared on equal futures.
    pub paired_first_action: bool,
    /// Samples per synchronous round; α and h are updated after each round, in sample
    /// order. 1 = the paper's fully sequential loop. Any value gives the same decisions on
    /// any thread count.
    pub round: usize,
    /// Run each round's samples on rayon's pool.
    pub parallel: bool,
    /// Warm start: simulate the previous decision's longest-lived plan (shifted by one frame)
    /// before sampling, so a good plan once found is not lost to sampling noise.
    pub warm_start: bool,
}

impl Options {
    /// Algorithm 1 as printed.
    pub fn paper() -> Options {
        Options {
            initial_horizon: 20,
            horizon_step: 1,
            horizon_cap: 90,
            alpha_update: AlphaUpdate::Raw,
            decision: DecisionRule::Count,
            fallback: Fallback::Idle,
            paired_first_action: false,
            round: 1,
            parallel: false,
            warm_start: false,
        }
    }

    /// The default: normalised α updates, rate decisions, longest-survival fallback, common
    /// random numbers across first actions, a warm start from the previous best plan, and an
    /// initial horizon of 60 frames.
    pub fn improved() -> Options {
        Options {
            alpha_update: AlphaUpdate::Normalized,
            decision: DecisionRule::Rate,
            fallback: Fallback::Longest,
            paired_first_action: true,
            warm_start: true,
            // Pipes are 86 px of overlap deep (22 frames): shorter horizons commit the bird to
            // approaches it cannot finish (measured in the README's ablation).
            initial_horizon: 60,
            ..Options::paper()
        }
    }

    /// The options of a mode.
    pub fn for_mode(mode: Mode) -> Options {
        match mode {
            Mode::Paper => Options::paper(),
            Mode::Improved => Options::improved(),
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Options::improved()
    }
}

/// How long to think.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Budget {
    /// ε: sample until this many milliseconds have passed (the paper's mode).
    Millis(f64),
    /// Draw exactly this many plans (deterministic for a given seed).
    Samples(u64),
}

/// What one decision did, for traces and the viewer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The chosen action.
    pub action: usize,
    /// The actions of the plan that lived longest (warm start, viewer overlay).
    pub plan: Vec<u8>,
    /// Plans drawn (a paired sample counts once per first action simulated).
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
    /// True if no plan survived and the fallback chose.
    pub fell_back: bool,
    /// Simulated plan-steps (for throughput figures).
    pub plan_steps: u64,
    /// Wall time of the decision in nanoseconds.
    pub elapsed_ns: u64,
}

/// Where a rollout's first actions come from.
#[derive(Clone, Copy, Debug, Default)]
enum Prefix {
    /// All actions ~ Categorical(θ).
    #[default]
    None,
    /// The first action is forced (paired samples).
    First(u8),
    /// The previous decision's best plan, shifted by one frame.
    Warm,
}

/// Enough to re-run a rollout exactly (to recover the actions of the best plan without
/// storing every plan's actions).
#[derive(Clone, Debug)]
struct Replay {
    rng: FastRng,
    cdf: [u64; MAX_ACTIONS],
    h: usize,
    prefix: Prefix,
}

/// The outcome of simulating one plan.
#[derive(Clone, Debug)]
struct Rollout {
    first: usize,
    survived: bool,
    /// Steps survived before the collision (h if survived).
    steps: usize,
    counts: [u32; MAX_ACTIONS],
    replay: Replay,
}

/// Simulates one plan of horizon `h`: actions from `prefix` first, then ~ Categorical(θ).
/// An action is drawn at every step even when the prefix overrides it, so paired rollouts
/// consume identical random streams. With `RECORD`, the actions are pushed to `record`.
fn rollout<S: Simulator, const RECORD: bool>(
    sim: &S,
    mut rng: FastRng,
    cdf: &[u64; MAX_ACTIONS],
    h: usize,
    prefix: Prefix,
    warm: &[u8],
    record: &mut Vec<u8>,
) -> Rollout {
    let replay = Replay {
        rng: rng.clone(),
        cdf: *cdf,
        h,
        prefix,
    };
    let k = sim.num_actions();
    let mut state = sim.start(&mut rng);
    let mut out = Rollout {
        first: 0,
        survived: false,
        steps: h,
        counts: [0; MAX_ACTIONS],
        replay,
    };
    for t in 1..=h {
        let drawn = categorical(&mut rng, cdf, k);
        let a = match prefix {
            Prefix::First(f) if t == 1 => usize::from(f),
            Prefix::Warm if t <= warm.len() => usize::from(warm[t - 1]).min(k - 1),
            _ => drawn,
        };
        if t == 1 {
            out.first = a;
        }
        if RECORD {
            record.push(a as u8);
        }
        out.counts[a] += 1;
        if sim.step(&mut state, t, a, &mut rng) {
            out.steps = t - 1;
            return out;
        }
    }
    out.survived = true;
    out
}

/// One sampled θ and its plan(s): one rollout, or one per first action when paired.
fn sample<S: Simulator>(
    sim: &S,
    opts: &Options,
    alpha: &[f64],
    h: usize,
    seed: u64,
    index: u64,
    out: &mut Vec<Rollout>,
) {
    let mut rng = sample_rng(seed, index);
    let k = alpha.len();
    let mut theta = [0.0; MAX_ACTIONS];
    dirichlet(&mut rng, alpha, &mut theta[..k]);
    let mut cdf = [0u64; MAX_ACTIONS];
    cumulative(&theta[..k], &mut cdf);
    let mut unused = Vec::new();
    if opts.paired_first_action {
        // Identical streams: every first action meets the same imagined future.
        for first in 0..k {
            let prefix = Prefix::First(first as u8);
            out.push(rollout::<S, false>(
                sim,
                rng.clone(),
                &cdf,
                h,
                prefix,
                &[],
                &mut unused,
            ));
        }
    } else {
        out.push(rollout::<S, false>(
            sim,
            rng,
            &cdf,
            h,
            Prefix::None,
            &[],
            &mut unused,
        ));
    }
}

/// Runs Algorithm 1 once and returns the decision. `alpha_prior` has one positive entry per
/// action (all ones for PB-Uniform); `seed` makes a sample budget reproducible; `warm` is the
/// previous decision's best plan shifted by one frame (empty: no warm start), simulated once
/// before sampling when [`Options::warm_start`] is on.
pub fn decide<S: Simulator>(
    sim: &S,
    alpha_prior: &[f64],
    budget: Budget,
    opts: &Options,
    seed: u64,
    warm: &[u8],
) -> Decision {
    let start = Instant::now();
    let k = sim.num_actions();
    assert!(
        (1..=MAX_ACTIONS).contains(&k),
        "the planner supports 1..={MAX_ACTIONS} actions"
    );
    assert_eq!(alpha_prior.len(), k, "one α per action");
    assert!(
        alpha_prior.iter().all(|a| a.is_finite() && *a > 0.0),
        "α must be positive and finite"
    );
    let cap = opts.horizon_cap.max(1);
    let mut alpha = alpha_prior.to_vec();
    let mut h = opts.initial_horizon.clamp(1, cap);
    let mut survivors_by_first = vec![0u64; k];
    let mut trials_by_first = vec![0u64; k];
    let mut longest = vec![0usize; k];
    let mut steps_by_first = vec![0u64; k];
    let (mut samples, mut survivors, mut plan_steps) = (0u64, 0u64, 0u64);
    let mut best: Option<(usize, Replay)> = None;
    let round = opts.round.max(1) as u64;
    let deadline = match budget {
        Budget::Millis(ms) => Some(start + Duration::from_secs_f64(ms.max(0.0) / 1e3)),
        Budget::Samples(_) => None,
    };
    let mut results: Vec<Rollout> = Vec::new();
    if opts.warm_start && !warm.is_empty() {
        // The old plan, extended to the current horizon with actions from α's mean.
        let mut cdf = [0u64; MAX_ACTIONS];
        cumulative(&alpha, &mut cdf);
        let horizon = h.max(warm.len().min(cap));
        let rng = sample_rng(seed, u64::MAX);
        let mut unused = Vec::new();
        results.push(rollout::<S, false>(
            sim,
            rng,
            &cdf,
            horizon,
            Prefix::Warm,
            warm,
            &mut unused,
        ));
    }
    let mut index = 0u64;
    let mut group_survived = false;
    loop {
        for r in results.drain(..) {
            samples += 1;
            plan_steps += r.steps as u64 + u64::from(!r.survived);
            trials_by_first[r.first] += 1;
            longest[r.first] = longest[r.first].max(r.steps);
            steps_by_first[r.first] += r.steps as u64;
            if best.as_ref().is_none_or(|(steps, _)| r.steps > *steps) {
                best = Some((r.steps, r.replay.clone()));
            }
            if r.survived {
                survivors += 1;
                survivors_by_first[r.first] += 1;
                if !matches!(r.replay.prefix, Prefix::Warm) {
                    let total: u32 = r.counts[..k].iter().sum();
                    for (a, c) in alpha.iter_mut().zip(&r.counts[..k]) {
                        *a += match opts.alpha_update {
                            AlphaUpdate::Raw => f64::from(*c),
                            AlphaUpdate::Normalized => f64::from(*c) / f64::from(total.max(1)),
                            AlphaUpdate::Frozen => 0.0,
                        };
                    }
                }
                group_survived = true;
            }
            // h grows once per sampled θ with a survivor; paired rollouts share a θ and come
            // in groups of k, closed by the one whose forced first action is k − 1.
            let closes_group = match r.replay.prefix {
                Prefix::First(f) => usize::from(f) + 1 == k,
                _ => true,
            };
            if closes_group {
                if group_survived {
                    h = (h + opts.horizon_step).min(cap);
                }
                group_survived = false;
            }
        }
        let this_round = match budget {
            Budget::Samples(n) => round.min(n.saturating_sub(index)),
            Budget::Millis(_) => {
                if Instant::now() >= deadline.expect("millis budget has a deadline") {
                    0
                } else {
                    round
                }
            }
        };
        if this_round == 0 {
            break;
        }
        if opts.parallel && this_round > 1 {
            let per_sample: Vec<Vec<Rollout>> = (index..index + this_round)
                .into_par_iter()
                .map(|i| {
                    let mut out = Vec::with_capacity(k);
                    sample(sim, opts, &alpha, h, seed, i, &mut out);
                    out
                })
                .collect();
            results.extend(per_sample.into_iter().flatten());
        } else {
            for i in index..index + this_round {
                sample(sim, opts, &alpha, h, seed, i, &mut results);
            }
        }
        index += this_round;
    }
    let fell_back = survivors == 0;
    let rates: Vec<f64> = survivors_by_first
        .iter()
        .zip(&trials_by_first)
        .map(|(&s, &t)| if t == 0 { 0.0 } else { s as f64 / t as f64 })
        .collect();
    let action = if fell_back {
        match opts.fallback {
            Fallback::Idle => 0,
            // Longest survival first; equal longest (common with paired futures) are split by
            // the mean survival time, scaled below one step so it never overrides a longer max.
            Fallback::Longest => argmax(
                &longest
                    .iter()
                    .zip(&steps_by_first)
                    .zip(&trials_by_first)
                    .map(|((&l, &total), &n)| {
                        l as f64 + total as f64 / (n.max(1) as f64 * (cap + 1) as f64)
                    })
                    .collect::<Vec<_>>(),
            ),
        }
    } else {
        match opts.decision {
            DecisionRule::Count => argmax(
                &survivors_by_first
                    .iter()
                    .map(|&s| s as f64)
                    .collect::<Vec<_>>(),
            ),
            DecisionRule::Rate => argmax(&rates),
            DecisionRule::Longest => argmax(
                &longest
                    .iter()
                    .zip(&rates)
                    // rate < 1 breaks ties between equal lengths without overriding them
                    .map(|(&l, &r)| l as f64 + r * 0.5)
                    .collect::<Vec<_>>(),
            ),
        }
    };
    let plan = best.map_or_else(Vec::new, |(_, replay)| {
        let mut actions = Vec::with_capacity(replay.h);
        rollout::<S, true>(
            sim,
            replay.rng,
            &replay.cdf,
            replay.h,
            replay.prefix,
            warm,
            &mut actions,
        );
        actions
    });
    Decision {
        action,
        plan,
        samples,
        survivors,
        horizon: h,
        alpha_prior: alpha_prior.to_vec(),
        alpha,
        survivors_by_first,
        trials_by_first,
        fell_back,
        plan_steps,
        elapsed_ns: start.elapsed().as_nanos() as u64,
    }
}

/// Index of the largest value; ties go to the lowest index (action 0, "do nothing").
pub fn argmax(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = i;
        }
    }
    best
}
