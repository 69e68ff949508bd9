//! Play recordings and the (φ(s), α) training pairs made from them.
//!
//! A dataset stores, per frame, the game state needed to re-render the 80×80 frame exactly
//! (the bird's y and every pipe's x and gap top) plus the action, reward and crash flag. It is
//! one JSON document:
//!
//! ```json
//! {"format": "pbbot-dataset", "version": 1, "preprocessing": "gray80-v1",
//!  "rules": { …every Rules field… }, "agent": "pb-uniform",
//!  "frames": [{"game": 0, "t": 0, "bird_y": 244.0, "pipes": [[288.0, 130.0], [432.0, 110.0]],
//!              "action": 0, "reward": 0.1, "crashed": false}, …]}
//! ```
//!
//! Frames of one game are consecutive with `t = 0, 1, …`; `pipes` lists every pipe in the game
//! at that frame (also those not yet on screen, so the render is exact); `action`, `reward`
//! and `crashed` describe the step taken *from* that frame.

use files::atomic_write;
use flappy::agents::Agent;
use flappy::render::{FRAME_LEN, Frame80, FrameStack, STACK, render80};
use flappy::{Action, Env, Limits, Pipe, Rules, Scenario, game_seed};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// The dataset format's name.
pub const FORMAT: &str = "pbbot-dataset";
/// The dataset format's version.
pub const VERSION: u32 = 1;
/// How frames are turned into network input: 80×80 gray drawn directly, 4 stacked oldest
/// first, bytes scaled by 1/255.
pub const PREPROCESSING: &str = "gray80-v1";

/// Why a dataset could not be used.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// I/O failure.
    #[error("cannot read dataset {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// Not JSON, truncated, or missing fields.
    #[error("dataset {path} is corrupt or truncated: {message}")]
    Corrupt {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A field has an unexpected value.
    #[error("dataset {path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// One recorded frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    /// Game index within the dataset.
    pub game: u32,
    /// Frame index within the game.
    pub t: u32,
    /// Bird's top edge.
    pub bird_y: f64,
    /// Every pipe's `[x, gap_top]`.
    pub pipes: Vec<[f64; 2]>,
    /// Action taken from this frame: 0 idle, 1 flap.
    pub action: u8,
    /// Reward of that step.
    pub reward: f64,
    /// The step ended the game with a crash.
    pub crashed: bool,
}

/// A recording of play.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Always [`PREPROCESSING`].
    pub preprocessing: String,
    /// The rules the games were played by (needed to re-render frames).
    pub rules: Rules,
    /// The agent that played.
    pub agent: String,
    /// The frames, game by game.
    pub frames: Vec<FrameRecord>,
}

/// One training pair: the frame index whose stack is the input, and α, the action counts
/// over the next Δ frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Index into [`Dataset::frames`].
    pub frame: usize,
    /// α_i = #{j ∈ [t, t+Δ) : a_j = i}.
    pub alpha: [f32; Action::COUNT],
}

impl Dataset {
    /// Plays games with agents from `make_agent` (game k seeded by `game_seed(seed, k)`) until
    /// at least `frames` frames are recorded; `on_frame` is told the running count.
    pub fn collect(
        make_agent: &dyn Fn() -> Box<dyn Agent>,
        rules: &Rules,
        limits: Limits,
        frames: usize,
        seed: u64,
        mut on_frame: impl FnMut(usize),
    ) -> Dataset {
        let mut records = Vec::with_capacity(frames + 1000);
        let mut agent_name = String::new();
        let mut game = 0u32;
        while records.len() < frames {
            let mut agent = make_agent();
            agent_name = agent.name();
            let mut env = Env::new(rules.clone(), limits);
            let (mut obs, _) = env.reset(game_seed(seed, u64::from(game)));
            agent.reset(game_seed(seed, u64::from(game)), &obs);
            let mut stack = FrameStack::default();
            let mut frame: Frame80 = [0; FRAME_LEN];
            render80(&env, &mut frame);
            stack.reset(&frame);
            for t in 0u32.. {
                let state = (
                    env.bird_y(),
                    env.pipes().iter().map(|p| [p.x, p.gap_top]).collect(),
                );
                let frames_arg = agent.needs_frames().then_some(&stack);
                let action = agent.act(&obs, frames_arg);
                let step = env.step(action);
                records.push(FrameRecord {
                    game,
                    t,
                    bird_y: state.0,
                    pipes: state.1,
                    action: action.index() as u8,
                    reward: step.reward,
                    crashed: step.terminated,
                });
                on_frame(records.len());
                if step.terminated || step.truncated {
                    break;
                }
                obs = step.obs;
                render80(&env, &mut frame);
                stack.push(&frame);
            }
            game += 1;
        }
        Dataset {
            format: FORMAT.into(),
            version: VERSION,
            preprocessing: PREPROCESSING.into(),
            rules: rules.clone(),
            agent: agent_name,
            frames: records,
        }
    }

