//! `FlappyBirdEnv`'s native half: one game behind Gymnasium's `step`, called without any
//! Python in between (the Python class in `pbbot/__init__.py` adds the spaces and seeding).

use crate::obs::{ObsMode, Slot, rules_from};
use flappy::render::{SIDE, STACK, render_rgb};
use flappy::{Action, Env, Info, Limits};
use numpy::{PyArray, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A fresh observation array of `rows` observations (None: one, without a batch axis) and
/// its bytes, to be written once before Python sees it.
pub(crate) fn new_obs_array<'py>(
    py: Python<'py>,
    mode: ObsMode,
    rows: Option<usize>,
) -> (Bound<'py, PyAny>, &'py mut [u8]) {
    let n = rows.unwrap_or(1);
    let bytes = n * Slot::obs_bytes(mode);
    // SAFETY: the arrays are new, contiguous and not yet shared; every byte is written by
    // the caller before the array is returned to Python.
    unsafe {
        let (array, data): (Bound<'py, PyAny>, *mut u8) = match (mode, rows) {
            (ObsMode::Positions, None) => {
                let a = PyArray::<f64, _>::new(py, [mode.len()], false);
                let d = a.data().cast();
                (a.into_any(), d)
            }
            (ObsMode::Positions, Some(n)) => {
                let a = PyArray::<f64, _>::new(py, [n, mode.len()], false);
                let d = a.data().cast();
                (a.into_any(), d)
            }
            (ObsMode::Features, None) => {
                let a = PyArray::<f32, _>::new(py, [mode.len()], false);
                let d = a.data().cast();
                (a.into_any(), d)
            }
            (ObsMode::Features, Some(n)) => {
                let a = PyArray::<f32, _>::new(py, [n, mode.len()], false);
                let d = a.data().cast();
                (a.into_any(), d)
            }
            (ObsMode::Pixels, None) => {
                let a = PyArray::<u8, _>::new(py, [STACK, SIDE, SIDE], false);
                let d = a.data();
                (a.into_any(), d)
            }
            (ObsMode::Pixels, Some(n)) => {
                let a = PyArray::<u8, _>::new(py, [n, STACK, SIDE, SIDE], false);
                let d = a.data();
                (a.into_any(), d)
            }
        };
        (array, std::slice::from_raw_parts_mut(data, bytes))
    }
}

/// An action from Python: 0 (idle) or 1 (flap), as any integer type.
pub(crate) fn action_of(value: i64) -> PyResult<Action> {
    match value {
        0 => Ok(Action::Idle),
        1 => Ok(Action::Flap),
        other => Err(PyValueError::new_err(format!(
            "action must be 0 (idle) or 1 (flap), got {other}"
        ))),
    }
}

/// `max_score` from Python: None or a positive integer.
pub(crate) fn limits_of(max_score: Option<i64>) -> PyResult<Limits> {
    let max_score = match max_score {
        None => None,
        Some(m) if (1..=i64::from(u32::MAX)).contains(&m) => Some(m as u32),
        Some(m) => {
            return Err(PyValueError::new_err(format!(
                "max_score must be None or a positive integer, got {m}"
            )));
        }
    };
    Ok(Limits {
        max_score,
        max_frames: None,
    })
}

/// A crash's name in `info["crash"]` (as in `pbbot eval --json`).
pub(crate) fn crash_name(crash: flappy::Crash) -> &'static str {
    match crash {
        flappy::Crash::Ground => "ground",
        flappy::Crash::PipeTop => "pipe-top",
        flappy::Crash::PipeBottom => "pipe-bottom",
        flappy::Crash::Ceiling => "ceiling",
    }
}

fn info_dict<'py>(py: Python<'py>, info: &Info, seed: u64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("score", info.score)?;
    d.set_item("frames", info.frames)?;
    d.set_item("seed", seed)?;
    if let Some(c) = info.crash {
        d.set_item("crash", crash_name(c))?;
    }
    Ok(d)
}

/// One seeded game of Flappy Bird (subclassed by `pbbot.FlappyBirdEnv`).
#[pyclass(subclass, module = "pbbot._native")]
pub(crate) struct Game {
    slot: Slot,
    mode: ObsMode,
    rgb: bool,
}

#[pymethods]
impl Game {
    #[new]
    #[pyo3(signature = (preset = "dqn", physics = None, obs = "positions", render_mode = None, max_score = None))]
    fn new(
        preset: &str,
        physics: Option<&Bound<'_, PyAny>>,
        obs: &str,
        render_mode: Option<&str>,
        max_score: Option<i64>,
    ) -> PyResult<Game> {
        let mode = ObsMode::parse(obs)?;
        let rgb = match render_mode {
            None => false,
            Some("rgb_array") => true,
            Some(other) => {
                return Err(PyValueError::new_err(format!(
                    "render_mode must be None or \"rgb_array\", got {other:?}"
                )));
            }
        };
        let rules = rules_from(preset, physics)?;
        let env = Env::new(rules, limits_of(max_score)?);
        Ok(Game {
            slot: Slot::new(env, mode),
            mode,
            rgb,
        })
    }

    /// Starts a game: the first of run `seed` when given, else the run's next (Gymnasium's
    /// seeding is done by the Python class, which always passes a seed the first time).
    #[pyo3(signature = (seed = None))]
    fn _reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let (array, out) = new_obs_array(py, self.mode, None);
        self.slot.reset(seed, out);
        let info = info_dict(py, &self.slot.env.info(), self.slot.game_seed)?;
        Ok((array, info))
    }

    /// Plays one frame: `(observation, reward, terminated, truncated, info)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(Bound<'py, PyAny>, f64, bool, bool, Bound<'py, PyDict>)> {
        let action = action_of(action)?;
        let (array, out) = new_obs_array(py, self.mode, None);
        let step = self.slot.step(action, out);
        let info = info_dict(py, &step.info, self.slot.game_seed)?;
        Ok((array, step.reward, step.terminated, step.truncated, info))
    }

    /// The screen as a (height, width, 3) uint8 array with `render_mode="rgb_array"`, else None.
    fn render<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyAny>> {
        if !self.rgb {
            return None;
        }
        let image = render_rgb(&self.slot.env);
        let flat = PyArray::from_vec(py, image.pixels);
        let shaped = flat
            .reshape([image.height, image.width, 3])
            .expect("width · height · 3 bytes");
        Some(shaped.into_any())
    }

    /// The rules this env plays, as a physics file (TOML).
    #[getter]
    fn physics_toml(&self) -> String {
        self.slot.env.rules().to_toml()
    }

    /// The hidden state, for tests and diagnostics (bots must not read it): bird y, velocity.
    fn _hidden_state(&self) -> (f64, f64) {
        (self.slot.env.bird_y(), self.slot.env.bird_velocity())
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(PyTypeError::new_err(
            "a FlappyBirdEnv cannot be pickled: create it again from its arguments (e.g. with gymnasium.make), and reset it with the same seed",
        ))
    }
}
