//! Flappy Bird as a [`Simulator`]: the fitted model plus where the pipes will be.
//!
//! Pipes do not depend on the bird, so one decision precomputes, for every future frame t,
//! the band of y the bird's top edge may occupy (from the visible pipes and the ground).
//! Pipes not on screen yet are imagined per rollout: each draws its gap top from the
//! empirical distribution of gaps seen so far, lazily, when a plan first reaches it (most
//! plans end before). A rollout step is then a velocity update, a move and two comparisons.
//!
//! The noise of the fitted model enters in one of two ways ([`Impulses`]): a Gaussian draw
//! per step, or, by default, the mean impulse with obstacles widened by a clearance margin:
//! above the bird, z times the spread the noise gives its height since its last flap (a rise,
//! or a fall towards a lower gap, cannot be corrected), or, for a course that has not flapped
//! yet, gravity's spread alone since now (the velocity now is seen); below it, one frame's
//! spread (a flap corrects at once).
//!
//! The pilot ([`Simulator::pilot`]) is the rule of thumb a player starts from: flap when
//! idling would take the bird below its aim, a height in the gap it must pass next (or in
//! every gap of the next flap cycle) that leaves room for one flap's rise above it, and no
//! higher than where a flap's course still clears every upper pipe ahead. Each rollout draws
//! its aim, so plans differ in how high they fly. Where a backward pass over the whole horizon
//! ([`Options::viability`]) finds that the rule's action leads where no course survives and
//! the other action does not, the pilot takes the other.

use crate::sampling::{FastRng, gaussian, uniform};
use crate::survival::{NoisyDynamics, SurvivalGrid, UnseenGap, gap_top_nodes};
use crate::viable::{MeanDynamics, Viability};
use crate::{CLEAR, CRASH, Contact, Impulses, Options, Simulator, UnseenPipes};
use flappy::{Observation, splitmix64};
use physics::{EffectKind, Estimate, FittedModel, Observer};
use rand::Rng;

/// Most imagined (off-screen) pipes one rollout can reach.
pub const MAX_UNSEEN: usize = 64;

/// A rollout's state.
#[derive(Clone, Copy, Debug)]
pub struct BirdState {
    /// Bird's top edge.
    pub y: f64,
    /// Velocity (down positive).
    pub v: f64,
    /// The rollout's key to its imagined pipes: unseen pipe j has gap top
    /// `support[hash(key, j) % len]`, so paired rollouts meet the same pipes.
    key: u64,
    /// The imagined pipe last met, and its gap top.
    slot: i64,
    top: f64,
    /// Frames since the plan's last flap (or since now), the index of its margin; a plan that
    /// has not flapped counts from [`FlappySim::unflapped_start`] instead
    /// ([`Options::margin_from_first_flap`]).
    since_flap: usize,
    /// Where in the next gap the pilot aims the bird's top edge (0 = gap top, 1 = lowest).
    aim: f64,
    /// With a path flap: the index of the path's move on the next idle frame (past its end:
    /// gravity).
    path_next: usize,
}

/// The constraint at one future step: collide if y < lo or y > hi, or, when an imagined pipe
/// overlaps the bird then (`unseen >= 0`), if y leaves that pipe's gap; within the clearance
/// margin of either, the bird is close.
#[derive(Clone, Copy, Debug)]
struct Band {
    lo: f64,
    hi: f64,
    unseen: i64,
}

/// The imagined Flappy Bird world for one decision.
#[derive(Clone, Debug)]
pub struct FlappySim {
    y0: f64,
    v0: f64,
    /// What the bird may touch at each future step (index t), in one flat array.
    bands: Vec<Band>,
    /// Clearance margin by frames since the last flap (the last entry holds beyond), and with
    /// [`Options::margin_from_first_flap`], after those `flapped_len`, the margins of a course
    /// that has not flapped, by frames since now.
    margins: Vec<f64>,
    /// Entries of `margins` for courses that have flapped.
    flapped_len: usize,
    /// Where a plan's `since_flap` starts: 0, or `flapped_len` where the margins of courses
    /// that have not flapped follow.
    unflapped_start: usize,
    /// 1 / margins (∞ for none), so a step multiplies instead of dividing.
    inv_margins: Vec<f64>,
    /// The margins above before their cap, where [`Options::soft_cap`] ranks the steps
    /// between the two (empty without it).
    uncapped: Vec<f64>,
    /// Clear steps report the px they spare ([`Options::prefer_room`]).
    prefer_room: bool,
    gap_support: Vec<f64>,
    gap_span: f64,
    idle_mean: f64,
    idle_std: f64,
    max_fall: f64,
    flap_sets: bool,
    flap_mean: f64,
    flap_std: f64,
    /// A path flap's moves (empty: the flap sets or adds).
    path: Vec<f64>,
    /// Where the current real path stands ([`BirdState::path_next`] at the start).
    path_next: usize,
    /// Where the path ends is not yet known ([`physics::ActionEffect::path_end_open`]): each
    /// rollout draws the velocity gravity starts from, between the path's last move and 0.
    end_open: bool,
    ceiling_clamp: bool,
    /// No path flap and no impulse noise: a step is a select between two velocities.
    exact_impulses: bool,
    /// The survival pass runs where the fit has measured no noise: the flap adds, so the
    /// viability pass cannot run ([`Options::survival_without_noise`]).
    pass_without_noise: bool,
    /// Some clearance margin is positive: without one, every step that does not crash is
    /// clear, and the margin arithmetic is skipped.
    margined: bool,
    /// Per future step, the range of heights (top edge) the pilot may aim at: the gap of the
    /// next pipe the bird will be in, less one flap's rise at the top, so a flap at the aim
    /// clears the upper pipe ([`Options::pilot`]); None without a pilot.
    aims: Option<Vec<(f64, f64)>>,
    /// Where some course survives, to overrule the pilot ([`Options::viability`]) or to tell
    /// where a flap corrects ([`Options::checked_correction`]).
    viable: Option<Viability>,
    /// The pilot defers to `viable` ([`Options::viability`]).
    steers: bool,
    /// The margin below grows where a flap would not correct ([`Options::checked_correction`]).
    checked_correction: bool,
    /// The next pipe not yet on screen, for a survival pass that takes the chance over its
    /// gap ([`Options::expect_unseen_gap`]); None without the option.
    next_unseen: Option<NextUnseen>,
}

/// Where the next pipe not yet on screen meets the bird, and the land without it.
#[derive(Clone, Debug)]
struct NextUnseen {
    /// The step at which it comes on screen.
    appears: usize,
    /// The steps at which it overlaps the bird.
    steps: std::ops::Range<usize>,
    /// What [`land`] gives, but with this pipe left out.
    land: Vec<(f64, f64)>,
}

/// Lowest and highest aim of the pilot, as fractions of its range: a spread of aims gives the
/// planner different ways through the same pipes.
const AIM_RANGE: (f64, f64) = (0.1, 0.9);

/// `x.min(cap)` for numbers that are never NaN: one compare, where `f64::min` pays for NaN
/// handling on every step.
#[inline(always)]
fn at_most(x: f64, cap: f64) -> f64 {
    if x > cap { cap } else { x }
}

/// One flap from rest at the model's mean impulses, as the pilot plans with it.
struct FlapCourse {
    /// The bird's height change (px, down positive) at the end of the flap's frame (index 0)
    /// and of each frame after it.
    heights: Vec<f64>,
    /// How far the flap lifts the bird before it falls again (0 if it does not lift it).
    rise: f64,
    /// Frames until the bird stops rising.
    frames: usize,
    /// `peak_from[j]`: the highest the course gets over `heights[j..]` (most negative), so a
    /// scan of the course can stop where nothing later can bind.
    peak_from: Vec<f64>,
}

