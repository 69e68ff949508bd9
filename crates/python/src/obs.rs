//! What a Python env returns as an observation, and the game construction every class shares.

use a3c::ObsKind;
use a3c::features::{Encoder, FEATURES_LEN};
use flappy::render::{FRAME_LEN, Frame80, FrameStack, STACK, render80};
use flappy::{Env, MAX_PIPES, Observation, Preset, Rules};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// Values before the pipes in a `positions` observation: bird x, y, w, h, ground y, screen
/// width, screen height, pipes on screen.
pub(crate) const POSITIONS_HEAD: usize = 8;
/// Values per pipe slot: x, width, gap top, gap bottom.
pub(crate) const PIPE_FIELDS: usize = 4;
/// Length of a `positions` observation.
pub(crate) const POSITIONS_LEN: usize = POSITIONS_HEAD + PIPE_FIELDS * MAX_PIPES;
/// Length of a `pixels` observation (4 stacked 80×80 frames).
pub(crate) const PIXELS_LEN: usize = STACK * FRAME_LEN;

/// The observation modes of `FlappyBirdEnv(obs=...)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ObsMode {
    /// Every position a player sees, as float64 (what the bot reads).
    Positions,
    /// The A3C feature vector, float32.
    Features,
    /// φ(s): 4 stacked 80×80 grayscale frames, uint8.
    Pixels,
}

impl ObsMode {
    pub(crate) fn parse(name: &str) -> PyResult<ObsMode> {
        match name {
            "positions" => Ok(ObsMode::Positions),
            "features" => Ok(ObsMode::Features),
            "pixels" => Ok(ObsMode::Pixels),
            other => Err(PyValueError::new_err(format!(
                "obs must be \"positions\", \"features\" or \"pixels\", got {other:?}"
            ))),
        }
    }

    /// Values per observation.
    pub(crate) fn len(self) -> usize {
        match self {
            ObsMode::Positions => POSITIONS_LEN,
            ObsMode::Features => FEATURES_LEN,
            ObsMode::Pixels => PIXELS_LEN,
        }
    }
}

/// Writes `obs` as a `positions` vector (unused pipe slots are zero).
pub(crate) fn write_positions(obs: &Observation, out: &mut [f64]) {
    let b = obs.bird;
    let pipes = obs.pipes();
    out[..POSITIONS_HEAD].copy_from_slice(&[
        b.x,
        b.y,
        b.w,
        b.h,
        obs.ground_y,
        obs.screen_width,
        obs.screen_height,
        pipes.len() as f64,
    ]);
    let slots = out[POSITIONS_HEAD..].chunks_exact_mut(PIPE_FIELDS);
    for (i, slot) in slots.enumerate() {
        match pipes.get(i) {
            Some(p) => slot.copy_from_slice(&[p.x, p.width, p.gap_top, p.gap_bottom]),
            None => slot.fill(0.0),
        }
    }
}

/// Reads a `positions` vector back (the inverse of [`write_positions`]).
pub(crate) fn read_positions(v: &[f64]) -> Result<Observation, String> {
    if v.len() != POSITIONS_LEN {
        return Err(format!(
            "a positions observation has {POSITIONS_LEN} values, got {}",
            v.len()
        ));
    }
    if v[..POSITIONS_HEAD].iter().any(|x| !x.is_finite()) {
        return Err("positions: the bird, ground and screen values must be finite".into());
    }
    let count = v[7];
    if count.fract() != 0.0 || !(0.0..=MAX_PIPES as f64).contains(&count) {
        return Err(format!(
            "positions: the pipe count (index 7) must be a whole number from 0 to {MAX_PIPES}, got {count}"
        ));
    }
    let pipes: Vec<flappy::PipeView> = v[POSITIONS_HEAD..]
        .chunks_exact(PIPE_FIELDS)
        .take(count as usize)
        .map(|p| flappy::PipeView {
            x: p[0],
            width: p[1],
            gap_top: p[2],
            gap_bottom: p[3],
        })
        .collect();
    // Comparisons with NaN are false, so NaN fails each test.
    let valid = |p: &flappy::PipeView| {
        p.x.is_finite() && p.width.is_finite() && p.width > 0.0 && p.gap_bottom > p.gap_top
    };
    if !pipes.iter().all(valid) {
        return Err(
            "positions: each pipe needs a finite x, width > 0 and gap_bottom > gap_top".into(),
        );
    }
    let (w, h) = (v[5], v[6]);
    if [v[2], v[3], w, h].iter().any(|&s| s <= 0.0) {
        return Err("positions: the bird's and the screen's sizes must be positive".into());
    }
    let bird = flappy::BirdBox {
        x: v[0],
        y: v[1],
        w: v[2],
        h: v[3],
    };
    Ok(Observation::new(bird, &pipes, v[4], w, h))
}

