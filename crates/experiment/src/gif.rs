//! Animated GIFs of games. The env is deterministic given its seed and the actions, so a game
//! is recorded as its action log and replayed here frame by frame: no frames are held while
//! the bot plays, and a wall-clock-budget game can be drawn exactly as it happened.

use crate::Error;
use crate::error::{invalid, io_error};
use flappy::render::{RgbImage, render_rgb};
use flappy::{Action, Env, Limits, Rules};
use planner::record::Trajectory;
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

/// Draws a line segment into `img` (clipped), 2 px wide so it survives downscaling.
pub fn draw_line(img: &mut RgbImage, from: (f64, f64), to: (f64, f64), rgb: [u8; 3]) {
    let steps = ((to.0 - from.0).abs().max((to.1 - from.1).abs()).ceil() as usize).max(1);
    for i in 0..=steps {
        let f = i as f64 / steps as f64;
        let (x, y) = (from.0 + (to.0 - from.0) * f, from.1 + (to.1 - from.1) * f);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (px, py) = (x.floor() as i64 + dx, y.floor() as i64 + dy);
            if px >= 0 && py >= 0 && (px as usize) < img.width && (py as usize) < img.height {
                let k = (py as usize * img.width + px as usize) * 3;
                img.pixels[k..k + 3].copy_from_slice(&rgb);
            }
        }
    }
}

/// Draws a decision's imagined plans from the bird at (x, y), `dx` px per future frame:
/// survivors green, crashes red.
pub fn draw_plans(img: &mut RgbImage, bird: (f64, f64), dx: f64, plans: &[Trajectory]) {
    for p in plans {
        let colour = if p.crashed {
            [230, 60, 60]
        } else {
            [40, 200, 120]
        };
        let mut at = bird;
        for (i, &y) in p.ys.iter().enumerate() {
            let next = (bird.0 + (i + 1) as f64 * dx, f64::from(y));
            draw_line(img, at, next, colour);
            at = next;
        }
    }
}

/// Draws extra marks on frame `frame` (the state after that many steps) before encoding.
pub type Overlay<'a> = &'a dyn Fn(usize, &Env, &mut RgbImage);

/// Replays `actions` from `seed` and writes the frames to `path` (atomically), with an
/// optional overlay. Returns the number of GIF frames.
pub fn write_replay(
    rules: &Rules,
    seed: u64,
    actions: &[Action],
    path: &Path,
    options: GifOptions,
) -> Result<usize, Error> {
    write_replay_with(rules, seed, actions, path, options, None)
}

/// [`write_replay`] with an overlay.
pub fn write_replay_with(
    rules: &Rules,
    seed: u64,
    actions: &[Action],
    path: &Path,
    options: GifOptions,
    overlay: Option<Overlay>,
) -> Result<usize, Error> {
    if options.every == 0 || options.downscale == 0 {
        return Err(invalid!("GIF frame step and downscale must be at least 1"));
    }
    let mut env = Env::new(rules.clone(), Limits::default());
    env.reset(seed);
    let draw = |frame: usize, env: &Env| {
        let mut img = render_rgb(env);
        if let Some(o) = overlay {
            o(frame, env, &mut img);
        }
        img
    };
    let first = draw(0, &env);
    let (w, h) = (
        first.width / options.downscale,
        first.height / options.downscale,
    );
    let mut bytes = Vec::new();
    let mut count = 0;
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w as u16, h as u16, &[])
            .map_err(|e| Error::Draw(format!("GIF: {e}")))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| Error::Draw(format!("GIF: {e}")))?;
        let delay = ((options.every as f64 * 100.0 / 30.0).round() as u16).max(2);
        let mut add = |img: &flappy::render::RgbImage| -> Result<(), Error> {
            let mut small = Vec::with_capacity(w * h * 3);
            for y in 0..h {
                for x in 0..w {
                    let i = ((y * options.downscale) * img.width + x * options.downscale) * 3;
                    small.extend_from_slice(&img.pixels[i..i + 3]);
                }
            }
            let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &small, 10);
            frame.delay = delay;
            encoder
                .write_frame(&frame)
                .map_err(|e| Error::Draw(format!("GIF: {e}")))
        };
        add(&first)?;
        count += 1;
        for (i, &a) in actions.iter().take(options.max_frames).enumerate() {
            let step = env.step(a);
            if (i + 1) % options.every == 0 || step.terminated || step.truncated {
                add(&draw(i + 1, &env))?;
                count += 1;
            }
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    files::atomic_write(path, &bytes)
        .map_err(|e| io_error!("cannot write {}: {e}", path.display()))?;
    Ok(count)
}