/// Where a flap from rest takes the bird over the next `limit` frames.
fn flap_course(model: &FittedModel, max_fall: f64, limit: usize) -> FlapCourse {
    let mut v = model.next_velocity(0.0, None, 1);
    let mut heights = vec![v];
    let mut stops_rising = None;
    let mut since = 0;
    while heights.len() < limit.max(1) {
        v = model.next_velocity(v, Some(since), 0).min(max_fall);
        since += 1;
        if stops_rising.is_none() && v >= 0.0 && since >= model.flap.path.len() {
            stops_rising = Some(heights.len());
        }
        heights.push(heights[heights.len() - 1] + v);
    }
    let frames = stops_rising.unwrap_or(heights.len());
    let rise = -heights[..frames].iter().copied().fold(0.0, f64::min);
    let mut peak_from = heights.clone();
    for j in (0..peak_from.len().saturating_sub(1)).rev() {
        peak_from[j] = peak_from[j].min(peak_from[j + 1]);
    }
    FlapCourse {
        heights,
        rise,
        frames,
        peak_from,
    }
}

/// The range each step's pilot aims at: the heights that keep the bird in every pipe it will
/// meet in the next `window` frames (one flap's cycle), so it starts moving to the next gap
/// while it is still in the last one. Where no height fits them all, the pipes met first win;
/// with no pipe ahead, `beyond`. The lowest aim is never above a height from which a flap
/// clears every upper pipe ahead on the flap's course (not flapping again is the fastest way
/// down, so a flap from higher cannot survive): when the next gap is much lower, a late flap
/// in this one would carry the bird over the next gap's top before it can fall to it, so the
/// pilot stays low and flaps as late as the bottom of this gap allows.
fn aims(bands: &[Band], beyond: (f64, f64), flap: &FlapCourse, window: usize) -> Vec<(f64, f64)> {
    let mut out = vec![beyond; bands.len()];
    let highest_top = bands.iter().map(|b| b.lo).fold(f64::NEG_INFINITY, f64::max);
    for (t, aim) in out.iter_mut().enumerate() {
        let mut range: Option<(f64, f64)> = None;
        for b in bands.iter().skip(t).take(window.max(1)) {
            if b.lo == f64::NEG_INFINITY {
                continue;
            }
            let next = match range {
                None => (b.lo, b.hi),
                Some((lo, hi)) => (lo.max(b.lo), hi.min(b.hi)),
            };
            if range.is_some() && next.0 + flap.rise > next.1 {
                break;
            }
            range = Some(next);
        }
        if let Some(r) = range {
            *aim = r;
        } else if let Some(next) = bands[t..].iter().find(|b| b.lo > f64::NEG_INFINITY) {
            *aim = (next.lo, next.hi);
        }
        // The lowest aim: one rise below the gap's top, and no higher than where a flap clears
        // every upper edge on its course (heights here are before the step's move, the course's
        // after each frame of it).
        let mut lowest = aim.0 + flap.rise;
        for (j, b) in bands[t..].iter().enumerate().take(flap.heights.len()) {
            if highest_top - flap.peak_from[j] <= lowest {
                break;
            }
            if b.lo > f64::NEG_INFINITY {
                lowest = lowest.max(b.lo - flap.heights[j]);
            }
        }
        aim.0 = lowest.min(aim.1);
    }
    out
}

/// Where a margin table's mean course starts and what stops its velocity, for a spread that
/// the fitted terminal speed erases ([`Options::terminal_spread`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Terminal {
    /// The course's velocity at its index 0: the flap's (a flap that sets it), or the bird's now.
    v0: f64,
    /// The fitted fastest fall (px/frame).
    max_fall: f64,
}

/// The spread (sd, px) of the bird's height t = 0, 1, … n−1 frames after the last flap: the noise the fit
/// measured (the flap's spread carried for t frames, gravity's random walk integrated twice)
/// plus what the fit is unsure of (the standard error of each mean, which shifts every frame
/// alike: a velocity offset for the flap, an acceleration for gravity), so a model fitted from
/// few frames plans with more room and one fitted from many with its noise alone.
///
/// With `terminal`, the spread follows the mean course from its start velocity: a frame
/// whose velocity the terminal speed caps erases the velocity's deviation from the mean, so a
/// bird falling at its terminal speed keeps the height spread it has, where the closed form
/// would grow it as t³ for ever.
fn height_spreads(
    model: &FittedModel,
    n: usize,
    flapped: bool,
    terminal: Option<Terminal>,
) -> Vec<f64> {
    // The bounded sds once per decision, not once per frame of the horizon.
    let known = |e: &Estimate, sd: f64| {
        if e.n == 0 {
            0.0
        } else {
            sd / (e.n as f64).sqrt()
        }
    };
    let (flap_sd, gravity_sd) = (
        cautious_std(&model.flap.gamma),
        cautious_std(&model.idle.gamma),
    );
    // A course that has not flapped carries none of the flap's noise: the velocity now is seen.
    let flap_sd = if flapped { flap_sd } else { 0.0 };
    let flap_se = known(&model.flap.gamma, flap_sd);
    let gravity_se = known(&model.idle.gamma, gravity_sd);
    if let Some(terminal) = terminal {
        return capped_fall_spreads(
            model.idle.gamma.mean,
            terminal,
            flapped.then(|| flap_sd.hypot(flap_se)),
            gravity_sd,
            gravity_se,
            n,
        );
    }
    (0..n)
        .map(move |i| {
            let t = i as f64;
            let flap = flap_sd * t;
            let gravity = gravity_sd * (t * t * t / 3.0).sqrt();
            let flap_mean = flap_se * t;
            let gravity_mean = gravity_se * t * (t + 1.0) / 2.0;
            (flap * flap + gravity * gravity + flap_mean * flap_mean + gravity_mean * gravity_mean)
                .sqrt()
        })
        .collect()
}

/// The height sds of a course that starts at `terminal.v0`, with a flap whose velocity has
/// the sd `flap_sd`, or (`None`) from a velocity seen now, and then idles n−1 frames under gravity N(`gravity`, `gravity_sd`²),
/// whose mean is itself unsure by `gravity_se` (one offset shared by every frame), with its
/// velocity capped at `terminal.max_fall`. The height, the velocity and gravity's offset are
/// carried as a Gaussian; a capped frame is linearised by Stein's lemma: the new velocity's
/// deviation is the uncapped one's times the chance that it stays below the cap, so the cap
/// erases a deviation where the mean course falls at its cap and leaves one far below it.
fn capped_fall_spreads(
    gravity: f64,
    terminal: Terminal,
    flap_sd: Option<f64>,
    gravity_sd: f64,
    gravity_se: f64,
    n: usize,
) -> Vec<f64> {
    let var_g = gravity_se * gravity_se;
    let v0_sd = flap_sd.unwrap_or(0.0);
    let (mut mean_v, mut var_v) = (terminal.v0, v0_sd * v0_sd);
    // The height's deviation is 0 at index 0; a flap's velocity moves it at index 1.
    let (mut var_y, mut cov_yv, mut cov_yg, mut cov_vg) = (0.0, 0.0, 0.0, 0.0);
    let mut out = Vec::with_capacity(n);
    out.push(0.0);
    let mut first = flap_sd.is_some();
    while out.len() < n {
        if first {
            // The flap's frame: its velocity, then the move.
            first = false;
        } else {
            let mean_x = mean_v + gravity;
            let var_x = var_v + var_g + 2.0 * cov_vg + gravity_sd * gravity_sd;
            let sd_x = var_x.max(0.0).sqrt();
            let below_cap = if sd_x > 0.0 {
                physics::normal_cdf((terminal.max_fall - mean_x) / sd_x)
            } else if mean_x < terminal.max_fall {
                1.0
            } else {
                0.0
            };
            mean_v = mean_x.min(terminal.max_fall);
            let new_cov_yv = below_cap * (cov_yv + cov_yg);
            cov_vg = below_cap * (cov_vg + var_g);
            var_v = below_cap * below_cap * var_x;
            cov_yv = new_cov_yv;
        }
        // y ← y + v.
        var_y += 2.0 * cov_yv + var_v;
        cov_yv += var_v;
        cov_yg += cov_vg;
        out.push(var_y.max(0.0).sqrt());
    }
    out
}

