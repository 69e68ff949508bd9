//! Every constant of the game, grouped in one [`Rules`] value, with presets taken from the
//! public replicas and a TOML overlay (`--physics FILE`) that changes only the fields it names.
//!
//! Sources (see `shared/reference/peer-rules.md` in the project's workspace):
//! * `dqn` — the DeepLearningFlappyBird replica (`game/wrapped_flappy_bird.py`), which the
//!   paper's baselines used. Our default.
//! * `flappy-classic` — the original pygame FlapPyBird (before its 2023 refactor).
//! * `gymnasium` — the PyPI package flappy-bird-gymnasium 0.4.0 (`envs/flappy_bird_env.py`).
//! * `path-flap`, `slow-wide`, `thrust` — test beds for the bot, not replicas: a flap that is a
//!   fixed path with a deadly ceiling, a 60-fps-like scale with one pipe on screen, a flap that
//!   adds to the velocity.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;
use thiserror::Error;

mod validate;

pub use validate::shown_number;

/// Most pipes that can exist at once; rule sets that would need more are rejected.
pub const MAX_PIPES: usize = 8;
/// Longest `flap_path`.
pub const MAX_FLAP_PATH: usize = 64;
/// Largest magnitude of any number in [`Rules`] (px, px per frame, rewards).
pub const MAX_EXTENT: f64 = 10_000.0;
/// Longest the bird may wait for the next pipe, in frames (5.5 minutes at 30 fps; the slowest
/// preset waits 200): rules whose pipes stop coming, or come slower, are refused, since a game
/// capped by score would end only after hours, or never.
pub const MAX_FRAMES_PER_PIPE: u64 = 10_000;

/// How pipes enter the screen after the initial ones.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PipeSpawn {
    /// DQN / Classic: a new pipe appears at `spawn_x` when the first pipe's x lies in
    /// `(screen_width − 2·pipe_spacing, screen_width − 2·pipe_spacing + pipe_speed]` (with the
    /// defaults that is the replicas' `0 < x < 5` on their integer positions); a pipe is removed once
    /// `x < −pipe_width`.
    Spawn,
    /// Gymnasium: a fixed set of pipes; one whose `x < −pipe_width` moves to `spawn_x` with a
    /// new gap.
    Recycle,
}

/// What a flap does to the bird.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlapMode {
    /// The replicas: the velocity becomes `flap_velocity` (gravity skips that frame).
    Set,
    /// A thrust: `flap_velocity` is added to the velocity (gravity skips that frame).
    Add,
    /// A stereotyped move: for the next `flap_path.len()` frames the bird moves by
    /// `flap_path[j]` px whatever its velocity (no gravity), then falls from rest. A flap
    /// during the path starts it again.
    Path,
}

/// What the top edge of the screen does to a bird that reaches it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ceiling {
    /// The bird's y is clamped at 0 (DQN).
    Clamp,
    /// The bird flies on above the screen (Classic, Gymnasium).
    None,
    /// A bird whose top edge goes above the screen dies.
    Kills,
}

