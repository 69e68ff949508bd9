//! The observer: fits the [`FittedModel`] online from observations and the bot's actions.

use crate::model::{ActionEffect, Ceiling, EffectKind, Estimate, FittedModel, default_model};
use crate::{
    HISTORY, MAX_PATH, MIN_FLAPS, MIN_IDLE, MIN_PATH_SAMPLES, PATH_BRIDGE, RISE_AGREEMENT,
    SET_AGREEMENT,
};
use flappy::Observation;
use std::collections::VecDeque;

/// One observed frame-to-frame move of the bird.
#[derive(Clone, Copy, Debug)]
struct Transition {
    /// Displacement in the previous frame (the velocity entering this one).
    u_prev: f64,
    /// Action taken this frame.
    action: usize,
    /// Displacement this frame.
    u: f64,
    /// Frames since the last flap (0: this frame flapped; `usize::MAX`: none this game).
    offset: usize,
}

/// Watches the game frame by frame and fits the [`FittedModel`].
#[derive(Clone, Debug)]
pub struct Observer {
    last: Option<Observation>,
    /// Displacement of the last clean move (None if unknown or disturbed by a boundary).
    last_u: Option<f64>,
    /// Best estimate of the bird's current velocity.
    velocity: f64,
    transitions: VecDeque<Transition>,
    /// The fastest fall among the moves `transitions` has let go (past the flap's path as
    /// fitted then): a window that forgot a fast fall would cap the imagined fall below what
    /// the bird was seen to do.
    fastest_fall_forgotten: f64,
    /// Flap moves whose entering velocity was unknown (a game's first move, or the first after
    /// a boundary): evidence for "the flap sets" only, the latest [`HISTORY`]. A bot that
    /// flaps on its first frame learns its flap a flap sooner.
    set_only_flaps: VecDeque<f64>,
    /// Frames since the last flap before the latest frame (None: no flap this game).
    since_flap: Option<usize>,
    /// Moves that ended at the top of the screen: (predicted y, observed y), the latest
    /// [`HISTORY`].
    top_moves: VecDeque<(f64, f64)>,
    /// The game said (or showed) that the top of the screen kills.
    ceiling_kills: bool,
    /// What the game told about the top of the screen (overrides what was seen).
    told_ceiling: Option<Ceiling>,
    /// The newest pipe seen: its x now and its gap, while it is tracked.
    newest: Option<(f64, f64)>,
    speed_samples: VecDeque<f64>,
    spacing_samples: VecDeque<f64>,
    /// Gap tops of pipes with both halves, each counted once when it came on screen.
    gap_tops: VecDeque<f64>,
    /// Where new pipes were first listed: a pipe is listed once its x is left of some line
    /// R, so R is right of every x at which a pipe was first seen (the largest is kept here)
    /// and at most one pipe step right of each (the smallest x + speed, in `reveal_by`).
    reveal_after: f64,
    /// See `reveal_after`.
    reveal_by: f64,
    model: FittedModel,
}

impl Default for Observer {
    fn default() -> Self {
        Observer::new()
    }
}

impl Observer {
    /// An observer with no data (the model is all defaults).
    pub fn new() -> Observer {
        Observer {
            last: None,
            last_u: None,
            velocity: 0.0,
            transitions: VecDeque::with_capacity(HISTORY),
            fastest_fall_forgotten: 0.0,
            set_only_flaps: VecDeque::new(),
            since_flap: None,
            top_moves: VecDeque::new(),
            ceiling_kills: false,
            told_ceiling: None,
            newest: None,
            speed_samples: VecDeque::with_capacity(HISTORY),
            spacing_samples: VecDeque::with_capacity(HISTORY),
            gap_tops: VecDeque::with_capacity(HISTORY),
            reveal_after: f64::NEG_INFINITY,
            reveal_by: f64::INFINITY,
            model: default_model(),
        }
    }