    /// Writes the dataset atomically.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let json = serde_json::to_vec(self).map_err(std::io::Error::other)?;
        atomic_write(path, &json)
    }

    /// Reads and checks a dataset: format, version, preprocessing, rules, and that every
    /// game's frames are consecutive.
    pub fn load(path: &Path) -> Result<Dataset, DatasetError> {
        let name = path.display().to_string();
        let bytes =
            files::read_bounded(path, files::DATASET_LIMIT).map_err(|e| DatasetError::Io {
                path: name.clone(),
                message: e.to_string(),
            })?;
        let ds: Dataset = serde_json::from_slice(&bytes).map_err(|e| DatasetError::Corrupt {
            path: name.clone(),
            message: e.to_string(),
        })?;
        ds.check().map_err(|message| DatasetError::Invalid {
            path: name,
            message,
        })?;
        Ok(ds)
    }

    fn check(&self) -> Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format is `{}`, expected `{FORMAT}`", self.format));
        }
        if self.version != VERSION {
            return Err(format!(
                "version {} is not supported (expected {VERSION})",
                self.version
            ));
        }
        if self.preprocessing != PREPROCESSING {
            return Err(format!(
                "preprocessing `{}` differs from this build's `{PREPROCESSING}`",
                self.preprocessing
            ));
        }
        self.rules.validate().map_err(|e| format!("rules: {e}"))?;
        if self.frames.is_empty() {
            return Err("no frames".into());
        }
        for (i, w) in self.frames.windows(2).enumerate() {
            let same_game = w[1].game == w[0].game;
            let ok = if same_game {
                Some(w[1].t) == w[0].t.checked_add(1) && !w[0].crashed
            } else {
                Some(w[1].game) == w[0].game.checked_add(1) && w[1].t == 0
            };
            if !ok {
                return Err(format!("frame {} does not follow frame {i}", i + 1));
            }
        }
        if self.frames[0].t != 0 {
            return Err("the first frame must have t = 0".into());
        }
        // Games are numbered from 0 (training sizes its split by the last game's number).
        if self.frames[0].game != 0 {
            return Err("the first frame must be of game 0".into());
        }
        for (i, f) in self.frames.iter().enumerate() {
            if usize::from(f.action) >= Action::COUNT || !f.bird_y.is_finite() {
                return Err(format!("frame {i} has an invalid action or position"));
            }
            if f.pipes.len() > flappy::MAX_PIPES || f.pipes.iter().flatten().any(|v| !v.is_finite())
            {
                return Err(format!("frame {i} has invalid pipes"));
            }
        }
        Ok(())
    }

    /// The training pairs for window Δ = `delta`: one per frame whose next Δ frames are all in
    /// the same game and end without a crash (the paper leaves out negatively rewarded tuples).
    pub fn targets(&self, delta: usize) -> Vec<Target> {
        let n = self.frames.len();
        let mut out = Vec::new();
        for i in 0..n {
            let end = i + delta;
            if delta == 0 || end > n {
                continue;
            }
            let window = &self.frames[i..end];
            if window
                .iter()
                .any(|f| f.game != self.frames[i].game || f.crashed)
            {
                continue;
            }
            let mut alpha = [0f32; Action::COUNT];
            for f in window {
                alpha[usize::from(f.action)] += 1.0;
            }
            out.push(Target { frame: i, alpha });
        }
        out
    }

    /// Renders frame `i`'s state into `out`.
    pub fn render(&self, i: usize, env: &mut Env, out: &mut Frame80) {
        let f = &self.frames[i];
        let scenario = Scenario {
            bird_y: f.bird_y,
            bird_velocity: 0.0,
            pipes: f
                .pipes
                .iter()
                .map(|p| Pipe {
                    x: p[0],
                    gap_top: p[1],
                })
                .collect(),
        };
        env.reset_to(&scenario, 0);
        render80(env, out);
    }

    /// The stacked input φ(s) of frame `i` (frames t−3 … t of its game, the first frame
    /// repeated before the game's start, exactly as [`FrameStack`] does in play), written into
    /// `out` as 4·80·80 bytes.
    pub fn stack(&self, i: usize, env: &mut Env, out: &mut [u8]) {
        let t = self.frames[i].t as usize;
        let mut frame: Frame80 = [0; FRAME_LEN];
        for slot in 0..STACK {
            let back = STACK - 1 - slot;
            let j = i - back.min(t);
            self.render(j, env, &mut frame);
            out[slot * FRAME_LEN..(slot + 1) * FRAME_LEN].copy_from_slice(&frame);
        }
    }

    /// A 64-bit FNV-1a hash of the dataset's JSON, recorded in checkpoints.
    pub fn content_hash(&self) -> String {
        let json = serde_json::to_vec(self).unwrap_or_default();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in json {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }
}
