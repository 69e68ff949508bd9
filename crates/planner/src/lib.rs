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
//! README's ablation table: common random numbers across first actions, plans carried over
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
pub mod record;
pub mod sampling;

use rand::Rng;
use rayon::prelude::*;
use sampling::{Dirichlet, FastRng, MAX_ACTIONS, categorical, cumulative, sample_rng, uniform};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// What an imagined step leads to, as the bird's clearance to the nearest obstacle in units
/// of the clearance margin: `>= 1` clear, `[0, 1)` close (alive, but only if the noise is
/// kind), negative a crash. [`CLEAR`] and [`CRASH`] serve worlds without margins.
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
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum DecisionRule {
    /// argmax of survivor counts per first action (the paper).
    Count,
    /// argmax of survivors / trials per first action: unbiased by how often the prior
    /// proposes each action.
    Rate,
    /// argmax of the best plan per first action (ties: the survival rate): "how long can I
    /// last if I do this and then play well", which still ranks actions when few or no plans
    /// reach the horizon. A plan's value is the steps it survived plus the steps it kept
    /// clear of every obstacle's margin, plus its closest approach as a fraction: with mean
    /// impulses the rollouts are deterministic, so the best plan is not a lucky noise draw.
    Longest,
    /// argmax of the rate at which plans reach a score of H*, the score that at least
    /// [`Options::quantile`] plans reached (ties: the mean score), where a plan's score is
    /// the steps it survived plus the steps it kept clear of every obstacle's margin. Clear
    /// survivors score 2h, so with enough of them this is [`DecisionRule::Rate`]; with none
    /// it still ranks actions, like [`DecisionRule::Longest`], but on several plans instead
    /// of the single luckiest one, and preferring room for noise. It needs no fallback.
    Quantile,
}

/// What to do when no plan survived (not used by [`DecisionRule::Quantile`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Fallback {
    /// Action 0 ("do nothing").
    Idle,
    /// The first action of the plan that survived longest (ties: the longer mean survival).
    Longest,
}

/// How a rollout imagines each action's impulse γ ~ N(μ_a, σ_a).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Impulses {
    /// One draw per step (the paper): a plan's survival is then one noise realisation, and
    /// choosing the plan that survived is choosing the luckiest draw.
    Sampled,
    /// γ = μ_a, and σ_a becomes a clearance margin (see [`Options::clearance`]): plans are
    /// judged on how the mean bird fares with room for the noise around it.
    Mean,
}

/// How a rollout imagines the pipes not yet on screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum UnseenPipes {
    /// Each rollout draws their gaps from the gaps seen so far: a plan that survives has then
    /// also met convenient gaps, and choosing it is betting on them.
    Draw,
    /// The bird must stay within the span of every gap seen so far: no bet on an unseen gap,
    /// which is seen (and planned for) long before it arrives.
    Span,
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
    /// Plans carried over: the longest-lived plans of the previous decision that began with
    /// the action taken are simulated again (shifted by one frame) before sampling, so good
    /// plans once found are not lost to sampling noise. 0 = none (the paper).
    pub carry: usize,
    /// K of [`DecisionRule::Quantile`]: H* is the horizon that at least K plans reached.
    pub quantile: usize,
    /// How impulses are imagined.
    pub impulses: Impulses,
    /// z: imagined obstacles are widened by z times the spread the fitted noise gives the
    /// bird's height since its last flap (0 = none; deterministic physics has no spread).
    /// Used with [`Impulses::Mean`].
    pub clearance: f64,
    /// How pipes not yet on screen are imagined.
    pub unseen: UnseenPipes,
    /// Fraction of samples that refine one of the best plans found so far (one action
    /// changed shortly before it crashed) instead of drawing a new θ; 0 = none (the paper).
    pub refine: f64,
    /// Fraction of sampled plans handed to the world's closed-loop [`Simulator::pilot`] after
    /// a prefix of 1 + U{0..=prefix} actions ~ Categorical(θ); the rest stay open-loop (every
    /// action sampled, the paper). A piloted plan answers "this start, then sensible play",
    /// which noise does not fool and which survives where blind sequences rarely do; the
    /// open-loop ones still find the odd manoeuvre the pilot would not fly. 0 = none.
    pub pilot: f64,
    /// Longest sampled prefix (after the first action) of a piloted plan.
    pub prefix: usize,
    /// A horizon in world terms: where the fitted pipes take more than `horizon_cap` frames to
    /// move this many pipe spacings, the cap (and the initial horizon, in proportion) grows
    /// to that many frames, so slow or sparse pipes are planned as far ahead in pipes as the
    /// default ones (at most [`MAX_WORLD_HORIZON`]). 0 = frames as given (the paper).
    #[serde(default)]
    pub horizon_pipes: f64,
}