    /// Forgets the current game's last frame but keeps everything learned (a new game of the
    /// same world). The first observation of the new game follows.
    pub fn new_game(&mut self, first: &Observation) {
        self.last = None;
        self.last_u = None;
        self.velocity = 0.0;
        self.since_flap = None;
        self.newest = None;
        self.observe_first(first);
    }

    /// Records how the last game ended: `at_top` if the bird died leaving the top of the
    /// screen (a game's own death report, or a bot that saw its bird there when it died).
    pub fn game_over(&mut self, at_top: bool) {
        if at_top {
            self.ceiling_kills = true;
            self.refit();
        }
    }

    /// Takes the game's word for what the top of the screen does (a protocol hint); it
    /// overrides what was seen. `Ceiling::Unknown` withdraws the hint.
    pub fn tell_ceiling(&mut self, ceiling: Ceiling) {
        self.told_ceiling = (ceiling != Ceiling::Unknown).then_some(ceiling);
        self.refit();
    }

    /// Frames since the bird's last flap before the latest observation (0: it flapped on
    /// that frame), None if it has not flapped this game.
    pub fn frames_since_flap(&self) -> Option<usize> {
        self.since_flap
    }

    fn observe_first(&mut self, obs: &Observation) {
        self.take_geometry(obs);
        for p in obs.pipes() {
            self.record_gap(p.gap_top, p.gap_bottom);
        }
        self.newest = obs.pipes().last().map(|p| (p.x, p.gap_top));
        self.last = Some(*obs);
        self.refit();
    }

    /// Counts a new pipe's gap; only a pipe with both halves tells where gaps lie.
    fn record_gap(&mut self, gap_top: f64, gap_bottom: f64) {
        if gap_top.is_finite() && gap_bottom.is_finite() {
            push_bounded(&mut self.gap_tops, gap_top);
        }
    }

    /// Records that `action` (0 idle, 1 flap) was taken on the frame after the previous
    /// observation and `obs` is what followed.
    pub fn observe(&mut self, action: usize, obs: &Observation) {
        let Some(prev) = self.last else {
            self.observe_first(obs);
            return;
        };
        self.take_geometry(obs);
        let (y0, y1) = (prev.bird.y, obs.bird.y);
        let u = y1 - y0;
        let at_top = y0 <= 0.0 || y1 <= 0.0;
        let at_ground = y1 + obs.bird.h >= obs.ground_y - 1.0;
        let predicted_v = self
            .model
            .next_velocity(self.velocity, self.since_flap, action);
        let offset = if action == 1 {
            0
        } else {
            self.since_flap.map_or(usize::MAX, |s| s.saturating_add(1))
        };
        if at_top && y1 <= 0.0 && y0 > 0.0 {
            if self.top_moves.len() == HISTORY {
                self.top_moves.pop_front();
            }
            self.top_moves.push_back((y0 + predicted_v, y1));
        }
        if at_top || at_ground {
            // A boundary moved the bird: its displacement is not its velocity.
            self.velocity = predicted_v;
            self.last_u = None;
        } else {
            if let Some(u_prev) = self.last_u {
                if self.transitions.len() == HISTORY {
                    let path_len = self.model.flap.path.len().max(1);
                    if let Some(t) = self.transitions.pop_front()
                        && t.action == 0
                        && t.offset >= path_len
                    {
                        self.fastest_fall_forgotten = self.fastest_fall_forgotten.max(t.u);
                    }
                }
                self.transitions.push_back(Transition {
                    u_prev,
                    action,
                    u,
                    offset,
                });
            } else if action == 1 {
                if self.set_only_flaps.len() == HISTORY {
                    self.set_only_flaps.pop_front();
                }
                self.set_only_flaps.push_back(u);
            }
            self.velocity = u;
            self.last_u = Some(u);
        }
        self.since_flap = (offset != usize::MAX).then_some(offset);
        self.track_pipes(&prev, obs);
        self.last = Some(*obs);
        self.refit();
    }

    /// The bird's current velocity (px per frame, down positive) as best known.
    pub fn velocity(&self) -> f64 {
        self.velocity
    }

