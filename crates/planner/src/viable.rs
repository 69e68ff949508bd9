//! Where a bird can still be: a backward pass over one decision's bands that gives, per future
//! step and velocity, the heights from which some course at the model's mean impulses
//! survives to the end of the horizon.
//!
//! The pilot's rule of thumb looks one gap ahead. Where a low gap follows high ones closely,
//! the bird must leave the high gap early, from near its top, and fall; the rule hovers near
//! the high gap's bottom and flaps there last, too late to come down in time, and from then on
//! no course survives. The backward pass sees the whole horizon: [`Viability::shield`]
//! overrides the rule where its action leads where no course survives and the other action
//! does not.
//!
//! With a flap that sets the velocity, every velocity a course can have after its first flap
//! is the flap's plus whole frames of gravity, up to the fastest fall: a short exact list, so
//! the pass is exact for those velocities. The heights of one step and velocity are kept as up
//! to [`MAX_PIECES`] intervals (two ways through — stay high and dive, or stay low — give two);
//! past that the shortest are dropped, so the pass may miss a course but never invents one.
//! A velocity off the list (before the first flap, or with noisy impulses) is not judged.
//! Under noise the pass keeps the planner's clearance margins (the velocity tells the frames
//! since the last flap, and so the margin above), so it only steers toward courses with room
//! for the noise.

/// Most disjoint intervals of heights kept per step and velocity.
const MAX_PIECES: usize = 4;

/// Most (step, velocity) cells one pass may fill: beyond, the pilot plays its rule alone.
const MAX_CELLS: usize = 32_768;

/// One interval of heights (the bird's top edge, px).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

/// Up to [`MAX_PIECES`] disjoint intervals, in increasing order.
#[derive(Clone, Copy, Debug)]
struct Spans {
    len: usize,
    pieces: [Span; MAX_PIECES],
}

impl Spans {
    const NONE: Spans = Spans {
        len: 0,
        pieces: [Span { lo: 0.0, hi: 0.0 }; MAX_PIECES],
    };

    fn pieces(&self) -> &[Span] {
        &self.pieces[..self.len]
    }

    fn contains(&self, y: f64) -> bool {
        self.pieces().iter().any(|s| s.lo <= y && y <= s.hi)
    }

    /// `a` moved by `da` together with `b` moved by `db`, cut to `band`.
    fn union_within(a: &Spans, da: f64, b: &Spans, db: f64, band: Span) -> Spans {
        let mut all = [Span { lo: 0.0, hi: 0.0 }; 2 * MAX_PIECES];
        let mut n = 0;
        for (spans, d) in [(a, da), (b, db)] {
            for s in spans.pieces() {
                let cut = Span {
                    lo: (s.lo + d).max(band.lo),
                    hi: (s.hi + d).min(band.hi),
                };
                if cut.lo <= cut.hi {
                    all[n] = cut;
                    n += 1;
                }
            }
        }
        let all = &mut all[..n];
        all.sort_unstable_by(|x, y| x.lo.total_cmp(&y.lo));
        // Merge in place: `all[..m]` holds the merged pieces.
        let mut m = 0;
        for i in 0..n {
            if m > 0 && all[i].lo <= all[m - 1].hi {
                all[m - 1].hi = all[m - 1].hi.max(all[i].hi);
            } else {
                all[m] = all[i];
                m += 1;
            }
        }
        while m > MAX_PIECES {
            let shortest = (0..m)
                .min_by(|&i, &j| (all[i].hi - all[i].lo).total_cmp(&(all[j].hi - all[j].lo)))
                .unwrap_or(0);
            all.copy_within(shortest + 1..m, shortest);
            m -= 1;
        }
        let mut out = Spans::NONE;
        out.len = m;
        out.pieces[..m].copy_from_slice(&all[..m]);
        out
    }
}

/// The bird's dynamics at the model's mean impulses, as the backward pass steps them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MeanDynamics {
    /// Velocity change per idle frame.
    pub gravity: f64,
    /// Fastest fall.
    pub max_fall: f64,
    /// The flap's impulse.
    pub flap: f64,
    /// The flap sets the velocity (else it adds to it: not handled by the pass).
    pub flap_sets: bool,
}

/// Velocity k of a pass with `nodes` of them: the flap's plus k frames of gravity, the last
/// the fastest fall.
fn node_velocity(d: MeanDynamics, nodes: usize, k: usize) -> f64 {
    if k + 1 == nodes {
        d.max_fall
    } else {
        d.flap + k as f64 * d.gravity
    }
}

