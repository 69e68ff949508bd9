//! Pixel observations: an 80×80 grayscale frame drawn directly at that size (the paper's
//! φ preprocessing, without rendering a big image first), a 288×512 RGB frame for people, and
//! the 4-frame stacker that forms the CNN's input.

use crate::game::{BirdBox, Env, Observation};

/// Side of the square grayscale frame.
pub const SIDE: usize = 80;
/// Pixels in one grayscale frame.
pub const FRAME_LEN: usize = SIDE * SIDE;
/// Frames in a stack (φ(s)).
pub const STACK: usize = 4;

/// Gray level of the background.
pub const GRAY_SKY: u8 = 0;
/// Gray level of pipes.
pub const GRAY_PIPE: u8 = 128;
/// Gray level of the ground.
pub const GRAY_GROUND: u8 = 192;
/// Gray level of the bird (drawn last, on top).
pub const GRAY_BIRD: u8 = 255;

/// An 80×80 grayscale frame, row-major, y down.
pub type Frame80 = [u8; FRAME_LEN];

/// Maps `[lo, hi)` in screen units to a pixel range `[a, b)` of `0..n`, at least one pixel wide
/// when the span is on screen, so small objects never vanish.
fn span(lo: f64, hi: f64, scale: f64, n: usize) -> Option<(usize, usize)> {
    let a = (lo * scale).round();
    let mut b = (hi * scale).round();
    if b <= a {
        b = a + 1.0;
    }
    let a = a.max(0.0);
    let b = b.min(n as f64);
    if b <= a {
        return None;
    }
    Some((a as usize, b as usize))
}

fn fill(frame: &mut [u8], width: usize, cols: (usize, usize), rows: (usize, usize), value: u8) {
    for row in rows.0..rows.1 {
        frame[row * width + cols.0..row * width + cols.1].fill(value);
    }
}

/// Draws the current state of `env` as an 80×80 grayscale frame into `out`.
pub fn render80(env: &Env, out: &mut Frame80) {
    let r = env.rules();
    let sx = SIDE as f64 / r.screen_width;
    let sy = SIDE as f64 / r.screen_height;
    out.fill(GRAY_SKY);
    for pipe in env.pipes() {
        let Some(cols) = span(pipe.x, pipe.x + r.pipe_width, sx, SIDE) else {
            continue;
        };
        if let Some(rows) = span(pipe.gap_top - r.pipe_height, pipe.gap_top, sy, SIDE) {
            fill(out, SIDE, cols, rows, GRAY_PIPE);
        }
        let lower = pipe.gap_top + r.pipe_gap;
        if let Some(rows) = span(lower, lower + r.pipe_height, sy, SIDE) {
            fill(out, SIDE, cols, rows, GRAY_PIPE);
        }
    }
    let bird = BirdBox {
        x: r.bird_x,
        y: env.bird_y(),
        w: r.bird_width,
        h: r.bird_height,
    };
    draw_ground_and_bird(out, (sx, sy), r.ground_y, r.screen_height, bird);
}

/// The ground from `ground_y` down, then the bird on top: the end of every 80×80 frame.
fn draw_ground_and_bird(
    out: &mut Frame80,
    (sx, sy): (f64, f64),
    ground_y: f64,
    screen_height: f64,
    bird: BirdBox,
) {
    if let Some(rows) = span(ground_y, screen_height, sy, SIDE) {
        fill(out, SIDE, (0, SIDE), rows, GRAY_GROUND);
    }
    if let (Some(cols), Some(rows)) = (
        span(bird.x, bird.x + bird.w, sx, SIDE),
        span(bird.y, bird.y + bird.h, sy, SIDE),
    ) {
        fill(out, SIDE, cols, rows, GRAY_BIRD);
    }
}

/// Draws what a player sees, `obs`, as an 80×80 grayscale frame into `out`: the frame
/// [`render80`] draws from the hidden state, for bots that only get positions (the Python
/// package, other games). Pipes run from the gap to the screen's edge, as in every replica.
pub fn render80_view(obs: &Observation, out: &mut Frame80) {
    let sx = SIDE as f64 / obs.screen_width;
    let sy = SIDE as f64 / obs.screen_height;
    out.fill(GRAY_SKY);
    for pipe in obs.pipes() {
        let Some(cols) = span(pipe.x, pipe.x + pipe.width, sx, SIDE) else {
            continue;
        };
        for (top, bottom) in [
            (f64::NEG_INFINITY, pipe.gap_top),
            (pipe.gap_bottom, f64::INFINITY),
        ] {
            if let Some(rows) = span(top, bottom, sy, SIDE) {
                fill(out, SIDE, cols, rows, GRAY_PIPE);
            }
        }
    }
    draw_ground_and_bird(out, (sx, sy), obs.ground_y, obs.screen_height, obs.bird);
}

