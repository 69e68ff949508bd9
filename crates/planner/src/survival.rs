//! Each first action's chance to survive under the fitted noise: a backward pass over a grid
//! of heights and velocities ([`Options::survival_grid`](crate::Options::survival_grid)).
//!
//! Clearance margins judge a course as clear or close, which is blind to how likely a narrow
//! way is to stay open. Traced losses on noisy gravity show it: a flap whose apex keeps 6 px
//! from a pipe (3.5σ of the true spread) is judged close, while idling, judged clear, leads
//! to a drop that a player who re-decides every frame passes with ~85% chance; or two first
//! actions are both clear and the survivor count picks the one with the smaller chance. The
//! pass computes, for every step t of the horizon, height y and velocity v, the chance that
//! a bird there survives to the horizon when it plays its best from then on, with gravity's
//! and the flap's noise drawn every frame (gravity's by a three-point Gauss–Hermite rule,
//! the flap's, one draw that moves a whole arc, by a normal cut into bins out to 4σ) and its
//! velocity capped at the fitted terminal speed. Values between grid points are
//! interpolated bilinearly, so the chances carry an error of about a percent.
//!
//! Pipes move the same whatever the bird does, so one pass serves the decisions of many
//! frames: the agent runs it again when a pipe appears, when the fit has moved
//! ([`NoisyDynamics::serves`]) or after [`REPASS_FRAMES`], and keeps the first frames' values
//! only.

/// Grid step in height (px), unless the heights need more than [`MAX_Y_ROWS`] of them.
const DY: f64 = 0.5;
/// Grid step in velocity (px/frame), unless the velocities need more than [`MAX_V_ROWS`].
const DV: f64 = 0.2;
/// About the most grid points in height: a game of any size (a protocol client may send a
/// screen a million px high) gets a coarser grid, not a pass that runs out of memory (with
/// [`MAX_V_ROWS`], at most ~2.6 MB a step).
const MAX_Y_ROWS: f64 = 1600.0;
/// About the most grid points in velocity (the dqn rules need ~110).
const MAX_V_ROWS: f64 = 400.0;
/// Velocities below the flap's (less a few of its sds) or above the terminal speed are
/// clamped to the grid's edge rows; this much room is added beyond them (px/frame).
const V_PAD: f64 = 1.0;
/// Height above the highest obstacle edge the grid reaches where the top of the screen does
/// not clamp the bird (px).
const Y_PAD: f64 = 60.0;

/// Two first actions whose chances differ by less than this are tied: the pass keeps its
/// values and node weights in f32, whose steps near 1 are 6e-8, so rounding alone leaves
/// chances a few of those apart. Without it a margin of 0 lets rounding overrule the sampled
/// choice wherever both chances are 1 (a traced `gravity-noise` loss was overruled 17 times
/// in its last 80 frames by differences of 3e-8, each time to idle).
pub const CHANCE_TIE: f64 = 1e-6;

/// Frames one pass serves at most: the agent runs a new pass after this many frames.
pub const REPASS_FRAMES: usize = 40;

/// Three-point Gauss–Hermite rule for a standard normal: (node, weight). Gravity's noise is
/// drawn every frame, so over the frames of a fall these compound into a spread whose tails
/// the rule represents well.
const NODES: [(f64, f32); 3] = [
    (-1.732_050_807_568_877_2, 1.0 / 6.0),
    (0.0, 2.0 / 3.0),
    (1.732_050_807_568_877_2, 1.0 / 6.0),
];

/// The rule for gravity's noise of sd `sd`: one node where there is no noise.
fn nodes(sd: f64) -> &'static [(f64, f32)] {
    if sd > 0.0 { &NODES } else { &[(0.0, 1.0)] }
}

/// How far out the flap's rule reaches (sds): beyond it, the rule's outermost bins hold the
/// rest of the mass.
const FLAP_REACH: f64 = 4.0;
/// The width of the flap's bins (sds) for a flap that sets the velocity: its rule is one row
/// per step, so 17 bins cost little.
const FLAP_BIN_SET: f64 = 0.5;
/// The width for a flap that adds to the velocity: it needs a row per velocity, so 9 bins
/// (about twice a pass's cost).
const FLAP_BIN_ADD: f64 = 1.0;

/// A standard normal cut into bins of `width` from −[`FLAP_REACH`] to +[`FLAP_REACH`] (the
/// two outer bins open-ended), each a node at its conditional mean carrying its mass.
///
/// The flap's noise is one draw that moves a whole arc: a flap 2.5σ strong lifts the apex
/// by 2.5σ, and whether that reaches a pipe is what the chance must see. Three Gauss–Hermite
/// nodes put nothing beyond 1.73σ and would call an apex 2σ from a pipe certain to pass;
/// here every bin edge's tail mass is exact (e.g. 0.62% beyond 2.5σ).
fn binned_normal(width: f64) -> Vec<(f64, f32)> {
    let half = (FLAP_REACH / width).round() as i64;
    let edge = |i: i64| {
        if i <= -half {
            f64::NEG_INFINITY
        } else if i > half {
            f64::INFINITY
        } else {
            (i as f64 - 0.5) * width
        }
    };
    (-half..=half)
        .map(|i| {
            let (a, b) = (edge(i), edge(i + 1));
            let mass = physics::normal_cdf(b) - physics::normal_cdf(a);
            ((density(a) - density(b)) / mass, mass as f32)
        })
        .collect()
}

/// What the pass steps: the fitted model's means and noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoisyDynamics {
    /// Gravity's mean (px/frame²).
    pub gravity: f64,
    /// Gravity's sd per frame.
    pub gravity_sd: f64,
    /// The fastest fall (px/frame).
    pub max_fall: f64,
    /// Whether `max_fall` is a terminal speed the fit confirmed; else it is only the fastest
    /// fall seen, which the bird may yet exceed.
    pub max_fall_confirmed: bool,
    /// The flap's mean impulse.
    pub flap: f64,
    /// The flap's sd.
    pub flap_sd: f64,
    /// Whether the flap sets the velocity (else it adds to it).
    pub flap_sets: bool,
    /// Whether the top of the screen holds the bird at y = 0.
    pub ceiling_clamp: bool,
}

