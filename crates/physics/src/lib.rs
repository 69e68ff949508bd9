//! Intuitive physics: a Newtonian model of Flappy Bird fitted online from what a player sees.
//!
//! The [`Observer`] is fed each [`Observation`] and the action the bot took; it never sees the
//! game's rules. From the bird's positions it recovers, by least squares on the per-frame
//! displacement `u_t = y_{t+1} − y_t`:
//! * gravity — the mean change of `u` on frames without a flap (`u_t = u_{t−1} + g`),
//! * the terminal (maximum fall) speed — the value at which `u` stops growing,
//! * each action's effect as a Gaussian γ_a ~ N(μ_a, σ_a), deciding from the residuals whether
//!   the action *sets* the velocity (`u_t = γ`) or *adds* to it (`u_t = u_{t−1} + γ`),
//! * whether the top of the screen clamps the bird (DQN) or lets it fly above,
//!
//! and from the pipes: their speed, spacing, gap size and the empirical distribution of gap
//! heights (used to imagine pipes not yet on screen). Until enough frames are seen, each
//! quantity falls back to a weak generic default and [`FittedModel::defaults_in_use`] says so.

use flappy::Observation;
use serde::Serialize;
use std::collections::VecDeque;
use std::fmt;

/// Transitions kept for refitting (about 34 s of play); older ones are forgotten.
pub const HISTORY: usize = 1024;
/// Frames without a flap needed before gravity is trusted.
pub const MIN_IDLE: usize = 3;
/// Flaps needed before the flap effect is trusted.
pub const MIN_FLAPS: usize = 2;

/// A fitted scalar: mean, spread of the samples, and how many there were.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (the noise in the process, not the error of the mean).
    pub std: f64,
    /// Number of samples (0 = a default).
    pub n: usize,
}

impl Estimate {
    fn default_value(mean: f64, std: f64) -> Estimate {
        Estimate { mean, std, n: 0 }
    }

    fn from_samples(samples: impl Iterator<Item = f64> + Clone) -> Option<Estimate> {
        let (n, sum) = samples
            .clone()
            .fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
        if n == 0 {
            return None;
        }
        let mean = sum / n as f64;
        let ss: f64 = samples.map(|x| (x - mean).powi(2)).sum();
        let std = if n > 1 {
            (ss / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Estimate { mean, std, n })
    }

    /// Standard error of the mean (∞ for a default).
    pub fn std_error(&self) -> f64 {
        if self.n == 0 {
            f64::INFINITY
        } else {
            self.std / (self.n as f64).sqrt()
        }
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.n == 0 {
            write!(f, "{:.3} (default)", self.mean)
        } else {
            write!(
                f,
                "{:.3} ± {:.3} (sd {:.3}, n = {})",
                self.mean,
                self.std_error(),
                self.std,
                self.n
            )
        }
    }
}

/// How an action changes the velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EffectKind {
    /// `v ← γ` (Flappy Bird's flap).
    Set,
    /// `v ← v + γ` (gravity, or a thrust).
    Add,
}

/// The Gaussian effect of one action on the velocity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ActionEffect {
    /// Set or add.
    pub kind: EffectKind,
    /// γ ~ N(mean, std).
    pub gamma: Estimate,
    /// Residual sd under the "set" hypothesis (NaN before data).
    pub residual_set: f64,
    /// Residual sd under the "add" hypothesis (NaN before data).
    pub residual_add: f64,
}

/// Everything the planner needs to imagine the future, all inferred from observations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedModel {
    /// Idle frames: `v ← min(v + γ_idle, max_fall)`; γ_idle is gravity.
    pub idle: ActionEffect,
    /// Flap frames.
    pub flap: ActionEffect,
    /// Terminal fall speed, once the bird was seen falling at a capped speed.
    pub max_fall: Option<f64>,
    /// The fastest fall seen so far (px per frame); until a cap is confirmed, simulations
    /// assume the bird falls no faster than this: assuming no cap would let imagined plans
    /// drop into gaps faster than the real bird can.
    pub fastest_fall: f64,
    /// The top of the screen holds the bird at y = 0 (seen clamping it).
    pub ceiling_clamp: bool,
    /// Pipe motion in px per frame, leftwards.
    pub pipe_speed: Estimate,
    /// Horizontal distance between consecutive pipes.
    pub pipe_spacing: Estimate,
    /// Gap tops of every distinct pipe seen (the empirical distribution for unseen pipes).
    pub gap_tops: Vec<f64>,
    /// Vertical gap size, from the latest pipe seen.
    pub gap_size: f64,
    /// Pipe width, from the latest pipe seen.
    pub pipe_width: f64,
    /// Bird box width and height, as seen.
    pub bird_size: (f64, f64),
    /// Bird's left edge, as seen.
    pub bird_x: f64,
    /// Ground y, as seen.
    pub ground_y: f64,
    /// Screen width, as seen.
    pub screen_width: f64,
    /// Names of the quantities still at their default (empty once the fit has converged).
    pub defaults_in_use: Vec<&'static str>,
}