    /// The latest observation.
    pub fn last_observation(&self) -> Option<&Observation> {
        self.last.as_ref()
    }

    /// The model fitted so far.
    pub fn model(&self) -> &FittedModel {
        &self.model
    }

    fn take_geometry(&mut self, obs: &Observation) {
        let m = &mut self.model;
        m.bird_size = (obs.bird.w, obs.bird.h);
        m.bird_x = obs.bird.x;
        m.ground_y = obs.ground_y;
        m.screen_width = obs.screen_width;
        // A pipe without a top or a bottom (an infinite edge) says nothing about the gap.
        if let Some(p) = obs
            .pipes()
            .iter()
            .rev()
            .find(|p| p.gap_top.is_finite() && p.gap_bottom.is_finite())
        {
            m.gap_size = p.gap_bottom - p.gap_top;
            m.pipe_width = p.width;
        }
    }

    fn track_pipes(&mut self, prev: &Observation, obs: &Observation) {
        // A pipe keeps its gap while it moves, so match pipes by gap and a plausible leftward
        // step; an unmatched pipe on the right is new.
        for p in obs.pipes() {
            let matched = prev.pipes().iter().find(|q| {
                q.gap_top == p.gap_top && q.gap_bottom == p.gap_bottom && {
                    let dx = q.x - p.x;
                    dx > 0.0 && dx < p.width
                }
            });
            match matched {
                Some(q) => push_bounded(&mut self.speed_samples, q.x - p.x),
                None => {
                    let rightmost = prev.pipes().iter().map(|q| q.x).fold(f64::MIN, f64::max);
                    if p.x <= rightmost {
                        continue;
                    }
                    self.reveal_after = self.reveal_after.max(p.x);
                    if let Some(speed) = mean(&self.speed_samples) {
                        self.reveal_by = self.reveal_by.min(p.x + speed);
                    }
                    self.record_gap(p.gap_top, p.gap_bottom);
                }
            }
        }
        for pair in obs.pipes().windows(2) {
            push_bounded(&mut self.spacing_samples, pair[1].x - pair[0].x);
        }
        // Where the newest pipe is now: on screen, or one pipe-speed further left each frame
        // since it left. A new pipe behind it gives a spacing sample even when only one pipe
        // is ever on screen (pairs on screen give theirs above).
        let speed = mean(&self.speed_samples);
        let newest_on_screen = obs.pipes().last().copied();
        self.newest = match (self.newest, newest_on_screen) {
            (Some((x, gap)), Some(p)) if p.gap_top == gap && p.x <= x + 1e-9 => Some((p.x, gap)),
            (Some((x, _)), Some(p)) => {
                let shown_together = obs.pipes().len() > 1;
                if !shown_together && p.x > x {
                    push_bounded(&mut self.spacing_samples, p.x - x);
                }
                Some((p.x, p.gap_top))
            }
            (Some((x, gap)), None) => speed.map(|s| (x - s, gap)),
            (None, p) => p.map(|p| (p.x, p.gap_top)),
        };
    }