/// The noise's sd as large as its samples allow: the 99% upper bound of σ from the sample sd
/// of n draws ((n−1)s²/σ² is χ² with n−1 degrees of freedom). A sd from a handful of flaps can
/// be far below the truth — three flaps of σ = 0.3 came out at s = 0.03 in a test game, which
/// then flapped into a pipe — while the bound is ~1.2 s at 100 samples and → s with many; a
/// noise never seen (s = 0, or fewer than two samples) stays 0.
fn cautious_std(e: &Estimate) -> f64 {
    if e.n < 2 || e.std.is_nan() || e.std <= 0.0 {
        return e.std.max(0.0);
    }
    let k = (e.n - 1) as f64;
    e.std * (k / chi2_lower_quantile_01(k)).sqrt()
}

/// The 1% quantile of χ² with k degrees of freedom: exact for k = 1 and 2, Wilson–Hilferty
/// above (which lies below the exact quantile for small k, so the bound errs on the safe
/// side).
fn chi2_lower_quantile_01(k: f64) -> f64 {
    // Φ⁻¹(0.01) and Φ⁻¹(0.505).
    const Z01: f64 = -2.326_347_874;
    const Z0505: f64 = 0.012_533_469;
    if k < 1.5 {
        Z0505 * Z0505
    } else if k < 2.5 {
        -2.0 * (0.99f64).ln()
    } else {
        let c = 2.0 / (9.0 * k);
        (k * (1.0 - c + Z01 * c.sqrt()).powi(3)).max(1e-12)
    }
}

/// The clearance margin for a bird that last flapped `i` frames ago (index i): z ·
/// spread(i), at most a quarter of the room in a gap. The plan re-decides every frame and a
/// flap is its correction, so what it cannot correct is the spread since its last flap.
fn clearance_margins(
    model: &FittedModel,
    z: f64,
    n: usize,
    flapped: bool,
    terminal: Option<Terminal>,
) -> Vec<f64> {
    let room = (model.gap_size - model.bird_size.1).max(0.0);
    uncapped_margins(model, z, n, flapped, terminal)
        .into_iter()
        .map(|m| m.min(room / 4.0))
        .collect()
}

/// Whether the fit has measured gravity's and the flap's noise, rather than holding the
/// defaults' made-up spreads.
fn noise_measured(model: &FittedModel) -> bool {
    !model
        .defaults_in_use
        .iter()
        .any(|d| *d == "gravity" || *d == "flap")
}

/// Gravity's and the flap's sds at their 99% bounds, where the fit has measured them.
fn measured_noise(model: &FittedModel) -> Option<(f64, f64)> {
    noise_sds(model, NoiseSpread::Bound)
}

/// Which of the fitted noise's sds a survival pass steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseSpread {
    /// Each sd at its 99% upper bound, as large as its samples allow (as the margins take
    /// it): cautious where few were seen.
    Bound,
    /// Each sd as its samples measured it.
    Measured,
}

/// Gravity's and the flap's sds at `spread`, where the fit has measured them.
fn noise_sds(model: &FittedModel, spread: NoiseSpread) -> Option<(f64, f64)> {
    let sd = |e: &Estimate| match spread {
        NoiseSpread::Bound => cautious_std(e),
        NoiseSpread::Measured => e.std.max(0.0),
    };
    noise_measured(model).then(|| (sd(&model.idle.gamma), sd(&model.flap.gamma)))
}

/// Whether sds at their bounds are no noise at all: rounding leaves a deterministic fit's sd
/// at ~1e-15, not 0.
fn is_noiseless((idle_std, flap_std): (f64, f64)) -> bool {
    idle_std < 1e-9 && flap_std < 1e-9
}

/// Whether the fit has measured gravity's and the flap's noise and found none.
fn fit_is_noiseless(model: &FittedModel) -> bool {
    measured_noise(model).is_some_and(is_noiseless)
}

/// z · spread(i) for i = 0 … n−1, without the cap of [`clearance_margins`] (zeros while the
/// noise is not measured).
fn uncapped_margins(
    model: &FittedModel,
    z: f64,
    n: usize,
    flapped: bool,
    terminal: Option<Terminal>,
) -> Vec<f64> {
    if z <= 0.0 || !noise_measured(model) {
        // Defaults have made-up spreads: no margin until the noise is measured.
        return vec![0.0; n];
    }
    height_spreads(model, n, flapped, terminal)
        .into_iter()
        .map(|spread| z * spread)
        .collect()
}

/// The margins of courses that have flapped, as `table(true)` gives them, then, with `split`,
/// those of courses that have not (`table(false)`), and where the second table starts. Split,
/// each table is one entry longer, its last entry repeated: a course's index runs one past
/// the horizon (its step in the last frame), and must still read its own table.
fn margin_layout(split: bool, table: impl Fn(bool) -> Vec<f64>) -> (Vec<f64>, usize) {
    let mut margins = table(true);
    if !split {
        return (margins, 0);
    }
    let padded = |mut t: Vec<f64>| {
        t.push(t.last().copied().unwrap_or(0.0));
        t
    };
    margins = padded(margins);
    let flapped_len = margins.len();
    margins.extend(padded(table(false)));
    (margins, flapped_len)
}

/// Per step, the heights of the bird's top edge that do not collide, with imagined pipes as
/// the span of the gaps seen: what the backward passes step through.
fn land(bands: &[Band], gap_support: &[f64], gap_span: f64) -> Vec<(f64, f64)> {
    let lowest = gap_support.iter().copied().fold(f64::INFINITY, f64::min);
    let highest = gap_support
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    bands
        .iter()
        .map(|b| {
            let (mut lo, mut hi) = (b.lo, b.hi);
            if b.unseen >= 0 && !gap_support.is_empty() {
                lo = lo.max(lowest);
                hi = hi.min(highest + gap_span);
            }
            (lo, hi)
        })
        .collect()
}

