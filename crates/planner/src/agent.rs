//! PB agents: the observer, the fitted model and Algorithm 1 wired into a
//! [`flappy::agents::Agent`].

use crate::flappy_sim::{FlappySim, NoiseSpread};
use crate::record::{Recorder, Trajectory};
use crate::survival::{CHANCE_TIE, NoisyDynamics, REPASS_FRAMES, SurvivalGrid};
use crate::{Budget, Decision, DecisionRule, Impulses, Options, decide_checked};
use flappy::agents::{Agent, AgentStats};
use flappy::render::FrameStack;
use flappy::{Action, Observation, splitmix64};
use physics::Observer;
use std::time::Instant;

/// Where α comes from before sampling.
pub trait Prior: Send {
    /// A short name for tables (`uniform`, `cnn`).
    fn name(&self) -> String;
    /// Whether the prior looks at the stacked frames φ(s).
    fn needs_frames(&self) -> bool;
    /// Writes α (positive, one per action) for the current state into `alpha`.
    fn alpha(&mut self, obs: &Observation, frames: Option<&FrameStack>, alpha: &mut [f64]);
}

/// α₀ for every action: PB-Uniform (α = all ones is the paper's choice).
#[derive(Clone, Copy, Debug)]
pub struct UniformPrior {
    /// α₀.
    pub alpha0: f64,
}

impl Prior for UniformPrior {
    fn name(&self) -> String {
        "uniform".into()
    }
    fn needs_frames(&self) -> bool {
        false
    }
    fn alpha(&mut self, _obs: &Observation, _frames: Option<&FrameStack>, alpha: &mut [f64]) {
        alpha.fill(self.alpha0);
    }
}

/// Another prior with its α scaled to sum to `total`: which actions the prior favours is
/// kept, how tightly θ ~ Dirichlet(α) gathers around that is set here. A prior trained on
/// action counts over Δ frames has Σα ≈ Δ, far tighter than α = (1, 1), so this separates
/// what the prior knows from how sure it is.
pub struct Rescaled {
    /// The prior whose proportions are kept.
    pub inner: Box<dyn Prior>,
    /// Σα after scaling (positive and finite).
    pub total: f64,
}

impl Prior for Rescaled {
    fn name(&self) -> String {
        format!("{}-sum{}", self.inner.name(), self.total)
    }
    fn needs_frames(&self) -> bool {
        self.inner.needs_frames()
    }
    fn alpha(&mut self, obs: &Observation, frames: Option<&FrameStack>, alpha: &mut [f64]) {
        self.inner.alpha(obs, frames, alpha);
        let sum: f64 = alpha.iter().sum();
        // The inner prior's α is positive, so the sum is too; the guard keeps α valid anyway.
        if sum.is_finite() && sum > 0.0 {
            for a in alpha.iter_mut() {
                *a = (*a * self.total / sum).max(f64::MIN_POSITIVE);
            }
        }
    }
}

/// Receives every decision (traces, viewers).
pub type DecisionSink = Box<dyn FnMut(&Decision, &Observer) + Send>;

/// One survival pass and the frames it serves ([`Options::survival_grid`]).
struct SurvivalPass {
    /// The frame whose world the pass stepped from (its step 0).
    frame: u64,
    /// Where the newest pipe on screen was at the last frame this pass served (−∞ for
    /// none): pipes only move left, so a newest pipe further right than a frame ago is a new
    /// one, which calls for a new pass. It is tracked frame by frame, not kept from the
    /// pass's own frame: where the spacing is a whole number of frames of pipe motion (the
    /// dqn rules: 144 px at 4 px a frame) each new pipe first shows at the very x its
    /// predecessor did.
    newest_x: f64,
    grid: SurvivalGrid,
}

impl SurvivalPass {
    /// Whether the pass no longer serves `frame`: a new pipe (its newest pipe is further
    /// right than `newest_x`), [`REPASS_FRAMES`] since it ran, or a fit (`now`) that has
    /// moved.
    fn is_stale(&self, frame: u64, newest_x: f64, now: &NoisyDynamics) -> bool {
        newest_x > self.newest_x
            || frame - self.frame >= REPASS_FRAMES as u64
            || !self.grid.dynamics().serves(now)
    }
}