/// The rules of `preset` with `physics` laid over them: None, a dict of fields, or the path
/// of a TOML file (str or os.PathLike).
pub(crate) fn rules_from(preset: &str, physics: Option<&Bound<'_, PyAny>>) -> PyResult<Rules> {
    let base = Preset::from_name(preset)
        .map_err(|e| PyValueError::new_err(format!("preset: {e}")))?
        .rules();
    let Some(physics) = physics.filter(|p| !p.is_none()) else {
        return Ok(base);
    };
    let py = physics.py();
    if physics.is_instance_of::<PyDict>() {
        // Through JSON and TOML, so a dict obeys exactly the rules of a physics file.
        let text: String = py
            .import("json")?
            .call_method1("dumps", (physics,))
            .map_err(|e| PyValueError::new_err(format!("physics: not JSON-like: {e}")))?
            .extract()?;
        let value: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| PyValueError::new_err(format!("physics: {e}")))?;
        let toml =
            toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("physics: {e}")))?;
        return Rules::overlay_toml(&base, &toml, "physics dict")
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    let path = match py.import("os")?.call_method1("fspath", (physics,)) {
        Ok(p) if p.is_instance_of::<PyString>() => p.extract::<String>()?,
        _ => {
            return Err(PyTypeError::new_err(
                "physics must be None, a dict of rule fields or the path of a TOML file",
            ));
        }
    };
    Rules::overlay_file(&base, std::path::Path::new(&path)).map_err(|e| match e {
        flappy::RulesError::Io { .. } => crate::error::ModelFileError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    })
}

/// One game and what its observations need (the feature encoder's memory, the frame stack).
pub(crate) struct Slot {
    pub(crate) env: Env,
    mode: ObsMode,
    encoder: Encoder,
    features: Vec<f32>,
    /// The frame stack of `pixels` (boxed: inline it would spread a vector env's games
    /// 32 KB apart, a cache miss per step).
    pixels: Option<Box<(FrameStack, Frame80)>>,
    /// Seed of the run: game k of it has seed `game_seed(run_seed, k)`, as in `pbbot eval`.
    run_seed: u64,
    /// Games of the run started so far.
    started: u64,
    /// The seed of the game being played.
    pub(crate) game_seed: u64,
}

impl Slot {
    pub(crate) fn new(env: Env, mode: ObsMode) -> Slot {
        Slot {
            env,
            mode,
            encoder: Encoder::new(ObsKind::Features),
            features: Vec::with_capacity(FEATURES_LEN),
            pixels: (mode == ObsMode::Pixels)
                .then(|| Box::new((FrameStack::default(), [0; FRAME_LEN]))),
            run_seed: 0,
            started: 0,
            game_seed: 0,
        }
    }

    /// Starts the next game: the first of run `seed` when given, else the next of this run.
    pub(crate) fn reset(&mut self, seed: Option<u64>, out: &mut [u8]) {
        if let Some(seed) = seed {
            self.run_seed = seed;
            self.started = 0;
        }
        self.game_seed = flappy::game_seed(self.run_seed, self.started);
        self.started += 1;
        let (obs, _) = self.env.reset(self.game_seed);
        self.encoder.reset();
        if let Some(p) = self.pixels.as_deref_mut() {
            render80(&self.env, &mut p.1);
            p.0.reset(&p.1);
        }
        self.write(&obs, out);
    }

    /// Plays `action` and writes the new observation.
    pub(crate) fn step(&mut self, action: flappy::Action, out: &mut [u8]) -> flappy::Step {
        let step = self.env.step(action);
        if let Some(p) = self.pixels.as_deref_mut() {
            render80(&self.env, &mut p.1);
            p.0.push(&p.1);
        }
        self.write(&step.obs, out);
        step
    }

    /// Writes the observation into `out`, the bytes of one row of the env's array.
    fn write(&mut self, obs: &Observation, out: &mut [u8]) {
        match self.mode {
            ObsMode::Positions => {
                let mut v = [0.0f64; POSITIONS_LEN];
                write_positions(obs, &mut v);
                for (o, x) in out.chunks_exact_mut(8).zip(v) {
                    o.copy_from_slice(&x.to_ne_bytes());
                }
            }
            ObsMode::Features => {
                self.features.clear();
                self.encoder.encode(obs, None, &mut self.features);
                for (o, x) in out.chunks_exact_mut(4).zip(&self.features) {
                    o.copy_from_slice(&x.to_ne_bytes());
                }
            }
            ObsMode::Pixels => {
                if let Some(p) = &self.pixels {
                    p.0.write_to(out);
                }
            }
        }
    }

    /// Bytes of one observation.
    pub(crate) fn obs_bytes(mode: ObsMode) -> usize {
        match mode {
            ObsMode::Positions => POSITIONS_LEN * 8,
            ObsMode::Features => FEATURES_LEN * 4,
            ObsMode::Pixels => PIXELS_LEN,
        }
    }
}