/// Longest horizon [`Options::horizon_pipes`] stretches to, in frames.
pub const MAX_WORLD_HORIZON: usize = 1000;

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
            carry: 0,
            quantile: 1,
            impulses: Impulses::Sampled,
            clearance: 0.0,
            unseen: UnseenPipes::Draw,
            refine: 0.0,
            pilot: 0.0,
            prefix: 0,
            horizon_pipes: 0.0,
        }
    }

    /// The default: normalised α updates, the longest-survival decision (with clearance:
    /// see [`DecisionRule::Longest`]), common random numbers across first actions, plans
    /// carried over between decisions and refined within one, mean impulses with a clearance
    /// margin of 4.5σ, unseen pipes as the span of the gaps seen, an initial horizon of 60
    /// frames, and plans handed to the world's pilot after a sampled prefix of up to 1 + 4
    /// actions.
    pub fn improved() -> Options {
        Options {
            pilot: 1.0,
            prefix: 4,
            alpha_update: AlphaUpdate::Normalized,
            decision: DecisionRule::Longest,
            fallback: Fallback::Longest,
            paired_first_action: true,
            carry: 1,
            quantile: 4,
            impulses: Impulses::Mean,
            // A flap happens thousands of times a game: at 3σ one in ~700 comes out beyond the
            // margin, at 4.5σ one in ~300,000 (measured in the README's noise table).
            clearance: 4.5,
            unseen: UnseenPipes::Span,
            refine: 0.5,
            // Pipes are 86 px of overlap deep (22 frames): shorter horizons commit the bird to
            // approaches it cannot finish (measured in the README's ablation).
            initial_horizon: 60,
            // The next gap and the one after it (72 frames with the default pipes: the 90-frame
            // cap stands there).
            horizon_pipes: 2.0,
            ..Options::paper()
        }
    }

    /// These options in a world whose pipes are `spacing` px apart and move `speed` px per
    /// frame (see [`Options::horizon_pipes`]).
    pub fn in_world(&self, spacing: f64, speed: f64) -> Options {
        let frames = self.horizon_pipes * spacing / speed;
        if !(frames.is_finite() && frames > self.horizon_cap as f64) || self.horizon_cap == 0 {
            return *self;
        }
        let cap = (frames.ceil() as usize).min(MAX_WORLD_HORIZON);
        Options {
            initial_horizon: self.initial_horizon * cap / self.horizon_cap,
            horizon_cap: cap,
            ..*self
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
    let start = Instant::now();
    let mut search = Search::new(sim, alpha_prior, opts, seed, carried); // h ← c; α ← prior
    if opts.carry > 0 {
        search.recheck();
    }
    let mut clock = Clock::new(budget, start, opts.round);
    while let Some(n) = clock.next_round() {
        // θ ~ Dir(α); plans ~ Cat(θ); simulate; survivors update α and h.
        search.round(n);
    }
    search.into_decision(start)
}

/// Where a plan's actions come from, besides Categorical(θ).
#[derive(Clone, Copy, Debug)]
enum Source {
    /// All actions ~ Categorical(θ).
    Sampled,
    /// A carried plan (its index) is followed while it lasts.
    Carried(usize),
}

/// Most single-action changes a refined plan accumulates.
const MAX_FLIPS: usize = 6;

/// Everything that determines a rollout, so the best ones can be replayed for their actions
/// instead of storing every plan's actions.
#[derive(Clone, Copy, Debug)]
struct Plan {
    rng: FastRng,
    cdf: [u64; MAX_ACTIONS],
    h: usize,
    source: Source,
    /// The first action, forced (paired samples).
    first: Option<u8>,
    /// Steps after this one are the pilot's ([`Options::pilot`]; usize::MAX: none).
    prefix: usize,
    /// Steps (ascending, 1-based) whose action is changed to the next one (refinement).
    flips: [u16; MAX_FLIPS],
    flip_count: u8,
}

impl Plan {
    /// This plan with the action at `step` changed, or None if it has no room for a change.
    fn with_flip(&self, step: usize) -> Option<Plan> {
        let n = usize::from(self.flip_count);
        let step = u16::try_from(step).ok()?;
        if n == MAX_FLIPS || self.flips[..n].contains(&step) {
            return None;
        }
        let mut out = *self;
        let at = out.flips[..n].partition_point(|&f| f < step);
        out.flips.copy_within(at..n, at + 1);
        out.flips[at] = step;
        out.flip_count += 1;
        Some(out)
    }
}

/// The outcome of simulating one plan.
#[derive(Clone, Copy, Debug)]
struct Outcome {
    plan: Plan,
    first: usize,
    /// Steps survived before the collision (h if survived).
    steps: usize,
    /// Steps before the plan first came within an obstacle's margin (at most `steps`).
    clear: usize,
    /// The smallest clearance while alive, in margins, at most 1.
    closest: f64,
    survived: bool,
    counts: [u32; MAX_ACTIONS],
}

impl Outcome {
    /// Survival plus clear survival: what the quantile rule and the longest-survival
    /// fallback rank plans by (2 · steps in a world without margins).
    fn score(&self) -> usize {
        self.steps + self.clear
    }

    /// The score with the closest approach as a fraction below one: of two plans with the
    /// same score, the one that kept more room.
    fn value(&self) -> f64 {
        self.score() as f64 + 0.5 * self.closest.clamp(0.0, 1.0)
    }
}

/// Simulates `plan`. An action is drawn at every step even when something else decides it, so
/// paired and refined rollouts consume identical random streams. With `RECORD`, the actions are pushed to
/// `record`.
fn rollout<S: Simulator, const RECORD: bool>(
    sim: &S,
    plan: &Plan,
    carried: &[Vec<u8>],
    record: &mut Vec<u8>,
) -> Outcome {
    let mut rng = plan.rng;
    let k = sim.num_actions();
    let forced: &[u8] = match plan.source {
        Source::Carried(i) => &carried[i],
        Source::Sampled => &[],
    };
    let flips = &plan.flips[..usize::from(plan.flip_count)];
    let flip_step = |i: usize| flips.get(i).map_or(usize::MAX, |&f| usize::from(f));
    let (mut flipped, mut next_flip) = (0, flip_step(0));
    let mut state = sim.start(&mut rng);
    // Locals rather than the outcome's fields, so the loop keeps them in registers.
    let (mut steps, mut clear, mut closest) = (plan.h, plan.h, 1.0f64);
    let mut counts = [0u32; MAX_ACTIONS];
    let mut first = 0;
    for t in 1..=plan.h {
        let drawn = categorical(&mut rng, &plan.cdf, k);
        let mut a = match plan.first {
            Some(f) if t == 1 => usize::from(f),
            _ if t <= forced.len() => usize::from(forced[t - 1]).min(k - 1),
            _ if t > plan.prefix => sim.pilot(&state, t).unwrap_or(drawn),
            _ => drawn,
        };
        if t == next_flip {
            flipped += 1;
            next_flip = flip_step(flipped);
            a = (a + 1) % k;
        }
        if t == 1 {
            first = a;
        }
        if RECORD {
            record.push(a as u8);
        }
        counts[a] += 1;
        let room = sim.step(&mut state, t, a, &mut rng);
        if room < 1.0 {
            clear = clear.min(t - 1);
            if room < 0.0 {
                steps = t - 1;
                break;
            }
            // room is in [0, 1) here: a plain compare, no NaN to handle.
            if room < closest {
                closest = room;
            }
        }
    }
    Outcome {
        plan: *plan,
        first,
        steps,
        clear,
        closest,
        survived: steps == plan.h,
        counts,
    }
}

/// Ends the loop when the budget is spent.
struct Clock {
    deadline: Option<Instant>,
    left: Option<u64>,
    round: u64,
}

impl Clock {
    fn new(budget: Budget, start: Instant, round: usize) -> Clock {
        let round = round.max(1) as u64;
        match budget {
            Budget::Millis(ms) => Clock {
                // A budget too large for a Duration never runs out (callers validate ε).
                deadline: Duration::try_from_secs_f64(ms.max(0.0) / 1e3)
                    .ok()
                    .and_then(|d| start.checked_add(d)),
                left: None,
                round,
            },
            Budget::Samples(n) => Clock {
                deadline: None,
                left: Some(n),
                round,
            },
        }
    }

    /// How many samples the next round draws; None once the budget is spent.
    fn next_round(&mut self) -> Option<u64> {
        match self.left.as_mut() {
            Some(left) => {
                let n = self.round.min(*left);
                *left -= n;
                (n > 0).then_some(n)
            }
            None => {
                let out = self.deadline.is_none_or(|d| Instant::now() < d);
                out.then_some(self.round)
            }
        }
    }
}

/// The state of one decision: α, h, the tally of outcomes and the samples drawn so far.
struct Search<'a, S: Simulator> {
    sim: &'a S,
    opts: &'a Options,
    seed: u64,
    k: usize,
    cap: usize,
    alpha_prior: Vec<f64>,
    alpha: Vec<f64>,
    dirichlet: Dirichlet,
    h: usize,
    drawn: u64,
    tally: Tally,
    buffer: Vec<Outcome>,
    carried: &'a [Vec<u8>],
}