/// `pass`, emptied where it no longer serves `frame` under `now` (or where there is no
/// `now`: the world runs no pass).
fn drop_stale(
    pass: &mut Option<SurvivalPass>,
    frame: u64,
    newest_x: f64,
    now: Option<&NoisyDynamics>,
) {
    if now.is_none_or(|now| {
        pass.as_ref()
            .is_some_and(|p| p.is_stale(frame, newest_x, now))
    }) {
        *pass = None;
    }
}

/// Whether the survival pass overrules the sampled first action `chosen`: the other's chance
/// must beat it by more than `margin` ([`Options::survival_margin`], and never by less than
/// [`CHANCE_TIE`]). With `measured`, the chances of a second pass with the noise as measured
/// ([`Options::measured_noise_check`]), that holds for the mean chance over the two passes,
/// each weighed alike: where the measured pass ties, the bound's ranking stands; where the
/// bound's chances are all small, its ranking weighs little. The margin applies to the mean, so
/// to twice that on the sums, while a margin of 0 keeps the tie on the sums as it is.
fn overrules(bound: &[f64; 2], measured: Option<&[f64; 2]>, chosen: usize, margin: f64) -> bool {
    let other = 1 - chosen;
    match measured {
        None => bound[chosen] + margin.max(CHANCE_TIE) < bound[other],
        Some(seen) => {
            bound[chosen] + seen[chosen] + (2.0 * margin).max(CHANCE_TIE)
                < bound[other] + seen[other]
        }
    }
}

/// The newest pipe's x (−∞ with none on screen).
fn newest_pipe_x(obs: &Observation) -> f64 {
    obs.pipes().last().map_or(f64::NEG_INFINITY, |p| p.x)
}

/// A probabilistic-programming bot.
pub struct PbAgent {
    name: String,
    prior: Box<dyn Prior>,
    options: Options,
    budget: Budget,
    observer: Observer,
    seed: u64,
    frame: u64,
    last_action: Option<usize>,
    /// The previous decision's best plans that began with the action taken, shifted to start
    /// at the next frame.
    carried: Vec<Vec<u8>>,
    stats: AgentStats,
    sink: Option<DecisionSink>,
    /// Rollouts per decision whose trajectories are kept for viewers (0: none).
    record_plans: usize,
    plans: Vec<Trajectory>,
    /// The last decision, kept only when recording plans (viewers read it).
    last: Option<Decision>,
    /// The survival pass serving this frame, if any: the noise at its bounds.
    survival: Option<SurvivalPass>,
    /// The pass with the noise as measured, run only where the bound's would overrule
    /// ([`Options::measured_noise_check`]), and kept while it serves.
    survival_measured: Option<SurvivalPass>,
}

impl PbAgent {
    /// A bot named `name` (e.g. `pb-uniform`) with the given prior, planner options and
    /// budget.
    pub fn new(name: &str, prior: Box<dyn Prior>, options: Options, budget: Budget) -> PbAgent {
        PbAgent {
            name: name.to_string(),
            prior,
            options,
            budget,
            observer: Observer::new(),
            seed: 0,
            frame: 0,
            last_action: None,
            carried: Vec::new(),
            stats: AgentStats::default(),
            sink: None,
            record_plans: 0,
            plans: Vec::new(),
            last: None,
            survival: None,
            survival_measured: None,
        }
    }

    /// Keeps the imagined trajectories of the first `limit` rollouts of each decision (see
    /// [`PbAgent::last_plans`]); the decisions themselves do not change.
    pub fn with_plan_recording(mut self, limit: usize) -> PbAgent {
        self.record_plans = limit;
        self
    }

    /// The last decision (only kept with [`PbAgent::with_plan_recording`]).
    pub fn last_decision(&self) -> Option<&Decision> {
        self.last.as_ref()
    }

    /// The recorded plans of the last decision.
    pub fn last_plans(&self) -> &[Trajectory] {
        &self.plans
    }

    /// Calls `sink` after every decision.
    pub fn with_sink(mut self, sink: DecisionSink) -> PbAgent {
        self.sink = Some(sink);
        self
    }

    /// The observer (and so the fitted model).
    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    /// The observer, to tell it what the game says about itself (protocol hints).
    pub fn observer_mut(&mut self) -> &mut Observer {
        &mut self.observer
    }