impl FittedModel {
    /// The effect of action `a` (0 idle, 1 flap).
    pub fn effect(&self, a: usize) -> &ActionEffect {
        if a == 0 { &self.idle } else { &self.flap }
    }

    /// Gap tops to draw unseen pipes from; a mid-screen default before any pipe was seen.
    pub fn gap_top_support(&self) -> Vec<f64> {
        if self.gap_tops.is_empty() {
            vec![(self.ground_y - self.gap_size) / 2.0]
        } else {
            self.gap_tops.clone()
        }
    }
}

impl fmt::Display for FittedModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = |k| match k {
            EffectKind::Set => "sets v",
            EffectKind::Add => "adds to v",
        };
        writeln!(
            f,
            "gravity (idle, {})   {}",
            kind(self.idle.kind),
            self.idle.gamma
        )?;
        writeln!(
            f,
            "flap ({})             {}   [residual sd: set {:.3}, add {:.3}]",
            kind(self.flap.kind),
            self.flap.gamma,
            self.flap.residual_set,
            self.flap.residual_add
        )?;
        match self.max_fall {
            Some(v) => writeln!(f, "max fall speed         {v:.3}")?,
            None => writeln!(
                f,
                "max fall speed         not yet observed (no cap assumed)"
            )?,
        }
        writeln!(f, "ceiling clamps bird    {}", self.ceiling_clamp)?;
        writeln!(f, "pipe speed             {}", self.pipe_speed)?;
        writeln!(f, "pipe spacing           {}", self.pipe_spacing)?;
        let mut tops = self.gap_tops.clone();
        tops.sort_by(f64::total_cmp);
        tops.dedup();
        writeln!(
            f,
            "gap tops seen          {} pipes, distinct values {:?}",
            self.gap_tops.len(),
            tops
        )?;
        writeln!(
            f,
            "gap size / pipe width  {} / {}",
            self.gap_size, self.pipe_width
        )?;
        if self.defaults_in_use.is_empty() {
            write!(f, "defaults in use        none (fit converged)")
        } else {
            write!(
                f,
                "defaults in use        {}",
                self.defaults_in_use.join(", ")
            )
        }
    }
}

/// One observed frame-to-frame move of the bird.
#[derive(Clone, Copy, Debug)]
struct Transition {
    /// Displacement in the previous frame (the velocity entering this one).
    u_prev: f64,
    /// Action taken this frame.
    action: usize,
    /// Displacement this frame.
    u: f64,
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
    /// Moves that ended at the top of the screen: (predicted y, observed y).
    top_moves: Vec<(f64, f64)>,
    speed_samples: VecDeque<f64>,
    spacing_samples: VecDeque<f64>,
    gap_tops: Vec<f64>,
    model: FittedModel,
}

impl Default for Observer {
    fn default() -> Self {
        Observer::new()
    }
}