impl NoisyDynamics {
    /// Whether a pass stepped with `self` still serves a world with `now`: the same kind of
    /// flap and ceiling and the same fastest fall (a new fastest fall seen moves it, and with
    /// it which falls end at a pipe's lip), means within 1%, sds within 10%. The fit moves a
    /// little every frame; a pass is not run again for that.
    pub fn serves(&self, now: &NoisyDynamics) -> bool {
        let near = |a: f64, b: f64, rel: f64| (a - b).abs() <= rel * a.abs().max(b.abs());
        self.flap_sets == now.flap_sets
            && self.ceiling_clamp == now.ceiling_clamp
            && self.max_fall == now.max_fall
            && self.max_fall_confirmed == now.max_fall_confirmed
            && near(self.gravity, now.gravity, 0.01)
            && near(self.flap, now.flap, 0.01)
            && near(self.gravity_sd, now.gravity_sd, 0.1)
            && near(self.flap_sd, now.flap_sd, 0.1)
    }
}

/// The next pipe not yet on screen, for a pass that takes the chance over its gap
/// ([`SurvivalGrid::expecting`]).
#[derive(Clone, Debug, PartialEq)]
pub struct UnseenGap {
    /// The step at which the game lists it, so its gap is known from then on.
    pub appears: usize,
    /// The steps at which it overlaps the bird.
    pub steps: std::ops::Range<usize>,
    /// Where its gap may be: the heights of the bird's top edge each lets through, with its
    /// chance (the chances sum to 1).
    pub gaps: Vec<((f64, f64), f32)>,
}

/// Most gaps [`UnseenGap::gaps`] is given: each is a sweep of its own.
pub const MAX_UNSEEN_GAPS: usize = 8;

