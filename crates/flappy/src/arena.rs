//! Plays seeded games: one at a time with hooks for recorders, or many in parallel with
//! results identical to a serial run (each game owns its env, agent and derived seed).

use crate::agents::{Agent, AgentStats};
use crate::game::{Action, Crash, Env, Limits, Step, game_seed};
use crate::render::{Frame80, FrameStack, render80};
use crate::rules::Rules;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The outcome of one game.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GameResult {
    /// The game's own seed (replays it alone).
    pub seed: u64,
    /// Pipes passed.
    pub score: u32,
    /// `step` calls, the crashing one included.
    pub frames: u64,
    /// True if the bird crashed (false: a limit truncated the game).
    pub crashed: bool,
    /// What it crashed into.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crash: Option<Crash>,
    /// The agent's counters.
    #[serde(skip)]
    pub stats: AgentStats,
}

/// Plays one game with `agent`. `on_step` sees the env after each step with the action taken
/// (recorders use it; pass `|_, _, _| {}` otherwise).
pub fn play_game(
    agent: &mut dyn Agent,
    rules: &Rules,
    limits: Limits,
    seed: u64,
    mut on_step: impl FnMut(&Env, Action, &Step),
) -> GameResult {
    let mut env = Env::new(rules.clone(), limits);
    let (mut obs, _) = env.reset(seed);
    agent.reset(seed, &obs);
    let wants_frames = agent.needs_frames();
    let mut stack = FrameStack::default();
    let mut frame: Frame80 = [0; crate::render::FRAME_LEN];
    if wants_frames {
        render80(&env, &mut frame);
        stack.reset(&frame);
    }
    loop {
        let action = agent.act(&obs, wants_frames.then_some(&stack));
        let step = env.step(action);
        on_step(&env, action, &step);
        if step.terminated || step.truncated {
            return GameResult {
                seed,
                score: step.info.score,
                frames: step.info.frames,
                crashed: step.terminated,
                crash: step.info.crash,
                stats: agent.stats(),
            };
        }
        obs = step.obs;
        if wants_frames {
            render80(&env, &mut frame);
            stack.push(&frame);
        }
    }
}

/// Plays games `games` (indices) in parallel; game `k` uses seed [`game_seed`]`(run_seed, k)` and a fresh
/// agent from `make_agent`. Results come back in game order; `on_done` is called as each
/// finishes (for progress bars), from worker threads.
pub fn play_games(
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
    rules: &Rules,
    limits: Limits,
    run_seed: u64,
    games: std::ops::Range<u64>,
    on_done: &(dyn Fn(&GameResult) + Sync),
) -> Vec<GameResult> {
    play_each(make_agent, rules, limits, run_seed, games, on_done, false)
        .into_iter()
        .map(|(result, _)| result)
        .collect()
}

/// [`play_games`], with each game's actions (for replays and GIFs).
pub fn play_games_logged(
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
    rules: &Rules,
    limits: Limits,
    run_seed: u64,
    games: std::ops::Range<u64>,
    on_done: &(dyn Fn(&GameResult) + Sync),
) -> Vec<(GameResult, Vec<Action>)> {
    play_each(make_agent, rules, limits, run_seed, games, on_done, true)
}

fn play_each(
    make_agent: &(dyn Fn() -> Box<dyn Agent> + Sync),
    rules: &Rules,
    limits: Limits,
    run_seed: u64,
    games: std::ops::Range<u64>,
    on_done: &(dyn Fn(&GameResult) + Sync),
    log: bool,
) -> Vec<(GameResult, Vec<Action>)> {
    games
        .into_par_iter()
        .map(|k| {
            let mut agent = make_agent();
            let mut actions = Vec::new();
            let result = play_game(
                agent.as_mut(),
                rules,
                limits,
                game_seed(run_seed, k),
                |_, action, _| {
                    if log {
                        actions.push(action);
                    }
                },
            );
            on_done(&result);
            (result, actions)
        })
        .collect()
}
