//! Which game: `--preset`, `--physics` and the limits.

use anyhow::Result;
use clap::Args;
use flappy::{Limits, Rules};
use std::path::PathBuf;

/// Which game: a preset and an optional TOML overlay.
#[derive(Args, Clone)]
pub(crate) struct GameArgs {
    /// Rule preset: dqn (default), flappy-classic, gymnasium; test beds path-flap, slow-wide, thrust.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
    /// TOML file overriding single fields of the preset (see `pbbot rules`).
    #[arg(long, value_name = "FILE")]
    pub physics: Option<PathBuf>,
    /// End a game once this many pipes are passed (truncated).
    #[arg(long)]
    pub max_score: Option<u32>,
    /// End a game after this many frames (truncated).
    #[arg(long)]
    pub max_frames: Option<u64>,
}

impl GameArgs {
    pub(crate) fn rules(&self) -> Result<Rules> {
        Ok(Rules::load(&self.preset, self.physics.as_deref())?)
    }

    pub(crate) fn limits(&self) -> Limits {
        Limits {
            max_score: self.max_score,
            max_frames: self.max_frames,
        }
    }
}