/// The heights a bird may land on at each future step, by velocity.
#[derive(Clone, Debug)]
pub(crate) struct Viability {
    d: MeanDynamics,
    inv_gravity: f64,
    /// Velocities: `flap + k·gravity` for k < nodes − 1, then `max_fall`.
    nodes: usize,
    /// `rows[t * nodes + k]`: the heights at which a bird that has just moved with velocity
    /// k in step t is inside step t's band and can survive every later step.
    rows: Vec<Spans>,
}

impl Viability {
    /// The pass over `bands[1..]` (per step: the heights that do not crash, lo ≤ y ≤ hi),
    /// keeping `above[s]` px from the upper edge s frames after the last flap (the last entry
    /// for any later frame; none if empty) and `below` px from the lower one; None where the
    /// dynamics are not a set flap and a fall of a few dozen velocities, or the pass would be
    /// too large.
    pub(crate) fn new(
        bands: &[(f64, f64)],
        d: MeanDynamics,
        above: &[f64],
        below: f64,
    ) -> Option<Viability> {
        let finite = [d.gravity, d.max_fall, d.flap]
            .iter()
            .all(|x| x.is_finite());
        if !(finite && d.flap_sets && d.gravity > 1e-3 && d.flap < d.max_fall) || bands.len() < 2 {
            return None;
        }
        let below_max = ((d.max_fall - d.flap) / d.gravity - 1e-9).ceil() as usize;
        let nodes = below_max + 1;
        if nodes.saturating_mul(bands.len()) > MAX_CELLS {
            return None;
        }
        let last = nodes - 1;
        let mut via = Viability {
            d,
            inv_gravity: 1.0 / d.gravity,
            nodes,
            rows: vec![Spans::NONE; bands.len() * nodes],
        };
        // Velocity k is k + 1 frames after a flap (the fastest fall: at least that many).
        let band = |t: usize, k: usize| Span {
            lo: bands[t].0
                + above
                    .get((k + 1).min(above.len().saturating_sub(1)))
                    .unwrap_or(&0.0),
            hi: bands[t].1 - below,
        };
        let end = bands.len() - 1;
        let everywhere = {
            let mut s = Spans::NONE;
            s.len = 1;
            s.pieces[0] = Span {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
            };
            s
        };
        for k in 0..nodes {
            via.rows[end * nodes + k] =
                Spans::union_within(&everywhere, 0.0, &Spans::NONE, 0.0, band(end, k));
        }
        let velocity = |k| node_velocity(d, nodes, k);
        for t in (1..end).rev() {
            let (now, later) = via.rows.split_at_mut((t + 1) * nodes);
            let now = &mut now[t * nodes..];
            let later = &later[..nodes];
            for (k, cell) in now.iter_mut().enumerate() {
                // From here, step t + 1 idles (to velocity k + 1, or the fastest fall) or flaps (0).
                let idle = (k + 1).min(last);
                let v_idle = velocity(idle);
                *cell = Spans::union_within(&later[idle], -v_idle, &later[0], -d.flap, band(t, k));
            }
        }
        Some(via)
    }

    fn velocity(&self, k: usize) -> f64 {
        node_velocity(self.d, self.nodes, k)
    }

    /// The listed velocity `v` is, if it is one.
    fn node(&self, v: f64) -> Option<usize> {
        let tolerance = 1e-6 * v.abs().max(1.0);
        if (v - self.d.max_fall).abs() <= tolerance {
            return Some(self.nodes - 1);
        }
        // Nearest k by a truncating cast (`round` is a library call in the rollout's loop).
        let k = (v - self.d.flap) * self.inv_gravity + 0.5;
        if !(k >= 0.0 && k < (self.nodes - 1) as f64) {
            return None;
        }
        let k = k as usize;
        ((self.velocity(k) - v).abs() <= tolerance).then_some(k)
    }

    /// Whether a bird at `y` (top edge) with velocity `v` before step `t` lands, taking
    /// `action` (1 = flap), where some course survives; None where the pass cannot tell (a
    /// velocity off its list, a step past its horizon).
    #[cfg(test)]
    pub(crate) fn survivable(&self, y: f64, v: f64, t: usize, action: usize) -> Option<bool> {
        let next = if action == 0 {
            (v + self.d.gravity).min(self.d.max_fall)
        } else {
            self.d.flap
        };
        let k = self.node(next)?;
        let cell = self.rows.get(t * self.nodes + k)?;
        Some(cell.contains(y + next))
    }

