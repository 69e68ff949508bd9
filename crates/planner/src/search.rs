//! One decision's search: plans, their rollouts, the budget's clock and the loop's state.

use crate::plan::{MAX_FLIPS, Outcome, Plan, Source};
use crate::sampling::{
    Dirichlet, FastRng, MAX_ACTIONS, categorical, cumulative, sample_rng, uniform,
};
use crate::tally::Tally;
use crate::{AlphaUpdate, Budget, Decision, NOISE_CHECKED_PLANS, Options, Simulator};
use rand::Rng;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Simulates `plan`. An action is drawn at every step even when something else decides it, so
/// paired and refined rollouts consume identical random streams. With `RECORD`, the actions are pushed to
/// `record`. With `roomy`, the closest approach counts room beyond the margin too
/// ([`Options::prefer_room`]).
pub(crate) fn rollout<S: Simulator, const RECORD: bool>(
    sim: &S,
    plan: &Plan,
    carried: &[Vec<u8>],
    record: &mut Vec<u8>,
    roomy: bool,
) -> Outcome {
    rollout_in::<S, RECORD, false>(sim, plan, carried, record, roomy, plan.rng)
}

/// [`rollout`], with the impulses drawn from `noise` instead of the plan's own stream when
/// `SEPARATE`: the plan takes the same actions wherever its world does not react, whatever
/// the noise draws, and the draws are the same for every plan flown with the same `noise`.
fn rollout_in<S: Simulator, const RECORD: bool, const SEPARATE: bool>(
    sim: &S,
    plan: &Plan,
    carried: &[Vec<u8>],
    record: &mut Vec<u8>,
    roomy: bool,
    mut noise: FastRng,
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
    let (mut steps, mut clear, mut closest) = (plan.h, plan.h, f64::INFINITY);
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
        let room = if SEPARATE {
            sim.step(&mut state, t, a, &mut noise)
        } else {
            sim.step(&mut state, t, a, &mut rng)
        };
        if room < 1.0 {
            clear = clear.min(t - 1);
            if room < 0.0 {
                steps = t - 1;
                break;
            }
        }
        // A plain compare: a NaN room (exactly at an edge without a margin) reads as clear.
        if room < closest {
            closest = room;
        }
    }
    if !roomy {
        closest = closest.min(1.0);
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

/// Mixed into a decision's seed for the noise of [`Search::check_noise`], so its draws are
/// not any sample's stream.
const NOISE_STREAMS: u64 = 0x6E6F_6973_7920_6472;

/// Ends the loop when the budget is spent.
pub(crate) struct Clock {
    deadline: Option<Instant>,
    left: Option<u64>,
    round: u64,
}

impl Clock {
    pub(crate) fn new(budget: Budget, start: Instant, round: usize) -> Clock {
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

    /// Whether `extra` more from now would run past a wall-clock budget (never with a
    /// sample budget).
    pub(crate) fn would_overrun(&self, extra: Duration) -> bool {
        self.deadline
            .is_some_and(|d| Instant::now().checked_add(extra).is_none_or(|end| end >= d))
    }

    /// How many samples the next round draws; None once the budget is spent.
    pub(crate) fn next_round(&mut self) -> Option<u64> {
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
pub(crate) struct Search<'a, S: Simulator> {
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
    pub(crate) fn new(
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
        let checked = if opts.noise_draws > 0 {
            NOISE_CHECKED_PLANS
        } else {
            1
        };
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
            tally: Tally::new(k, cap, opts.carry.max(1).max(checked)),
            buffer: Vec::new(),
            carried,
        }
    }

    /// Simulates the carried plans, extended to the current horizon with actions drawn from
    /// α's mean. They are tallied but, not being samples of the program, change neither α
    /// nor h.
    pub(crate) fn recheck(&mut self) {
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
            let outcome = rollout::<S, false>(
                self.sim,
                &plan,
                carried,
                &mut Vec::new(),
                self.opts.ranks_room(),
            );
            self.tally.absorb(&outcome);
        }
    }

    /// Draws and simulates `n` samples at the current α and h, then absorbs them in order.
    pub(crate) fn round(&mut self, n: u64) {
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
    /// action changed before it crashed (half the time among the 12 actions before the crash),
    /// or anywhere if it survived; otherwise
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
                    self.opts.ranks_room(),
                ));
            }
        } else {
            out.push(rollout::<S, false>(
                self.sim,
                &plan,
                self.carried,
                &mut Vec::new(),
                self.opts.ranks_room(),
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
        // Half the refinements change one of the 12 actions before the crash; the other half
        // any action before it, since a crash can be sealed many frames earlier (a flap in a
        // high gap that leaves the bird too little time to fall to a low one).
        let window = if rng.next_u64() & 1 == 0 {
            steps.clamp(1, 12)
        } else {
            steps.max(1)
        } as u64;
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

    /// Plans [`Search::check_noise`] will fly: what a wall-clock budget keeps time for.
    pub(crate) fn noise_check_plans(&self) -> u64 {
        (self.k * NOISE_CHECKED_PLANS * self.opts.noise_draws) as u64
    }

    /// Plans simulated so far.
    pub(crate) fn plans(&self) -> u64 {
        self.tally.samples
    }

    /// [`Options::noise_draws`]: flies each first action's best plans again in `noisy`, the
    /// same world with its noise drawn per step, and tallies per first action the most draws
    /// one of its plans survived. Draw j has the same noise for every plan, so the plans are
    /// compared on equal luck; each plan keeps its own aim, prefix and changed steps, and the
    /// pilot flies the rest from wherever the noise took the bird.
    pub(crate) fn check_noise(&mut self, noisy: &S) {
        let draws = self.opts.noise_draws as u64;
        let mut survived_by_first = [0u64; MAX_ACTIONS];
        let mut steps = 0u64;
        for (a, survived) in survived_by_first.iter_mut().enumerate().take(self.k) {
            for (_, plan) in self.tally.best[a].iter().take(NOISE_CHECKED_PLANS) {
                let mut survived_draws = 0;
                for j in 0..draws {
                    let noise = sample_rng(self.seed ^ NOISE_STREAMS, j);
                    let outcome = rollout_in::<S, false, true>(
                        noisy,
                        plan,
                        self.carried,
                        &mut Vec::new(),
                        false,
                        noise,
                    );
                    steps += outcome.steps as u64 + u64::from(!outcome.survived);
                    survived_draws += u64::from(outcome.survived);
                }
                *survived = (*survived).max(survived_draws);
            }
        }
        self.tally.plan_steps += steps;
        self.tally.noisy_survivors = Some(survived_by_first);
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

    pub(crate) fn into_decision(self, start: Instant) -> Decision {
        let t = &self.tally;
        let (action, fell_back) = t.choose(self.opts, self.h);
        let replay = |plan: &Plan| {
            let mut actions = Vec::with_capacity(plan.h);
            rollout::<S, true>(
                self.sim,
                plan,
                self.carried,
                &mut actions,
                self.opts.ranks_room(),
            );
            actions
        };
        let best_by_first: Vec<Vec<u8>> = (0..self.k)
            .map(|a| t.best[a].first().map_or_else(Vec::new, |(_, p)| replay(p)))
            .collect();
        // The best plan over all first actions is one of those (ties: the earlier action).
        let plan = (0..self.k)
            .filter_map(|a| t.best[a].first().map(|b| (b.0, a)))
            .fold(None::<(f64, usize)>, |best, b| match best {
                Some(x) if x.0 >= b.0 => Some(x),
                _ => Some(b),
            })
            .map_or_else(Vec::new, |(_, a)| best_by_first[a].clone());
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
            value_by_first: t.longest[..self.k].to_vec(),
            noisy_by_first: t
                .noisy_survivors
                .map_or_else(Vec::new, |n| n[..self.k].to_vec()),
            best_by_first,
            chances: Vec::new(),
            measured_chances: Vec::new(),
            pass_age: None,
            overruled: false,
            fell_back,
            plan_steps: t.plan_steps,
            elapsed_ns: start.elapsed().as_nanos() as u64,
        }
    }
}