impl FlappySim {
    /// The world seen in `obs`, with the bird as `observer` last saw it, as its fitted model
    /// predicts it for the next `opts.horizon_cap` frames, imagining impulses and clearance
    /// as `opts` says.
    pub fn new(observer: &Observer, obs: &Observation, opts: &Options) -> FlappySim {
        let model = observer.model();
        let velocity = observer.velocity();
        let n = opts.horizon_cap.max(1) + 1;
        // A path flap's noise goes on after the flap, through its moves: there an idle course
        // carries it too.
        let split = opts.margin_from_first_flap
            && opts.impulses == Impulses::Mean
            && model.flap.kind != EffectKind::Path;
        // The table's course starts where its start is known: after a flap that sets the
        // velocity, or now (a split table's unflapped courses); one table for every course
        // follows none.
        let terminal = |flapped: bool| {
            let max_fall = model.max_fall.filter(|_| opts.terminal_spread)?;
            let v0 = if flapped {
                (split && model.flap.kind == EffectKind::Set).then_some(model.flap.gamma.mean)?
            } else {
                velocity
            };
            Some(Terminal { v0, max_fall })
        };
        let (margins, unflapped_start) = match opts.impulses {
            Impulses::Mean => margin_layout(split, |flapped| {
                clearance_margins(model, opts.clearance, n, flapped, terminal(flapped))
            }),
            Impulses::Sampled => (vec![0.0; n], 0),
        };
        let flapped_len = if split {
            unflapped_start
        } else {
            margins.len()
        };
        let uncapped = if opts.soft_cap && opts.impulses == Impulses::Mean {
            margin_layout(split, |flapped| {
                uncapped_margins(model, opts.clearance, n, flapped, terminal(flapped))
            })
            .0
        } else {
            Vec::new()
        };
        let (bird_w, bird_h) = (obs.bird.w, obs.bird.h);
        let bird_x = obs.bird.x;
        // The replicas end the game when the bird's bottom is within 1 px of the ground.
        let ground_hi = obs.ground_y - 1.0 - bird_h - 1e-6;
        let mut bands = vec![
            Band {
                lo: f64::NEG_INFINITY,
                hi: ground_hi,
                unseen: -1,
            };
            n
        ];
        let speed = model.pipe_speed.mean;
        let width = model.pipe_width;
        let overlaps = |x0: f64, t: usize| {
            let x = x0 - speed * t as f64;
            bird_x < x + width && bird_x + bird_w > x
        };
        for p in obs.pipes() {
            for (t, band) in bands.iter_mut().enumerate().skip(1) {
                if overlaps(p.x, t) {
                    band.lo = band.lo.max(p.gap_top);
                    band.hi = band.hi.min(p.gap_bottom - bird_h);
                }
            }
        }
        let spacing = model.pipe_spacing.mean.max(width);
        // The next pipe comes one spacing behind the newest one, on screen or not (with none
        // known, at the right edge at the earliest).
        let last_x = obs
            .pipes()
            .last()
            .map(|p| p.x)
            .or(model.newest_pipe_x)
            .unwrap_or(obs.screen_width)
            .max(obs.screen_width - spacing);
        let gap_support = model.gap_top_support();
        let gap_span = model.gap_size - bird_h;
        let lowest = gap_support.iter().copied().fold(f64::INFINITY, f64::min);
        let highest = gap_support
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        // The land of the pass as `land` gives it, less the next unseen pipe, which the pass
        // then takes gap by gap.
        let expecting = opts.expect_unseen_gap && opts.survival_grid && speed > 0.0;
        let mut next_unseen = None;
        let mut without_next: Vec<(f64, f64)> = if expecting {
            bands.iter().map(|b| (b.lo, b.hi)).collect()
        } else {
            Vec::new()
        };
        for j in 0..MAX_UNSEEN {
            let x0 = last_x + (j + 1) as f64 * spacing;
            if j == 0 && expecting {
                let mut steps = (1..n).filter(|&t| overlaps(x0, t));
                if let Some(first) = steps.next() {
                    let end = steps.next_back().unwrap_or(first) + 1;
                    // The first step at which the game lists it (its left edge on screen,
                    // in most games).
                    let appears = ((x0 - model.pipe_reveal_x) / speed).floor() + 1.0;
                    next_unseen = Some((appears.clamp(1.0, n as f64) as usize, first..end));
                }
            }
            for (t, band) in bands.iter_mut().enumerate().skip(1) {
                if overlaps(x0, t) {
                    match opts.unseen {
                        UnseenPipes::Draw => band.unseen = j as i64,
                        UnseenPipes::Span => {
                            band.lo = band.lo.max(lowest);
                            band.hi = band.hi.min(highest + gap_span);
                        }
                    }
                    if j > 0 && expecting && !gap_support.is_empty() {
                        let (lo, hi) = &mut without_next[t];
                        *lo = lo.max(lowest);
                        *hi = hi.min(highest + gap_span);
                    }
                }
            }
        }
        let noisy = opts.impulses == Impulses::Sampled;
        let margined = margins.iter().any(|m| *m > 0.0);
        let max_fall = model
            .max_fall
            .unwrap_or(model.fastest_fall.max(velocity).max(model.idle.gamma.mean));
        let aims = (opts.pilot > 0.0).then(|| {
            let beyond = if gap_support.is_empty() {
                (0.0, ground_hi)
            } else {
                (lowest, highest + gap_span)
            };
            let flap = flap_course(model, max_fall, n);
            aims(&bands, beyond, &flap, 2 * flap.frames)
        });
        // The bird's top edge must stay at or below 0 where the top of the screen is, or may
        // be, deadly: folded into every band once, not checked per step.
        if model.ceiling.is_deadly() {
            for band in &mut bands {
                band.lo = band.lo.max(0.0);
            }
            for (lo, _) in &mut without_next {
                *lo = lo.max(0.0);
            }
        }
        let next_unseen = next_unseen.map(|(appears, steps)| NextUnseen {
            appears,
            steps,
            land: without_next,
        });
        // The pass steps the mean velocities, not a path's moves nor noisy draws: there the
        // rule plays alone.
        let steering = opts.viability.steers(fit_is_noiseless(model));
        let wants_pass = steering || (opts.checked_correction && margined);
        let viable =
            (aims.is_some() && wants_pass && !noisy && model.flap.kind != EffectKind::Path)
                .then(|| {
                    let land = land(&bands, &gap_support, gap_span);
                    let dynamics = MeanDynamics {
                        gravity: model.idle.gamma.mean,
                        max_fall,
                        flap: model.flap.gamma.mean,
                        flap_sets: model.flap.kind == EffectKind::Set,
                    };
                    // The rollouts' margins: growing above since the last flap, one frame's below.
                    // (The pass keeps the flapped courses' margins, whatever the option.)
                    let below = margins.get(1).copied().unwrap_or(0.0);
                    Viability::new(&land, dynamics, &margins[..flapped_len], below)
                })
                .flatten();
        let end_open = model.flap.kind == EffectKind::Path && model.flap.path_end_open;
        let mut path_next = observer
            .frames_since_flap()
            .map_or(usize::MAX, |s| s.saturating_add(1));
        // A bird still rising past the moves its path is known for may still be in the path,
        // whose end is open: its rollouts draw where it ends, as after a flap.
        if end_open
            && path_next != usize::MAX
            && path_next > model.flap.path.len()
            && velocity < 0.0
        {
            path_next = model.flap.path.len();
        }
        FlappySim {
            y0: obs.bird.y,
            v0: velocity,
            bands,
            inv_margins: margins.iter().map(|m| 1.0 / m).collect(),
            margined,
            flapped_len,
            unflapped_start,
            uncapped,
            prefer_room: opts.prefer_room,
            exact_impulses: !noisy && model.flap.kind != EffectKind::Path,
            pass_without_noise: opts.survival_without_noise && model.flap.kind == EffectKind::Add,
            margins,
            gap_support,
            gap_span,
            idle_mean: model.idle.gamma.mean,
            idle_std: if noisy { model.idle.gamma.std } else { 0.0 },
            max_fall,
            flap_sets: model.flap.kind == EffectKind::Set,
            flap_mean: model.flap.gamma.mean,
            flap_std: if noisy { model.flap.gamma.std } else { 0.0 },
            path: match model.flap.kind {
                EffectKind::Path => model.flap.path.clone(),
                _ => Vec::new(),
            },
            path_next,
            end_open,
            ceiling_clamp: model.ceiling == physics::Ceiling::Clamp,
            aims,
            steers: steering && viable.is_some(),
            checked_correction: opts.checked_correction && viable.is_some(),
            viable,
            next_unseen,
        }
    }

    /// This world with its fitted noise drawn per step, each sd at its 99% bound (as the
    /// margins take it), and no margins: what [`Options::noise_draws`] flies the best plans
    /// in. None where the fit has measured no noise, so the check could not tell plans apart.
    pub fn noisy_twin(&self, observer: &Observer) -> Option<FlappySim> {
        let (idle_std, flap_std) =
            measured_noise(observer.model()).filter(|&sds| !is_noiseless(sds))?;
        let n = self.margins.len();
        Some(FlappySim {
            unflapped_start: 0,
            flapped_len: n,
            margins: vec![0.0; n],
            inv_margins: vec![f64::INFINITY; n],
            margined: false,
            uncapped: Vec::new(),
            prefer_room: false,
            exact_impulses: false,
            idle_std,
            flap_std,
            // The pilot alone reacts to the noise: the backward pass assumes mean impulses.
            viable: None,
            steers: false,
            checked_correction: false,
            ..self.clone()
        })
    }

    /// Longest horizon this world was prepared for.
    pub fn horizon_cap(&self) -> usize {
        self.bands.len() - 1
    }