    fn refit(&mut self) {
        let mut m = std::mem::replace(&mut self.model, default_model());
        let defaults = default_model();
        let mut in_default = Vec::new();

        // Gravity, the terminal speed and the flap's path length depend on each other:
        // gravity and the cap are measured past the path, and the path ends where gravity
        // explains the moves. A first guess from falling moves (no rising path contributes
        // to them), then, once the path's end is decided, from every move past it.
        let idle = || self.transitions.iter().filter(|t| t.action == 0);
        let mut path_len = 1;
        let mut path_decided = false;
        let mut gravity = None;
        let mut cap = f64::INFINITY;
        // Round 0's fit, kept for when round 1's moves turn out to follow another law.
        let mut first_guess = None;
        for round in 0..2 {
            let past_path = || idle().filter(|t| t.offset >= path_len);
            // A terminal speed is a fall: rising moves are a flap's doing.
            let top_speed = past_path()
                .map(|t| t.u)
                .filter(|u| *u > 0.0)
                .fold(f64::NEG_INFINITY, f64::max);
            let at_cap = past_path()
                .filter(|t| (t.u - top_speed).abs() < 1e-9 && t.u_prev >= t.u - 1e-9)
                .count();
            m.max_fall = (at_cap >= 2).then_some(top_speed);
            m.fastest_fall = top_speed.max(self.fastest_fall_forgotten).max(0.0);
            cap = m.max_fall.unwrap_or(f64::INFINITY);
            // A move at the fastest speed seen may have been capped (a partial increment),
            // known cap or not: leave it out of gravity. (Before any fall, nothing was.)
            let uncapped_below = if top_speed.is_finite() {
                top_speed - 1e-9
            } else {
                f64::INFINITY
            };
            let free_fall = || past_path().filter(|t| t.u < uncapped_below);
            let is_fall = |t: &&Transition| t.u_prev >= 0.0 && t.u > 0.0;
            let falls: Vec<f64> = free_fall()
                .filter(is_fall)
                .map(|t| t.u - t.u_prev)
                .collect();
            // A bird that flapped before it ever fell (where gravity is weak a flap's rise
            // lasts a second) would otherwise judge every rise by the default gravity, which
            // may be several times the true pull, and take each flap for a path. Its rises
            // measure gravity too where they slow down alike, as a pull does and a path's
            // moves need not.
            let from_rises = round == 0 && falls.len() < MIN_IDLE;
            let increments: Vec<f64> = if round == 0 && !from_rises {
                falls
            } else {
                free_fall().map(|t| t.u - t.u_prev).collect()
            };
            let estimate = Estimate::from_samples(increments.iter().copied());
            // Gravity pulls down: anything else is a path not yet recognised. Without it, the
            // default still tells a path from a flap the bird then falls from.
            let measured = estimate.filter(|g| {
                g.n >= MIN_IDLE
                    && g.mean > 0.0
                    && (!from_rises || robust_spread(&increments) <= RISE_AGREEMENT * g.mean)
            });
            if round == 1
                && let Some((g0, len0, max_fall0, fastest0, cap0)) = first_guess
                && !rises_agree(g0, free_fall().filter(|t| !is_fall(t)))
            {
                // The moves between the path's end and the fall do not slow down as the falls
                // do: the path goes on past where it was judged to end (a smooth rise slows
                // down by about gravity's pull on its way to the top, and a path cut there
                // bends gravity towards the rest of the rise, which then keeps it cut). Keep
                // the falls' gravity and leave the end open until flaps show where it is.
                (gravity, path_len, path_decided) = (Some(g0), len0, false);
                (m.max_fall, m.fastest_fall, cap) = (max_fall0, fastest0, cap0);
                break;
            }
            gravity = measured;
            let g = measured.unwrap_or(defaults.idle.gamma);
            // Whether gravity could explain a move seen only a few times is judged with a
            // robust spread: a few falls that follow another law (flappy-bird-env's fall from
            // rest at the start, v·t + 1.5 t², is itself a path) would otherwise widen the sd
            // until a flap's rise looked like gravity and the path ended after two moves.
            let spread = match measured {
                // (No spread to shrink in a noiseless world: skip the sort.)
                Some(_) if g.std > 0.0 => g.std.min(robust_spread(&increments)),
                _ => g.std,
            };
            (path_len, path_decided) = self.path_length(g.mean, spread, cap);
            first_guess = measured.map(|g| (g, path_len, m.max_fall, m.fastest_fall, cap));
            if measured.is_none() || !path_decided {
                // Too few flaps to tell where a path ends: the moves past it may be part of it.
                break;
            }
        }
        match gravity {
            Some(g) => {
                m.idle.gamma = g;
            }
            None => {
                m.idle = defaults.idle;
                in_default.push("gravity");
            }
        }

        // The flap: "sets" unless "adds" evidently leaves the smaller residual; a path when
        // the frames after it follow one better than they follow gravity.
        let flaps = || self.transitions.iter().filter(|t| t.action == 1);
        let set_tested = Estimate::from_samples(flaps().map(|t| t.u));
        let set_all = Estimate::from_samples(
            flaps()
                .map(|t| t.u)
                .chain(self.set_only_flaps.iter().copied()),
        );
        let add = Estimate::from_samples(flaps().map(|t| t.u - t.u_prev));
        let kind = match (set_tested, add) {
            (Some(set), Some(add)) if add.n >= MIN_FLAPS => Some(if path_len > 1 {
                EffectKind::Path
            } else if evidently_adds(set, add) {
                EffectKind::Add
            } else {
                EffectKind::Set
            }),
            // Too few flaps to test "adds": flaps that set one velocity every time are
            // evidence enough to stop guessing.
            _ => set_all
                .filter(|s| s.n >= MIN_FLAPS && s.std <= SET_AGREEMENT * s.mean.abs())
                .map(|_| EffectKind::Set),
        };
        match (kind, set_all) {
            (Some(kind), Some(set)) => {
                let gamma = match (kind, add) {
                    (EffectKind::Add, Some(add)) => add,
                    _ => set,
                };
                m.flap = ActionEffect {
                    kind,
                    gamma,
                    residual_set: set_tested.map_or(f64::NAN, |e| e.std),
                    residual_add: add.map_or(f64::NAN, |e| e.std),
                    path: Vec::new(),
                    residual_path: f64::NAN,
                    residual_gravity_in_path: f64::NAN,
                    path_end_open: false,
                };
                if kind == EffectKind::Path {
                    let g = m.idle.gamma.mean;
                    let fit = (1..path_len).map(|j| self.path_fit(j, g, cap));
                    let (mut path_ss, mut gravity_ss, mut n) = (0.0, 0.0, 0usize);
                    let mut moves = vec![set.mean];
                    let mut spread = vec![set.std * set.std];
                    for f in fit {
                        moves.push(f.mean);
                        spread.push(f.spread * f.spread);
                        path_ss += f.path_ss;
                        gravity_ss += f.gravity_ss;
                        n += f.n;
                    }
                    // The path's noise: the pooled spread of its moves.
                    m.flap.gamma.std = (spread.iter().sum::<f64>() / spread.len() as f64).sqrt();
                    m.flap.path = moves;
                    m.flap.residual_path = (path_ss / n.max(1) as f64).sqrt();
                    m.flap.residual_gravity_in_path = (gravity_ss / n.max(1) as f64).sqrt();
                    m.flap.path_end_open = !path_decided;
                }
            }
            (None, Some(seen)) => {
                // Flaps seen, but too few to tell whether they set or add: take the kind under
                // which a flap now would rise further (it sets while the bird falls, adds while
                // it rises), with the moves seen. The default's weak "adds -8" would have a
                // falling bird expect a hop where a strong set flap throws it a gap's height
                // up, and a flap cannot be taken back: a bird that rises less than it expected
                // can flap again, one that rises more can only wait for gravity.
                m.flap = ActionEffect {
                    kind: if self.velocity > 0.0 {
                        EffectKind::Set
                    } else {
                        EffectKind::Add
                    },
                    gamma: Estimate {
                        std: seen.std.max(defaults.flap.gamma.std),
                        ..seen
                    },
                    ..defaults.flap
                };
                in_default.push("flap");
            }
            _ => {
                m.flap = defaults.flap;
                in_default.push("flap");
            }
        }

        // Ceiling: did moves into the top end where free flight would have put them? Only a
        // move that free flight takes above the top says anything: one that ends at y = 0 is
        // allowed by a deadly top too (it kills at y < 0), and once counted as "free" it made a
        // deadly top pass-through and the planner fly into it.
        let (clamped, free) = self.top_moves.iter().filter(|(pred, _)| *pred < -0.5).fold(
            (0, 0),
            |(clamped, free), (pred, seen)| {
                if seen - pred > 0.5 {
                    (clamped + 1, free)
                } else {
                    (clamped, free + 1)
                }
            },
        );
        m.ceiling = if let Some(told) = self.told_ceiling {
            told
        } else if self.ceiling_kills {
            Ceiling::Kills
        } else if clamped > free {
            Ceiling::Clamp
        } else if free > 0 {
            Ceiling::PassThrough
        } else {
            Ceiling::Unknown
        };
        m.newest_pipe_x = self.newest.map(|(x, _)| x);
        // The screen's right edge, as in most games, unless where new pipes were first seen
        // rules it out; then the leftmost line the sightings allow (a pipe counted as
        // unknown a frame too long is the cautious error). A small tolerance absorbs the
        // speed estimate's rounding.
        let (after, by, edge) = (self.reveal_after, self.reveal_by, m.screen_width);
        m.pipe_reveal_x = if after.is_finite() && !(after < edge && edge <= by + 1e-6) {
            after.min(by)
        } else {
            edge
        };

        match Estimate::from_samples(self.speed_samples.iter().copied()) {
            Some(s) => m.pipe_speed = s,
            None => {
                m.pipe_speed = defaults.pipe_speed;
                in_default.push("pipe_speed");
            }
        }
        match Estimate::from_samples(self.spacing_samples.iter().copied()) {
            Some(s) => m.pipe_spacing = s,
            None => {
                m.pipe_spacing = defaults.pipe_spacing;
                in_default.push("pipe_spacing");
            }
        }
        if self.gap_tops.is_empty() {
            in_default.push("gap_tops");
        }
        m.gap_tops.clear();
        m.gap_tops.extend(&self.gap_tops);
        m.defaults_in_use = in_default;
        self.model = m;
    }
}