/// The gap tops seen (`tops`, with repeats) as at most [`MAX_UNSEEN_GAPS`] tops with their
/// frequencies: each distinct top where there are few, else the medians of equal-count runs
/// of the sorted tops.
pub fn gap_top_nodes(tops: &[f64]) -> Vec<(f64, f32)> {
    let mut sorted: Vec<f64> = tops.iter().copied().filter(|t| t.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n == 0 {
        return Vec::new();
    }
    let mut distinct: Vec<(f64, usize)> = Vec::new();
    for &t in &sorted {
        match distinct.last_mut() {
            Some((top, count)) if *top == t => *count += 1,
            _ => distinct.push((t, 1)),
        }
    }
    if distinct.len() <= MAX_UNSEEN_GAPS {
        return distinct
            .into_iter()
            .map(|(t, c)| (t, (c as f64 / n as f64) as f32))
            .collect();
    }
    (0..MAX_UNSEEN_GAPS)
        .map(|k| {
            let (a, b) = (k * n / MAX_UNSEEN_GAPS, (k + 1) * n / MAX_UNSEEN_GAPS);
            (sorted[(a + b) / 2], ((b - a) as f64 / n as f64) as f32)
        })
        .collect()
}

/// The chances of one pass, for its first steps.
#[derive(Clone, Debug)]
pub struct SurvivalGrid {
    dynamics: NoisyDynamics,
    /// The flap noise's rule (one node where there is none).
    flap_nodes: Vec<(f64, f32)>,
    y_min: f64,
    dy: f64,
    ny: usize,
    v_min: f64,
    dv: f64,
    nv: usize,
    /// The band of each kept step (`land[t]`), so the first move of a decision is judged
    /// exactly rather than between grid points.
    land: Vec<(f64, f64)>,
    /// `values[t][iv * ny + iy]`: the chance that a bird at step t with height
    /// `y_min + iy·dy` and velocity `v_min + iv·dv` survives to the horizon.
    values: Vec<Vec<f32>>,
}

impl SurvivalGrid {
    /// The pass over `land` (per step t = 0 … h, the heights of the bird's top edge that do
    /// not collide: `land[0]` is now), keeping the values of steps 0 … `kept`.
    pub fn new(land: &[(f64, f64)], dynamics: NoisyDynamics, kept: usize) -> SurvivalGrid {
        let mut grid = SurvivalGrid::sized(land, dynamics, kept);
        grid.pass(land, kept);
        grid
    }

    /// The pass over `land` (which leaves out the pipe `unseen`), taking the chance over
    /// where that pipe's gap will be: a bird at the step it appears is worth the gaps'
    /// weighted values there, each from a sweep with that gap
    /// ([`Options::expect_unseen_gap`](crate::Options::expect_unseen_gap)).
    pub fn expecting(
        land: &[(f64, f64)],
        unseen: &UnseenGap,
        dynamics: NoisyDynamics,
        kept: usize,
    ) -> SurvivalGrid {
        let mut grid = SurvivalGrid::sized(land, dynamics, kept);
        if land.len() > 1 && !unseen.gaps.is_empty() {
            grid.pass_expecting(land, unseen, kept);
        } else {
            grid.pass(land, kept);
        }
        grid
    }

    /// The grid `land`'s heights and `dynamics`' velocities need, with no values yet.
    fn sized(land: &[(f64, f64)], dynamics: NoisyDynamics, kept: usize) -> SurvivalGrid {
        let finite = |x: f64| x.is_finite().then_some(x);
        let lowest_edge = land.iter().filter_map(|b| finite(b.0)).fold(0.0, f64::min);
        let y_min = if dynamics.ceiling_clamp {
            0.0
        } else {
            lowest_edge - Y_PAD
        };
        let y_max = land
            .iter()
            .filter_map(|b| finite(b.1))
            .fold(y_min + DY, f64::max);
        let dy = DY.max((y_max - y_min) / MAX_Y_ROWS);
        let ny = ((y_max - y_min) / dy).ceil() as usize + 2;
        let one_flap = dynamics.flap.min(0.0) - 4.0 * dynamics.flap_sd;
        // Flaps that add stack, so the bird may rise at any speed; a velocity below the grid
        // is judged as its edge row's slower rise, which can stop where the faster one cannot.
        // So the rows reach the fastest rise that gravity stops within the grid's heights:
        // any faster one leaves them, as its edge row does (and no faster than the heights in
        // one frame, which leaves them at once whatever the gravity a client's positions fit).
        let fastest_rise = if dynamics.flap_sets || dynamics.gravity <= 0.0 {
            one_flap
        } else {
            let heights = y_max - y_min;
            one_flap.min(-(2.0 * dynamics.gravity * heights).sqrt().min(heights))
        };
        let v_min = fastest_rise - V_PAD;
        let v_max = dynamics.max_fall.max(v_min) + V_PAD;
        let dv = DV.max((v_max - v_min) / MAX_V_ROWS);
        let nv = ((v_max - v_min) / dv).ceil() as usize + 2;
        let flap_nodes = if dynamics.flap_sd > 0.0 {
            binned_normal(if dynamics.flap_sets {
                FLAP_BIN_SET
            } else {
                FLAP_BIN_ADD
            })
        } else {
            vec![(0.0, 1.0)]
        };
        SurvivalGrid {
            dynamics,
            flap_nodes,
            y_min,
            dy,
            ny,
            v_min,
            dv,
            nv,
            land: land[..land.len().min(kept + 1)].to_vec(),
            values: Vec::new(),
        }
    }

    fn height(&self, iy: usize) -> f64 {
        self.y_min + iy as f64 * self.dy
    }

    /// Every step's values from the horizon back to now; steps up to `kept` are kept.
    fn pass(&mut self, land: &[(f64, f64)], kept: usize) {
        let Some(&last) = land.last() else {
            return;
        };
        let h = land.len() - 1;
        let mut stored = vec![Vec::new(); h.min(kept + 1)];
        self.sweep(land, self.terminal(last), h, 0, &mut |t, cur| {
            if t < stored.len() {
                stored[t] = cur.to_vec();
            }
        });
        self.values = stored;
    }

    /// The pass of [`SurvivalGrid::expecting`]: one sweep per gap of `unseen` back to the step
    /// it appears, their values there weighted by the gaps' chances, then one sweep on to now.
    /// The steps after the pipe do not depend on its gap: one sweep serves every gap there.
    /// Kept steps after the appearance hold the weighted values.
    fn pass_expecting(&mut self, land: &[(f64, f64)], unseen: &UnseenGap, kept: usize) {
        let h = land.len() - 1;
        let appears = unseen.appears.clamp(1, h);
        let mut stored = vec![Vec::new(); h.min(kept + 1)];
        let after = unseen.steps.end.max(appears);
        let shared = (after < h).then(|| {
            self.sweep(land, self.terminal(land[h]), h, after, &mut |t, cur| {
                if t < stored.len() {
                    stored[t] = cur.to_vec();
                }
            })
        });
        let mut at_appearance = vec![0f32; self.ny * self.nv];
        let mut own = land.to_vec();
        for &((lo, hi), w) in &unseen.gaps {
            for t in unseen.steps.clone().filter(|&t| t < land.len()) {
                own[t] = (land[t].0.max(lo), land[t].1.min(hi));
            }
            let (from, next) = match &shared {
                Some(values) => (after, values.clone()),
                None => (h, self.terminal(own[h])),
            };
            let values = self.sweep(&own, next, from, appears, &mut |t, cur| {
                if t < stored.len() {
                    let acc = &mut stored[t];
                    acc.resize(cur.len(), 0.0);
                    acc.iter_mut().zip(cur).for_each(|(a, c)| *a += w * c);
                }
            });
            at_appearance
                .iter_mut()
                .zip(&values)
                .for_each(|(a, v)| *a += w * v);
        }
        self.sweep(land, at_appearance, appears, 0, &mut |t, cur| {
            if t < appears && t < stored.len() {
                stored[t] = cur.to_vec();
            }
        });
        self.values = stored;
    }

    /// Values at step `h` of a horizon that ends there: 1 inside its band, 0 outside.
    fn terminal(&self, (lo, hi): (f64, f64)) -> Vec<f32> {
        let mut values = vec![0f32; self.ny * self.nv];
        for iv in 0..self.nv {
            for iy in 0..self.ny {
                let y = self.height(iy);
                values[iv * self.ny + iy] = f32::from(lo <= y && y <= hi);
            }
        }
        values
    }

    /// Steps the values `next` of step `from` back to step `to` through `land`, handing each
    /// step's values to `keep` (step `to`'s too, where it is before `from`), and returns step
    /// `to`'s.
    fn sweep(
        &self,
        land: &[(f64, f64)],
        next: Vec<f32>,
        from: usize,
        to: usize,
        keep: &mut dyn FnMut(usize, &[f32]),
    ) -> Vec<f32> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been found to run AVX2.
            return unsafe { self.sweep_avx2(land, next, from, to, keep) };
        }
        self.sweep_body(land, next, from, to, keep)
    }

    /// [`SurvivalGrid::sweep`] compiled for AVX2: the rows' arithmetic runs eight cells at a
    /// time instead of four. The operations and their order are the same (no fused
    /// multiply-adds), so the values are too.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn sweep_avx2(
        &self,
        land: &[(f64, f64)],
        next: Vec<f32>,
        from: usize,
        to: usize,
        keep: &mut dyn FnMut(usize, &[f32]),
    ) -> Vec<f32> {
        self.sweep_body(land, next, from, to, keep)
    }

    /// [`SurvivalGrid::sweep`]'s work, inlined into each build of it.
    #[inline(always)]
    fn sweep_body(
        &self,
        land: &[(f64, f64)],
        mut next: Vec<f32>,
        from: usize,
        to: usize,
        keep: &mut dyn FnMut(usize, &[f32]),
    ) -> Vec<f32> {
        let (ny, nv) = (self.ny, self.nv);
        let mut cur = vec![0f32; ny * nv];
        let mut flap_row = vec![0f32; ny];
        let mut row = vec![0f32; ny];
        let mut flap_add = vec![0f32; ny];
        let mut mixed = Vec::with_capacity(ny + 1);
        let d = self.dynamics;
        for t in (to..from).rev() {
            let (lo, hi) = land[t];
            // The rows alive at t: heights inside the band (the rest is a crash: 0).
            let first = ((lo - self.y_min) / self.dy).ceil().max(0.0) as usize;
            let last = if hi.is_finite() {
                (((hi - self.y_min) / self.dy).floor() as isize).min(ny as isize - 1)
            } else {
                ny as isize - 1
            };
            if (first as isize) > last {
                cur.fill(0.0);
            } else {
                let last = last as usize;
                if d.flap_sets {
                    // A set flap leaves the same velocity whatever the bird's: one row.
                    flap_row[first..=last].fill(0.0);
                    for &(z, w) in &self.flap_nodes {
                        let v = d.flap + d.flap_sd * z;
                        self.accumulate(&next, v, w, first, last, &mut flap_row, &mut mixed);
                    }
                }
                for iv in 0..nv {
                    let v = self.v_min + iv as f64 * self.dv;
                    row[first..=last].fill(0.0);
                    for &(z, w) in nodes(d.gravity_sd) {
                        let idle = (v + d.gravity + d.gravity_sd * z).min(d.max_fall);
                        self.accumulate(&next, idle, w, first, last, &mut row, &mut mixed);
                    }
                    let flap = if d.flap_sets {
                        &flap_row
                    } else {
                        flap_add[first..=last].fill(0.0);
                        for &(z, w) in &self.flap_nodes {
                            let v = v + d.flap + d.flap_sd * z;
                            self.accumulate(&next, v, w, first, last, &mut flap_add, &mut mixed);
                        }
                        &flap_add
                    };
                    // Rows outside the band are a crash; the band's are written whole, as
                    // slices, so the loop vectorises (indexed, it ran a cell at a time).
                    let out = &mut cur[iv * ny..(iv + 1) * ny];
                    out[..first].fill(0.0);
                    out[last + 1..].fill(0.0);
                    for ((o, idle), flap) in out[first..=last]
                        .iter_mut()
                        .zip(&row[first..=last])
                        .zip(&flap[first..=last])
                    {
                        *o = idle.max(*flap);
                    }
                }
            }
            keep(t, &cur);
            std::mem::swap(&mut next, &mut cur);
        }
        next
    }

    /// Adds `w` × the value at step t+1 (`next`) of the bird that moves with velocity `v`
    /// from each height of rows `first ..= last` into `out` (`mixed`: room for a row).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn accumulate(
        &self,
        next: &[f32],
        v: f64,
        w: f32,
        first: usize,
        last: usize,
        out: &mut [f32],
        mixed: &mut Vec<f32>,
    ) {
        let ny = self.ny;
        let fv = ((v - self.v_min) / self.dv).clamp(0.0, (self.nv - 1) as f64 - 1e-9);
        let jv = fv as usize;
        let b = (fv - jv as f64) as f32;
        let jv1 = (jv + 1).min(self.nv - 1);
        // Moves beyond the grid's height land on its edge rows whatever their size: bounding
        // the shift keeps the index arithmetic in range for any fitted velocity.
        let reach = 2.0 * ny as f64;
        let shift = (v / self.dy).clamp(-reach, reach);
        let k = shift.floor();
        let a = (shift - k) as f32;
        let k = k as isize;
        let (row0, row1) = (
            &next[jv * ny..(jv + 1) * ny],
            &next[jv1 * ny..(jv1 + 1) * ny],
        );
        let top = ny as isize - 1;
        // Heights above the grid are held at its top row: the ceiling's clamp, or (where the
        // sky is open) the grid's edge; below it, at its bottom row (a crash).
        let at = |i: isize| i.clamp(0, top) as usize;
        let blend = |o: &mut f32, i0: usize, i1: usize| {
            let lower = row0[i0] + a * (row0[i1] - row0[i0]);
            let upper = row1[i0] + a * (row1[i1] - row1[i0]);
            *o += w * (lower + b * (upper - lower));
        };
        // Rows whose two neighbours lie inside the grid, as plain slices (no clamping, so the
        // loop vectorises); the few rows either side clamp.
        let inner_first = (first as isize).max(-k);
        let inner_last = (last as isize).min(top - 1 - k);
        for iy in first as isize..(inner_first.min(last as isize + 1)) {
            blend(&mut out[iy as usize], at(iy + k), at(iy + k + 1));
        }
        if inner_first <= inner_last {
            let (from, to) = (inner_first as usize, inner_last as usize);
            let n = to - from + 1;
            let src = (inner_first + k) as usize;
            // First between the two velocities, then between the two heights.
            mixed.clear();
            mixed.extend(
                row0[src..src + n + 1]
                    .iter()
                    .zip(&row1[src..src + n + 1])
                    .map(|(x0, x1)| x0 + b * (x1 - x0)),
            );
            for ((o, x0), x1) in out[from..=to]
                .iter_mut()
                .zip(&mixed[..n])
                .zip(&mixed[1..n + 1])
            {
                *o += w * (x0 + a * (x1 - x0));
            }
        }
        for iy in (inner_last + 1).max(first as isize)..=last as isize {
            blend(&mut out[iy as usize], at(iy + k), at(iy + k + 1));
        }
    }

    /// The value at step t of a bird at height y with velocity v (bilinear).
    fn value(&self, t: usize, y: f64, v: f64) -> f64 {
        let grid = &self.values[t];
        let fy = ((y - self.y_min) / self.dy).clamp(0.0, (self.ny - 1) as f64 - 1e-9);
        let fv = ((v - self.v_min) / self.dv).clamp(0.0, (self.nv - 1) as f64 - 1e-9);
        let (iy, iv) = (fy as usize, fv as usize);
        let (a, b) = (fy - iy as f64, fv - iv as f64);
        let (iy1, iv1) = ((iy + 1).min(self.ny - 1), (iv + 1).min(self.nv - 1));
        let at = |iv: usize, iy: usize| f64::from(grid[iv * self.ny + iy]);
        let lower = at(iv, iy) + a * (at(iv, iy1) - at(iv, iy));
        let upper = at(iv1, iy) + a * (at(iv1, iy1) - at(iv1, iy));
        lower + b * (upper - lower)
    }

    /// [`SurvivalGrid::value`] for a bird known to be inside step t's band: its height is
    /// held to the band's rows, so it is not blended with the crash beyond the lip (a bird
    /// just inside would otherwise be worth only part of the row it is beside).
    fn value_inside(&self, t: usize, y: f64, v: f64) -> f64 {
        let (lo, hi) = self.land[t];
        let top = (self.ny - 1) as f64;
        let first = ((lo - self.y_min) / self.dy).ceil().clamp(0.0, top);
        let last = if hi.is_finite() {
            ((hi - self.y_min) / self.dy).floor().clamp(0.0, top)
        } else {
            top
        };
        if first > last {
            return self.value(t, y, v);
        }
        let y = y.clamp(self.y_min + first * self.dy, self.y_min + last * self.dy);
        self.value(t, y, v)
    }

    /// What the pass stepped.
    pub fn dynamics(&self) -> &NoisyDynamics {
        &self.dynamics
    }

    /// Steps whose values are kept (decisions at steps 0 … `steps() − 2` can be judged).
    pub fn steps(&self) -> usize {
        self.values.len()
    }

    /// The chance of each first action (idle, flap) for a bird at step `t` of this pass with
    /// height `y` and velocity `v`; `None` past the kept steps.
    pub fn chances(&self, t: usize, y: f64, v: f64) -> Option<[f64; 2]> {
        if t + 1 >= self.values.len() {
            return None;
        }
        // The first move is tested against its band exactly: a bird a hair past a pipe's
        // lip is dead, while the grid's interpolation would give it nearly the chance of the
        // grid point inside.
        let (lo, hi) = self.land[t + 1];
        let expect = |velocity: &dyn Fn(f64) -> f64, rule: &[(f64, f32)]| {
            rule.iter()
                .map(|&(z, w)| {
                    let v = velocity(z);
                    let y = self.moved(y, v);
                    if lo <= y && y <= hi {
                        f64::from(w) * self.value(t + 1, y, v)
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        let idle = expect(
            &|z| self.idle_velocity(v, z),
            nodes(self.dynamics.gravity_sd),
        );
        let flap = expect(&|z| self.flap_velocity(v, z), &self.flap_nodes);
        Some([idle, flap])
    }

    /// The velocity after idling from velocity `v` with gravity's noise drawn at `z` sds.
    fn idle_velocity(&self, v: f64, z: f64) -> f64 {
        self.free_fall_velocity(v, z).min(self.dynamics.max_fall)
    }

    /// [`SurvivalGrid::idle_velocity`] without the fall cap.
    fn free_fall_velocity(&self, v: f64, z: f64) -> f64 {
        let d = self.dynamics;
        v + d.gravity + d.gravity_sd * z
    }

    /// The velocity after flapping from velocity `v` with the flap's noise drawn at `z` sds.
    fn flap_velocity(&self, v: f64, z: f64) -> f64 {
        let d = self.dynamics;
        let gamma = d.flap + d.flap_sd * z;
        if d.flap_sets { gamma } else { v + gamma }
    }

    /// The height a bird at `y` moves to with velocity `v` (held at the top where the
    /// ceiling clamps).
    fn moved(&self, y: f64, v: f64) -> f64 {
        let y = y + v;
        if self.dynamics.ceiling_clamp {
            y.max(0.0)
        } else {
            y
        }
    }

    /// [`SurvivalGrid::chances`] with the first move's noise integrated over exactly the
    /// draws that keep the bird in its band ([`Options::exact_first_move`](crate::Options::exact_first_move)).
    ///
    /// The rules above decide the first move by their nodes: gravity's outermost is 1.73σ
    /// out, so a bird whose next frame passes a lip 2.5σ of that frame's noise away is judged
    /// certain to pass, where it fails with a chance of 0.62% (a traced `fast-narrow` loss
    /// idled on that, 0.9989 against the flap's 0.9988, and the draw came out past the lip);
    /// 1.7σ away it loses a node's sixth, where the truth is 4.5%. Here the band's edges
    /// cut the normal where they lie, and the draws in between are weighed in bins of
    /// [`EXACT_BIN`] sds.
    pub fn exact_chances(&self, t: usize, y: f64, v: f64) -> Option<[f64; 2]> {
        if t + 1 >= self.values.len() {
            return None;
        }
        let d = self.dynamics;
        let mut idle = self.first_move(t, y, d.gravity_sd, &|z| self.idle_velocity(v, z));
        if !d.max_fall_confirmed && self.free_fall_velocity(v, EXACT_REACH) > d.max_fall {
            // The fastest fall seen is no cap: the next frame may fall faster than any seen
            // so far, and the worse of the two is the first move's chance. (Two traced
            // `floaty` losses idled at a pipe's bottom lip that the capped fall just cleared.)
            let free = |z: f64| self.free_fall_velocity(v, z);
            idle = idle.min(self.first_move(t, y, d.gravity_sd, &free));
        }
        Some([
            idle,
            self.first_move(t, y, d.flap_sd, &|z| self.flap_velocity(v, z)),
        ])
    }

    /// The chance of a first move from height `y` at step `t` whose velocity is `velocity(z)`
    /// for a standard normal draw z scaled by `sd` (non-decreasing in z).
    fn first_move(&self, t: usize, y: f64, sd: f64, velocity: &dyn Fn(f64) -> f64) -> f64 {
        let (lo, hi) = self.land[t + 1];
        let height = |z: f64| self.moved(y, velocity(z));
        let worth = |z: f64| self.value_inside(t + 1, height(z), velocity(z));
        if sd <= 0.0 {
            let h = height(0.0);
            return if lo <= h && h <= hi { worth(0.0) } else { 0.0 };
        }
        // The height after the move does not fall as z grows, so the draws that keep the
        // bird in its band are one interval; its ends are found by bisection, and an end
        // the band does not bind is open.
        let (a, b) = (-EXACT_REACH, EXACT_REACH);
        if height(b) < lo || height(a) > hi {
            return 0.0;
        }
        let from = if height(a) >= lo {
            f64::NEG_INFINITY
        } else {
            bisect(a, b, &|z| height(z) >= lo)
        };
        let to = if height(b) <= hi {
            f64::INFINITY
        } else {
            // The first z past the band's top: the draws below it land inside.
            bisect(a, b, &|z| height(z) > hi)
        };
        if from >= to {
            return 0.0;
        }
        let (inner_from, inner_to) = (from.max(a), to.min(b));
        let bins = ((inner_to - inner_from) / EXACT_BIN).ceil().max(1.0) as usize;
        let width = (inner_to - inner_from) / bins as f64;
        let edge = |i: usize| match i {
            0 => from,
            i if i == bins => to,
            i => inner_from + i as f64 * width,
        };
        (0..bins)
            .map(|i| {
                let (lo_z, hi_z) = (edge(i), edge(i + 1));
                let mass = normal_mass(lo_z, hi_z);
                if mass <= 0.0 {
                    return 0.0;
                }
                // The bin's conditional mean, held inside the bin (and so inside the band)
                // against rounding in the far tails.
                let mean = ((density(lo_z) - density(hi_z)) / mass)
                    .clamp(lo_z.max(-EXACT_REACH - 1.0), hi_z.min(EXACT_REACH + 1.0));
                let z = if height(mean) < lo || height(mean) > hi {
                    (lo_z.max(inner_from) + hi_z.min(inner_to)) / 2.0
                } else {
                    mean
                };
                mass * worth(z)
            })
            .sum()
    }
}

/// How far out (sds) [`SurvivalGrid::exact_chances`] looks for the band's edges; the mass
/// beyond is 2·10⁻⁹.
const EXACT_REACH: f64 = 6.0;
/// The width (sds) of [`SurvivalGrid::exact_chances`]' bins between the band's edges.
pub const EXACT_BIN: f64 = 0.25;

/// The standard normal density (0 at ±∞).
fn density(z: f64) -> f64 {
    if z.is_finite() {
        (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
    } else {
        0.0
    }
}

/// P(a < Z < b) for a standard normal, from the nearer tail, so a bin far out keeps its
/// digits.
fn normal_mass(a: f64, b: f64) -> f64 {
    if a >= 0.0 {
        physics::normal_cdf(-a) - physics::normal_cdf(-b)
    } else {
        physics::normal_cdf(b) - physics::normal_cdf(a)
    }
}

/// The point in [a, b] where `past` turns from false (at a) to true (at b), to within
/// 10⁻¹² sds: the first z where it holds, give or take that.
fn bisect(mut a: f64, mut b: f64, past: &dyn Fn(f64) -> bool) -> f64 {
    while b - a > 1e-12 {
        let mid = 0.5 * (a + b);
        if past(mid) { b = mid } else { a = mid }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dynamics(gravity_sd: f64) -> NoisyDynamics {
        NoisyDynamics {
            gravity: 1.0,
            gravity_sd,
            max_fall: 10.0,
            max_fall_confirmed: true,
            flap: -9.0,
            flap_sd: 0.0,
            flap_sets: true,
            ceiling_clamp: false,
        }
    }

    #[test]
    fn in_open_sky_both_actions_survive_and_above_the_ground_only_a_flap_does() {
        let land = vec![(f64::NEG_INFINITY, 300.0); 40];
        let grid = SurvivalGrid::new(&land, dynamics(0.1), 5);
        let [idle, flap] = grid.chances(0, 100.0, 0.0).unwrap();
        assert!(idle > 0.999 && flap > 0.999, "{idle} {flap}");
        // 3 px above the ground at 10 px/frame: idling crashes at once.
        let [idle, flap] = grid.chances(0, 297.0, 10.0).unwrap();
        assert!(idle < 1e-6 && flap > 0.999, "{idle} {flap}");
        assert!(grid.chances(5, 100.0, 0.0).is_none(), "past the kept steps");
        assert!(grid.chances(4, 100.0, 0.0).is_some());
    }

    #[test]
    fn the_exact_first_move_sees_the_tail_past_a_lip_that_the_nodes_miss() {
        // A bird at rest at 100 idles into 101 ± 0.1 (gravity 1, sd 0.1); the next frame's
        // band ends `k` sds below that, and the sky is open after it.
        let next_frame = |lo: f64, hi: f64| {
            let mut land = vec![(f64::NEG_INFINITY, 300.0); 40];
            land[1] = (lo, hi);
            land
        };
        let phi = physics::normal_cdf;
        for k in [2.5, 1.7, -0.5] {
            let grid = SurvivalGrid::new(&next_frame(0.0, 101.0 + 0.1 * k), dynamics(0.1), 5);
            let by_nodes = grid.chances(0, 100.0, 0.0).unwrap()[0];
            let exact = grid.exact_chances(0, 100.0, 0.0).unwrap()[0];
            // The nodes' verdict is off by a node's mass, give or take the grid's blend of
            // the crash beyond the lip: 0.94, 0.83 and 0.06 here.
            assert!((by_nodes - phi(k)).abs() > 0.03, "{k}σ: {by_nodes}");
            assert!(
                (exact - phi(k)).abs() < 1e-4,
                "{k}σ: {exact} against {}",
                phi(k)
            );
        }
        // A flap that sets −9 ± 0.3 from 100 and must stay at or below 91 − 2.5σ: Φ(−2.5)
        // of it does, and the band cut on both sides keeps what lies between.
        let flapping = NoisyDynamics {
            flap_sd: 0.3,
            ..dynamics(0.1)
        };
        let grid = SurvivalGrid::new(&next_frame(91.75, 300.0), flapping, 5);
        let flap = grid.exact_chances(0, 100.0, 0.0).unwrap()[1];
        assert!((flap - phi(-2.5)).abs() < 1e-4, "{flap}");
        let grid = SurvivalGrid::new(&next_frame(90.7, 91.3), flapping, 5);
        let flap = grid.exact_chances(0, 100.0, 0.0).unwrap()[1];
        assert!((flap - (phi(1.0) - phi(-1.0))).abs() < 1e-4, "{flap}");
        // Without noise, landing on a grid row, the two agree, and a move past the band is
        // a crash either way.
        let grid = SurvivalGrid::new(&next_frame(0.0, 101.0), dynamics(0.0), 5);
        assert_eq!(
            grid.exact_chances(0, 100.0, 0.0),
            grid.chances(0, 100.0, 0.0)
        );
        assert_eq!(grid.exact_chances(0, 100.001, 0.0).unwrap()[0], 0.0);
        assert!(
            grid.exact_chances(5, 100.0, 0.0).is_none(),
            "past the kept steps"
        );
    }

    #[test]
    fn a_fall_cap_not_yet_confirmed_does_not_hold_the_first_move() {
        // Falling at 10 px/frame, the fastest seen, 10.5 px above a lip: held at 10 the bird
        // clears it, accelerating to 11 it does not. A confirmed cap holds; the fastest fall
        // seen so far does not, and idling is then judged by the faster fall.
        let mut land = vec![(f64::NEG_INFINITY, 300.0); 40];
        land[1] = (f64::NEG_INFINITY, 110.5);
        let chances = |confirmed: bool, sd: f64| {
            let d = NoisyDynamics {
                max_fall_confirmed: confirmed,
                ..dynamics(sd)
            };
            SurvivalGrid::new(&land, d, 5)
                .exact_chances(0, 100.0, 10.0)
                .unwrap()
        };
        for sd in [0.0, 0.1] {
            let [idle, flap] = chances(true, sd);
            assert!(idle > 0.999 && flap > 0.999, "{idle} {flap}");
            let [idle, flap] = chances(false, sd);
            // 11 ± 0.1 past a lip 10.5 below: 5σ short of it.
            assert!(idle < 1e-6 && flap > 0.999, "{idle} {flap}");
        }
        // Well below the seen fastest, the two agree.
        let d = |confirmed| NoisyDynamics {
            max_fall_confirmed: confirmed,
            ..dynamics(0.1)
        };
        let slow = |confirmed| {
            SurvivalGrid::new(&land, d(confirmed), 5)
                .exact_chances(0, 100.0, 5.0)
                .unwrap()
        };
        assert_eq!(slow(true), slow(false));
    }

    #[test]
    fn a_first_move_a_hair_past_a_lip_is_a_crash() {
        // At the terminal speed of 10 px/frame, 10 px above the band's lowest height: idling
        // lands on the edge and lives; a thousandth of a px lower it lands past it and dies,
        // although the grid point it lands beside is alive.
        let land = vec![(f64::NEG_INFINITY, 300.0); 40];
        let grid = SurvivalGrid::new(&land, dynamics(0.1), 5);
        let on_edge = grid.chances(0, 290.0, 10.0).unwrap()[0];
        let past = grid.chances(0, 290.001, 10.0).unwrap()[0];
        assert!(on_edge > 0.99, "{on_edge}");
        assert_eq!(past, 0.0);
    }

    #[test]
    fn an_idle_course_through_a_window_survives_with_the_gaussian_chance() {
        // A bird at rest idles for 20 frames (a flap of −40 would rise into the band's top,
        // 30 px above the mean course, which gravity's noise reaches with a chance of 1e-8)
        // and must then be at most 1 sd of that noise below its mean course: Φ(1) = 0.841.
        let steps = 20;
        let sd = 0.1;
        let mean = |t: usize| 100.0 + (t * (t + 1)) as f64 / 2.0;
        let spread = sd * ((steps * (steps + 1) * (2 * steps + 1)) as f64 / 6.0).sqrt();
        let land: Vec<(f64, f64)> = (0..=steps)
            .map(|t| {
                let hi = if t == steps {
                    mean(t) + spread
                } else {
                    f64::INFINITY
                };
                (mean(t) - 30.0, hi)
            })
            .collect();
        // No terminal speed in reach: the mean course above holds.
        let free = |sd| NoisyDynamics {
            max_fall: 30.0,
            flap: -40.0,
            ..dynamics(sd)
        };
        let grid = SurvivalGrid::new(&land, free(sd), 1);
        let [idle, flap] = grid.chances(0, 100.0, 0.0).unwrap();
        assert!(flap < 1e-6, "{flap}");
        assert!((idle - 0.841).abs() < 0.03, "{idle}");
        // The narrower the window, the smaller the chance; no noise, no doubt.
        let exact = SurvivalGrid::new(&land, free(0.0), 1);
        assert!(exact.chances(0, 100.0, 0.0).unwrap()[0] > 0.999);
        let noisier = SurvivalGrid::new(&land, free(2.0 * sd), 1);
        let wide = noisier.chances(0, 100.0, 0.0).unwrap()[0];
        assert!((wide - 0.691).abs() < 0.03, "Φ(½): {wide}");
    }

    #[test]
    fn the_flap_rule_is_a_normal_cut_into_bins_with_exact_tails() {
        for width in [FLAP_BIN_SET, FLAP_BIN_ADD] {
            let rule = binned_normal(width);
            let total: f64 = rule.iter().map(|&(_, w)| f64::from(w)).sum();
            let mean: f64 = rule.iter().map(|&(z, w)| z * f64::from(w)).sum();
            let var: f64 = rule.iter().map(|&(z, w)| z * z * f64::from(w)).sum();
            assert!(
                (total - 1.0).abs() < 1e-6 && mean.abs() < 1e-6,
                "{total} {mean}"
            );
            // Each node at its bin's mean: a little less spread than the normal.
            assert!((0.9..=1.0).contains(&var), "{var}");
            let beyond = |t: f64| -> f64 {
                rule.iter()
                    .filter(|&&(z, _)| z > t)
                    .map(|&(_, w)| f64::from(w))
                    .sum()
            };
            // The tails at the bins' outer edges: P(Z > 2.5) = 0.0062 and P(Z > 3.5) =
            // 0.00023 for bins 1σ wide, P(Z > 2.75) = 0.0030 and P(Z > 3.75) = 0.00009 for
            // bins ½σ wide.
            let (near, far) = if width == FLAP_BIN_ADD {
                ([2.5, 0.00621], [3.5, 0.000233])
            } else {
                ([2.75, 0.00298], [3.75, 0.0000884])
            };
            assert!(
                (beyond(near[0]) - near[1]).abs() < 1e-4,
                "{}",
                beyond(near[0])
            );
            assert!((beyond(far[0]) - far[1]).abs() < 1e-5, "{}", beyond(far[0]));
        }
        assert_eq!(binned_normal(FLAP_BIN_SET).len(), 17);
        assert_eq!(binned_normal(FLAP_BIN_ADD).len(), 9);
    }

    #[test]
    fn a_flap_whose_apex_a_strong_draw_lifts_into_a_pipe_has_that_draws_tail() {
        // Gravity 1 without noise; a set flap of −9 ± 0.2 from rest rises 45 + 10δ px for a
        // flap 9 + δ strong (0 ≤ δ < 1). A pipe edge 45 + 10·(2.6·0.2) px above the bird is
        // hit by draws beyond 2.6σ: the chance is Φ(2.6) = 0.9953. Three Gauss–Hermite nodes
        // (none beyond 1.73σ) would call it certain.
        let sd = 0.2;
        let line = |z: f64| 200.0 - (45.0 + 10.0 * sd * z);
        let flap_only = NoisyDynamics {
            flap_sd: sd,
            ..dynamics(0.0)
        };
        let chance = |z: f64| {
            let land = vec![(line(z), 380.0); 30];
            SurvivalGrid::new(&land, flap_only, 1)
                .chances(0, 200.0, 0.0)
                .unwrap()[1]
        };
        let near = chance(2.6);
        assert!((near - 0.9953).abs() < 0.003, "{near}");
        assert!(chance(5.0) > 0.9999);
        // Nearer edges, within the bins' coarseness: Φ(2) = 0.977, Φ(1) = 0.841.
        assert!((chance(2.0) - 0.977).abs() < 0.01, "{}", chance(2.0));
        assert!((chance(1.0) - 0.841).abs() < 0.02, "{}", chance(1.0));
    }

    #[test]
    fn a_screen_of_any_size_gets_a_grid_of_bounded_size() {
        // A million px of sky and a flap of −10⁴ px/frame: coarser steps, not a huge grid.
        let land = vec![(-1e6, 1e6); 5];
        let huge = NoisyDynamics {
            flap: -1e4,
            ..dynamics(0.1)
        };
        let grid = SurvivalGrid::new(&land, huge, 2);
        // A velocity far beyond any grid moves the bird off its edge, not the arithmetic.
        let wild = SurvivalGrid::new(
            &land,
            NoisyDynamics {
                flap: -1e300,
                ..dynamics(0.1)
            },
            2,
        );
        assert!(wild.chances(0, 0.0, 1e300).is_some());
        assert!(grid.ny <= MAX_Y_ROWS as usize + 3, "{}", grid.ny);
        assert!(grid.nv <= MAX_V_ROWS as usize + 3, "{}", grid.nv);
        let [idle, flap] = grid.chances(0, 0.0, 0.0).unwrap();
        assert!(idle > 0.99 && flap > 0.99, "{idle} {flap}");
    }

    #[test]
    fn a_ceiling_that_clamps_holds_the_bird_at_the_top() {
        // A flap at the top: clamped at 0 the bird lives; with an open sky it rises into a
        // band that ends 5 px above the screen's top.
        let land = vec![(-5.0, 300.0); 30];
        let clamped = SurvivalGrid::new(
            &land,
            NoisyDynamics {
                ceiling_clamp: true,
                ..dynamics(0.1)
            },
            2,
        );
        let open = SurvivalGrid::new(&land, dynamics(0.1), 2);
        assert!(clamped.chances(0, 2.0, 0.0).unwrap()[1] > 0.999);
        assert!(open.chances(0, 2.0, 0.0).unwrap()[1] < 1e-6);
    }

    #[test]
    fn the_sweep_this_cpu_runs_gives_the_portable_builds_values_to_the_bit() {
        // A pipe's gap between open sky, noisy gravity and a noisy flap of each kind: the
        // AVX2 build (where the CPU has it) must compute what every other machine does.
        let mut land = vec![(f64::NEG_INFINITY, 300.0); 40];
        for band in &mut land[18..25] {
            *band = (100.0, 190.0);
        }
        for flap_sets in [true, false] {
            let noisy = NoisyDynamics {
                flap_sd: 0.3,
                flap_sets,
                ..dynamics(0.1)
            };
            let grid = SurvivalGrid::sized(&land, noisy, 39);
            let (mut dispatched, mut portable) = (Vec::new(), Vec::new());
            let last = grid.terminal(land[39]);
            let a = grid.sweep(&land, last.clone(), 39, 0, &mut |_, v| {
                dispatched.push(v.to_vec())
            });
            let b = grid.sweep_body(&land, last, 39, 0, &mut |_, v| portable.push(v.to_vec()));
            assert_eq!(dispatched.len(), 39);
            let bits =
                |v: &[Vec<f32>]| -> Vec<u32> { v.iter().flatten().map(|x| x.to_bits()).collect() };
            assert_eq!(bits(&dispatched), bits(&portable), "flap_sets {flap_sets}");
            assert_eq!(bits(&[a]), bits(&[b]));
            // Not a grid of zeros or ones: the noise leaves chances in between.
            assert!(dispatched.iter().flatten().any(|&x| x > 0.01 && x < 0.99));
        }
    }

    #[test]
    fn gaps_seen_become_nodes_weighted_by_how_often_they_were_seen() {
        let few = gap_top_nodes(&[110.0, 100.0, 110.0, f64::NAN, 130.0]);
        assert_eq!(few, vec![(100.0, 0.25), (110.0, 0.5), (130.0, 0.25)]);
        assert!(gap_top_nodes(&[]).is_empty());
        // Many distinct tops: the medians of equal runs, each an eighth.
        let tops: Vec<f64> = (0..80).map(f64::from).collect();
        let many = gap_top_nodes(&tops);
        assert_eq!(many.len(), MAX_UNSEEN_GAPS);
        assert!(many.iter().all(|&(_, w)| (w - 0.125).abs() < 1e-6));
        assert_eq!(many[0].0, 5.0);
        assert_eq!(many[7].0, 75.0);
    }

    /// Open sky over a ground at 300, and a pipe at steps 18..25 whose gap is not known.
    fn unseen_pipe(gaps: Vec<((f64, f64), f32)>) -> (Vec<(f64, f64)>, UnseenGap) {
        let land = vec![(f64::NEG_INFINITY, 300.0); 40];
        let unseen = UnseenGap {
            appears: 15,
            steps: 18..25,
            gaps,
        };
        (land, unseen)
    }

    #[test]
    fn with_one_possible_gap_the_expectation_is_the_plain_pass_through_it() {
        let (land, unseen) = unseen_pipe(vec![((100.0, 150.0), 1.0)]);
        let mut folded = land.clone();
        for t in unseen.steps.clone() {
            folded[t] = (100.0, 150.0);
        }
        let plain = SurvivalGrid::new(&folded, dynamics(0.1), 20);
        let expected = SurvivalGrid::expecting(&land, &unseen, dynamics(0.1), 20);
        assert_eq!(plain.values, expected.values);
    }

    #[test]
    fn a_height_between_two_far_gaps_is_worth_one_of_them_not_both() {
        // The gap is at the top or at the bottom, equally likely, and is seen 3 frames before
        // the pipe: too late to cross the 80 px between them. The span of the two calls the
        // middle safe; a bird waiting at one gap meets it half the time.
        let gaps = vec![((0.0, 80.0), 0.5), ((160.0, 240.0), 0.5)];
        let (land, unseen) = unseen_pipe(gaps);
        let mut spanned = land.clone();
        for t in unseen.steps.clone() {
            spanned[t] = (0.0, 240.0);
        }
        let span = SurvivalGrid::new(&spanned, dynamics(0.1), 5);
        let expected = SurvivalGrid::expecting(&land, &unseen, dynamics(0.1), 5);
        let best = |g: &SurvivalGrid| {
            let [idle, flap] = g.chances(0, 120.0, 0.0).unwrap();
            idle.max(flap)
        };
        assert!(best(&span) > 0.99, "{}", best(&span));
        let half = best(&expected);
        assert!((half - 0.5).abs() < 0.05, "{half}");
        // Seen early enough, either gap is reached: the expectation is the span's again.
        let early = UnseenGap {
            appears: 1,
            ..unseen
        };
        let seen_early = SurvivalGrid::expecting(&land, &early, dynamics(0.1), 5);
        assert!(best(&seen_early) > 0.99, "{}", best(&seen_early));
    }
}