    /// Judges `decision` by the survival pass, running a new pass where the last one is
    /// stale (a new pipe, [`REPASS_FRAMES`] since, or a fit that has moved: `sim` is this
    /// decision's world), and takes the other action where its chance is clearly higher
    /// (and, with [`Options::measured_noise_check`], its mean chance over that pass and one
    /// with the noise as measured is too).
    /// The passes' time counts in the decision's.
    fn check_survival(
        &mut self,
        obs: &Observation,
        sim: &FlappySim,
        options: &Options,
        decision: &mut Decision,
    ) {
        let start = Instant::now();
        let newest_x = newest_pipe_x(obs);
        let model = self.observer.model();
        let bound = sim.noisy_dynamics(model, NoiseSpread::Bound);
        let measured = sim.noisy_dynamics(model, NoiseSpread::Measured);
        drop_stale(&mut self.survival, self.frame, newest_x, bound.as_ref());
        drop_stale(
            &mut self.survival_measured,
            self.frame,
            newest_x,
            measured.as_ref(),
        );
        if bound.is_some() && self.survival.is_none() {
            self.survival = self.new_pass(obs, options, newest_x, NoiseSpread::Bound);
        }
        for pass in [&mut self.survival, &mut self.survival_measured]
            .into_iter()
            .flatten()
        {
            pass.newest_x = newest_x;
        }
        if let Some(chances) = self.chances(obs, options, NoiseSpread::Bound) {
            let chosen = decision.action.min(1);
            let other = 1 - chosen;
            let margin = options.survival_margin;
            let mut overrule = overrules(&chances, None, chosen, margin);
            // Where the bound is the measured noise to within what a pass serves, the second
            // pass would say the same.
            let distinct = matches!((&bound, &measured), (Some(b), Some(m)) if !b.serves(m));
            if overrule && options.measured_noise_check && distinct {
                if self.survival_measured.is_none() {
                    self.survival_measured =
                        self.new_pass(obs, options, newest_x, NoiseSpread::Measured);
                }
                if let Some(seen) = self.chances(obs, options, NoiseSpread::Measured) {
                    overrule = overrules(&chances, Some(&seen), chosen, margin);
                    decision.measured_chances = seen.to_vec();
                }
            }
            if overrule {
                decision.action = other;
                decision.overruled = true;
                // What the next decision carries must begin with what is done now.
                decision.kept = decision
                    .best_by_first
                    .get(other)
                    .filter(|p| !p.is_empty())
                    .cloned()
                    .into_iter()
                    .take(options.carry)
                    .collect();
            }
            decision.chances = chances.to_vec();
            decision.pass_age = self
                .survival
                .as_ref()
                .map(|p| (self.frame - p.frame) as usize);
        }
        decision.elapsed_ns += start.elapsed().as_nanos() as u64;
    }

    /// A survival pass from this frame's world (`obs`), its noise at `spread`, serving the
    /// next [`REPASS_FRAMES`] frames.
    fn new_pass(
        &self,
        obs: &Observation,
        options: &Options,
        newest_x: f64,
        spread: NoiseSpread,
    ) -> Option<SurvivalPass> {
        // Far enough that every frame it serves still sees its own horizon.
        let longer = Options {
            horizon_cap: options.horizon_cap + REPASS_FRAMES,
            ..*options
        };
        let world = FlappySim::new(&self.observer, obs, &longer);
        world
            .survival_grid(self.observer.model(), REPASS_FRAMES + 1, spread)
            .map(|grid| SurvivalPass {
                frame: self.frame,
                newest_x,
                grid,
            })
    }

    /// Each first action's chance by the pass at `spread` serving this frame (`None`
    /// without one, or past its kept steps).
    fn chances(
        &self,
        obs: &Observation,
        options: &Options,
        spread: NoiseSpread,
    ) -> Option<[f64; 2]> {
        let pass = match spread {
            NoiseSpread::Bound => self.survival.as_ref(),
            NoiseSpread::Measured => self.survival_measured.as_ref(),
        }?;
        let step = (self.frame - pass.frame) as usize;
        let velocity = self.observer.velocity();
        if options.exact_first_move {
            pass.grid.exact_chances(step, obs.bird.y, velocity)
        } else {
            pass.grid.chances(step, obs.bird.y, velocity)
        }
    }
}

impl Agent for PbAgent {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn needs_frames(&self) -> bool {
        self.prior.needs_frames()
    }

    fn reset(&mut self, seed: u64, first: &Observation) {
        self.seed = seed;
        self.frame = 0;
        self.last_action = None;
        self.carried.clear();
        self.survival = None;
        self.survival_measured = None;
        self.stats = AgentStats::default();
        self.observer.new_game(first);
    }

