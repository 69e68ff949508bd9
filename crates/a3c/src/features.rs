//! What the network sees. `features`: the bird's height and the next two pipes (distance, gap
//! top, gap bottom) now, and how each changed since the previous frame — a fixed linear map of
//! two frames' positions, so velocity is implicit and no constant of the game is read.
//! `pixels`: the prior's φ(s), 4 stacked 80×80 frames scaled to [0, 1].

use crate::ObsKind;
use flappy::Observation;
use flappy::render::{FRAME_LEN, FrameStack, STACK};

/// Values per frame: bird y, then (dx, gap top, gap bottom) for two pipes.
const PER_FRAME: usize = 7;
/// Length of the `features` vector: this frame's values and their change since the last.
pub const FEATURES_LEN: usize = 2 * PER_FRAME;
/// Length of the `pixels` vector.
pub const PIXELS_LEN: usize = STACK * FRAME_LEN;
/// Per-frame changes are a few pixels; scaling them brings them to the size of the positions,
/// which an MLP with standard initialisation learns from far faster.
const CHANGE_SCALE: f32 = 20.0;

/// Encoded length for `kind`.
pub fn obs_len(kind: ObsKind) -> usize {
    match kind {
        ObsKind::Features => FEATURES_LEN,
        ObsKind::Pixels => PIXELS_LEN,
    }
}

/// Positions of one frame, in screen units (y / height, x / width).
fn positions(obs: &Observation) -> [f32; PER_FRAME] {
    let (w, h) = (obs.screen_width.max(1.0), obs.screen_height.max(1.0));
    let bird = obs.bird;
    let mut out = [0.0f32; PER_FRAME];
    out[0] = ((bird.y + bird.h / 2.0) / h) as f32;
    let ahead = obs.pipes().iter().filter(|p| p.x + p.width >= bird.x);
    let mut slots = out[1..].chunks_exact_mut(3);
    for p in ahead.take(2) {
        let slot = slots.next().expect("two slots");
        slot[0] = ((p.x - bird.x) / w) as f32;
        slot[1] = (p.gap_top / h) as f32;
        slot[2] = (p.gap_bottom / h) as f32;
    }
    // A pipe not yet on screen reads as far away with a centred gap.
    for slot in slots {
        slot.copy_from_slice(&[1.0, 0.4, 0.6]);
    }
    out
}

/// Turns observations into the network's input, keeping the one frame of memory `features`
/// needs.
#[derive(Clone, Debug)]
pub struct Encoder {
    kind: ObsKind,
    previous: Option<[f32; PER_FRAME]>,
}

impl Encoder {
    /// An encoder for `kind`.
    pub fn new(kind: ObsKind) -> Encoder {
        Encoder {
            kind,
            previous: None,
        }
    }

    /// The kind it encodes.
    pub fn kind(&self) -> ObsKind {
        self.kind
    }

    /// Forgets the previous frame (call at the start of each game).
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Appends the encoding of `obs` (and, for pixels, `frames`) to `out`. Panics if pixels are
    /// wanted and `frames` is None: callers ask for frames when the kind needs them.
    pub fn encode(&mut self, obs: &Observation, frames: Option<&FrameStack>, out: &mut Vec<f32>) {
        match self.kind {
            ObsKind::Features => {
                let now = positions(obs);
                let before = self.previous.unwrap_or(now);
                out.extend_from_slice(&now);
                out.extend(now.iter().zip(&before).map(|(n, b)| (n - b) * CHANGE_SCALE));
                self.previous = Some(now);
            }
            ObsKind::Pixels => {
                let frames = frames.expect("pixel observations need the frame stack");
                let start = out.len();
                out.resize(start + PIXELS_LEN, 0.0);
                let mut bytes = vec![0u8; PIXELS_LEN];
                frames.write_to(&mut bytes);
                for (o, b) in out[start..].iter_mut().zip(bytes) {
                    *o = f32::from(b) / 255.0;
                }
            }
        }
    }
}
