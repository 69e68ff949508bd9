//! The observation message of the agent protocol (docs/protocol.md): what any Flappy-like
//! game sends a bot each frame (bird box or outline, pipes that may lack a half, ground,
//! screen), checked and turned into an [`Observation`]. `pbbot serve` and the Python package
//! read it; the bot never sees more than this.

use crate::game::{BirdBox, Observation, PipeView};
use crate::rules::MAX_PIPES;
use serde::Deserialize;

/// Largest coordinate or size, in pixels, a message may give: far beyond any screen, yet small
/// enough that the fit's differences and squares of positions stay exact-ish. A bird at
/// y = 1e300 is a broken client, and one such frame would poison the session's fit.
pub const MAX_COORDINATE: f64 = 1e6;

/// Why a message is not a valid observation (one line, for the client).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct MessageError(String);

impl From<&str> for MessageError {
    fn from(message: &str) -> MessageError {
        MessageError(message.to_string())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BirdMessage {
    #[serde(default)]
    x: Option<f64>,
    #[serde(default)]
    y: Option<f64>,
    #[serde(default = "default_bird_w")]
    w: f64,
    #[serde(default = "default_bird_h")]
    h: f64,
    /// v2: the bird's outline (e.g. a rotated sprite's corners); the bot plays its covering box.
    #[serde(default)]
    polygon: Option<Vec<[f64; 2]>>,
}

impl BirdMessage {
    fn to_box(&self) -> Result<BirdBox, MessageError> {
        if let Some(points) = &self.polygon {
            if points.len() < 3 || points.len() > 64 {
                return Err("bird.polygon needs 3 to 64 points".into());
            }
            if points
                .iter()
                .flatten()
                .any(|v| !(v.is_finite() && v.abs() <= MAX_COORDINATE))
            {
                return Err(MessageError(format!(
                    "bird.polygon must be finite numbers within ±{MAX_COORDINATE} px"
                )));
            }
            let (mut x0, mut y0) = (f64::INFINITY, f64::INFINITY);
            let (mut x1, mut y1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            for [x, y] in points {
                (x0, y0, x1, y1) = (x0.min(*x), y0.min(*y), x1.max(*x), y1.max(*y));
            }
            if x1 <= x0 || y1 <= y0 {
                return Err("bird.polygon must enclose an area".into());
            }
            return Ok(BirdBox {
                x: x0,
                y: y0,
                w: x1 - x0,
                h: y1 - y0,
            });
        }
        let (Some(x), Some(y)) = (self.x, self.y) else {
            return Err("bird needs x and y (or a polygon)".into());
        };
        Ok(BirdBox {
            x,
            y,
            w: self.w,
            h: self.h,
        })
    }
}

fn default_bird_w() -> f64 {
    34.0
}
fn default_bird_h() -> f64 {
    24.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PipeMessage {
    x: f64,
    /// Left out (or null) for a pipe with no upper half.
    #[serde(default)]
    gap_top: Option<f64>,
    /// Left out (or null) for a pipe with no lower half.
    #[serde(default)]
    gap_bottom: Option<f64>,
    #[serde(default = "default_pipe_w")]
    width: f64,
}

fn default_pipe_w() -> f64 {
    52.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScreenMessage {
    w: f64,
    h: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
/// One frame as the game sends it (the protocol's `obs` without its `type`).
pub struct ObservationMessage {
    bird: BirdMessage,
    #[serde(default)]
    pipes: Vec<PipeMessage>,
    ground_y: f64,
    #[serde(default)]
    screen: Option<ScreenMessage>,
    /// Optional pixels; accepted for compatibility, not used by the physics bot.
    #[serde(default)]
    #[allow(dead_code)]
    frame: Option<serde::de::IgnoredAny>,
}

impl ObservationMessage {
    /// The observation, with the death line `death_y` (bird bottom) in place of the ground
    /// when the game said so.
    pub fn to_observation(&self, death_y: Option<f64>) -> Result<Observation, MessageError> {
        let screen = self.screen.as_ref().map_or((288.0, 512.0), |s| (s.w, s.h));
        let bird = self.bird.to_box()?;
        let nums = [
            bird.x,
            bird.y,
            bird.w,
            bird.h,
            self.ground_y,
            screen.0,
            screen.1,
        ];
        let in_range = |v: &f64| v.is_finite() && v.abs() <= MAX_COORDINATE;
        if !nums.iter().all(in_range) || bird.w <= 0.0 || bird.h <= 0.0 {
            return Err(MessageError(format!(
                "bird, ground_y and screen must be finite numbers within ±{MAX_COORDINATE} px, sizes positive"
            )));
        }
        if screen.0 <= 0.0 || screen.1 <= 0.0 {
            return Err("screen width and height must be positive".into());
        }
        if self.pipes.len() > MAX_PIPES {
            return Err(MessageError(format!("at most {MAX_PIPES} pipes")));
        }
        let mut pipes = Vec::with_capacity(self.pipes.len());
        for p in &self.pipes {
            let top = p.gap_top.unwrap_or(f64::NEG_INFINITY);
            let bottom = p.gap_bottom.unwrap_or(f64::INFINITY);
            let finite_or_absent = |v: Option<f64>| v.is_none_or(|v| in_range(&v));
            let finite = in_range(&p.x)
                && in_range(&p.width)
                && finite_or_absent(p.gap_top)
                && finite_or_absent(p.gap_bottom);
            if !finite
                || (p.gap_top.is_none() && p.gap_bottom.is_none())
                || bottom <= top
                || p.width <= 0.0
            {
                return Err(MessageError(format!(
                    "each pipe needs x, width > 0, a gap_top or a gap_bottom (numbers within ±{MAX_COORDINATE} px), and gap_bottom > gap_top"
                )));
            }
            pipes.push(PipeView {
                x: p.x,
                width: p.width,
                gap_top: top,
                gap_bottom: bottom,
            });
        }
        pipes.sort_by(|a, b| a.x.total_cmp(&b.x));
        // The bot's death line is `ground_y − 1` (the replicas' test).
        let ground_y = death_y.map_or(self.ground_y, |d| d + 1.0);
        Ok(Observation::new(bird, &pipes, ground_y, screen.0, screen.1))
    }
}
