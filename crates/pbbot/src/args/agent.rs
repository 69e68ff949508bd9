//! Which agent plays and, for the planners, how: `--agent`, `--mode`, the budget and every
//! planner option, checked once before any game starts.

use super::{DEFAULT_A3C, DEFAULT_PRIOR, MAX_BUDGET_MS, MAX_BUDGET_SAMPLES, check_count, shipped};
use agents::{AgentKind, AgentSpec, Models};
use anyhow::{Result, bail};
use clap::Args;
use flappy::agents::Agent;
use flappy::shown_number;
use planner::agent::PbAgent;
use planner::{
    AlphaUpdate, Budget, DecisionRule, Fallback, Impulses, Mode, Options, UnseenPipes, Viability,
};
use std::path::PathBuf;

/// Which agent and, for PB agents, how it plans.
#[derive(Args, Clone)]
pub(crate) struct AgentArgs {
    /// idle | random (flaps with probability 0.1; random:P with P) | flap-every-N | pb-uniform | pb-cnn | a3c
    #[arg(long, default_value = "pb-uniform")]
    pub agent: String,
    /// The trained network of `a3c` (from `pbbot train-a3c`).
    #[arg(long, value_name = "FILE", default_value = DEFAULT_A3C)]
    pub model: PathBuf,
    /// `a3c`: sample actions from π instead of playing greedily.
    #[arg(long)]
    pub sample: bool,
    /// The CNN prior of `pb-cnn` (safetensors checkpoint).
    #[arg(long, value_name = "FILE", default_value = DEFAULT_PRIOR)]
    pub prior: PathBuf,
    /// Planner mode: `paper` is Algorithm 1 as printed; `improved` adds our changes.
    #[arg(long, value_enum, default_value = "improved")]
    pub mode: Mode,
    /// ε: wall-clock budget per decision in milliseconds (the paper's mode) [default: 1.5].
    #[arg(long, conflicts_with = "budget_samples")]
    pub budget_ms: Option<f64>,
    /// N: plans sampled per decision (deterministic for a seed on any machine).
    #[arg(long)]
    pub budget_samples: Option<u64>,
    /// c: initial simulation horizon in frames [paper: 20, improved: 60].
    #[arg(long)]
    pub horizon: Option<usize>,
    /// δ: horizon growth per surviving plan [mode default: 1].
    #[arg(long)]
    pub horizon_step: Option<usize>,
    /// Horizon cap in frames [mode default: 90].
    #[arg(long)]
    pub horizon_cap: Option<usize>,
    /// α₀ of the uniform prior.
    #[arg(long, default_value_t = 1.0)]
    pub alpha0: f64,
    /// Scale the prior's α to sum to S, keeping its proportions (PB-CNN's sums to about Δ =
    /// 20; α = (1, 1) sums to 2).
    #[arg(long, value_name = "S")]
    pub prior_sum: Option<f64>,
    /// Override: α update rule.
    #[arg(long, value_enum)]
    pub alpha_update: Option<AlphaUpdate>,
    /// Override: decision rule.
    #[arg(long, value_enum)]
    pub decision: Option<DecisionRule>,
    /// Override: fallback when no plan survives (count, rate and longest rules).
    #[arg(long, value_enum)]
    pub fallback: Option<Fallback>,
    /// Override: K of the quantile rule (H* is the horizon at least K plans reached).
    #[arg(long)]
    pub quantile: Option<usize>,
    /// Override: common random numbers across first actions (true/false).
    #[arg(long)]
    pub paired: Option<bool>,
    /// Override: plans carried over from the previous decision (0 = none).
    #[arg(long)]
    pub carry: Option<usize>,
    /// Override: impulses imagined as one Gaussian draw per step (sampled) or at their mean
    /// with a clearance margin (mean).
    #[arg(long, value_enum)]
    pub impulses: Option<Impulses>,
    /// Override: z of the clearance margin (z · the fitted noise's spread over a flap's rise).
    #[arg(long)]
    pub clearance: Option<f64>,
    /// Override: pipes not yet on screen drawn per rollout from the gaps seen (draw) or as the
    /// span of every gap seen (span).
    #[arg(long, value_enum)]
    pub unseen: Option<UnseenPipes>,
    /// Override: fraction of samples that refine the best plans so far (0..1).
    #[arg(long)]
    pub refine: Option<f64>,
    /// Override: fraction of sampled plans handed to a closed-loop pilot after a short sampled
    /// prefix; the rest stay open-loop (0..1; 0 = none, the paper).
    #[arg(long)]
    pub pilot: Option<f64>,
    /// Override: longest sampled prefix of a piloted plan after its first action (frames).
    #[arg(long)]
    pub prefix: Option<usize>,
    /// Override: a horizon in world terms: the cap grows to the frames the fitted pipes take
    /// to move this many spacings, where that is longer (0 = frames as given, the paper).
    #[arg(long, value_name = "PIPES")]
    pub horizon_pipes: Option<f64>,
    /// Override: the pilot defers to a backward pass over the whole horizon where its action
    /// leads somewhere no course survives and the other does not: off, on, or auto (on where
    /// the fit has measured no noise); true/false read as on/off.
    #[arg(long, value_enum)]
    pub viability: Option<Viability>,
    /// Override: clear plans are ranked by how much room beyond the clearance margin they
    /// keep, instead of tying (true/false; only noisy fits have margins).
    #[arg(long)]
    pub prefer_room: Option<bool>,
    /// Override: the cap on the clearance margin above is soft: steps between the capped and
    /// the uncapped margin are clear but ranked by the px beyond the cap (true/false).
    #[arg(long)]
    pub soft_cap: Option<bool>,
    /// Override: the margin below grows since the last flap wherever a flap there would
    /// lead where no course survives, instead of one frame's spread (true/false).
    #[arg(long)]
    pub checked_correction: Option<bool>,
    /// Override: fly each first action's best plans again this many times with the fitted
    /// noise drawn per step; of first actions whose best plans tie, prefer the one whose
    /// plans survive the most (0 = off; at most 1024).
    #[arg(long, value_name = "K")]
    pub noise_draws: Option<usize>,
    /// Override: a course's margin counts the flap's noise only from its first flap; before
    /// it, gravity's spread alone, since the velocity now is seen (true/false).
    #[arg(long)]
    pub margin_from_first_flap: Option<bool>,
    /// Override: a margin's height spread stops growing where the fitted terminal speed caps
    /// the fall (true/false).
    #[arg(long)]
    pub terminal_spread: Option<bool>,
    /// Override: a backward pass over a grid of heights and velocities gives each first
    /// action's chance to survive under the fitted noise, and overrules the sampled choice
    /// where the other action's is clearly higher (true/false).
    #[arg(long)]
    pub survival_grid: Option<bool>,
    /// Override: how much more likely to survive, by the survival pass, the other first
    /// action must be to overrule the sampled choice (a chance in [0, 1]; default 0: the
    /// likelier action).
    #[arg(long, value_name = "P")]
    pub survival_margin: Option<f64>,
    /// Override: the survival pass takes the chance over the next unseen pipe's gap (the gaps
    /// seen, known once that pipe is on screen) instead of the span of the gaps seen
    /// (true/false).
    #[arg(long)]
    pub expect_unseen_gap: Option<bool>,
    /// Override: the survival pass judges each action's first move by the noise's exact
    /// chance to keep the bird clear of the next frame's obstacles (true/false).
    #[arg(long)]
    pub exact_first_move: Option<bool>,
    /// Override: the survival pass overrules the sampled choice only where the other action's
    /// mean chance over it and a second pass, with the noise as measured rather than at its
    /// 99% bound, is the higher (true/false).
    #[arg(long)]
    pub measured_noise_check: Option<bool>,
    /// Override: the survival pass also runs where the fit has measured no noise and the flap
    /// adds to the velocity, where the viability pass cannot run (true/false).
    #[arg(long)]
    pub survival_without_noise: Option<bool>,
    /// Samples per synchronous round (α and h update between rounds).
    #[arg(long)]
    pub round: Option<usize>,
    /// Spread each round's samples over all cores.
    #[arg(long)]
    pub parallel_samples: bool,
}