impl<'a, S: Simulator> Search<'a, S> {
    fn new(
        sim: &'a S,
        alpha_prior: &[f64],
        opts: &'a Options,
        seed: u64,
        carried: &'a [Vec<u8>],
    ) -> Self {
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
        Search {
            sim,
            opts,
            seed,
            k,
            cap,
            alpha_prior: alpha_prior.to_vec(),
            alpha: alpha_prior.to_vec(),
            dirichlet: Dirichlet::new(alpha_prior),
            h: opts.initial_horizon.clamp(1, cap),
            drawn: 0,
            tally: Tally::new(k, cap, opts.carry.max(1)),
            buffer: Vec::new(),
            carried,
        }
    }

    /// Simulates the carried plans, extended to the current horizon with actions drawn from
    /// α's mean. They are tallied but, not being samples of the program, change neither α
    /// nor h.
    fn recheck(&mut self) {
        let carried = self.carried;
        let mut cdf = [0u64; MAX_ACTIONS];
        cumulative(&self.alpha, &mut cdf);
        for (i, actions) in carried.iter().enumerate().take(self.opts.carry) {
            let plan = Plan {
                rng: sample_rng(self.seed, u64::MAX - i as u64),
                cdf,
                h: self.h.max(actions.len().min(self.cap)),
                source: Source::Carried(i),
                first: None,
                // Past the carried actions the pilot (if any) plays on.
                prefix: if self.opts.pilot > 0.0 { 0 } else { usize::MAX },
                flips: [0; MAX_FLIPS],
                flip_count: 0,
            };
            let outcome = rollout::<S, false>(self.sim, &plan, carried, &mut Vec::new());
            self.tally.absorb(&outcome);
        }
    }