    /// The survival pass ([`crate::survival`]) over this world's horizon under `model`'s
    /// noise, its sds at `spread`, keeping the values of its first `kept` + 1 steps; `None`
    /// where the flap is a path, impulses are drawn per step, or the fit has measured no
    /// noise (a flap that adds aside, with [`Options::survival_without_noise`]).
    pub fn survival_grid(
        &self,
        model: &FittedModel,
        kept: usize,
        spread: NoiseSpread,
    ) -> Option<SurvivalGrid> {
        let dynamics = self.noisy_dynamics(model, spread)?;
        if let Some(next) = &self.next_unseen {
            let gaps = gap_top_nodes(&self.gap_support)
                .into_iter()
                .map(|(top, w)| ((top, top + self.gap_span), w))
                .collect();
            let unseen = UnseenGap {
                appears: next.appears,
                steps: next.steps.clone(),
                gaps,
            };
            return Some(SurvivalGrid::expecting(&next.land, &unseen, dynamics, kept));
        }
        let land = land(&self.bands, &self.gap_support, self.gap_span);
        Some(SurvivalGrid::new(&land, dynamics, kept))
    }

    /// What [`FlappySim::survival_grid`] would step: this world's means, with `model`'s
    /// noise at `spread`; `None` where it runs no pass.
    pub fn noisy_dynamics(
        &self,
        model: &FittedModel,
        spread: NoiseSpread,
    ) -> Option<NoisyDynamics> {
        if !self.exact_impulses {
            return None;
        }
        let (gravity_sd, flap_sd) = noise_sds(model, spread)
            .filter(|&(g, f)| g > 0.0 || f > 0.0 || self.pass_without_noise)?;
        Some(NoisyDynamics {
            gravity: self.idle_mean,
            gravity_sd,
            max_fall: self.max_fall,
            max_fall_confirmed: model.max_fall.is_some(),
            flap: self.flap_mean,
            flap_sd,
            flap_sets: self.flap_sets,
            ceiling_clamp: self.ceiling_clamp,
        })
    }

    /// The clearance margin (px) kept from obstacles above a bird that last flapped `frames`
    /// ago (below it, `margin(1)`).
    pub fn margin(&self, frames: usize) -> f64 {
        self.margins[frames.min(self.flapped_len - 1)]
    }

    /// The next idle frame is the first past the moves of a path whose end is open.
    #[inline(always)]
    fn enters_open_end(&self, s: &BirdState) -> bool {
        self.end_open && s.path_next == self.path.len()
    }

    #[cold]
    fn imagine_gap(&self, key: u64, slot: i64) -> f64 {
        let m = self.gap_support.len() as u64;
        self.gap_support[(splitmix64(key ^ slot as u64) % m) as usize]
    }
}

impl Simulator for FlappySim {
    type State = BirdState;

    fn num_actions(&self) -> usize {
        2
    }

    #[inline(always)]
    fn start(&self, rng: &mut FastRng) -> BirdState {
        BirdState {
            y: self.y0,
            v: self.v0,
            key: rng.next_u64(),
            slot: -1,
            top: 0.0,
            since_flap: self.unflapped_start,
            aim: match self.aims {
                Some(_) => AIM_RANGE.0 + (AIM_RANGE.1 - AIM_RANGE.0) * uniform(rng),
                None => 0.0,
            },
            path_next: self.path_next,
        }
    }

    /// Flaps when idling would take the bird's top edge below its aim in the next gap.
    #[inline(always)]
    fn pilot(&self, s: &BirdState, t: usize) -> Option<usize> {
        let aims = self.aims.as_ref()?;
        let (lo, hi) = aims[t.min(aims.len() - 1)];
        let fall = match self.path.get(s.path_next) {
            Some(&mv) => mv,
            None if self.enters_open_end(s) => at_most(0.5 * s.v + self.idle_mean, self.max_fall),
            None => at_most(s.v + self.idle_mean, self.max_fall),
        };
        // Never flap above `lo` (one rise below the gap's top): a bird that would cross both
        // its aim and `lo` in one frame flaps the frame after.
        let target = (lo + s.aim * (hi - lo)).max(lo + fall).min(hi);
        let rule = usize::from(s.y + fall > target);
        Some(match &self.viable {
            Some(viable) if self.steers => {
                viable.steer(rule, t, s.v, s.y + fall, s.y + self.flap_mean)
            }
            _ => rule,
        })
    }

    #[inline(always)]
    fn step(&self, s: &mut BirdState, t: usize, action: usize, rng: &mut FastRng) -> Contact {
        let y_before = s.y;
        if self.exact_impulses {
            // Both outcomes, then a select: the action is a coin flip a branch would mispredict
            // half the time. (Same numbers as the general case below with σ = 0.)
            let idle = at_most(s.v + self.idle_mean, self.max_fall);
            let flap = if self.flap_sets {
                self.flap_mean
            } else {
                s.v + self.flap_mean
            };
            let flapped = action != 0;
            s.v = if flapped { flap } else { idle };
            s.since_flap = if flapped { 1 } else { s.since_flap + 1 };
        } else if action == 0 {
            if s.path_next < self.path.len() {
                s.v = gaussian(rng, self.path[s.path_next], self.flap_std);
                s.path_next += 1;
            } else {
                if self.enters_open_end(s) {
                    // Where the path ends is unknown: from its last move kept to a stop.
                    s.v *= uniform(rng);
                    s.path_next += 1;
                }
                s.v = at_most(
                    s.v + gaussian(rng, self.idle_mean, self.idle_std),
                    self.max_fall,
                );
            }
            s.since_flap += 1;
        } else {
            if self.path.is_empty() {
                let gamma = gaussian(rng, self.flap_mean, self.flap_std);
                s.v = if self.flap_sets { gamma } else { s.v + gamma };
            } else {
                s.v = gaussian(rng, self.path[0], self.flap_std);
                s.path_next = 1;
            }
            s.since_flap = 1;
        }
        s.y += s.v;
        if self.ceiling_clamp && s.y < 0.0 {
            s.y = 0.0;
        }
        // Past the prepared horizon the last band holds (the planner never goes there).
        let band = self.bands[t.min(self.bands.len() - 1)];
        let (mut lo, mut hi) = (band.lo, band.hi);
        if band.unseen >= 0 {
            if s.slot != band.unseen {
                s.slot = band.unseen;
                s.top = self.imagine_gap(s.key, band.unseen);
            }
            lo = lo.max(s.top);
            hi = hi.min(s.top + self.gap_span);
        }
        if s.y < lo || s.y > hi {
            return CRASH;
        }
        if !self.margined {
            return CLEAR;
        }
        // Above, the margin grows since the last flap: a rise (or a fall towards a lower
        // gap) cannot be corrected. Below, a flap corrects at once, so one frame's spread.
        // (A zero margin gives ∞, or NaN exactly at the edge, which `min` and `<` read as clear.)
        let inv = &self.inv_margins;
        let i = s.since_flap.min(inv.len() - 1);
        let mut j = 1.min(inv.len() - 1);
        let above = s.y - lo;
        // Closer to the edge below than the spread since the last flap: one frame's spread
        // suffices only if flapping here instead would have left a course that survives.
        if self.checked_correction
            && action == 0
            && (hi - s.y) * inv[i] < 1.0
            && let Some(viable) = &self.viable
            && viable.flap_survives(t, y_before) == Some(false)
        {
            j = i;
        }
        let room = (above * inv[i]).min((hi - s.y) * inv[j]);
        if room < 1.0 {
            return room;
        }
        let m = &self.margins;
        // Clear of the capped margin but not of the uncapped one: 1 + the px beyond the cap
        // (`Options::soft_cap`).
        if self.uncapped.get(i).is_some_and(|full| above < *full) {
            return 1.0 + (above - m[i]);
        }
        if self.prefer_room {
            // 1 + the px to spare beyond the margins. Px, not margins: the margin below is
            // one frame's spread, so in margins the roomiest course would hug the lower pipe.
            return 1.0 + (above - m[i]).min((hi - s.y) - m[j]);
        }
        CLEAR
    }
}

