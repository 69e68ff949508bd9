//! `pbbot.Bot`'s native half: an agent that sees positions (a protocol observation or a
//! `positions` vector) and answers an action, deciding with the GIL released.

use crate::error::ModelFileError;
use crate::obs::read_positions;
use agents::{AgentError, AgentKind, AgentSpec, Models};
use flappy::agents::Agent;
use flappy::message::ObservationMessage;
use flappy::render::{FRAME_LEN, Frame80, FrameStack, render80_view};
use flappy::{Action, Observation};
use numpy::PyReadonlyArray1;
use planner::agent::PbAgent;
use planner::{Budget, Decision};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};

/// What `Bot.last_decision` reports of a planner's decision.
#[derive(Clone, Default)]
struct Summary {
    action: usize,
    samples: u64,
    survivors: u64,
    horizon: usize,
    alpha_prior: Vec<f64>,
    alpha: Vec<f64>,
    fell_back: bool,
    plan_steps: u64,
    elapsed_ns: u64,
}

impl Summary {
    fn of(d: &Decision) -> Summary {
        Summary {
            action: d.action,
            samples: d.samples,
            survivors: d.survivors,
            horizon: d.horizon,
            alpha_prior: d.alpha_prior.clone(),
            alpha: d.alpha.clone(),
            fell_back: d.fell_back,
            plan_steps: d.plan_steps,
            elapsed_ns: d.elapsed_ns,
        }
    }
}

enum Player {
    /// PB-Uniform or PB-CNN: the fitted model and each decision can be read.
    Planner(Box<PbAgent>),
    /// A3C.
    Other(Box<dyn Agent>),
}

impl Player {
    fn agent(&mut self) -> &mut dyn Agent {
        match self {
            Player::Planner(a) => a.as_mut(),
            Player::Other(a) => a.as_mut(),
        }
    }
}

/// A game in progress: the agent and the frames it sees when its prior reads pixels.
struct Play {
    player: Player,
    /// Set by `reset`; the next observation starts that game.
    pending_seed: Option<u64>,
    /// The seed of the game being played (the next game without a `reset` gets this + 1).
    seed: u64,
    in_game: bool,
    stack: FrameStack,
    frame: Frame80,
    /// When the last `act` started and ended its decision (for the overhead figure).
    last_act_ns: u64,
}

/// A bot that plays any Flappy-like game from positions (subclassed by `pbbot.Bot`).
#[pyclass(subclass, module = "pbbot._native")]
pub(crate) struct NativeBot {
    play: Mutex<Play>,
    last: Arc<Mutex<Option<Summary>>>,
    name: String,
}

fn model_file_error(e: AgentError) -> PyErr {
    ModelFileError::new_err(e.to_string())
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic inside a decision is a bug that already raised; the state is still usable.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn budget_of(budget_ms: Option<f64>, budget_samples: Option<i64>) -> PyResult<Budget> {
    match (budget_ms, budget_samples) {
        (Some(_), Some(_)) => Err(PyValueError::new_err(
            "budget_ms and budget_samples: give one, not both",
        )),
        (Some(ms), None) if ms.is_finite() && ms > 0.0 && ms <= Budget::MAX_MILLIS => {
            Ok(Budget::Millis(ms))
        }
        (Some(ms), None) => Err(PyValueError::new_err(format!(
            "budget_ms must be a positive number of milliseconds up to {}, got {ms}",
            Budget::MAX_MILLIS
        ))),
        (None, Some(n)) if (1..=Budget::MAX_SAMPLES as i64).contains(&n) => {
            Ok(Budget::Samples(n as u64))
        }
        (None, Some(n)) => Err(PyValueError::new_err(format!(
            "budget_samples must be an integer from 1 to {}, got {n}",
            Budget::MAX_SAMPLES
        ))),
        (None, None) => Ok(Budget::Millis(1.5)),
    }
}

/// The model file `agent` plays with, which the caller must name.
fn required_file<'a>(path: Option<&'a Path>, field: &str, kind: AgentKind) -> PyResult<&'a Path> {
    path.ok_or_else(|| {
        PyValueError::new_err(format!(
            "{field}: agent \"{kind}\" needs a model file (the repository ships models/{})",
            if field == "prior" {
                "prior-default.safetensors"
            } else {
                "a3c-features.safetensors"
            }
        ))
    })
}