/// All the game's constants. Units: pixels and frames (30 frames per second).
///
/// Velocities are in pixels per frame, positive downwards (screen coordinates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rules {
    /// Screen width (288 in every replica).
    pub screen_width: f64,
    /// Screen height (512 in every replica).
    pub screen_height: f64,
    /// y of the ground's top edge: 0.79 · 512 = 404.48.
    pub ground_y: f64,
    /// Bird's left edge; it never moves horizontally (57).
    pub bird_x: f64,
    /// Bird sprite width (34).
    pub bird_width: f64,
    /// Bird sprite height (24).
    pub bird_height: f64,
    /// Bird's top edge at reset (244).
    pub bird_start_y: f64,
    /// Bird's velocity at reset (0 in DQN, −9 in Classic and Gymnasium).
    pub bird_start_velocity: f64,
    /// Added to the velocity on every frame without a flap (1).
    pub gravity: f64,
    /// A flap *sets* the velocity to this value and skips gravity that frame (−9); with
    /// `flap_mode = "add"` it is added instead.
    pub flap_velocity: f64,
    /// What a flap does: `set` (every replica), `add`, or `path` (see [`FlapMode`]).
    pub flap_mode: FlapMode,
    /// The per-frame moves (px, negative up) of a `path` flap; unused otherwise.
    pub flap_path: Vec<f64>,
    /// Velocity never exceeds this when falling (10).
    pub max_fall_velocity: f64,
    /// A flap only acts while the bird's y is above this value (−2 · bird height = −48).
    pub flap_min_y: f64,
    /// The top of the screen: DQN clamps the bird's y at 0; the others let it fly above; some
    /// games kill it there. (Older files may say `ceiling_clamp = true | false`.)
    pub ceiling: Ceiling,
    /// Standard deviation of Gaussian jitter added to `flap_velocity` on each flap, or to each
    /// frame's move of a path flap (0).
    pub flap_noise_std: f64,
    /// Standard deviation of Gaussian jitter added to `gravity` on each frame (0).
    pub gravity_noise_std: f64,
    /// Pipe width (52).
    pub pipe_width: f64,
    /// Height of each pipe sprite above and below the gap (320).
    pub pipe_height: f64,
    /// Vertical size of the gap between upper and lower pipe (100).
    pub pipe_gap: f64,
    /// Pipes move left by this many pixels per frame (4).
    pub pipe_speed: f64,
    /// Horizontal distance between consecutive initial pipes, and the scale of the spawn
    /// trigger (144).
    pub pipe_spacing: f64,
    /// x of the first pipe at reset (288 DQN and Gymnasium, 488 Classic).
    pub first_pipe_x: f64,
    /// Pipes present at reset, `pipe_spacing` apart (2, Gymnasium 3).
    pub initial_pipes: u32,
    /// How later pipes appear.
    pub pipe_spawn: PipeSpawn,
    /// x where a new (or recycled) pipe appears (298 = screen width + 10; Gymnasium 397.6).
    pub spawn_x: f64,
    /// Smallest gap top y (100 DQN, 80 Classic).
    pub gap_top_min: f64,
    /// Largest gap top y (170 DQN, 221 Classic).
    pub gap_top_max: f64,
    /// Gap tops are drawn uniformly from `gap_top_min, gap_top_min + step, …, ≤ gap_top_max`
    /// (10 DQN, 1 Classic).
    pub gap_top_step: f64,
    /// Reward per frame survived (0.1).
    pub reward_alive: f64,
    /// Reward for passing a pipe; replaces the frame reward (1).
    pub reward_pipe: f64,
    /// Reward on the crashing frame; replaces the others (−1).
    pub reward_crash: f64,
}

/// A named preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// DeepLearningFlappyBird (the default).
    Dqn,
    /// The original pygame FlapPyBird.
    FlappyClassic,
    /// flappy-bird-gymnasium 0.4.0.
    Gymnasium,
    /// A test bed: a flap is a stereotyped six-frame rise, and the top of the screen kills.
    PathFlap,
    /// A test bed: 60-fps-like scale (gravity 0.25, flap −4.5, pipes at 2 px per frame, 400
    /// px apart, so one pipe is on screen at a time), no ceiling.
    SlowWide,
    /// A test bed: a flap adds −7 to the velocity instead of setting it; the top kills.
    Thrust,
}

impl Preset {
    /// Every preset, in the order the CLI lists them.
    pub const ALL: [Preset; 6] = [
        Preset::Dqn,
        Preset::FlappyClassic,
        Preset::Gymnasium,
        Preset::PathFlap,
        Preset::SlowWide,
        Preset::Thrust,
    ];