    /// Draws and simulates `n` samples at the current α and h, then absorbs them in order.
    fn round(&mut self, n: u64) {
        let first = self.drawn;
        self.drawn += n;
        let mut outcomes = std::mem::take(&mut self.buffer);
        if self.opts.parallel && n > 1 {
            let groups: Vec<Vec<Outcome>> = (first..first + n)
                .into_par_iter()
                .map(|i| {
                    let mut group = Vec::with_capacity(self.k);
                    self.sample(i, &mut group);
                    group
                })
                .collect();
            outcomes.extend(groups.into_iter().flatten());
        } else {
            for i in first..first + n {
                self.sample(i, &mut outcomes);
            }
        }
        // One sample is one group of outcomes: k when paired, else one.
        let group = if self.opts.paired_first_action {
            self.k
        } else {
            1
        };
        for chunk in outcomes.chunks(group) {
            let mut survived = false;
            for o in chunk {
                self.tally.absorb(o);
                // Refined plans are search, not samples of the program: α and h ignore them.
                if o.survived && o.plan.flip_count == 0 {
                    survived = true;
                    self.add_to_alpha(&o.counts);
                }
            }
            // h grows once per sampled θ with a survivor.
            if survived {
                self.h = (self.h + self.opts.horizon_step).min(self.cap);
            }
        }
        outcomes.clear();
        self.buffer = outcomes;
    }

