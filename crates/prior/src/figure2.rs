//! The paper's Figure 2 probe: two scripted scenes, one where the bird must climb and one
//! where it must fall, to read the α a prior gives each.

use flappy::render::{FRAME_LEN, FrameStack, render80};
use flappy::{Action, Env, Limits, Pipe, Preset, Scenario};

/// The paper's α = (flap, idle) on its climb and fall frames.
pub const PAPER_CLIMB: (f64, f64) = (3.6, 16.8);
/// See [`PAPER_CLIMB`].
pub const PAPER_FALL: (f64, f64) = (0.7, 19.7);
/// The paper's θ*_flap, the flap rate that holds altitude in its game.
pub const PAPER_HOVER_RATE: f64 = 0.072;

/// A scripted scene on the DQN rules, stepped idle for 3 frames so the stack shows motion.
pub fn scene(bird_y: f64, bird_velocity: f64, gap_top: f64) -> FrameStack {
    let mut env = Env::new(Preset::Dqn.rules(), Limits::default());
    env.reset_to(
        &Scenario {
            bird_y,
            bird_velocity,
            pipes: vec![Pipe { x: 160.0, gap_top }, Pipe { x: 304.0, gap_top }],
        },
        0,
    );
    let mut frame = [0u8; FRAME_LEN];
    render80(&env, &mut frame);
    let mut stack = FrameStack::default();
    stack.reset(&frame);
    for _ in 0..3 {
        env.step(Action::Idle);
        render80(&env, &mut frame);
        stack.push(&frame);
    }
    stack
}

/// The two scenes: (label, frames), climb first.
pub fn scenes() -> [(&'static str, FrameStack); 2] {
    [
        (
            "must climb: bird low (y 300) and falling, gap 100..200 ahead",
            scene(300.0, 2.0, 100.0),
        ),
        (
            "must fall: bird high (y 80) and falling, gap 170..270 ahead",
            scene(80.0, 2.0, 170.0),
        ),
    ]
}