/// The mean of `samples`, None for none.
fn mean(samples: &VecDeque<f64>) -> Option<f64> {
    (!samples.is_empty()).then(|| samples.iter().sum::<f64>() / samples.len() as f64)
}

/// What the moves `j` frames after a flap (with no flap since) say about a path through j.
struct PathFit {
    /// Their mean.
    mean: f64,
    /// Their sd.
    spread: f64,
    /// Held-out squared error of "the bird moves by the mean of the other flaps" (two folds
    /// by flap parity).
    path_ss: f64,
    /// Squared error of "gravity acts on the velocity".
    gravity_ss: f64,
    /// The smallest absolute error of gravity on one move (∞ for none).
    closest_gravity: f64,
    /// Gravity's mean error on these moves (0 for none).
    gravity_miss: f64,
    /// Gravity's mean error on these moves, in standard errors of that mean (∞ where a
    /// noiseless world's moves all miss alike, 0 where they all fit): how surely gravity
    /// misses them the same way, as a path's own law would make it.
    gravity_bias: f64,
    /// How many.
    n: usize,
}

impl Observer {
    fn path_fit(&self, j: usize, g: f64, cap: f64) -> PathFit {
        let at = || {
            self.transitions
                .iter()
                .filter(move |t| t.action == 0 && t.offset == j)
        };
        let n = at().count();
        let mut fold_sum = [0.0; 2];
        let mut fold_n = [0usize; 2];
        for (i, t) in at().enumerate() {
            fold_sum[i % 2] += t.u;
            fold_n[i % 2] += 1;
        }
        let fold_mean = |f: usize| fold_sum[f] / fold_n[f].max(1) as f64;
        let (mut path_ss, mut gravity_ss, mut closest_gravity) = (0.0, 0.0, f64::INFINITY);
        let miss = |t: &Transition| t.u - (t.u_prev + g).min(cap);
        for (i, t) in at().enumerate() {
            path_ss += (t.u - fold_mean(1 - i % 2)).powi(2);
            let m = miss(t);
            gravity_ss += m * m;
            closest_gravity = closest_gravity.min(m.abs());
        }
        let misses = Estimate::from_samples(at().map(miss));
        let gravity_bias = misses.map_or(0.0, |m| {
            if m.mean.abs() < 1e-9 {
                0.0
            } else {
                m.mean.abs() * (m.n as f64).sqrt() / m.std
            }
        });
        let e = Estimate::from_samples(at().map(|t| t.u));
        PathFit {
            mean: e.map_or(0.0, |e| e.mean),
            spread: e.map_or(0.0, |e| e.std),
            path_ss,
            gravity_ss,
            closest_gravity,
            gravity_miss: misses.map_or(0.0, |m| m.mean),
            gravity_bias,
            n,
        }
    }

