//! The fitted model: each quantity as an estimate with its spread and sample count, each
//! action's effect, the top of the screen, and the weak defaults used until data exists.

use serde::Serialize;
use std::fmt;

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
    pub(crate) fn default_value(mean: f64, std: f64) -> Estimate {
        Estimate { mean, std, n: 0 }
    }

    pub(crate) fn from_samples(samples: impl Iterator<Item = f64> + Clone) -> Option<Estimate> {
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
    /// The bird moves by `path[j]` on the j-th frame of the flap (j = 0 the flap itself) for
    /// `path.len()` frames whatever its velocity, then gravity takes over from the last move.
    Path,
}

/// What the top of the screen does to the bird, as far as has been seen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ceiling {
    /// The bird was never seen above the top: plans treat leaving the screen as deadly.
    Unknown,
    /// Moves into the top end at y = 0.
    Clamp,
    /// The bird flew on above the top.
    PassThrough,
    /// A game ended with the bird at the top (or the game said the ceiling killed it).
    Kills,
}

impl Ceiling {
    /// Whether plans must keep the bird's top edge at y ≥ 0 (cautious until seen otherwise).
    pub fn is_deadly(self) -> bool {
        matches!(self, Ceiling::Unknown | Ceiling::Kills)
    }
}

/// The Gaussian effect of one action on the velocity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActionEffect {
    /// Set or add.
    pub kind: EffectKind,
    /// γ ~ N(mean, std).
    pub gamma: Estimate,
    /// Residual sd under the "set" hypothesis (NaN before data).
    pub residual_set: f64,
    /// Residual sd under the "add" hypothesis (NaN before data).
    pub residual_add: f64,
    /// The path's mean moves (kind [`EffectKind::Path`]; empty otherwise).
    pub path: Vec<f64>,
    /// Held-out residual sd on the frames after a flap that the path covers (1..k): of the
    /// path itself, and of gravity acting on the velocity instead (NaN without a path).
    pub residual_path: f64,
    /// See `residual_path`.
    pub residual_gravity_in_path: f64,
    /// Too few flaps were seen to go on past the path's last move to tell where it ends (a
    /// bot that flaps again before a path ends never sees its end). The bird may keep the
    /// last move or the path may stop there: gravity then acts from a velocity in between,
    /// which plans draw (the mean: half the last move). Gravity acting on the last move
    /// alone would imagine a fast path's rise going on for many frames, under which no plan
    /// that lets the path run survives, so the bot would never see where it ends.
    pub path_end_open: bool,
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
    /// What the top of the screen does.
    pub ceiling: Ceiling,
    /// Pipe motion in px per frame, leftwards.
    pub pipe_speed: Estimate,
    /// Where the newest pipe seen is now (it may have left the screen): the next pipe comes
    /// one spacing behind it. None before any pipe.
    pub newest_pipe_x: Option<f64>,
    /// Horizontal distance between consecutive pipes.
    pub pipe_spacing: Estimate,
    /// A pipe is listed (and its gap known) once its left edge is left of this x: the
    /// screen's right edge, unless where new pipes were first seen says otherwise (a game
    /// that lists pipes before they are drawn, or only once they are wholly on screen).
    pub pipe_reveal_x: f64,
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

    /// The mean move (px, the new velocity) on a frame with action `a`, for a bird moving at
    /// `v` whose last flap was `since_flap` frames before this one (0: the frame before),
    /// None if it never flapped. Obeys the known fall cap.
    pub fn next_velocity(&self, v: f64, since_flap: Option<usize>, a: usize) -> f64 {
        let path = &self.flap.path;
        if a == 1 {
            return match self.flap.kind {
                EffectKind::Set => self.flap.gamma.mean,
                EffectKind::Add => v + self.flap.gamma.mean,
                EffectKind::Path => path[0],
            };
        }
        let j = since_flap.map_or(usize::MAX, |s| s.saturating_add(1));
        let mut v = v;
        if self.flap.kind == EffectKind::Path {
            if j < path.len() {
                return path[j];
            }
            if j == path.len() && self.flap.path_end_open {
                v *= 0.5;
            }
        }
        let v = match self.idle.kind {
            EffectKind::Set => self.idle.gamma.mean,
            _ => v + self.idle.gamma.mean,
        };
        self.max_fall.map_or(v, |cap| v.min(cap))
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
            EffectKind::Path => "a path",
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
        if self.flap.kind == EffectKind::Path {
            let moves: Vec<String> = self.flap.path.iter().map(|p| format!("{p:.2}")).collect();
            writeln!(
                f,
                "flap path              {} frames: [{}]{}   [held-out sd on frames 1..{} after a flap: path {:.3}, gravity {:.3}]",
                self.flap.path.len(),
                moves.join(", "),
                if self.flap.path_end_open {
                    ", its end not yet seen"
                } else {
                    ""
                },
                self.flap.path.len() - 1,
                self.flap.residual_path,
                self.flap.residual_gravity_in_path
            )?;
        }
        match self.max_fall {
            Some(v) => writeln!(f, "max fall speed         {v:.3}")?,
            None => writeln!(
                f,
                "max fall speed         not yet confirmed (the fastest fall seen, {:.3}, stands in)",
                self.fastest_fall
            )?,
        }
        let ceiling = match self.ceiling {
            Ceiling::Unknown => "not seen (assumed deadly)",
            Ceiling::Clamp => "clamps the bird",
            Ceiling::PassThrough => "lets the bird fly above",
            Ceiling::Kills => "kills",
        };
        writeln!(f, "top of the screen      {ceiling}")?;
        writeln!(f, "pipe speed             {}", self.pipe_speed)?;
        writeln!(f, "pipe spacing           {}", self.pipe_spacing)?;
        let edge = if self.pipe_reveal_x == self.screen_width {
            " (the screen's right edge)"
        } else {
            ""
        };
        writeln!(f, "pipes listed left of   {:.3}{edge}", self.pipe_reveal_x)?;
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

/// Weak generic defaults, used only until data exists. They describe "a bird that falls
/// and can flap up", not any particular game's constants.
pub(crate) fn default_model() -> FittedModel {
    FittedModel {
        idle: ActionEffect {
            kind: EffectKind::Add,
            gamma: Estimate::default_value(1.0, 0.3),
            residual_set: f64::NAN,
            residual_add: f64::NAN,
            path: Vec::new(),
            residual_path: f64::NAN,
            residual_gravity_in_path: f64::NAN,
            path_end_open: false,
        },
        flap: ActionEffect {
            // Until flaps are measured, assume they accumulate: of the kinds, the one under
            // which flapping again and again is most dangerous (a thrust can fly a bird out
            // of the screen before its second flap is measured).
            kind: EffectKind::Add,
            gamma: Estimate::default_value(-8.0, 1.0),
            residual_set: f64::NAN,
            residual_add: f64::NAN,
            path: Vec::new(),
            residual_path: f64::NAN,
            residual_gravity_in_path: f64::NAN,
            path_end_open: false,
        },
        max_fall: None,
        fastest_fall: 0.0,
        ceiling: Ceiling::Unknown,
        pipe_speed: Estimate::default_value(4.0, 0.0),
        newest_pipe_x: None,
        pipe_spacing: Estimate::default_value(150.0, 0.0),
        pipe_reveal_x: 288.0,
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
