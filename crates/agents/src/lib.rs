//! One vocabulary for every agent, used by the CLI, the experiment grid, the viewer, the
//! protocol server and the Python package: an [`AgentKind`] names the player
//! (`pb-uniform`, `pb-cnn`, `a3c`, `idle`, `random[:P]`, `flap-every-N`) and reads and writes
//! that name; an [`AgentSpec`] adds how a planner plans (its [`Options`], [`Budget`] and
//! α₀); [`Models`] holds the networks, loaded once so a bad file fails before any game; and
//! [`AgentSpec::build`] is the one place an agent is made.
//!
//! ```
//! use agents::{AgentKind, AgentSpec, Models};
//! let spec = AgentSpec::new("pb-uniform".parse().unwrap());
//! let agent = spec.build(&Models::default()).unwrap();
//! assert_eq!(agent.name(), "pb-uniform");
//! assert_eq!("flap-every-9".parse::<AgentKind>().unwrap(), AgentKind::FlapEvery(9));
//! ```

use flappy::agents::{Agent, FlapEvery, Idle, RandomAgent};
use planner::agent::{PbAgent, Prior, Rescaled, UniformPrior};
use planner::{Budget, Mode, Options};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// Why an agent cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// Not an agent name.
    #[error("{0}")]
    Name(String),
    /// A value out of range; the message names the setting.
    #[error("{0}")]
    Setting(String),
    /// The agent needs a network that was not loaded.
    #[error("{0} needs its model, which was not loaded")]
    MissingModel(AgentKind),
    /// A model file that cannot be read or is not a model.
    #[error("{0}")]
    ModelFile(String),
}

/// `x` if it is a positive, finite number (α₀, a prior's Σα); otherwise an error naming
/// `field` as the caller spells it (`--alpha0`, `prior_sum`, …).
pub fn positive(field: &str, x: f64) -> Result<f64, AgentError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(AgentError::Setting(format!(
            "{field} must be a positive number, got {}",
            flappy::shown_number(x)
        )))
    }
}

/// Who plays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AgentKind {
    /// Never flaps.
    Idle,
    /// Flaps with this probability each frame.
    Random(f64),
    /// Flaps every N frames.
    FlapEvery(u64),
    /// Algorithm 1 with α = α₀ (all ones by default).
    PbUniform,
    /// Algorithm 1 with α from the CNN prior.
    PbCnn,
    /// The A3C policy network.
    A3c,
}

impl AgentKind {
    /// The names the parser takes, for help texts.
    pub const SYNTAX: &'static str = "idle, random[:P], flap-every-N, pb-uniform, pb-cnn, a3c";

    /// Whether it plans (PB-Uniform or PB-CNN).
    pub fn is_planner(self) -> bool {
        matches!(self, AgentKind::PbUniform | AgentKind::PbCnn)
    }
}

impl FromStr for AgentKind {
    type Err = AgentError;

    fn from_str(name: &str) -> Result<AgentKind, AgentError> {
        if let Some(rest) = name.strip_prefix("flap-every-") {
            return rest
                .parse()
                .ok()
                .filter(|n| *n >= 1)
                .map(AgentKind::FlapEvery)
                .ok_or_else(|| {
                    AgentError::Name(format!(
                        "bad agent `{name}`: expected flap-every-N with N ≥ 1"
                    ))
                });
        }
        if let Some(p) = name.strip_prefix("random:") {
            return p
                .parse::<f64>()
                .ok()
                .filter(|p| (0.0..=1.0).contains(p))
                .map(AgentKind::Random)
                .ok_or_else(|| {
                    AgentError::Name(format!(
                        "bad agent `{name}`: expected random:P with 0 ≤ P ≤ 1"
                    ))
                });
        }
        Ok(match name {
            "idle" => AgentKind::Idle,
            "random" => AgentKind::Random(0.1),
            "pb-uniform" => AgentKind::PbUniform,
            "pb-cnn" => AgentKind::PbCnn,
            "a3c" => AgentKind::A3c,
            other => {
                return Err(AgentError::Name(format!(
                    "unknown agent `{other}` (expected {})",
                    AgentKind::SYNTAX
                )));
            }
        })
    }
}

impl fmt::Display for AgentKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AgentKind::Idle => write!(f, "idle"),
            AgentKind::Random(p) if *p == 0.1 => write!(f, "random"),
            AgentKind::Random(p) => write!(f, "random:{p}"),
            AgentKind::FlapEvery(n) => write!(f, "flap-every-{n}"),
            AgentKind::PbUniform => write!(f, "pb-uniform"),
            AgentKind::PbCnn => write!(f, "pb-cnn"),
            AgentKind::A3c => write!(f, "a3c"),
        }
    }
}