impl AgentArgs {
    /// The agent named by `--agent`.
    pub(crate) fn kind(&self) -> Result<AgentKind> {
        Ok(self.agent.parse()?)
    }

    pub(crate) fn budget(&self) -> Result<Budget> {
        Ok(match (self.budget_ms, self.budget_samples) {
            (Some(ms), _) => {
                if !(ms.is_finite() && ms > 0.0 && ms <= MAX_BUDGET_MS) {
                    bail!(
                        "--budget-ms must be a positive number of milliseconds up to {MAX_BUDGET_MS}, got {}",
                        shown_number(ms)
                    );
                }
                Budget::Millis(ms)
            }
            (None, Some(n)) => {
                check_count("--budget-samples", n, MAX_BUDGET_SAMPLES)?;
                Budget::Samples(n)
            }
            (None, None) => Budget::Millis(1.5),
        })
    }

    pub(crate) fn options(&self) -> Result<Options> {
        let mut o = Options::for_mode(self.mode);
        if let Some(c) = self.horizon {
            o.initial_horizon = c;
        }
        if let Some(d) = self.horizon_step {
            o.horizon_step = d;
        }
        if let Some(cap) = self.horizon_cap {
            o.horizon_cap = cap;
        }
        if o.initial_horizon == 0 || o.horizon_cap == 0 {
            bail!("--horizon and --horizon-cap must be at least 1");
        }
        if o.horizon_cap > 10_000 {
            bail!("--horizon-cap must be at most 10000 frames");
        }
        o.alpha_update = self.alpha_update.unwrap_or(o.alpha_update);
        o.decision = self.decision.unwrap_or(o.decision);
        o.fallback = self.fallback.unwrap_or(o.fallback);
        o.paired_first_action = self.paired.unwrap_or(o.paired_first_action);
        o.carry = self.carry.unwrap_or(o.carry);
        o.impulses = self.impulses.unwrap_or(o.impulses);
        o.unseen = self.unseen.unwrap_or(o.unseen);
        o.viability = self.viability.unwrap_or(o.viability);
        o.prefer_room = self.prefer_room.unwrap_or(o.prefer_room);
        o.soft_cap = self.soft_cap.unwrap_or(o.soft_cap);
        o.checked_correction = self.checked_correction.unwrap_or(o.checked_correction);
        o.margin_from_first_flap = self
            .margin_from_first_flap
            .unwrap_or(o.margin_from_first_flap);
        o.terminal_spread = self.terminal_spread.unwrap_or(o.terminal_spread);
        o.survival_grid = self.survival_grid.unwrap_or(o.survival_grid);
        o.expect_unseen_gap = self.expect_unseen_gap.unwrap_or(o.expect_unseen_gap);
        o.exact_first_move = self.exact_first_move.unwrap_or(o.exact_first_move);
        o.measured_noise_check = self.measured_noise_check.unwrap_or(o.measured_noise_check);
        o.survival_without_noise = self
            .survival_without_noise
            .unwrap_or(o.survival_without_noise);
        if let Some(f) = self.pilot {
            if !(0.0..=1.0).contains(&f) {
                bail!(
                    "--pilot must be a fraction in [0, 1], got {}",
                    shown_number(f)
                );
            }
            o.pilot = f;
        }
        if let Some(p) = self.prefix {
            if p > o.horizon_cap {
                bail!(
                    "--prefix must be at most the horizon cap ({}), got {p}",
                    o.horizon_cap
                );
            }
            o.prefix = p;
        }
        if let Some(p) = self.horizon_pipes {
            if !(p.is_finite() && (0.0..=100.0).contains(&p)) {
                bail!(
                    "--horizon-pipes must be a number of pipes in [0, 100], got {}",
                    shown_number(p)
                );
            }
            o.horizon_pipes = p;
        }
        if let Some(r) = self.refine {
            if !(0.0..=1.0).contains(&r) {
                bail!(
                    "--refine must be a fraction in [0, 1], got {}",
                    shown_number(r)
                );
            }
            o.refine = r;
        }
        if let Some(k) = self.quantile {
            if k == 0 {
                bail!("--quantile must be at least 1");
            }
            o.quantile = k;
        }
        if let Some(z) = self.clearance {
            if !(z.is_finite() && (0.0..=10.0).contains(&z)) {
                bail!(
                    "--clearance must be a number in [0, 10], got {}",
                    shown_number(z)
                );
            }
            o.clearance = z;
        }
        if let Some(p) = self.survival_margin {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                bail!(
                    "--survival-margin must be a chance in [0, 1], got {}",
                    shown_number(p)
                );
            }
            o.survival_margin = p;
        }
        if let Some(k) = self.noise_draws {
            if k > 1024 {
                bail!("--noise-draws must be at most 1024, got {k}");
            }
            o.noise_draws = k;
        }
        if o.carry > 64 {
            bail!("--carry must be at most 64 plans");
        }
        if let Some(r) = self.round {
            if r == 0 {
                bail!("--round must be at least 1");
            }
            o.round = r;
        }
        o.parallel = self.parallel_samples;
        Ok(o)
    }

    /// The agent these flags describe, every flag checked.
    pub(crate) fn spec(&self) -> Result<AgentSpec> {
        let kind = self.kind()?;
        agents::positive("--alpha0", self.alpha0)?;
        if let Some(sum) = self.prior_sum {
            agents::positive("--prior-sum", sum)?;
        }
        Ok(AgentSpec {
            kind,
            options: self.options()?,
            budget: self.budget()?,
            alpha0: self.alpha0,
            prior_sum: self.prior_sum,
            sample: self.sample,
        })
    }

    /// The networks the agent plays with, loaded once here so a bad model file fails before
    /// any game starts.
    fn models(&self, kind: AgentKind) -> Result<Models> {
        Ok(Models::for_agent(
            kind,
            &shipped(&self.prior),
            &shipped(&self.model),
        )?)
    }

    /// A factory of fresh agents (one per game), validating every flag up front.
    pub(crate) fn factory(&self) -> Result<Box<dyn Fn() -> Box<dyn Agent> + Sync>> {
        let spec = self.spec()?;
        let models = self.models(spec.kind)?;
        spec.build(&models)?;
        Ok(Box::new(move || {
            spec.build(&models)
                .expect("the same spec and models built an agent above")
        }))
    }

    /// A factory of PB agents for `pb-uniform` / `pb-cnn` (None for other agents).
    pub(crate) fn pb_maker(&self) -> Result<Option<Box<dyn Fn() -> PbAgent + Sync>>> {
        let spec = self.spec()?;
        if !spec.kind.is_planner() {
            return Ok(None);
        }
        let models = self.models(spec.kind)?;
        spec.planner(&models)?;
        Ok(Some(Box::new(move || {
            spec.planner(&models)
                .expect("the same spec and models built a planner above")
        })))
    }

    /// The mode, budget and options of a planner's results (all None for other agents).
    pub(crate) fn labels(&self) -> Result<crate::summary::Labels> {
        if self.kind()?.is_planner() {
            Ok((
                Some(agents::mode_name(self.mode).to_string()),
                Some(agents::budget_label(self.budget()?)),
                Some(self.options()?),
            ))
        } else {
            Ok((None, None, None))
        }
    }
}

impl AgentArgs {
    /// Flags for `agent` with every other option at its default.
    pub(crate) fn parse_agent(agent: &str, mode: Mode, budget_ms: f64) -> AgentArgs {
        AgentArgs {
            agent: agent.to_string(),
            prior: PathBuf::from(DEFAULT_PRIOR),
            model: PathBuf::from(DEFAULT_A3C),
            sample: false,
            mode,
            budget_ms: Some(budget_ms),
            budget_samples: None,
            horizon: None,
            horizon_step: None,
            horizon_cap: None,
            alpha0: 1.0,
            prior_sum: None,
            alpha_update: None,
            decision: None,
            fallback: None,
            quantile: None,
            paired: None,
            carry: None,
            impulses: None,
            clearance: None,
            unseen: None,
            refine: None,
            pilot: None,
            prefix: None,
            horizon_pipes: None,
            viability: None,
            prefer_room: None,
            soft_cap: None,
            checked_correction: None,
            noise_draws: None,
            margin_from_first_flap: None,
            terminal_spread: None,
            survival_grid: None,
            survival_margin: None,
            expect_unseen_gap: None,
            exact_first_move: None,
            measured_noise_check: None,
            survival_without_noise: None,
            round: None,
            parallel_samples: false,
        }
    }
}
