//! Playing many seeded games of one agent configuration: what `eval` and `demo` share.

use crate::args::{AgentArgs, GameArgs, MAX_GAMES, MAX_THREADS, check_count};
use crate::summary::{Summary, summarise};
use crate::ui::games_bar;
use anyhow::{Result, bail};
use flappy::arena::{play_games, play_games_logged};
use indicatif::ProgressBar;

/// Runs `games` games of one agent configuration; the building block of eval and demo.
pub(crate) fn evaluate(
    game: &GameArgs,
    agent: &AgentArgs,
    games: std::ops::Range<u64>,
    seed: u64,
    quiet: bool,
) -> Result<Summary> {
    check_count("--games", games.end - games.start, MAX_GAMES)?;
    let rules = game.rules()?;
    let factory = agent.factory()?;
    let name = factory().name();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        games_bar(games.end - games.start, &name)
    };
    let results = play_games(&*factory, &rules, game.limits(), seed, games, &|_| {
        bar.inc(1)
    });
    bar.finish_and_clear();
    Ok(summarise(name, agent.labels()?, &results))
}

/// One row's games with every game's action log (for replays).
pub(crate) fn play_logged(
    game: &GameArgs,
    agent: &AgentArgs,
    games: u64,
    seed: u64,
) -> Result<(Summary, Vec<Vec<flappy::Action>>)> {
    let rules = game.rules()?;
    let factory = agent.factory()?;
    let name = factory().name();
    let bar = games_bar(games, &name);
    let played = play_games_logged(&*factory, &rules, game.limits(), seed, 0..games, &|_| {
        bar.inc(1)
    });
    bar.finish_and_clear();
    let (results, logs): (Vec<_>, Vec<_>) = played.into_iter().unzip();
    Ok((summarise(name, agent.labels()?, &results), logs))
}

/// Runs `f` on a pool of `threads` workers (None: rayon's default, all cores).
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T> {
    match threads {
        None => Ok(f()),
        Some(n) if n == 0 || n > MAX_THREADS => {
            bail!("--threads must be between 1 and {MAX_THREADS}, got {n}")
        }
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
            Ok(pool.install(f))
        }
    }
}
