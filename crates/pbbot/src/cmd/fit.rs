//! `pbbot fit`: watch pb-uniform play and print the physics it fitted beside the true rules.

use crate::args::{FitArgs, check_count};
use anyhow::Result;
use flappy::Limits;
use flappy::arena::play_game;
use planner::agent::{PbAgent, UniformPrior};
use planner::{Budget, Options};

pub(crate) fn run(a: FitArgs) -> Result<()> {
    // A million frames is some minutes of play at N = 256; the fit has long settled by then.
    check_count("--frames", a.frames, 1_000_000)?;
    let rules = a.game.rules()?;
    let mut agent = PbAgent::new(
        "pb-uniform",
        Box::new(UniformPrior { alpha0: 1.0 }),
        Options::improved(),
        Budget::Samples(256),
    );
    let limits = Limits {
        max_frames: Some(a.frames),
        ..a.game.limits()
    };
    let r = play_game(&mut agent, &rules, limits, a.seed, |_, _, _| {});
    println!(
        "watched {} frames of pb-uniform play (score {}); fitted model:",
        r.frames, r.score
    );
    println!("{}", agent.observer().model());
    let flap = match rules.flap_mode {
        flappy::FlapMode::Set => format!("sets {}", rules.flap_velocity),
        flappy::FlapMode::Add => format!("adds {}", rules.flap_velocity),
        flappy::FlapMode::Path => format!("path {:?} then falls from rest", rules.flap_path),
    };
    println!(
        "true rules (never read by the bot): gravity {}, flap {flap}, max fall {}, ceiling {:?}, pipe speed {}, gap {}, flap noise sd {}, gravity noise sd {}",
        rules.gravity,
        rules.max_fall_velocity,
        rules.ceiling,
        rules.pipe_speed,
        rules.pipe_gap,
        rules.flap_noise_std,
        rules.gravity_noise_std
    );
    Ok(())
}