    fn act(&mut self, obs: &Observation, frames: Option<&FrameStack>) -> Action {
        if let Some(a) = self.last_action {
            self.observer.observe(a, obs);
        }
        let prior_start = Instant::now();
        let mut alpha = [0.0; Action::COUNT];
        self.prior.alpha(obs, frames, &mut alpha);
        let prior_ns = prior_start.elapsed().as_nanos() as u64;
        let model = self.observer.model();
        let options = self
            .options
            .in_world(model.pipe_spacing.mean, model.pipe_speed.mean);
        let sim = FlappySim::new(&self.observer, obs, &options);
        let noisy = (options.noise_draws > 0
            && options.decision == DecisionRule::Longest
            && options.impulses == Impulses::Mean)
            .then(|| sim.noisy_twin(&self.observer))
            .flatten();
        let seed = splitmix64(self.seed ^ splitmix64(self.frame));
        let mut decision = if self.record_plans > 0 {
            let recorder = Recorder::new(&sim, self.record_plans, |s| s.y);
            let noisy = noisy.as_ref().map(|n| Recorder::new(n, 0, |s| s.y));
            let d = decide_checked(
                &recorder,
                noisy.as_ref(),
                &alpha,
                self.budget,
                &options,
                seed,
                &self.carried,
            );
            self.plans = recorder.into_trajectories();
            d
        } else {
            decide_checked(
                &sim,
                noisy.as_ref(),
                &alpha,
                self.budget,
                &options,
                seed,
                &self.carried,
            )
        };
        if options.survival_grid {
            self.check_survival(obs, &sim, &options, &mut decision);
        }
        self.stats.decisions += 1;
        self.stats.decision_ns += decision.elapsed_ns;
        self.stats.prior_ns += prior_ns;
        self.stats.samples += decision.samples;
        self.stats.survivors += decision.survivors;
        if let Some(sink) = self.sink.as_mut() {
            sink(&decision, &self.observer);
        }
        self.frame += 1;
        self.last_action = Some(decision.action);
        if self.record_plans > 0 {
            self.last = Some(decision.clone());
        }
        // The kept plans begin with what we do now; the next decision starts one frame on.
        self.carried.clear();
        self.carried.extend(
            decision
                .kept
                .iter()
                .filter(|p| p.len() > 1)
                .map(|p| p[1..].to_vec()),
        );
        Action::from_index(decision.action)
    }

    fn stats(&self) -> AgentStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::overrules;

    #[test]
    fn a_margin_of_zero_still_ties_the_pass_rounding() {
        assert!(!overrules(&[1.0, 1.0 - 5e-7], None, 1, 0.0));
        assert!(!overrules(&[1.0 - 5e-7, 1.0], None, 0, 0.0));
        assert!(overrules(&[0.5, 0.6], None, 0, 0.0));
        // On the two passes' sums the tie is the same 1e-6, as before the margin reached them.
        assert!(!overrules(
            &[0.5, 0.5 + 6e-7],
            Some(&[0.3, 0.3 + 3e-7]),
            0,
            0.0
        ));
        assert!(overrules(
            &[0.5, 0.5 + 6e-7],
            Some(&[0.3, 0.3 + 6e-7]),
            0,
            0.0
        ));
    }

    #[test]
    fn a_set_margin_holds_for_the_mean_over_the_two_passes() {
        let bound = [0.1, 0.5];
        assert!(overrules(&bound, None, 0, 0.2));
        assert!(!overrules(&bound, None, 0, 0.4));
        // Mean edge 0.25 of the other action: above a margin of 0.2, below one of 0.3.
        assert!(overrules(&bound, Some(&[0.8, 0.9]), 0, 0.2));
        assert!(!overrules(&bound, Some(&[0.8, 0.9]), 0, 0.3));
        // Mean edge 0.15: the bound's 0.4 alone clears a margin of 0.2, the mean does not.
        assert!(!overrules(&bound, Some(&[0.8, 0.7]), 0, 0.2));
        assert!(overrules(&bound, Some(&[0.8, 0.7]), 0, 0.1));
        // The same for a sampled flap.
        assert!(!overrules(&[0.5, 0.1], Some(&[0.7, 0.8]), 1, 0.2));
    }
}