    /// One sample and its plan(s): one rollout, or one per first action when paired. With
    /// probability [`Options::refine`] the plan is one of the best found so far with one
    /// action changed, shortly before it crashed (or anywhere, if it survived); otherwise
    /// θ ~ Dirichlet(α) and the plan ~ Categorical(θ).
    fn sample(&self, index: u64, out: &mut Vec<Outcome>) {
        let mut rng = sample_rng(self.seed, index);
        let plan = match self.refined(&mut rng) {
            Some(plan) => plan,
            None => {
                // No draw without a pilot, so open-loop runs keep their random streams.
                let piloted = self.opts.pilot > 0.0 && uniform(&mut rng) < self.opts.pilot;
                let prefix = if piloted {
                    1 + (rng.next_u64() % (self.opts.prefix as u64 + 1)) as usize
                } else {
                    usize::MAX
                };
                let mut theta = [0.0; MAX_ACTIONS];
                self.dirichlet.sample(&mut rng, &mut theta[..self.k]);
                let mut plan = Plan {
                    rng,
                    cdf: [0; MAX_ACTIONS],
                    h: self.h,
                    source: Source::Sampled,
                    first: None,
                    prefix,
                    flips: [0; MAX_FLIPS],
                    flip_count: 0,
                };
                cumulative(&theta[..self.k], &mut plan.cdf);
                plan
            }
        };
        if self.opts.paired_first_action {
            // Identical streams: every first action meets the same imagined future.
            for first in 0..self.k {
                let forced = Plan {
                    first: Some(first as u8),
                    ..plan
                };
                out.push(rollout::<S, false>(
                    self.sim,
                    &forced,
                    self.carried,
                    &mut Vec::new(),
                ));
            }
        } else {
            out.push(rollout::<S, false>(
                self.sim,
                &plan,
                self.carried,
                &mut Vec::new(),
            ));
        }
    }

    /// A refinement of one of the best plans so far, if this sample is one.
    fn refined(&self, rng: &mut FastRng) -> Option<Plan> {
        if self.opts.refine <= 0.0 || uniform(rng) >= self.opts.refine {
            return None;
        }
        let elite = &self.tally.elite;
        let (_, (parent, trouble)) =
            elite.get((rng.next_u64() % elite.len().max(1) as u64) as usize)?;
        let steps = *trouble;
        let window = steps.clamp(1, 12) as u64;
        let step = if steps >= parent.h {
            2 + (rng.next_u64() % (parent.h.max(2) as u64 - 1)) as usize
        } else {
            (steps + 1)
                .saturating_sub((rng.next_u64() % window) as usize)
                .max(2)
        };
        let first = if self.opts.paired_first_action {
            None
        } else {
            parent.first
        };
        parent.with_flip(step).map(|p| Plan { first, ..p })
    }