    /// The preset's CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Dqn => "dqn",
            Preset::FlappyClassic => "flappy-classic",
            Preset::Gymnasium => "gymnasium",
            Preset::PathFlap => "path-flap",
            Preset::SlowWide => "slow-wide",
            Preset::Thrust => "thrust",
        }
    }

    /// Looks a preset up by its CLI name.
    pub fn from_name(name: &str) -> Result<Preset, RulesError> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| RulesError::UnknownPreset(name.to_string()))
    }

    /// The preset's rules.
    pub fn rules(self) -> Rules {
        let dqn = Rules {
            screen_width: 288.0,
            screen_height: 512.0,
            ground_y: 512.0 * 0.79,
            bird_x: 57.0,
            bird_width: 34.0,
            bird_height: 24.0,
            bird_start_y: 244.0,
            bird_start_velocity: 0.0,
            gravity: 1.0,
            flap_velocity: -9.0,
            flap_mode: FlapMode::Set,
            flap_path: Vec::new(),
            max_fall_velocity: 10.0,
            flap_min_y: -48.0,
            ceiling: Ceiling::Clamp,
            flap_noise_std: 0.0,
            gravity_noise_std: 0.0,
            pipe_width: 52.0,
            pipe_height: 320.0,
            pipe_gap: 100.0,
            pipe_speed: 4.0,
            pipe_spacing: 144.0,
            first_pipe_x: 288.0,
            initial_pipes: 2,
            pipe_spawn: PipeSpawn::Spawn,
            spawn_x: 298.0,
            gap_top_min: 100.0,
            gap_top_max: 170.0,
            gap_top_step: 10.0,
            reward_alive: 0.1,
            reward_pipe: 1.0,
            reward_crash: -1.0,
        };
        match self {
            Preset::Dqn => dqn,
            Preset::FlappyClassic => Rules {
                bird_start_velocity: -9.0,
                ceiling: Ceiling::None,
                first_pipe_x: 488.0,
                gap_top_min: 80.0,
                gap_top_max: 221.0,
                gap_top_step: 1.0,
                ..dqn
            },
            Preset::Gymnasium => Rules {
                bird_start_velocity: -9.0,
                ceiling: Ceiling::None,
                initial_pipes: 3,
                pipe_spawn: PipeSpawn::Recycle,
                spawn_x: 288.0 + 52.0 + 57.6,
                ..dqn
            },
            Preset::PathFlap => Rules {
                flap_mode: FlapMode::Path,
                flap_path: vec![-5.5, -8.5, -10.0, -10.0, -8.5, -5.5],
                ceiling: Ceiling::Kills,
                ..dqn
            },
            Preset::SlowWide => Rules {
                gravity: 0.25,
                flap_velocity: -4.5,
                max_fall_velocity: 5.0,
                ceiling: Ceiling::None,
                bird_start_velocity: -4.5,
                pipe_speed: 2.0,
                pipe_spacing: 400.0,
                initial_pipes: 2,
                pipe_spawn: PipeSpawn::Recycle,
                // A pipe leaving at x < −52 reappears one spacing behind the other.
                spawn_x: 2.0 * 400.0 - 52.0 - 2.0,
                ..dqn
            },
            Preset::Thrust => Rules {
                flap_mode: FlapMode::Add,
                flap_velocity: -7.0,
                ceiling: Ceiling::Kills,
                ..dqn
            },
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a rule set was refused.
#[derive(Debug, Error)]
pub enum RulesError {
    /// The preset name is not one of [`Preset::ALL`].
    #[error(
        "unknown preset `{0}` (expected one of: dqn, flappy-classic, gymnasium, path-flap, slow-wide, thrust)"
    )]
    UnknownPreset(String),
    /// The physics file could not be read.
    #[error("cannot read physics file {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
    /// The TOML did not parse or named an unknown field.
    #[error("invalid physics file {path}: {message}")]
    Parse {
        /// The file (or `<string>`).
        path: String,
        /// The parser's message, one line.
        message: String,
    },
    /// A field has a value the game cannot run with.
    #[error("invalid value for `{field}`: {reason}")]
    Invalid {
        /// The offending field.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

fn invalid(field: &'static str, reason: impl Into<String>) -> RulesError {
    RulesError::Invalid {
        field,
        reason: reason.into(),
    }
}

impl Default for Rules {
    fn default() -> Self {
        Preset::Dqn.rules()
    }
}

impl Rules {
    /// Applies a TOML overlay on `base`. The text may name a `preset = "…"` to start from
    /// instead of `base`; every other key must be a field of [`Rules`]. The result is validated.
    pub fn overlay_toml(base: &Rules, text: &str, origin: &str) -> Result<Rules, RulesError> {
        let parse_err = |message: String| RulesError::Parse {
            path: origin.to_string(),
            message: message.lines().next().unwrap_or("").trim().to_string(),
        };
        let mut patch: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            // The parser's first line names the location; the rest is a source excerpt.
            parse_err(e.message().to_string())
        })?;
        let start = match patch.remove("preset") {
            Some(toml::Value::String(name)) => Preset::from_name(&name)?.rules(),
            Some(_) => return Err(parse_err("`preset` must be a string".into())),
            None => base.clone(),
        };
        let mut merged = toml::Table::try_from(&start).map_err(|e| parse_err(e.to_string()))?;
        for (key, value) in patch {
            // The older boolean spelling of `ceiling`.
            let (key, value) = match (key.as_str(), value) {
                ("ceiling_clamp", toml::Value::Boolean(clamp)) => (
                    "ceiling".to_string(),
                    toml::Value::String(if clamp { "clamp" } else { "none" }.into()),
                ),
                (_, value) => (key, value),
            };
            if !merged.contains_key(&key) {
                return Err(parse_err(format!("unknown field `{key}`")));
            }
            // TOML writes 10 as an integer; the fields are floats, so widen integers given
            // for float fields.
            let value = match (&merged[&key], value) {
                (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
                (toml::Value::Array(_), toml::Value::Array(items)) => toml::Value::Array(
                    items
                        .into_iter()
                        .map(|v| match v {
                            toml::Value::Integer(i) => toml::Value::Float(i as f64),
                            v => v,
                        })
                        .collect(),
                ),
                (_, v) => v,
            };
            let expected = &merged[&key];
            if std::mem::discriminant(expected) != std::mem::discriminant(&value) {
                return Err(parse_err(format!(
                    "`{key}` must be of type {}, not {}",
                    expected.type_str(),
                    value.type_str()
                )));
            }
            merged.insert(key, value);
        }
        let rules: Rules = merged
            .try_into()
            .map_err(|e: toml::de::Error| parse_err(e.message().to_string()))?;
        rules.validate()?;
        Ok(rules)
    }

    /// The rules of preset `preset` with the physics file `physics` laid over them, if any:
    /// what every command's `--preset` and `--physics` mean.
    pub fn load(preset: &str, physics: Option<&Path>) -> Result<Rules, RulesError> {
        let base = Preset::from_name(preset)?.rules();
        match physics {
            Some(path) => Rules::overlay_file(&base, path),
            None => Ok(base),
        }
    }

    /// Reads a TOML overlay from a file (see [`Rules::overlay_toml`]).
    pub fn overlay_file(base: &Rules, path: &Path) -> Result<Rules, RulesError> {
        let text =
            files::read_bounded_text(path, files::TEXT_LIMIT).map_err(|error| RulesError::Io {
                path: path.display().to_string(),
                error,
            })?;
        Rules::overlay_toml(base, &text, &path.display().to_string())
    }

    /// The rules as TOML (every field), e.g. to start a physics file from.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("Rules always serialises")
    }

    /// The number of distinct gap-top values.
    pub fn gap_top_choices(&self) -> u64 {
        (((self.gap_top_max - self.gap_top_min) / self.gap_top_step + 1e-9).floor() as u64)
            .saturating_add(1)
    }
}