#[pymethods]
impl NativeBot {
    #[new]
    #[pyo3(signature = (agent = "pb-uniform", mode = "improved", budget_ms = None, budget_samples = None, prior = None, model = None, sample = false, alpha0 = 1.0, prior_sum = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        agent: &str,
        mode: &str,
        budget_ms: Option<f64>,
        budget_samples: Option<i64>,
        prior: Option<std::path::PathBuf>,
        model: Option<std::path::PathBuf>,
        sample: bool,
        alpha0: f64,
        prior_sum: Option<f64>,
    ) -> PyResult<NativeBot> {
        let value_error =
            |field: &str, e: AgentError| PyValueError::new_err(format!("{field}: {e}"));
        let kind: AgentKind = agent.parse().map_err(|e| value_error("agent", e))?;
        let mut models = Models::default();
        match kind {
            AgentKind::PbUniform => {}
            AgentKind::PbCnn => {
                let path = required_file(prior.as_deref(), "prior", kind)?;
                models.cnn = Some(agents::load_prior(path).map_err(model_file_error)?);
            }
            AgentKind::A3c => {
                let path = required_file(model.as_deref(), "model", kind)?;
                models.a3c = Some(agents::load_a3c(path).map_err(model_file_error)?);
            }
            other => {
                return Err(PyValueError::new_err(format!(
                    "agent must be \"pb-uniform\", \"pb-cnn\" or \"a3c\", got \"{other}\""
                )));
            }
        }
        let invalid = |e: AgentError| PyValueError::new_err(e.to_string());
        agents::positive("alpha0", alpha0).map_err(invalid)?;
        if let Some(sum) = prior_sum {
            agents::positive("prior_sum", sum).map_err(invalid)?;
        }
        let spec = AgentSpec {
            alpha0,
            prior_sum,
            sample,
            ..AgentSpec::new(kind)
                .with_mode(agents::parse_mode(mode).map_err(|e| value_error("mode", e))?)
                .with_budget(budget_of(budget_ms, budget_samples)?)
        };
        let last: Arc<Mutex<Option<Summary>>> = Arc::default();
        let player = if kind.is_planner() {
            let sink = Arc::clone(&last);
            let planner = spec
                .planner(&models)
                .map_err(|e| value_error("agent", e))?
                .with_sink(Box::new(move |d: &Decision, _| {
                    *lock(&sink) = Some(Summary::of(d))
                }));
            Player::Planner(Box::new(planner))
        } else {
            Player::Other(spec.build(&models).map_err(|e| value_error("agent", e))?)
        };
        Ok(NativeBot {
            play: Mutex::new(Play {
                player,
                pending_seed: Some(0),
                seed: 0,
                in_game: false,
                stack: FrameStack::default(),
                frame: [0; FRAME_LEN],
                last_act_ns: 0,
            }),
            last,
            name: agent.to_string(),
        })
    }

    /// Starts a new game whose random choices come from `seed` (the fitted physics carries
    /// over from earlier games).
    #[pyo3(signature = (seed = 0))]
    fn reset(&self, seed: u64) {
        let mut play = lock(&self.play);
        play.pending_seed = Some(seed);
        play.in_game = false;
        *lock(&self.last) = None;
    }

    /// Decides on a `positions` observation (float64, as `FlappyBirdEnv(obs="positions")`
    /// returns it).
    fn _act_positions(
        &self,
        py: Python<'_>,
        positions: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<usize> {
        let obs = read_positions(positions.as_slice()?).map_err(PyValueError::new_err)?;
        self.decide(py, &obs)
    }

    /// Decides on a protocol observation, as JSON text (`bird`, `pipes`, `ground_y`,
    /// `screen`; see docs/protocol.md); `death_y` is the protocol's hint.
    #[pyo3(signature = (message, death_y = None))]
    fn _act_message(&self, py: Python<'_>, message: &str, death_y: Option<f64>) -> PyResult<usize> {
        let parsed: ObservationMessage = serde_json::from_str(message)
            .map_err(|e| PyValueError::new_err(format!("observation: {e}")))?;
        let obs = parsed
            .to_observation(death_y)
            .map_err(|e| PyValueError::new_err(format!("observation: {e}")))?;
        self.decide(py, &obs)
    }

    /// Tells the bot how the game ended (`"pipe"`, `"ground"`, `"ceiling"` or None): a crash
    /// at the top teaches it that the ceiling kills.
    #[pyo3(signature = (cause = None))]
    fn game_over(&self, cause: Option<&str>) -> PyResult<()> {
        let at_top = match cause {
            None | Some("pipe" | "ground" | "pipe-top" | "pipe-bottom") => false,
            Some("ceiling") => true,
            Some(other) => {
                return Err(PyValueError::new_err(format!(
                    "cause must be \"pipe\", \"ground\", \"ceiling\" or None, got {other:?}"
                )));
            }
        };
        let mut play = lock(&self.play);
        if let Player::Planner(a) = &mut play.player {
            a.observer_mut().game_over(at_top);
        }
        play.in_game = false;
        Ok(())
    }

    /// The last decision's diagnostics and the fitted physics as JSON text (None before the
    /// first decision; `physics` only for the planners).
    fn _last_decision_json(&self) -> Option<String> {
        let play = lock(&self.play);
        let model = match &play.player {
            Player::Planner(a) => serde_json::to_value(a.observer().model()).ok(),
            Player::Other(_) => None,
        };
        let s = lock(&self.last).clone();
        if s.is_none() && play.last_act_ns == 0 {
            return None;
        }
        let mut v = serde_json::json!({
            "agent": self.name,
            "act_ms": play.last_act_ns as f64 / 1e6,
            "physics": model,
        });
        if let Some(s) = s {
            let extra = serde_json::json!({
                "action": s.action,
                "samples": s.samples,
                "survivors": s.survivors,
                "horizon": s.horizon,
                "alpha_prior": s.alpha_prior,
                "alpha": s.alpha,
                "fell_back": s.fell_back,
                "plan_steps": s.plan_steps,
                "decision_ms": s.elapsed_ns as f64 / 1e6,
            });
            if let (Some(v), Some(extra)) = (v.as_object_mut(), extra.as_object()) {
                v.extend(extra.clone());
            }
        }
        Some(v.to_string())
    }

    /// The agent's name.
    #[getter]
    fn agent(&self) -> &str {
        &self.name
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(pyo3::exceptions::PyTypeError::new_err(
            "a Bot cannot be pickled: create it again from its arguments (its fitted physics is rebuilt from play)",
        ))
    }
}