/// The benchmarks' workload: the world a second into a seeded game on the dqn rules, after
/// hovering play (pipes on screen, the physics fitted), as a decision under `opts` sees it.
/// `pbbot bench` and `cargo bench -p planner` measure decisions here.
pub fn mid_game(opts: &Options) -> FlappySim {
    let (observer, obs) = mid_game_view();
    FlappySim::new(&observer, &obs, opts)
}

/// What the bird has seen by [`mid_game`]'s decision, to build its world from (`pbbot bench`
/// times that too).
pub fn mid_game_view() -> (Observer, Observation) {
    hovered(flappy::Preset::Dqn.rules(), 5, 60)
}

/// [`mid_game_view`]'s game with gravity's noise (σ = 0.1): a world the survival pass
/// ([`FlappySim::survival_grid`]) judges, for `pbbot bench` to time it.
pub fn noisy_mid_game_view() -> (Observer, Observation) {
    let rules = flappy::Rules {
        gravity_noise_std: 0.1,
        ..flappy::Preset::Dqn.rules()
    };
    hovered(rules, 5, 60)
}

/// What the bird has seen after `frames` of hovering play in a game of `rules` seeded `seed`.
fn hovered(rules: flappy::Rules, seed: u64, frames: usize) -> (Observer, Observation) {
    let mut env = flappy::Env::new(rules, flappy::Limits::default());
    let (mut obs, _) = env.reset(seed);
    let mut observer = Observer::new();
    observer.new_game(&obs);
    for _ in 0..frames {
        let a = flappy::agents::hover(&obs);
        obs = env.step(a).obs;
        observer.observe(a.index(), &obs);
    }
    (observer, obs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A measured model with flap N(−9, 0.3) and gravity N(1, 0.1), each from `n` frames.
    fn noisy_model(n: usize) -> FittedModel {
        let mut model = Observer::new().model().clone();
        model.defaults_in_use.clear();
        model.flap.gamma = Estimate {
            mean: -9.0,
            std: 0.3,
            n,
        };
        model.idle.gamma = Estimate {
            mean: 1.0,
            std: 0.1,
            n,
        };
        model.gap_size = 1000.0;
        model
    }

    /// A high gap (tops 100–176 for the bird's top edge) met at steps 11–32, then the lowest
    /// one (170–246) at steps 49–71: the two overlap by 6 px, less than a flap's rise.
    fn high_then_low_gap() -> Vec<Band> {
        let mut bands = vec![
            Band {
                lo: f64::NEG_INFINITY,
                hi: 380.0,
                unseen: -1,
            };
            90
        ];
        for (steps, lo, hi) in [(11..=32, 100.0, 176.0), (49..=71, 170.0, 246.0)] {
            for b in &mut bands[steps] {
                (b.lo, b.hi) = (lo, hi);
            }
        }
        bands
    }

    #[test]
    fn the_noisy_twin_draws_the_fitted_noise_and_a_noiseless_fit_has_none() {
        let opts = Options::improved();
        let (exact, obs) = mid_game_view();
        assert!(
            FlappySim::new(&exact, &obs, &opts)
                .noisy_twin(&exact)
                .is_none(),
            "a deterministic fit has no noise to fly in"
        );
        let rules = flappy::Rules {
            flap_noise_std: 0.3,
            ..flappy::Preset::Dqn.rules()
        };
        let (observer, obs) = hovered(rules, 3, 150);
        let sim = FlappySim::new(&observer, &obs, &opts);
        assert!(sim.margin(1) > 0.0);
        let twin = sim.noisy_twin(&observer).expect("a noisy fit");
        let flap = &observer.model().flap.gamma;
        assert!(
            twin.flap_std >= flap.std && flap.std > 0.1,
            "{}",
            twin.flap_std
        );
        assert!(
            twin.idle_std < 1e-9,
            "gravity had no noise: {}",
            twin.idle_std
        );
        assert!(!twin.margined && twin.margins.iter().all(|m| *m == 0.0));
        // One flap, flown with the same plan stream and two noise streams: the mean world
        // gives the fitted mean, the twin its draws.
        let flown = |world: &FlappySim, noise: u64| {
            let mut plan = FastRng::new(1);
            let mut state = world.start(&mut plan);
            let mut noise = FastRng::new(noise);
            world.step(&mut state, 1, 1, &mut noise);
            state.v
        };
        assert_eq!(flown(&sim, 2), flap.mean);
        let (a, b) = (flown(&twin, 2), flown(&twin, 3));
        assert!(a != b && a != flap.mean, "{a} {b}");
        assert_eq!(a, flown(&twin, 2), "seeded");
    }

    #[test]
    fn with_no_cap_in_reach_the_propagated_spread_is_the_exact_sum() {
        let model = noisy_model(50);
        let (flap_sd, g_sd) = (
            cautious_std(&model.flap.gamma),
            cautious_std(&model.idle.gamma),
        );
        let (flap_se, g_se) = (flap_sd / 50f64.sqrt(), g_sd / 50f64.sqrt());
        let far = |v0| Some(Terminal { v0, max_fall: 1e9 });
        let flapped = height_spreads(&model, 40, true, far(-9.0));
        let unflapped = height_spreads(&model, 40, false, far(3.0));
        for t in 0..40 {
            let t_ = t as f64;
            // After a flap: t moves at the flap's velocity, gravity's draws k = 1 … t−1 each
            // carried for t − k moves, its mean's offset for t(t−1)/2.
            let var = t_ * t_ * (flap_sd * flap_sd + flap_se * flap_se)
                + g_sd * g_sd * (t_ - 1.0) * t_ * (2.0 * t_ - 1.0) / 6.0
                + (g_se * t_ * (t_ - 1.0) / 2.0).powi(2);
            let var = if t == 0 { 0.0 } else { var };
            assert!((flapped[t] - var.sqrt()).abs() < 1e-9, "flapped {t}");
            // From now: each of the t moves follows a draw of gravity.
            let var = g_sd * g_sd * t_ * (t_ + 1.0) * (2.0 * t_ + 1.0) / 6.0
                + (g_se * t_ * (t_ + 1.0) / 2.0).powi(2);
            assert!((unflapped[t] - var.sqrt()).abs() < 1e-9, "unflapped {t}");
        }
    }

    #[test]
    fn a_bird_at_its_terminal_speed_keeps_the_spread_it_has() {
        let model = noisy_model(50);
        // Falling at the cap already: gravity's draw (1 ± 0.1) cannot take it below.
        let at_cap = height_spreads(
            &model,
            40,
            false,
            Some(Terminal {
                v0: 10.0,
                max_fall: 10.0,
            }),
        );
        assert!(at_cap.iter().all(|s| *s < 1e-9), "{at_cap:?}");
        // After a flap of −9 the mean course reaches 10 at frame 20: the spread grows until
        // about then and holds after, where the closed form grows on.
        let capped = height_spreads(
            &model,
            60,
            true,
            Some(Terminal {
                v0: -9.0,
                max_fall: 10.0,
            }),
        );
        let open = height_spreads(&model, 60, true, None);
        assert!(
            capped[15] > 0.9 * open[15],
            "{} vs {}",
            capped[15],
            open[15]
        );
        assert!((capped[59] - capped[30]).abs() < 1e-6 * capped[30]);
        assert!(capped[30] < capped[20] * 1.2 && capped[30] < 0.6 * open[30]);
        assert!(
            capped.windows(2).all(|w| w[1] >= w[0] - 1e-12),
            "never shrinks"
        );
    }

    #[test]
    fn the_survival_pass_runs_where_the_fit_has_measured_noise() {
        let (observer, obs) = noisy_mid_game_view();
        let sim = FlappySim::new(&observer, &obs, &Options::improved());
        let grid = sim
            .survival_grid(observer.model(), 3, NoiseSpread::Bound)
            .expect("gravity's noise is measured");
        assert_eq!(grid.steps(), 4);
        let [idle, flap] = grid.chances(0, obs.bird.y, observer.velocity()).unwrap();
        assert!(idle.max(flap) > 0.9, "hovering mid-screen: {idle} {flap}");
        // No noise, no pass: the exact game, and impulses drawn per step.
        let (exact, exact_obs) = mid_game_view();
        let plain = FlappySim::new(&exact, &exact_obs, &Options::improved());
        assert!(
            plain
                .survival_grid(exact.model(), 3, NoiseSpread::Bound)
                .is_none()
        );
        let sampled = Options {
            impulses: Impulses::Sampled,
            ..Options::improved()
        };
        let drawn = FlappySim::new(&observer, &obs, &sampled);
        assert!(
            drawn
                .survival_grid(observer.model(), 3, NoiseSpread::Bound)
                .is_none()
        );
    }

    #[test]
    fn auto_viability_steers_the_pilot_where_the_fit_is_noiseless_and_not_where_it_is_noisy() {
        use crate::Viability as ViabilityOption;
        let with = |viability| Options {
            viability,
            ..Options::improved()
        };
        let (exact, exact_obs) = mid_game_view();
        let (noisy, noisy_obs) = noisy_mid_game_view();
        let steers = |observer: &Observer, obs: &Observation, v| {
            let sim = FlappySim::new(observer, obs, &with(v));
            (sim.steers, sim.viable.is_some())
        };
        // Before the noise is measured (a fresh observer holds the defaults' spreads).
        let mut fresh = Observer::new();
        fresh.new_game(&exact_obs);
        assert_eq!(Options::improved().viability, ViabilityOption::Auto);
        // (world, option, whether the pilot steers by a built pass)
        let cases = [
            ("noiseless", &exact, &exact_obs, ViabilityOption::Auto, true),
            ("noisy", &noisy, &noisy_obs, ViabilityOption::Auto, false),
            ("noisy", &noisy, &noisy_obs, ViabilityOption::On, true),
            ("noiseless", &exact, &exact_obs, ViabilityOption::Off, false),
            ("fresh", &fresh, &exact_obs, ViabilityOption::Auto, false),
        ];
        for (world, observer, obs, option, expected) in cases {
            assert_eq!(
                steers(observer, obs, option),
                (expected, expected),
                "{world} world, {option:?}"
            );
        }
    }

    /// The pass over a noisy game of `rules` after 80 frames, with and without
    /// [`Options::expect_unseen_gap`], and the states it serves to compare them at.
    fn passes_with_and_without_expectation(
        rules: flappy::Rules,
    ) -> (SurvivalGrid, SurvivalGrid, Vec<(usize, f64, f64)>) {
        let (observer, obs) = hovered(rules, 5, 80);
        let model = observer.model();
        let pass = |expect| {
            let opts = Options {
                expect_unseen_gap: expect,
                horizon_cap: 130,
                ..Options::improved()
            };
            FlappySim::new(&observer, &obs, &opts)
                .survival_grid(model, 41, NoiseSpread::Bound)
                .unwrap()
        };
        let states = (0..40)
            .step_by(3)
            .flat_map(|t| {
                (0..24).map(move |k| (t, 20.0 + 15.0 * f64::from(k), -6.0 + f64::from(k % 8) * 2.0))
            })
            .collect();
        (pass(false), pass(true), states)
    }

    #[test]
    fn a_game_that_lists_pipes_later_reveals_the_next_gap_later_to_the_pass() {
        // The same noisy game, seen as is and through a game that lists a pipe only once it
        // is wholly on screen: the next pipe's gap is known a pipe width later.
        let rules = flappy::Rules {
            gravity_noise_std: 0.1,
            ..flappy::Preset::Dqn.rules()
        };
        let (edge, speed, width) = (rules.screen_width, rules.pipe_speed, rules.pipe_width);
        let late = |o: &Observation| {
            let shown: Vec<_> = o
                .pipes()
                .iter()
                .copied()
                .filter(|p| p.x + p.width < edge)
                .collect();
            Observation::new(o.bird, &shown, o.ground_y, edge, o.screen_height)
        };
        let appears = |listed: &dyn Fn(&Observation) -> Observation| {
            let mut env = flappy::Env::new(rules.clone(), flappy::Limits::default());
            let (mut obs, _) = env.reset(5);
            let mut observer = Observer::new();
            observer.new_game(&listed(&obs));
            for _ in 0..200 {
                let a = flappy::agents::hover(&obs);
                obs = env.step(a).obs;
                observer.observe(a.index(), &listed(&obs));
            }
            let opts = Options {
                expect_unseen_gap: true,
                ..Options::improved()
            };
            let sim = FlappySim::new(&observer, &listed(&obs), &opts);
            (
                observer.model().pipe_reveal_x,
                sim.next_unseen.expect("a pipe to come").appears,
            )
        };
        let (edge_seen, on_screen) = appears(&|o| *o);
        let (line, wholly) = appears(&late);
        assert_eq!(edge_seen, edge);
        assert!(line <= edge - width, "{line}");
        let later = wholly as f64 - on_screen as f64;
        assert!((later - width / speed).abs() <= 1.0, "{on_screen} {wholly}");
    }

    #[test]
    fn where_every_gap_is_the_same_the_expected_gap_is_the_span() {
        let one_gap = flappy::Rules {
            gravity_noise_std: 0.1,
            flap_noise_std: 0.3,
            gap_top_min: 130.0,
            gap_top_max: 130.0,
            ..flappy::Preset::Dqn.rules()
        };
        let (span, expected, states) = passes_with_and_without_expectation(one_gap);
        for (t, y, v) in states {
            assert_eq!(
                span.chances(t, y, v),
                expected.chances(t, y, v),
                "{t} {y} {v}"
            );
        }
    }

    #[test]
    fn the_expected_gap_is_never_more_hopeful_than_the_span_of_the_gaps() {
        // Every gap lies inside the span, and a pass's chances only grow with the land. (The
        // robustness table's fast pipes and narrow gap, where that matters.)
        let noisy = flappy::Rules {
            gravity: 1.2,
            flap_velocity: -10.0,
            max_fall_velocity: 12.0,
            pipe_speed: 5.0,
            pipe_gap: 90.0,
            gravity_noise_std: 0.1,
            flap_noise_std: 0.3,
            ..flappy::Preset::Dqn.rules()
        };
        let (span, expected, states) = passes_with_and_without_expectation(noisy);
        let mut lower = 0;
        for (t, y, v) in states {
            let (a, b) = (
                span.chances(t, y, v).unwrap(),
                expected.chances(t, y, v).unwrap(),
            );
            for k in 0..2 {
                assert!(b[k] <= a[k] + 1e-5, "{t} {y} {v}: {b:?} vs {a:?}");
                lower += usize::from(b[k] < a[k] - 1e-3);
            }
        }
        assert!(
            lower > 0,
            "the gaps seen differ, so some state is worth less"
        );
    }

    #[test]
    fn a_bird_seen_falling_at_its_terminal_speed_plans_an_idle_course_without_spread() {
        let rules = flappy::Rules {
            gravity_noise_std: 0.1,
            ..flappy::Preset::Dqn.rules()
        };
        // Hovering, then a dive until the fit has seen the fall capped.
        let mut env = flappy::Env::new(rules, flappy::Limits::default());
        let (mut obs, _) = env.reset(3);
        let mut observer = Observer::new();
        observer.new_game(&obs);
        for frame in 0..200 {
            let a = if frame < 60 {
                flappy::agents::hover(&obs)
            } else {
                flappy::Action::Idle
            };
            obs = env.step(a).obs;
            observer.observe(a.index(), &obs);
            if frame > 60 && observer.model().max_fall.is_some() {
                break;
            }
        }
        assert!(observer.model().max_fall.is_some(), "the cap is fitted");
        assert!(observer.velocity() > 9.5, "{}", observer.velocity());
        let on_opts = Options {
            terminal_spread: true,
            ..Options::improved()
        };
        let on = FlappySim::new(&observer, &obs, &on_opts);
        let off = FlappySim::new(&observer, &obs, &Options::improved());
        let unflapped = |sim: &FlappySim, k: usize| sim.margins[sim.unflapped_start + k];
        assert!(unflapped(&off, 15) > 5.0, "{}", unflapped(&off, 15));
        for k in 0..40 {
            assert!(unflapped(&on, k) < 0.5, "{k}: {}", unflapped(&on, k));
        }
        // After a flap the course climbs first: the spread grows much as before until near the
        // cap (the closed form also counts a gravity draw in the flap's frame, which the
        // propagation does not: a few frames in, that is within a quarter).
        for k in 5..12 {
            let (a, b) = (on.margin(k), off.margin(k));
            assert!((a - b).abs() <= 0.25 * b, "{k}: {a} vs {b}");
        }
    }

    #[test]
    fn a_course_that_has_not_flapped_carries_only_gravity_s_spread() {
        // A noisy flap and exact gravity: idling's course is known, a flap's is not.
        let rules = flappy::Rules {
            flap_noise_std: 0.3,
            ..flappy::Preset::Dqn.rules()
        };
        let (observer, obs) = hovered(rules, 3, 150);
        let off_opts = Options {
            margin_from_first_flap: false,
            ..Options::improved()
        };
        let off = FlappySim::new(&observer, &obs, &off_opts);
        let on = FlappySim::new(&observer, &obs, &Options::improved());
        assert_eq!(
            on.unflapped_start, on.flapped_len,
            "the default splits the margins"
        );
        for k in 0..off.horizon_cap() + 3 {
            assert_eq!(on.margin(k), off.margin(k), "after a flap, as before: {k}");
        }
        assert!(off.margin(11) > 2.0, "{}", off.margin(11));
        // Flies `flaps_at` (a flap at those steps, idling elsewhere) for 11 steps and returns
        // the contact of the last one.
        let flown = |sim: &FlappySim, flaps_at: &[usize]| {
            let mut rng = FastRng::new(7);
            let mut s = sim.start(&mut rng);
            let mut contact = CLEAR;
            for t in 0..11 {
                contact = sim.step(&mut s, t, usize::from(flaps_at.contains(&t)), &mut rng);
            }
            (contact, s.y)
        };
        // `sim` with an open sky, but for an edge 1 px above where the mean course of
        // `flaps_at` is at step 10 (the mean course does not depend on the margins).
        let edged = |sim: &FlappySim, flaps_at: &[usize]| {
            let mut open = sim.clone();
            for b in &mut open.bands {
                (b.lo, b.hi, b.unseen) = (f64::NEG_INFINITY, 1e9, -1);
            }
            let (_, y) = flown(&open, flaps_at);
            open.bands[10].lo = y - 1.0;
            open
        };
        for flaps_at in [&[][..], &[0], &[3]] {
            let (with, _) = flown(&edged(&on, flaps_at), flaps_at);
            let (without, _) = flown(&edged(&off, flaps_at), flaps_at);
            assert!(without < 1.0, "inside the flap's spread: {without}");
            if flaps_at.is_empty() {
                assert_eq!(with, CLEAR, "no flap, no flap noise, and gravity is exact");
            } else {
                assert_eq!(with, without, "the spread since the flap, as before");
            }
        }
    }

    #[test]
    fn from_its_lowest_aim_a_flap_clears_every_upper_pipe_it_will_meet() {
        let mut model = Observer::new().model().clone();
        model.flap.kind = EffectKind::Set;
        model.flap.gamma.mean = -9.0;
        model.idle.gamma.mean = 1.0;
        let bands = high_then_low_gap();
        let flap = flap_course(&model, 10.0, bands.len());
        // v = −9, −8, …, 0: nine rising frames, 45 px.
        assert_eq!((flap.frames, flap.rise), (9, 45.0));
        assert_eq!(&flap.heights[..3], &[-9.0, -17.0, -24.0]);
        let window = 2 * flap.frames;
        let aims = aims(&bands, (0.0, 380.0), &flap, window);
        let mut unsafe_anywhere = 0;
        for (t, &(lo, hi)) in aims.iter().enumerate() {
            assert!(lo <= hi, "step {t}: {lo} > {hi}");
            if lo == hi {
                // No height is safe to flap from: the pilot flaps at the gap's bottom only.
                continue;
            }
            for (j, (b, dy)) in bands[t..].iter().zip(&flap.heights).enumerate() {
                if lo + dy < b.lo {
                    unsafe_anywhere += 1;
                    eprintln!(
                        "step {t}: a flap from {lo} is at {} at step {}",
                        lo + dy,
                        t + j
                    );
                }
            }
        }
        assert_eq!(unsafe_anywhere, 0);
        // In the high gap's last frames the pilot leans to its bottom: a flap from 145 (one
        // rise below the top) on step 31 would be back at 145 on step 49, in the low pipe, and
        // one on the last step would still be 9 px above the low gap's top 17 frames later.
        assert_eq!(aims[31], (170.0, 176.0));
        assert_eq!(aims[32], (176.0, 176.0));
        // Away from the change, the aim is as before: one rise below each gap's top.
        assert_eq!(aims[15], (145.0, 176.0));
        assert_eq!(aims[55], (215.0, 246.0));
    }

    #[test]
    fn a_fit_from_few_frames_plans_with_more_room() {
        let margin = |n| clearance_margins(&noisy_model(n), 2.0, 21, true, None)[10];
        // Noise alone at t = 10: sqrt((0.3·10)² + 0.1²·10³/3) = 3.512, times z = 2.
        let noise_only = 2.0 * (9.0f64 + 1000.0 / 300.0).sqrt();
        assert!((margin(usize::MAX / 2) - noise_only).abs() < 1e-6);
        // n = 5: σ at its 99% bound from 4 degrees of freedom, and the errors of the means
        // (0.3/√5·10 and 0.1/√5·55 at that bound) in quadrature.
        let f = (4.0 / chi2_lower_quantile_01(4.0)).sqrt();
        assert!(f > 3.5 && f < 4.1, "{f}");
        let few = 2.0 * f * (9.0 + 1000.0 / 300.0 + 1.8 + 0.002 * 3025.0f64).sqrt();
        assert!((margin(5) - few).abs() < 1e-9, "{} vs {few}", margin(5));
        assert!(margin(5) > margin(50) && margin(50) > margin(5000));
        // A noiseless fit is certain: no margin however few its frames.
        let mut exact = noisy_model(3);
        exact.flap.gamma.std = 0.0;
        exact.idle.gamma.std = 0.0;
        assert_eq!(clearance_margins(&exact, 2.0, 21, true, None)[10], 0.0);
    }

    #[test]
    fn chi_square_quantiles_and_the_sd_bound() {
        // Tables: χ²₀.₀₁(1) = 0.000157, (2) = 0.0201, (10) = 2.558, (100) = 70.065.
        for (k, exact, tol) in [
            (1.0, 0.000_157, 2e-6),
            (2.0, 0.020_1, 1e-4),
            (10.0, 2.558, 0.06),
            (100.0, 70.065, 0.1),
        ] {
            let q = chi2_lower_quantile_01(k);
            assert!((q - exact).abs() < tol, "k = {k}: {q} vs {exact}");
            // Never above the exact quantile: the bound on σ never shrinks below the truth's.
            assert!(q <= exact + 1e-6, "k = {k}: {q}");
        }
        let sd = |std, n| cautious_std(&Estimate { mean: -9.0, std, n });
        assert_eq!(sd(0.0, 50), 0.0, "no noise seen, none imagined");
        assert_eq!(sd(0.3, 1), 0.3);
        // Three flaps whose sd came out at a tenth of the truth still bound it.
        assert!(sd(0.03, 3) >= 0.29, "{}", sd(0.03, 3));
        assert!(sd(0.3, 100) > 0.3 && sd(0.3, 100) < 0.3 * 1.25);
        assert!(sd(0.3, 100_000) < 0.3 * 1.01);
    }
}