    /// Whether a flap in step `t` from `y` (the bird's top edge before the step) lands where
    /// some course survives; None past the pass's horizon.
    #[inline(always)]
    pub(crate) fn flap_survives(&self, t: usize, y: f64) -> Option<bool> {
        // Velocity 0 is the flap's own.
        let cell = self.rows.get(t * self.nodes)?;
        Some(cell.contains(y + self.d.flap))
    }

    /// `rule`'s action, unless the pass says it leads where no course survives and the other
    /// one leads where some course does: before step `t`, with velocity `v`, idling lands the
    /// bird at `y_idle` and flapping at `y_flap`.
    #[inline(always)]
    pub(crate) fn steer(&self, rule: usize, t: usize, v: f64, y_idle: f64, y_flap: f64) -> usize {
        let lands = |next: f64, y: f64| {
            let cell = self.rows.get(t * self.nodes + self.node(next)?)?;
            Some(cell.contains(y))
        };
        let idle = ((v + self.d.gravity).min(self.d.max_fall), y_idle);
        let flap = (self.d.flap, y_flap);
        let (ours, theirs) = if rule == 0 {
            (idle, flap)
        } else {
            (flap, idle)
        };
        if lands(ours.0, ours.1) == Some(false) && lands(theirs.0, theirs.1) == Some(true) {
            1 - rule
        } else {
            rule
        }
    }