    /// Frames a flap's path lasts (1: the flap sets or adds, then gravity acts): the run of
    /// frames after a flap on which a path predicts held-out flaps clearly better than
    /// gravity `g` (noise sd `g_std`); and whether its end was decided. A frame that too few
    /// flaps reached for a held-out test joins the path (undecided) only if gravity misses
    /// every move seen there by far more than its noise: a bot learning a path must not
    /// imagine gravity where it has not seen it act. Past the path's first move, a frame
    /// gravity explains ends the path only if none of the [`PATH_BRIDGE`] frames after it is
    /// surely the path's again (many flaps there, or, where few flaps reached it, its moves
    /// far from gravity's on average): a smooth rise slows down by about gravity's pull for
    /// a frame or two on its way to the top, and a path cut there hands the rest of the rise
    /// to gravity, whose fit those moves then bend, or leaves its end open, and a bot that
    /// rarely lets a path run would not learn the rest of it for many flaps.
    fn path_length(&self, g: f64, g_std: f64, cap: f64) -> (usize, bool) {
        // "Clearly": half the squared error, and more than rounding (a deterministic world
        // fits both laws exactly).
        let path_is_clearly_better = |f: &PathFit| {
            f.n >= MIN_PATH_SAMPLES && f.path_ss < 0.5 * f.gravity_ss - 1e-9 * f.n as f64
        };
        // Gravity misses every move seen there by far more than its noise.
        let far = 4.0 * g_std + 0.25;
        let unexplained = |f: &PathFit| f.n > 0 && f.closest_gravity > far;
        // Only a path already under way is bridged (so a flap that sets or adds is never
        // made a path this way), and only to a frame that gravity misses the same way on
        // many flaps (one lucky frame in a noisy world is not a path) or, where too few
        // flaps reached it to test, misses by far on average (not on every one: the more
        // flaps a frame has seen, the likelier one of them came out near gravity's guess, and
        // a path bridged on one flap would be cut again on the next few).
        let resumes = |k: usize| {
            (k >= 2)
                .then(|| {
                    (k + 1..(k + 1 + PATH_BRIDGE).min(MAX_PATH)).find(|&j| {
                        let f = self.path_fit(j, g, cap);
                        if f.n < 2 * MIN_PATH_SAMPLES {
                            f.n > 0 && f.gravity_miss.abs() > far
                        } else {
                            path_is_clearly_better(&f) && f.gravity_bias > 4.0
                        }
                    })
                })
                .flatten()
        };
        let mut k = 1;
        while k < MAX_PATH {
            let f = self.path_fit(k, g, cap);
            let ends = if f.n < MIN_PATH_SAMPLES {
                (!unexplained(&f)).then_some(false)
            } else {
                (!path_is_clearly_better(&f)).then_some(true)
            };
            if let Some(decided) = ends {
                match resumes(k) {
                    Some(j) => k = j,
                    None => return (k, decided),
                }
            }
            k += 1;
        }
        (MAX_PATH, true)
    }
}