/// A planner mode's name: `paper` or `improved`.
pub fn parse_mode(name: &str) -> Result<Mode, AgentError> {
    match name {
        "paper" => Ok(Mode::Paper),
        "improved" => Ok(Mode::Improved),
        other => Err(AgentError::Setting(format!(
            "unknown mode `{other}` (paper, improved)"
        ))),
    }
}

/// The name [`parse_mode`] reads.
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Paper => "paper",
        Mode::Improved => "improved",
    }
}

/// A budget's label in tables and results: `1.5ms` or `N=256`.
pub fn budget_label(budget: Budget) -> String {
    match budget {
        Budget::Millis(ms) => format!("{ms}ms"),
        Budget::Samples(n) => format!("N={n}"),
    }
}

/// The networks agents may play with, each loaded once.
#[derive(Clone, Default)]
pub struct Models {
    /// PB-CNN's prior.
    pub cnn: Option<prior::CnnPrior>,
    /// The A3C policy.
    pub a3c: Option<a3c::agent::Policy>,
}

impl Models {
    /// Loads what `kind` needs from `prior` (PB-CNN) or `a3c` (A3C); nothing for the rest.
    pub fn for_agent(kind: AgentKind, prior: &Path, a3c: &Path) -> Result<Models, AgentError> {
        let mut models = Models::default();
        match kind {
            AgentKind::PbCnn => models.cnn = Some(load_prior(prior)?),
            AgentKind::A3c => models.a3c = Some(load_a3c(a3c)?),
            _ => {}
        }
        Ok(models)
    }
}

/// Loads a PB-CNN checkpoint.
pub fn load_prior(path: &Path) -> Result<prior::CnnPrior, AgentError> {
    prior::CnnPrior::load(path).map_err(|e| AgentError::ModelFile(e.to_string()))
}

/// Loads an A3C checkpoint.
pub fn load_a3c(path: &Path) -> Result<a3c::agent::Policy, AgentError> {
    a3c::agent::Policy::load(path).map_err(|e| AgentError::ModelFile(e.to_string()))
}

/// An agent and, for a planner, how it plans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentSpec {
    /// Who plays.
    pub kind: AgentKind,
    /// The planner's options (of its mode, with any overrides).
    pub options: Options,
    /// The planner's budget per decision.
    pub budget: Budget,
    /// PB-Uniform's α₀.
    pub alpha0: f64,
    /// Σα the prior's α is scaled to, keeping its proportions (None: as the prior gives it;
    /// see [`Rescaled`]).
    pub prior_sum: Option<f64>,
    /// A3C samples a ~ π instead of playing argmax π.
    pub sample: bool,
}

impl AgentSpec {
    /// `kind` with the improved planner at ε = 1.5 ms, α₀ = 1, greedy A3C.
    pub fn new(kind: AgentKind) -> AgentSpec {
        AgentSpec {
            kind,
            options: Options::improved(),
            budget: Budget::Millis(1.5),
            alpha0: 1.0,
            prior_sum: None,
            sample: false,
        }
    }

    /// The same agent planning with `mode`'s options.
    pub fn with_mode(self, mode: Mode) -> AgentSpec {
        AgentSpec {
            options: Options::for_mode(mode),
            ..self
        }
    }

    /// The same agent with `budget`.
    pub fn with_budget(self, budget: Budget) -> AgentSpec {
        AgentSpec { budget, ..self }
    }

    /// Checks the settings every agent of this spec will use.
    pub fn validate(&self) -> Result<(), AgentError> {
        positive("alpha0", self.alpha0)?;
        if let Some(sum) = self.prior_sum {
            positive("prior-sum", sum)?;
        }
        match self.budget {
            Budget::Millis(ms) if !(ms.is_finite() && ms > 0.0 && ms <= Budget::MAX_MILLIS) => {
                Err(AgentError::Setting(format!(
                    "the budget must be a positive number of milliseconds up to {}, got {}",
                    Budget::MAX_MILLIS,
                    flappy::shown_number(ms)
                )))
            }
            Budget::Samples(n) if !(1..=Budget::MAX_SAMPLES).contains(&n) => {
                Err(AgentError::Setting(format!(
                    "the budget must be 1 to {} samples, got {n}",
                    Budget::MAX_SAMPLES
                )))
            }
            _ => Ok(()),
        }
    }