    fn add_to_alpha(&mut self, counts: &[u32; MAX_ACTIONS]) {
        let total: u32 = counts[..self.k].iter().sum();
        let mut changed = false;
        for (a, &c) in self.alpha.iter_mut().zip(&counts[..self.k]) {
            let add = match self.opts.alpha_update {
                AlphaUpdate::Raw => f64::from(c),
                AlphaUpdate::Normalized => f64::from(c) / f64::from(total.max(1)),
                AlphaUpdate::Frozen => 0.0,
            };
            changed |= add != 0.0;
            *a += add;
        }
        if changed {
            self.dirichlet = Dirichlet::new(&self.alpha);
        }
    }

    fn into_decision(self, start: Instant) -> Decision {
        let t = &self.tally;
        let (action, fell_back) = t.choose(self.opts, self.h);
        let replay = |plan: &Plan| {
            let mut actions = Vec::with_capacity(plan.h);
            rollout::<S, true>(self.sim, plan, self.carried, &mut actions);
            actions
        };
        let plan = (0..self.k)
            .filter_map(|a| t.best[a].first())
            .fold(None::<&(f64, Plan)>, |best, b| match best {
                Some(x) if x.0 >= b.0 => Some(x),
                _ => Some(b),
            })
            .map_or_else(Vec::new, |(_, p)| replay(p));
        let kept = t.best[action]
            .iter()
            .take(self.opts.carry)
            .map(|(_, p)| replay(p))
            .collect();
        Decision {
            action,
            plan,
            kept,
            samples: t.samples,
            survivors: t.survivors_total,
            horizon: self.h,
            alpha_prior: self.alpha_prior,
            alpha: self.alpha,
            survivors_by_first: t.survivors[..self.k].to_vec(),
            trials_by_first: t.trials[..self.k].to_vec(),
            fell_back,
            plan_steps: t.plan_steps,
            elapsed_ns: start.elapsed().as_nanos() as u64,
        }
    }
}

/// What the outcomes say about each first action.
struct Tally {
    k: usize,
    trials: [u64; MAX_ACTIONS],
    survivors: [u64; MAX_ACTIONS],
    /// Highest value per first action.
    longest: [f64; MAX_ACTIONS],
    /// Sum of scores per first action.
    scores: [u64; MAX_ACTIONS],
    /// `lived[a · (top + 1) + s]`: plans with first action a that scored exactly s.
    lived: Vec<u64>,
    /// Highest score possible: 2 · cap.
    top: usize,
    samples: u64,
    survivors_total: u64,
    plan_steps: u64,
    /// Per first action, the best-scoring plans (score, plan), best first; ties keep the
    /// earlier plan.
    best: Vec<Vec<(f64, Plan)>>,
    keep: usize,
    /// The best plans over all first actions, with their first action fixed and the step
    /// before they first crashed or came close: the parents of refined plans.
    elite: Vec<(f64, (Plan, usize))>,
}

impl Tally {
    fn new(k: usize, cap: usize, keep: usize) -> Tally {
        Tally {
            k,
            trials: [0; MAX_ACTIONS],
            survivors: [0; MAX_ACTIONS],
            longest: [0.0; MAX_ACTIONS],
            scores: [0; MAX_ACTIONS],
            lived: vec![0; k * (2 * cap + 1)],
            top: 2 * cap,
            samples: 0,
            survivors_total: 0,
            plan_steps: 0,
            best: vec![Vec::with_capacity(keep + 1); k],
            keep,
            elite: Vec::with_capacity(ELITE + 1),
        }
    }