/// Whether the moves `rising` past a path (their increments on the move before) slow down as
/// gravity `g` does: their mean within four standard errors of `g`'s, the difference of the
/// two means judged with `g`'s spread (none in a noiseless world, where they agree exactly).
fn rises_agree<'a>(g: Estimate, rising: impl Iterator<Item = &'a Transition> + Clone) -> bool {
    let Some(rises) = Estimate::from_samples(rising.map(|t| t.u - t.u_prev)) else {
        return true;
    };
    let se = g.std * (1.0 / rises.n as f64 + 1.0 / g.n as f64).sqrt();
    (rises.mean - g.mean).abs() <= 4.0 * se + 1e-6
}

/// Whether flaps evidently add to the velocity rather than set it: the residual variance
/// under "sets" must exceed that under "adds" by more than chance allows (the 1% quantile of
/// F with n − 1 and n − 1 degrees of freedom). Flaps taken at one speed leave both laws the
/// same residual up to noise, and which is smaller is then the noise's pick (with two flaps
/// one residual is often ten times the other); "sets", the law of the public replicas,
/// stands until flaps at other speeds decide. A noiseless "adds" (residual 0) is evident at
/// once.
fn evidently_adds(set: Estimate, add: Estimate) -> bool {
    add.std < set.std && add.n >= 2 && (set.std / add.std).powi(2) > f_equal_dof_99(add.n - 1)
}

