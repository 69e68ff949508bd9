//! Which game: `--preset`, `--physics` and the limits.

use anyhow::Result;
use clap::Args;
use flappy::{Limits, Rules};
use std::path::PathBuf;

/// The pipes a game ends at when neither `--max-score` nor `--max-frames` is given: the
/// planners rarely crash on the default rules, and a game with no end would never finish
/// `eval` or `play`. A larger `--max-score` (up to 4,294,967,295) plays longer.
pub(crate) const DEFAULT_MAX_SCORE: u32 = 1000;

/// Which world: a preset and an optional TOML overlay.
#[derive(Args, Clone)]
pub(crate) struct WorldArgs {
    /// Rule preset: dqn (default), flappy-classic, gymnasium; test beds path-flap, slow-wide, thrust.
    #[arg(long, default_value = "dqn")]
    pub preset: String,
    /// TOML file overriding single fields of the preset (see `pbbot rules`).
    #[arg(long, value_name = "FILE")]
    pub physics: Option<PathBuf>,
}

impl WorldArgs {
    /// The preset's rules with the physics file laid over them.
    pub(crate) fn rules(&self) -> Result<Rules> {
        Ok(Rules::load(&self.preset, self.physics.as_deref())?)
    }
}

/// Which game: the world and the limits.
#[derive(Args, Clone)]
pub(crate) struct GameArgs {
    #[command(flatten)]
    pub world: WorldArgs,
    /// End a game once this many pipes are passed (truncated). Without it or --max-frames, a
    /// game ends at 1000 pipes: a bot that never crashes would otherwise play forever.
    /// At least 1: a game capped at 0 would end before it began.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_score: Option<u32>,
    /// End a game after this many frames (truncated; at least 1).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_frames: Option<u64>,
}

impl GameArgs {
    pub(crate) fn rules(&self) -> Result<Rules> {
        self.world.rules()
    }

    /// The limits asked for, or [`DEFAULT_MAX_SCORE`] pipes where neither is.
    pub(crate) fn limits(&self) -> Limits {
        let uncapped = self.max_score.is_none() && self.max_frames.is_none();
        Limits {
            max_score: self.max_score.or(uncapped.then_some(DEFAULT_MAX_SCORE)),
            max_frames: self.max_frames,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn game(max_score: Option<u32>, max_frames: Option<u64>) -> GameArgs {
        GameArgs {
            world: WorldArgs {
                preset: "dqn".into(),
                physics: None,
            },
            max_score,
            max_frames,
        }
    }

    #[test]
    fn a_game_without_limits_ends_at_the_default_cap_and_given_limits_stand() {
        let default = game(None, None).limits();
        assert_eq!(default.max_score, Some(DEFAULT_MAX_SCORE));
        assert_eq!(default.max_frames, None);
        let scored = game(Some(7), None).limits();
        assert_eq!((scored.max_score, scored.max_frames), (Some(7), None));
        // A frame limit alone already ends every game: no pipe cap is added to it.
        let framed = game(None, Some(300)).limits();
        assert_eq!((framed.max_score, framed.max_frames), (None, Some(300)));
    }
}