/// Weak generic defaults, used only until data exists. They describe "a bird that falls
/// and can flap up", not any particular game's constants.
fn default_model() -> FittedModel {
    FittedModel {
        idle: ActionEffect {
            kind: EffectKind::Add,
            gamma: Estimate::default_value(1.0, 0.3),
            residual_set: f64::NAN,
            residual_add: f64::NAN,
        },
        flap: ActionEffect {
            kind: EffectKind::Set,
            gamma: Estimate::default_value(-8.0, 1.0),
            residual_set: f64::NAN,
            residual_add: f64::NAN,
        },
        max_fall: None,
        fastest_fall: 0.0,
        ceiling_clamp: false,
        pipe_speed: Estimate::default_value(4.0, 0.0),
        pipe_spacing: Estimate::default_value(150.0, 0.0),
        gap_tops: Vec::new(),
        gap_size: 100.0,
        pipe_width: 50.0,
        bird_size: (34.0, 24.0),
        bird_x: 57.0,
        ground_y: 400.0,
        screen_width: 288.0,
        defaults_in_use: vec!["gravity", "flap", "pipe_speed", "pipe_spacing", "gap_tops"],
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
            top_moves: Vec::new(),
            speed_samples: VecDeque::with_capacity(HISTORY),
            spacing_samples: VecDeque::with_capacity(HISTORY),
            gap_tops: Vec::new(),
            model: default_model(),
        }
    }

    /// Forgets the current game's last frame but keeps everything learned (a new game of the
    /// same world). The first observation of the new game follows.
    pub fn new_game(&mut self, first: &Observation) {
        self.last = None;
        self.last_u = None;
        self.velocity = 0.0;
        self.observe_first(first);
    }

    fn observe_first(&mut self, obs: &Observation) {
        self.take_geometry(obs);
        for p in obs.pipes() {
            self.gap_tops.push(p.gap_top);
        }
        self.last = Some(*obs);
        self.refit();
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
        let predicted_v = self.predict_velocity(self.velocity, action);
        if at_top && y1 <= 0.0 && y0 > 0.0 {
            self.top_moves.push((y0 + predicted_v, y1));
        }
        if at_top || at_ground {
            // A boundary moved the bird: its displacement is not its velocity.
            self.velocity = predicted_v;
            self.last_u = None;
        } else {
            if let Some(u_prev) = self.last_u {
                if self.transitions.len() == HISTORY {
                    self.transitions.pop_front();
                }
                self.transitions.push_back(Transition { u_prev, action, u });
            }
            self.velocity = u;
            self.last_u = Some(u);
        }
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

    fn predict_velocity(&self, v: f64, action: usize) -> f64 {
        let e = self.model.effect(action);
        let v = match e.kind {
            EffectKind::Set => e.gamma.mean,
            EffectKind::Add => v + e.gamma.mean,
        };
        match (action, self.model.max_fall) {
            (0, Some(cap)) => v.min(cap),
            _ => v,
        }
    }

    fn take_geometry(&mut self, obs: &Observation) {
        let m = &mut self.model;
        m.bird_size = (obs.bird.w, obs.bird.h);
        m.bird_x = obs.bird.x;
        m.ground_y = obs.ground_y;
        m.screen_width = obs.screen_width;
        if let Some(p) = obs.pipes().last() {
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
                    if p.x > rightmost {
                        if self.gap_tops.len() == HISTORY {
                            self.gap_tops.remove(0);
                        }
                        self.gap_tops.push(p.gap_top);
                    }
                }
            }
        }
        for pair in obs.pipes().windows(2) {
            push_bounded(&mut self.spacing_samples, pair[1].x - pair[0].x);
        }
    }

    fn refit(&mut self) {
        let mut m = std::mem::replace(&mut self.model, default_model());
        let defaults = default_model();
        let mut in_default = Vec::new();

        // Gravity and the terminal speed, from idle frames.
        let idle = || self.transitions.iter().filter(|t| t.action == 0);
        let top_speed = idle().map(|t| t.u).fold(f64::NEG_INFINITY, f64::max);
        let at_cap = idle()
            .filter(|t| (t.u - top_speed).abs() < 1e-9 && t.u_prev >= t.u - 1e-9)
            .count();
        m.max_fall = (at_cap >= 2).then_some(top_speed);
        m.fastest_fall = top_speed.max(0.0);
        // A move at the fastest speed seen may have been capped (a partial increment), known
        // cap or not: leave it out of gravity.
        let below_cap = move |t: &&Transition| t.u < top_speed - 1e-9;
        let g = Estimate::from_samples(idle().filter(below_cap).map(|t| t.u - t.u_prev));
        match g {
            Some(g) if g.n >= MIN_IDLE => {
                m.idle.gamma = g;
            }
            _ => {
                m.idle = defaults.idle;
                in_default.push("gravity");
            }
        }

        // The flap: "sets" vs "adds", whichever leaves the smaller residual.
        let flaps = || self.transitions.iter().filter(|t| t.action == 1);
        let set = Estimate::from_samples(flaps().map(|t| t.u));
        let add = Estimate::from_samples(flaps().map(|t| t.u - t.u_prev));
        match (set, add) {
            (Some(set), Some(add)) if set.n >= MIN_FLAPS => {
                let (kind, gamma) = if set.std <= add.std {
                    (EffectKind::Set, set)
                } else {
                    (EffectKind::Add, add)
                };
                m.flap = ActionEffect {
                    kind,
                    gamma,
                    residual_set: set.std,
                    residual_add: add.std,
                };
            }
            _ => {
                m.flap = defaults.flap;
                in_default.push("flap");
            }
        }

        // Ceiling: did moves into the top end where free flight would have put them?
        let clamped = self
            .top_moves
            .iter()
            .filter(|(pred, seen)| *pred < -0.5 && (seen - pred) > 0.5)
            .count();
        let free = self.top_moves.len() - clamped;
        m.ceiling_clamp = clamped > free;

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
        m.gap_tops.clone_from(&self.gap_tops);
        m.defaults_in_use = in_default;
        self.model = m;
    }
}

fn push_bounded(q: &mut VecDeque<f64>, x: f64) {
    if q.len() == HISTORY {
        q.pop_front();
    }
    q.push_back(x);
}