impl NativeBot {
    fn decide(&self, py: Python<'_>, obs: &Observation) -> PyResult<usize> {
        let play = &self.play;
        let action = py.detach(|| {
            let mut guard = lock(play);
            let play = &mut *guard;
            let start = std::time::Instant::now();
            if !play.in_game || play.pending_seed.is_some() {
                let seed = play
                    .pending_seed
                    .take()
                    .unwrap_or(play.seed.wrapping_add(1));
                play.seed = seed;
                play.player.agent().reset(seed, obs);
                play.in_game = true;
                play.stack = FrameStack::default();
                if play.player.agent().needs_frames() {
                    render80_view(obs, &mut play.frame);
                    play.stack.reset(&play.frame);
                }
            } else if play.player.agent().needs_frames() {
                render80_view(obs, &mut play.frame);
                play.stack.push(&play.frame);
            }
            let wants = play.player.agent().needs_frames();
            let frames = wants.then_some(&play.stack);
            let action = match &mut play.player {
                Player::Planner(a) => a.act(obs, frames),
                Player::Other(a) => a.act(obs, frames),
            };
            play.last_act_ns = start.elapsed().as_nanos() as u64;
            action
        });
        Ok(match action {
            Action::Idle => 0,
            Action::Flap => 1,
        })
    }
}