/// The 99% quantile of F(d, d): a table to d = 10, then ln F as normal with variance
/// 2ψ′(d/2) (ψ′ by its asymptotic series; within 3% of published values beyond the table).
fn f_equal_dof_99(d: usize) -> f64 {
    const TABLE: [f64; 10] = [
        4052.18, 99.0, 29.46, 15.98, 10.97, 8.47, 6.99, 6.03, 5.35, 4.85,
    ];
    if (1..=TABLE.len()).contains(&d) {
        return TABLE[d - 1];
    }
    let x = d as f64 / 2.0;
    let trigamma = 1.0 / x + 1.0 / (2.0 * x * x) + 1.0 / (6.0 * x * x * x);
    (2.326_347_874 * (2.0 * trigamma).sqrt()).exp()
}

/// 1.4826 × the median absolute deviation: the sd of normal samples, unmoved by a minority
/// that follows another law (0 for fewer than two samples).
fn robust_spread(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        if v.len().is_multiple_of(2) {
            0.5 * (v[m - 1] + v[m])
        } else {
            v[m]
        }
    };
    let mut v = xs.to_vec();
    let centre = median(&mut v);
    let mut deviations: Vec<f64> = xs.iter().map(|x| (x - centre).abs()).collect();
    1.4826 * median(&mut deviations)
}

fn push_bounded(q: &mut VecDeque<f64>, x: f64) {
    if q.len() == HISTORY {
        q.pop_front();
    }
    q.push_back(x);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_f_quantile_matches_published_tables_and_falls_to_one() {
        // F(d, d) at 0.99 from standard tables, past the built-in table's end.
        for (d, want) in [
            (12, 4.16),
            (15, 3.52),
            (20, 2.94),
            (30, 2.39),
            (60, 1.84),
            (120, 1.53),
        ] {
            let got = f_equal_dof_99(d);
            assert!((got / want - 1.0).abs() < 0.03, "d = {d}: {got} vs {want}");
        }
        let q: Vec<f64> = (1..500).map(f_equal_dof_99).collect();
        assert!(q.windows(2).all(|w| w[1] < w[0]), "decreasing in d");
        assert!(q[q.len() - 1] > 1.0);
    }

    #[test]
    fn adding_needs_evidence_beyond_chance() {
        let est = |std: f64, n: usize| Estimate { mean: -5.0, std, n };
        // Two flaps: one residual ten times the other is within chance.
        assert!(!evidently_adds(est(0.3, 2), est(0.03, 2)));
        // A noiseless thrust is evident at once; equal residuals never are.
        assert!(evidently_adds(est(0.3, 2), est(0.0, 2)));
        assert!(!evidently_adds(est(0.0, 5), est(0.0, 5)));
        // Many flaps: a residual a third smaller is enough.
        assert!(evidently_adds(est(0.45, 200), est(0.3, 200)));
        assert!(!evidently_adds(est(0.45, 5), est(0.3, 5)));
    }
}