    /// A planner of this spec (PB-Uniform or PB-CNN, whose prior comes from `models`).
    pub fn planner(&self, models: &Models) -> Result<PbAgent, AgentError> {
        self.validate()?;
        let prior: Box<dyn Prior> = match self.kind {
            AgentKind::PbUniform => Box::new(UniformPrior {
                alpha0: self.alpha0,
            }),
            AgentKind::PbCnn => Box::new(
                models
                    .cnn
                    .clone()
                    .ok_or(AgentError::MissingModel(self.kind))?,
            ),
            other => {
                return Err(AgentError::Name(format!(
                    "{other} is not a planner (pb-uniform, pb-cnn)"
                )));
            }
        };
        let prior: Box<dyn Prior> = match self.prior_sum {
            Some(total) => Box::new(Rescaled {
                inner: prior,
                total,
            }),
            None => prior,
        };
        Ok(PbAgent::new(
            &self.kind.to_string(),
            prior,
            self.options,
            self.budget,
        ))
    }

    /// The agent of this spec: the one place any agent is made.
    pub fn build(&self, models: &Models) -> Result<Box<dyn Agent>, AgentError> {
        Ok(match self.kind {
            AgentKind::Idle => Box::new(Idle),
            AgentKind::Random(p) => Box::new(RandomAgent::new(p)),
            AgentKind::FlapEvery(n) => Box::new(FlapEvery::new(n)),
            AgentKind::A3c => models
                .a3c
                .as_ref()
                .ok_or(AgentError::MissingModel(self.kind))?
                .agent(self.sample),
            AgentKind::PbUniform | AgentKind::PbCnn => Box::new(self.planner(models)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back_as_they_are_written() {
        for name in [
            "idle",
            "random",
            "random:0.25",
            "flap-every-9",
            "pb-uniform",
            "pb-cnn",
            "a3c",
        ] {
            let kind: AgentKind = name.parse().unwrap();
            assert_eq!(kind.to_string(), name);
        }
        assert_eq!(
            "random:0.1".parse::<AgentKind>().unwrap().to_string(),
            "random"
        );
    }

    #[test]
    fn bad_names_say_what_is_expected() {
        for (name, expected) in [
            ("pb-dqn", "unknown agent `pb-dqn` (expected idle,"),
            ("flap-every-0", "expected flap-every-N with N ≥ 1"),
            ("random:2", "expected random:P with 0 ≤ P ≤ 1"),
            ("random:x", "expected random:P"),
        ] {
            let e = name.parse::<AgentKind>().unwrap_err().to_string();
            assert!(e.contains(expected), "{name}: {e}");
        }
    }

    #[test]
    fn build_makes_the_named_agent_and_checks_its_settings() {
        let models = Models::default();
        for name in ["idle", "random:0.5", "flap-every-3", "pb-uniform"] {
            let agent = AgentSpec::new(name.parse().unwrap())
                .build(&models)
                .unwrap();
            assert!(
                agent.name().starts_with(name.split(':').next().unwrap()),
                "{name}"
            );
        }
        let missing = AgentSpec::new(AgentKind::PbCnn).build(&models);
        assert!(matches!(
            missing,
            Err(AgentError::MissingModel(AgentKind::PbCnn))
        ));
        let missing = AgentSpec::new(AgentKind::A3c).build(&models);
        assert!(matches!(
            missing,
            Err(AgentError::MissingModel(AgentKind::A3c))
        ));
        let bad = AgentSpec {
            alpha0: -1.0,
            ..AgentSpec::new(AgentKind::PbUniform)
        };
        let error = |spec: AgentSpec| spec.build(&models).err().expect("refused").to_string();
        assert!(error(bad).contains("alpha0"));
        let bad = AgentSpec::new(AgentKind::PbUniform).with_budget(Budget::Samples(0));
        assert!(error(bad).contains("samples"));
        assert!(AgentSpec::new(AgentKind::Idle).planner(&models).is_err());
    }

    #[test]
    fn modes_and_budgets_have_one_spelling() {
        for mode in [Mode::Paper, Mode::Improved] {
            assert_eq!(parse_mode(mode_name(mode)).unwrap(), mode);
        }
        assert!(parse_mode("fast").is_err());
        assert_eq!(budget_label(Budget::Millis(1.5)), "1.5ms");
        assert_eq!(budget_label(Budget::Samples(256)), "N=256");
    }
}
