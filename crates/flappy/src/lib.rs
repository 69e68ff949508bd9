//! Flappy Bird, faithful to the public replicas, seeded, headless and fast.
//!
//! * [`Rules`] holds every constant; [`Preset`] gives the replicas' values; a TOML overlay
//!   changes single fields ([`Rules::overlay_file`]).
//! * [`Env`] is a Gymnasium-style environment: [`Env::reset`] with a seed, [`Env::step`] with an
//!   [`Action`], returning a [`Step`] (observation, reward, terminated, truncated, info).
//! * [`render`] draws 80×80 grayscale frames (the CNN's input) and RGB frames for people.
//! * [`message`] reads the agent protocol's observation of any Flappy-like game.
//! * [`room`] says how much room a world leaves a perfect player (none: no one can pass it).
//! * [`agents`] has the simple agents, and [`arena`] plays many seeded games in parallel with
//!   results identical to a serial run.
//!
//! ```
//! use flappy::{Action, Env, Limits, Preset};
//! let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
//! let (obs, _) = env.reset(7);
//! assert_eq!(obs.bird.y, 244.0);
//! let step = env.step(Action::Flap);
//! assert_eq!(step.obs.bird.y, 235.0); // a flap sets the velocity to −9
//! ```

// Library code reports errors; the few `expect`s left state an invariant in their message.
#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod agents;
pub mod arena;
mod game;
pub mod message;
pub mod render;
mod room;
mod rules;

pub use game::{
    Action, BirdBox, Crash, Env, Info, Limits, Observation, Pipe, PipeView, Scenario, Step,
    game_seed, hover_flap_rate, splitmix64,
};
pub use room::{Room, room};
pub use rules::{
    Ceiling, FlapMode, MAX_FLAP_PATH, MAX_PIPES, PipeSpawn, Preset, Rules, RulesError, shown_number,
};
