//! Animated GIFs of games. The env is deterministic given its seed and the actions, so a game
//! is recorded as its action log and replayed here frame by frame: no frames are held while
//! the bot plays, and a wall-clock-budget game can be drawn exactly as it happened.

use flappy::render::render_rgb;
use flappy::{Action, Env, Limits, Rules};
use std::path::Path;

/// How a GIF is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GifOptions {
    /// Keep every k-th game frame (the game runs at 30 fps).
    pub every: usize,
    /// Stop after this many game frames.
    pub max_frames: usize,
    /// Integer downscale of the 288×512 screen.
    pub downscale: usize,
}

impl Default for GifOptions {
    fn default() -> Self {
        GifOptions {
            every: 2,
            max_frames: 600,
            downscale: 2,
        }
    }
}

/// Replays `actions` from `seed` and writes the frames to `path` (atomically). Returns the
/// number of GIF frames.
pub fn write_replay(
    rules: &Rules,
    seed: u64,
    actions: &[Action],
    path: &Path,
    options: GifOptions,
) -> Result<usize, String> {
    if options.every == 0 || options.downscale == 0 {
        return Err("GIF frame step and downscale must be at least 1".into());
    }
    let mut env = Env::new(rules.clone(), Limits::default());
    env.reset(seed);
    let first = render_rgb(&env);
    let (w, h) = (
        first.width / options.downscale,
        first.height / options.downscale,
    );
    let mut bytes = Vec::new();
    let mut count = 0;
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w as u16, h as u16, &[])
            .map_err(|e| format!("GIF: {e}"))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| format!("GIF: {e}"))?;
        let delay = ((options.every as f64 * 100.0 / 30.0).round() as u16).max(2);
        let mut add = |img: &flappy::render::RgbImage| -> Result<(), String> {
            let mut small = Vec::with_capacity(w * h * 3);
            for y in 0..h {
                for x in 0..w {
                    let i = ((y * options.downscale) * img.width + x * options.downscale) * 3;
                    small.extend_from_slice(&img.pixels[i..i + 3]);
                }
            }
            let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &small, 10);
            frame.delay = delay;
            encoder.write_frame(&frame).map_err(|e| format!("GIF: {e}"))
        };
        add(&first)?;
        count += 1;
        for (i, &a) in actions.iter().take(options.max_frames).enumerate() {
            let step = env.step(a);
            if (i + 1) % options.every == 0 || step.terminated || step.truncated {
                add(&render_rgb(&env))?;
                count += 1;
            }
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    prior::atomic_write(path, &bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(count)
}
