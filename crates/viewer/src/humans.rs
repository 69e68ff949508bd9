//! The human baseline measured here: each finished human game is one JSON line in a local
//! results file.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One human game.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanGame {
    /// Seconds since the Unix epoch when it ended.
    pub time: u64,
    /// Rule preset.
    pub preset: String,
    /// The game's seed (replays it with `actions`).
    pub seed: u64,
    /// Pipes passed.
    pub score: u32,
    /// Frames played.
    pub frames: u64,
    /// One character a frame: `1` flap, `0` idle.
    pub actions: String,
}

/// Appends `game` to `path` as one line (one `write` call, so concurrent sessions never
/// interleave within a line).
pub fn append(path: &Path, game: &HumanGame) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut line = serde_json::to_string(game).map_err(std::io::Error::other)?;
    line.push('\n');
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    f.write_all(line.as_bytes())?;
    f.sync_data()
}

/// The games in `path` and the number of lines that were not games (e.g. a torn last line).
pub fn read(path: &Path) -> std::io::Result<(Vec<HumanGame>, usize)> {
    let text = files::read_bounded_text(path, files::TEXT_LIMIT)?;
    let mut games = Vec::new();
    let mut bad = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str(line) {
            Ok(g) => games.push(g),
            Err(_) => bad += 1,
        }
    }
    Ok((games, bad))
}