    /// [`Viability::steer`] for a bird at `y` with velocity `v` (tests).
    #[cfg(test)]
    pub(crate) fn shield(&self, rule: usize, y: f64, v: f64, t: usize) -> usize {
        let d = self.d;
        let idle = (v + d.gravity).min(d.max_fall);
        self.steer(rule, t, v, y + idle, y + d.flap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dqn() -> MeanDynamics {
        MeanDynamics {
            gravity: 1.0,
            max_fall: 10.0,
            flap: -9.0,
            flap_sets: true,
        }
    }

    fn idle(d: MeanDynamics, v: f64) -> f64 {
        (v + d.gravity).min(d.max_fall)
    }

    /// Exhaustive search: does some sequence of actions survive `bands[t..]` from (y, v)?
    fn brute(bands: &[(f64, f64)], d: MeanDynamics, y: f64, v: f64, t: usize) -> bool {
        if t >= bands.len() {
            return true;
        }
        [idle(d, v), d.flap].iter().any(|&next| {
            let y2 = y + next;
            bands[t].0 <= y2 && y2 <= bands[t].1 && brute(bands, d, y2, next, t + 1)
        })
    }

    /// Whether the pass finds a course from (y, v) before step t (None: it cannot tell).
    fn alive(via: &Viability, y: f64, v: f64, t: usize) -> Option<bool> {
        Some(via.survivable(y, v, t, 0)? || via.survivable(y, v, t, 1)?)
    }

    /// Bands of pipes 52 px wide meeting a bird 34 px wide at x = 57 (its top edge kept in
    /// [top, top + 76]) as they move 4 px a frame from `pipes` (x, gap top), over the ground.
    fn pipes_ahead(pipes: &[(f64, f64)], steps: usize) -> Vec<(f64, f64)> {
        (0..=steps)
            .map(|t| {
                let mut band: (f64, f64) = (f64::NEG_INFINITY, 379.48);
                for &(x, top) in pipes {
                    let px = x - 4.0 * t as f64;
                    if 57.0 < px + 52.0 && 91.0 > px {
                        band = (band.0.max(top), band.1.min(top + 76.0));
                    }
                }
                band
            })
            .collect()
    }

    #[test]
    fn it_agrees_with_an_exhaustive_search() {
        // A high gap, then a low one 14 frames after it, over a horizon short enough to search
        // every course (pruned where they crash).
        let bands = pipes_ahead(&[(70.0, 100.0), (214.0, 170.0)], 46);
        let d = dqn();
        let via = Viability::new(&bands, d, &[], 0.0).expect("a set flap");
        let (mut alive_count, mut dead) = (0, 0);
        for y in (40..260).step_by(3) {
            for v in [-9.0, -6.0, -2.0, 0.0, 3.0, 7.0, 10.0] {
                let (y, t) = (y as f64, 1);
                let exact = brute(&bands, d, y, v, t);
                assert_eq!(alive(&via, y, v, t), Some(exact), "from ({y}, {v})");
                if exact {
                    alive_count += 1;
                } else {
                    dead += 1;
                }
            }
        }
        assert!(alive_count > 20 && dead > 20, "{alive_count} {dead}");
        // Off the list of velocities, or past the horizon, the pass does not judge.
        assert_eq!(via.survivable(150.0, 0.5, 1, 0), None);
        assert_eq!(via.survivable(150.0, 0.0, 47, 0), None);
    }

    #[test]
    fn it_finds_the_early_dive_a_one_gap_rule_misses() {
        // A game's state (bird top edge 113, rising at 2 px a frame) 49 frames before a low
        // gap: the only courses idle 12 frames, flap twice near the high gap's bottom to climb
        // to its top, then fall about 30 frames.
        let bands = pipes_ahead(&[(142.0, 100.0), (286.0, 170.0)], 60);
        let via = Viability::new(&bands, dqn(), &[], 0.0).expect("a set flap");
        assert!(brute(&bands, dqn(), 113.0, -2.0, 1));
        assert_eq!(alive(&via, 113.0, -2.0, 1), Some(true));
        // Twelve idle frames take the bird to 167 at 10 px a frame; flapping there survives,
        // one more idle frame (177, below the high gap) does not.
        assert_eq!(via.survivable(167.0, 10.0, 13, 0), Some(false));
        assert_eq!(via.survivable(167.0, 10.0, 13, 1), Some(true));
        assert_eq!(via.shield(0, 167.0, 10.0, 13), 1);
        // Those courses pass within 20 px of a pipe's upper edge: a pass that must keep 20 px
        // there (as a margin for flap noise would ask) finds none, and does not steer.
        let roomy = Viability::new(&bands, dqn(), &[20.0], 0.0).expect("a set flap");
        assert_eq!(alive(&roomy, 113.0, -2.0, 1), Some(false));
        assert_eq!(roomy.shield(0, 167.0, 10.0, 13), 0);
        // In one wide gap it still finds room to spare.
        let wide = pipes_ahead(&[(142.0, 60.0)], 60);
        let roomy = Viability::new(&wide, dqn(), &[20.0], 0.0).expect("a set flap");
        assert_eq!(alive(&roomy, 100.0, 0.0, 1), Some(true));
    }

    #[test]
    fn the_shield_only_overrides_toward_survival() {
        let bands = pipes_ahead(&[(250.0, 100.0)], 45);
        let via = Viability::new(&bands, dqn(), &[], 0.0).expect("a set flap");
        // Falling fast just above the ground: idling hits it, a flap saves the bird.
        assert_eq!(via.survivable(372.0, 10.0, 1, 0), Some(false));
        assert_eq!(via.shield(0, 372.0, 10.0, 1), 1);
        assert_eq!(via.shield(1, 372.0, 10.0, 1), 1);
        // Where both survive, the rule's choice stands.
        assert_eq!(alive(&via, 150.0, 0.0, 1), Some(true));
        assert_eq!(via.survivable(150.0, 0.0, 1, 1), Some(true));
        assert_eq!(via.shield(0, 150.0, 0.0, 1), 0);
        assert_eq!(via.shield(1, 150.0, 0.0, 1), 1);
        // Where neither does (too low to climb into the gap in time), neither does the rule.
        assert_eq!(alive(&via, 370.0, 10.0, 30), Some(false));
        assert_eq!(via.shield(0, 370.0, 10.0, 30), 0);
    }

    #[test]
    fn only_a_set_flap_and_a_bounded_pass() {
        let bands = pipes_ahead(&[(250.0, 100.0)], 45);
        let add = MeanDynamics {
            flap_sets: false,
            ..dqn()
        };
        assert!(Viability::new(&bands, add, &[], 0.0).is_none());
        let feather = MeanDynamics {
            gravity: 0.001,
            ..dqn()
        };
        assert!(Viability::new(&bands, feather, &[], 0.0).is_none());
        let nan = MeanDynamics {
            flap: f64::NAN,
            ..dqn()
        };
        assert!(Viability::new(&bands, nan, &[], 0.0).is_none());
        // Gravity off the flap's grid: the fastest fall is its own velocity.
        let odd = MeanDynamics {
            gravity: 0.7,
            max_fall: 9.5,
            ..dqn()
        };
        let via = Viability::new(&bands, odd, &[], 0.0).expect("a set flap");
        assert_eq!(via.node(9.5), Some(via.nodes - 1));
        assert_eq!(via.node(-9.0 + 0.7 * 26.0), Some(26));
        assert_eq!(via.node(9.3), None);
    }
}
