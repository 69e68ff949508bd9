//! How much room a world leaves a perfect player. Rules drawn from wide ranges can ask for the
//! impossible: a flap that rises further than the gap is tall, in a pipe the bird needs longer
//! to cross than one rise and fall take, cannot be fitted through it by anyone. [`room`] tells
//! such worlds from hard ones by search over every sequence of actions, in the game's own motion
//! and collision rules with the noise taken out, so that a bot's losses there can be read for
//! what they are.

use crate::game::{Bird, Pipe, edge_crash, pipe_clearance, tightest_pipe_spacing};
use crate::rules::{Rules, RulesError};
use rayon::prelude::*;
use serde::Serialize;

/// Frames before the first pipe arrives, in which the bird may get into any state it can reach
/// (a flap's whole rise and fall take well under this in every preset).
const LEAD_IN: u32 = 60;
/// Pipes in each search: the two extreme gaps, one after the other (the climb, then the drop in
/// the other search). Two pipes from a free start bound what a longer game allows from above,
/// and every long game meets both pairs.
const PIPES: usize = 2;
/// Start heights, px apart; the lead-in spreads them over every reachable state.
const START_STEP: f64 = 2.0;
/// States closer than 1/`Y_CELLS` px in height and 1/`V_CELLS` px a frame in velocity count as
/// one (the one with the wider margin is kept), which bounds the search; the margin found is
/// good to about that.
const Y_CELLS: f64 = 4.0;
const V_CELLS: f64 = 16.0;

/// What [`room`] found for a world.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Room {
    /// The widest margin, px, that a perfect player can keep between its box and every pipe
    /// edge while it passes the highest gap then the lowest, and the lowest then the highest,
    /// with the noise taken out (from the best state it could be in; a longer game can only
    /// leave less): `None` where no sequence of actions passes one of the pairs, infinite where
    /// the bird can go around the pipes.
    pub margin: Option<f64>,
    /// The tightest distance between two consecutive pipes, px (the search's pipe spacing);
    /// `None` where fewer than two pipes ever pass, and the search uses one pipe.
    pub pipe_spacing: Option<f64>,
    /// The smallest and the largest gap top of the pairs searched (px, y down: the highest gap
    /// on screen, then the lowest).
    pub gap_tops: (f64, f64),
    /// How many gap tops the rules draw from, evenly: a given pair of consecutive gaps comes
    /// once in `gap_choices²` pairs.
    pub gap_choices: u64,
    /// Frames the bird's box overlaps each pipe horizontally.
    pub frames_in_a_pipe: u32,
}

/// Searches every sequence of idle and flap over a lead-in and two pipes `pipe_spacing` apart,
/// the highest gap the rules allow then the lowest, and the lowest then the highest, and
/// returns the widest margin any sequence keeps from the pipes through both pairs. The motion, the
/// clamps, the ground, the deadly ceiling and the hit test are the env's own; the noise is set
/// to zero, so a margin of a few px under noise of that size means a world few players could
/// pass for long.
pub fn room(rules: &Rules) -> Result<Room, RulesError> {
    rules.validate()?;
    let mut r = rules.clone();
    r.flap_noise_std = 0.0;
    r.gravity_noise_std = 0.0;
    let pipe_spacing = tightest_pipe_spacing(&r, 20);
    let min_top = r.gap_top_min;
    let max_top = r.gap_top_min + (r.gap_top_choices() - 1) as f64 * r.gap_top_step;
    let mut margin = Some(f64::INFINITY);
    for (first, second) in [(min_top, max_top), (max_top, min_top)] {
        let count = if pipe_spacing.is_some() { PIPES } else { 1 };
        let pipes: Vec<Pipe> = (0..count)
            .map(|k| Pipe {
                x: r.bird_x
                    + r.bird_width
                    + r.pipe_speed * f64::from(LEAD_IN)
                    + k as f64 * pipe_spacing.unwrap_or(0.0),
                gap_top: if k == 0 { first } else { second },
            })
            .collect();
        margin = match (margin, widest_margin(&r, &pipes)) {
            (Some(m), Some(found)) => Some(m.min(found)),
            _ => None,
        };
    }
    Ok(Room {
        margin,
        pipe_spacing,
        gap_tops: (min_top, max_top),
        gap_choices: r.gap_top_choices(),
        frames_in_a_pipe: frames_in_a_pipe(&r),
    })
}