    fn absorb(&mut self, o: &Outcome) {
        let a = o.first;
        self.samples += 1;
        self.plan_steps += o.steps as u64 + u64::from(!o.survived);
        let score = o.score();
        self.trials[a] += 1;
        self.scores[a] += score as u64;
        self.longest[a] = self.longest[a].max(o.value());
        self.lived[a * (self.top + 1) + score.min(self.top)] += 1;
        if o.survived {
            self.survivors[a] += 1;
            self.survivors_total += 1;
        }
        keep_best(&mut self.best[a], self.keep, o.value(), o.plan);
        let parent = Plan {
            first: Some(a as u8),
            ..o.plan
        };
        // Where the plan first crashed or came close: a change shortly before can save it.
        keep_best(&mut self.elite, ELITE, o.value(), (parent, o.clear));
    }

    fn mean_score(&self, a: usize) -> f64 {
        self.scores[a] as f64 / self.trials[a].max(1) as f64
    }

    fn rate(&self, a: usize) -> f64 {
        self.survivors[a] as f64 / self.trials[a].max(1) as f64
    }

    /// The chosen action, and whether no plan survived.
    fn choose(&self, opts: &Options, h: usize) -> (usize, bool) {
        let fell_back = self.survivors_total == 0;
        let by = |value: &dyn Fn(usize) -> (f64, f64)| argmax_by(self.k, value);
        let action = match (opts.decision, fell_back) {
            (DecisionRule::Quantile, _) => {
                let reach = self.quantile_score(opts.quantile.max(1), h);
                by(&|a| {
                    let reached: u64 = self.lived_by(a)[reach..].iter().sum();
                    (
                        reached as f64 / self.trials[a].max(1) as f64,
                        self.mean_score(a),
                    )
                })
            }
            (_, true) => match opts.fallback {
                Fallback::Idle => 0,
                Fallback::Longest => by(&|a| (self.longest[a], self.mean_score(a))),
            },
            (DecisionRule::Count, false) => by(&|a| (self.survivors[a] as f64, 0.0)),
            (DecisionRule::Rate, false) => by(&|a| (self.rate(a), 0.0)),
            (DecisionRule::Longest, false) => by(&|a| (self.longest[a], self.rate(a))),
        };
        (action, fell_back)
    }

    /// Plans with first action `a` by score.
    fn lived_by(&self, a: usize) -> &[u64] {
        &self.lived[a * (self.top + 1)..(a + 1) * (self.top + 1)]
    }

    /// H*: the highest score that at least `k` plans reached, at most 2h (carried plans may
    /// have run longer than h; they count as reaching 2h).
    fn quantile_score(&self, k: usize, h: usize) -> usize {
        let best = (2 * h).min(self.top);
        let mut at_least: u64 = (0..self.k)
            .map(|a| self.lived_by(a)[best..].iter().sum::<u64>())
            .sum();
        let mut score = best;
        while at_least < k as u64 && score > 0 {
            score -= 1;
            at_least += (0..self.k).map(|a| self.lived_by(a)[score]).sum::<u64>();
        }
        score
    }
}

/// Plans kept as parents for refinement.
const ELITE: usize = 16;

/// Inserts (value, plan) into `best` (sorted best first, at most `keep` long) if it belongs.
fn keep_best<T>(best: &mut Vec<(f64, T)>, keep: usize, score: f64, plan: T) {
    if best.len() < keep || best.last().is_some_and(|(s, _)| score > *s) {
        let at = best.partition_point(|(s, _)| *s >= score);
        best.insert(at, (score, plan));
        best.truncate(keep);
    }
}

/// The action whose `value` is largest, compared lexicographically; ties go to the lowest
/// index (action 0, "do nothing").
fn argmax_by(k: usize, value: &dyn Fn(usize) -> (f64, f64)) -> usize {
    let mut best = 0;
    let mut best_value = value(0);
    for a in 1..k {
        let v = value(a);
        if v.0 > best_value.0 || (v.0 == best_value.0 && v.1 > best_value.1) {
            best = a;
            best_value = v;
        }
    }
    best
}

/// Index of the largest value; ties go to the lowest index (action 0, "do nothing").
pub fn argmax(values: &[f64]) -> usize {
    argmax_by(values.len(), &|i| (values[i], 0.0))
}