/// An RGB image, row-major, 3 bytes a pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width · height · 3` bytes.
    pub pixels: Vec<u8>,
}

impl RgbImage {
    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, rgb: [u8; 3]) {
        let (Some(cols), Some(rows)) = (
            span(x0, x1, 1.0, self.width),
            span(y0, y1, 1.0, self.height),
        ) else {
            return;
        };
        for row in rows.0..rows.1 {
            for col in cols.0..cols.1 {
                let i = (row * self.width + col) * 3;
                self.pixels[i..i + 3].copy_from_slice(&rgb);
            }
        }
    }
}

/// Draws the current state at full screen resolution in colour, for people (GIFs, viewer).
pub fn render_rgb(env: &Env) -> RgbImage {
    let r = env.rules();
    let (w, h) = (
        r.screen_width.round() as usize,
        r.screen_height.round() as usize,
    );
    let mut img = RgbImage {
        width: w,
        height: h,
        pixels: [78u8, 192, 202].repeat(w * h),
    };
    for pipe in env.pipes() {
        let (x0, x1) = (pipe.x, pipe.x + r.pipe_width);
        let lower = pipe.gap_top + r.pipe_gap;
        for (y0, y1) in [
            (pipe.gap_top - r.pipe_height, pipe.gap_top),
            (lower, lower + r.pipe_height),
        ] {
            img.rect(x0, y0, x1, y1, [84, 56, 71]);
            img.rect(x0 + 2.0, y0 + 2.0, x1 - 2.0, y1 - 2.0, [115, 191, 46]);
            img.rect(x0 + 6.0, y0 + 2.0, x0 + 12.0, y1 - 2.0, [158, 228, 89]);
        }
    }
    img.rect(
        0.0,
        r.ground_y,
        r.screen_width,
        r.screen_height,
        [222, 216, 149],
    );
    img.rect(
        0.0,
        r.ground_y,
        r.screen_width,
        r.ground_y + 4.0,
        [84, 56, 71],
    );
    img.rect(
        0.0,
        r.ground_y + 4.0,
        r.screen_width,
        r.ground_y + 12.0,
        [115, 191, 46],
    );
    let (bx, by) = (r.bird_x, env.bird_y());
    img.rect(bx, by, bx + r.bird_width, by + r.bird_height, [84, 56, 71]);
    img.rect(
        bx + 2.0,
        by + 2.0,
        bx + r.bird_width - 2.0,
        by + r.bird_height - 2.0,
        [250, 200, 40],
    );
    img.rect(bx + 22.0, by + 4.0, bx + 28.0, by + 10.0, [255, 255, 255]);
    img.rect(bx + 25.0, by + 6.0, bx + 27.0, by + 9.0, [0, 0, 0]);
    img.rect(bx + 24.0, by + 13.0, bx + 34.0, by + 18.0, [250, 90, 60]);
    img
}

/// The last [`STACK`] frames, oldest first: the CNN's input φ(s), 4×80×80.
#[derive(Clone, Debug)]
pub struct FrameStack {
    frames: [Frame80; STACK],
    newest: usize,
}

impl Default for FrameStack {
    fn default() -> Self {
        FrameStack {
            frames: [[0; FRAME_LEN]; STACK],
            newest: STACK - 1,
        }
    }
}

impl FrameStack {
    /// Fills every slot with `frame` (call at reset, so the first stack has no black frames).
    pub fn reset(&mut self, frame: &Frame80) {
        for slot in &mut self.frames {
            slot.copy_from_slice(frame);
        }
        self.newest = STACK - 1;
    }

    /// Adds the newest frame, dropping the oldest.
    pub fn push(&mut self, frame: &Frame80) {
        self.newest = (self.newest + 1) % STACK;
        self.frames[self.newest].copy_from_slice(frame);
    }

    /// Frame `i` of the stack, 0 = oldest.
    pub fn frame(&self, i: usize) -> &Frame80 {
        &self.frames[(self.newest + 1 + i) % STACK]
    }

    /// Writes the stack into `out` (4·80·80 bytes, channel-major, oldest channel first).
    pub fn write_to(&self, out: &mut [u8]) {
        assert_eq!(
            out.len(),
            STACK * FRAME_LEN,
            "stack buffer has the wrong size"
        );
        for i in 0..STACK {
            out[i * FRAME_LEN..(i + 1) * FRAME_LEN].copy_from_slice(self.frame(i));
        }
    }
}