/// The widest margin over every sequence of actions past `pipes` (their x at frame 0), or
/// `None` if every sequence crashes.
fn widest_margin(r: &Rules, pipes: &[Pipe]) -> Option<f64> {
    let at = |pipe: &Pipe, t: u32| Pipe {
        x: pipe.x - r.pipe_speed * f64::from(t),
        ..*pipe
    };
    let last = pipes.last()?;
    // The frame after which the last pipe is behind the bird.
    let frames = ((last.x + r.pipe_width - r.bird_x) / r.pipe_speed).ceil() as u32 + 1;
    let mut states: Vec<(Bird, f64)> = (0..)
        .map(|i| f64::from(i) * START_STEP)
        .take_while(|&y| edge_crash(r, y).is_none())
        .map(|y| {
            let bird = Bird {
                y,
                velocity: 0.0,
                path_step: None,
            };
            (bird, f64::INFINITY)
        })
        .collect();
    // Each candidate with its cell packed in one number (height, velocity, the path's step),
    // so that sorting compares cells in one comparison; only equality of cells matters.
    let cell = |b: &Bird| {
        let y = (b.y * Y_CELLS).round() as i64 as u64;
        let v = (b.velocity * V_CELLS).round() as i64 as u64 & ((1 << 56) - 1);
        let path = b.path_step.map_or(0, |j| j + 1) as u64 & 0xff;
        (u128::from(y) << 64) | u128::from(v << 8 | path)
    };
    let mut next: Vec<(u128, Bird, f64)> = Vec::with_capacity(2 * states.len());
    for t in 1..=frames {
        let moved: Vec<Pipe> = pipes.iter().map(|p| at(p, t)).collect();
        let moved = &moved;
        let step = |&(bird, margin): &(Bird, f64)| {
            [false, true].into_iter().filter_map(move |flap| {
                let mut b = bird;
                b.advance(r, flap, |_| 0.0);
                if edge_crash(r, b.y).is_some() {
                    return None;
                }
                let mut m = margin;
                for pipe in moved {
                    if let Some((above, below)) = pipe_clearance(r, pipe, b.y) {
                        m = m.min(above).min(below);
                    }
                }
                (m >= 0.0).then(|| (cell(&b), b, m))
            })
        };
        next.clear();
        next.par_extend(states.par_iter().flat_map_iter(step));
        // One state per cell: the one with the widest margin (the rest of the order only makes
        // the state kept the same on any number of threads).
        next.par_sort_unstable_by(|(a, ba, ma), (b, bb, mb)| {
            a.cmp(b)
                .then(mb.total_cmp(ma))
                .then(ba.y.total_cmp(&bb.y))
                .then(ba.velocity.total_cmp(&bb.velocity))
        });
        next.dedup_by(|later, kept| later.0 == kept.0);
        states.clear();
        states.extend(next.iter().map(|&(_, b, m)| (b, m)));
        if states.is_empty() {
            return None;
        }
    }
    states.iter().map(|&(_, m)| m).reduce(f64::max)
}

/// Frames a pipe's box overlaps the bird's horizontally as it goes by.
fn frames_in_a_pipe(r: &Rules) -> u32 {
    let pipe = Pipe {
        x: r.bird_x + r.bird_width,
        gap_top: r.gap_top_min,
    };
    (1..=100_000u32)
        .map(|t| Pipe {
            x: pipe.x - r.pipe_speed * f64::from(t),
            ..pipe
        })
        .take_while(|p| p.x + r.pipe_width > r.bird_x)
        .filter(|p| pipe_clearance(r, p, 0.0).is_some())
        .count() as u32
}
