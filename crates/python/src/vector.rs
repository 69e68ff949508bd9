//! `FlappyBirdVectorEnv`'s native half: every game steps in one call, with the GIL released
//! and the games spread over the cores, writing straight into fresh numpy arrays.
//!
//! Autoreset is Gymnasium's `NEXT_STEP` mode: the step after a game ends resets that game
//! (its action is ignored) and returns the new game's first observation with reward 0.

use crate::env::{action_of, limits_of, new_obs_array};
use crate::obs::{ObsMode, Slot, rules_from};
use flappy::{Action, Env};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

/// Most games in one vector env.
const MAX_ENVS: usize = 1 << 20;
/// Games stepped by one task: enough work to pay for handing it to another core.
const CHUNK: usize = 128;

/// What one game's step wrote besides its observation.
#[derive(Clone, Copy, Default)]
struct Outcome {
    reward: f64,
    terminated: bool,
    truncated: bool,
    score: u32,
    frames: u64,
}

/// Many seeded games stepped together (subclassed by `pbbot.FlappyBirdVectorEnv`).
#[pyclass(subclass, module = "pbbot._native")]
pub(crate) struct VecGame {
    slots: Vec<Slot>,
    /// The game ended on the last step: the next step resets it.
    ended: Vec<bool>,
    mode: ObsMode,
}

#[pymethods]
impl VecGame {
    #[new]
    #[pyo3(signature = (num_envs, preset = "dqn", physics = None, obs = "features", max_score = None, render_mode = None))]
    fn new(
        num_envs: i64,
        preset: &str,
        physics: Option<&Bound<'_, PyAny>>,
        obs: &str,
        max_score: Option<i64>,
        render_mode: Option<&str>,
    ) -> PyResult<VecGame> {
        let n = usize::try_from(num_envs)
            .ok()
            .filter(|n| (1..=MAX_ENVS).contains(n))
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "num_envs must be an integer from 1 to {MAX_ENVS}, got {num_envs}"
                ))
            })?;
        if render_mode.is_some() {
            return Err(PyValueError::new_err(
                "render_mode: the vector env does not render (use FlappyBirdEnv)",
            ));
        }
        let mode = ObsMode::parse(obs)?;
        let rules = rules_from(preset, physics)?;
        let limits = limits_of(max_score)?;
        let slots = (0..n)
            .map(|_| Slot::new(Env::new(rules.clone(), limits), mode))
            .collect();
        Ok(VecGame {
            slots,
            ended: vec![false; n],
            mode,
        })
    }

    /// Starts a game in every env: the first of run `seeds[i]` when given, else each env's
    /// next game.
    #[pyo3(signature = (seeds = None))]
    fn _reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let n = self.slots.len();
        if let Some(s) = &seeds
            && s.len() != n
        {
            return Err(PyValueError::new_err(format!(
                "seed: expected one seed per env ({n}), got {}",
                s.len()
            )));
        }
        let (array, out) = new_obs_array(py, self.mode, Some(n));
        let bytes = Slot::obs_bytes(self.mode);
        for (i, (slot, row)) in self
            .slots
            .iter_mut()
            .zip(out.chunks_exact_mut(bytes))
            .enumerate()
        {
            slot.reset(seeds.as_ref().map(|s| s[i]), row);
        }
        self.ended.fill(false);
        let infos = PyDict::new(py);
        let seeds: Vec<u64> = self.slots.iter().map(|s| s.game_seed).collect();
        infos.set_item("seed", PyArray1::from_vec(py, seeds))?;
        infos.set_item("_seed", PyArray1::from_vec(py, vec![true; n]))?;
        Ok((array, infos))
    }

    /// Plays one frame in every env: `(observations, rewards, terminations, truncations,
    /// infos)`, each with one row per env; `infos` has `score` and `frames`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyDict>,
    )> {
        let n = self.slots.len();
        let actions: PyReadonlyArray1<'py, i64> = match actions.extract() {
            Ok(a) => a,
            Err(_) => py
                .import("numpy")?
                .call_method1("asarray", (actions, "int64"))
                .and_then(|a| a.extract())
                .map_err(|_| {
                    PyTypeError::new_err("actions must be a 1-D array of integers, one per env")
                })?,
        };
        let actions = actions.as_slice()?;
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions: expected one per env ({n}), got {}",
                actions.len()
            )));
        }
        let actions: Vec<Action> = actions
            .iter()
            .map(|&a| action_of(a))
            .collect::<PyResult<_>>()?;
        let (array, out) = new_obs_array(py, self.mode, Some(n));
        let bytes = Slot::obs_bytes(self.mode);
        let mut outcomes = vec![Outcome::default(); n];
        let (slots, ended) = (&mut self.slots[..], &mut self.ended[..]);
        let step_chunk = |(((slots, ended), (rows, actions)), outcomes): (
            ((&mut [Slot], &mut [bool]), (&mut [u8], &[Action])),
            &mut [Outcome],
        )| {
            for i in 0..slots.len() {
                let row = &mut rows[i * bytes..(i + 1) * bytes];
                let (slot, o) = (&mut slots[i], &mut outcomes[i]);
                if ended[i] {
                    slot.reset(None, row);
                    ended[i] = false;
                    let info = slot.env.info();
                    *o = Outcome {
                        score: info.score,
                        frames: info.frames,
                        ..Outcome::default()
                    };
                    continue;
                }
                let step = slot.step(actions[i], row);
                ended[i] = step.terminated || step.truncated;
                *o = Outcome {
                    reward: step.reward,
                    terminated: step.terminated,
                    truncated: step.truncated,
                    score: step.info.score,
                    frames: step.info.frames,
                };
            }
        };
        py.detach(|| {
            if n <= CHUNK {
                // One chunk: stepping it here saves the hand-off to the pool.
                step_chunk((((slots, ended), (out, &actions)), &mut outcomes));
                return;
            }
            slots
                .par_chunks_mut(CHUNK)
                .zip(ended.par_chunks_mut(CHUNK))
                .zip(
                    out.par_chunks_mut(CHUNK * bytes)
                        .zip(actions.par_chunks(CHUNK)),
                )
                .zip(outcomes.par_chunks_mut(CHUNK))
                .for_each(step_chunk);
        });
        let rewards = PyArray1::from_iter(py, outcomes.iter().map(|o| o.reward));
        let terminated = PyArray1::from_iter(py, outcomes.iter().map(|o| o.terminated));
        let truncated = PyArray1::from_iter(py, outcomes.iter().map(|o| o.truncated));
        let infos = PyDict::new(py);
        infos.set_item(
            "score",
            PyArray1::from_iter(py, outcomes.iter().map(|o| o.score)),
        )?;
        infos.set_item("_score", PyArray1::from_vec(py, vec![true; n]))?;
        infos.set_item(
            "frames",
            PyArray1::from_iter(py, outcomes.iter().map(|o| o.frames)),
        )?;
        infos.set_item("_frames", PyArray1::from_vec(py, vec![true; n]))?;
        Ok((
            array,
            rewards.into_any(),
            terminated.into_any(),
            truncated.into_any(),
            infos,
        ))
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(PyTypeError::new_err(
            "a FlappyBirdVectorEnv cannot be pickled: create it again from its arguments and reset it with the same seed",
        ))
    }
}
