//! A plan as the search keeps it (everything that determines its rollout, so the best can be
//! replayed for their actions instead of storing every plan's actions) and the outcome of
//! simulating it: what the search draws and the tally ranks.

use crate::sampling::{FastRng, MAX_ACTIONS};

/// Where a plan's actions come from, besides Categorical(θ).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Source {
    /// All actions ~ Categorical(θ).
    Sampled,
    /// A carried plan (its index) is followed while it lasts.
    Carried(usize),
}

/// Most single-action changes a refined plan accumulates.
pub(crate) const MAX_FLIPS: usize = 6;

/// Everything that determines a rollout, so the best ones can be replayed for their actions
/// instead of storing every plan's actions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plan {
    pub(crate) rng: FastRng,
    pub(crate) cdf: [u64; MAX_ACTIONS],
    pub(crate) h: usize,
    pub(crate) source: Source,
    /// The first action, forced (paired samples).
    pub(crate) first: Option<u8>,
    /// Steps after this one are the pilot's ([`Options::pilot`]; usize::MAX: none).
    pub(crate) prefix: usize,
    /// Steps (ascending, 1-based) whose action is changed to the next one (refinement).
    pub(crate) flips: [u16; MAX_FLIPS],
    pub(crate) flip_count: u8,
}

impl Plan {
    /// This plan with the action at `step` changed, or None if it has no room for a change.
    pub(crate) fn with_flip(&self, step: usize) -> Option<Plan> {
        let n = usize::from(self.flip_count);
        let step = u16::try_from(step).ok()?;
        if n == MAX_FLIPS || self.flips[..n].contains(&step) {
            return None;
        }
        let mut out = *self;
        let at = out.flips[..n].partition_point(|&f| f < step);
        out.flips.copy_within(at..n, at + 1);
        out.flips[at] = step;
        out.flip_count += 1;
        Some(out)
    }
}

/// The outcome of simulating one plan.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Outcome {
    pub(crate) plan: Plan,
    pub(crate) first: usize,
    /// Steps survived before the collision (h if survived).
    pub(crate) steps: usize,
    /// Steps before the plan first came within an obstacle's margin (at most `steps`).
    pub(crate) clear: usize,
    /// The smallest clearance while alive, in margins: at most 1 unless
    /// [`Options::prefer_room`](crate::Options::prefer_room).
    pub(crate) closest: f64,
    pub(crate) survived: bool,
    pub(crate) counts: [u32; MAX_ACTIONS],
}

impl Outcome {
    /// Survival plus clear survival: what the quantile rule and the longest-survival
    /// fallback rank plans by (2 · steps in a world without margins).
    #[inline]
    pub(crate) fn score(&self) -> usize {
        self.steps + self.clear
    }

    /// The score with the closest approach as a fraction below one: of two plans with the
    /// same score, the one that kept more room. Approaches inside the margin fill [0, ½),
    /// clear ones (a contact c ≥ 1) ½ + 0.49 · (1 − 1/c), so the fraction stays below one.
    #[inline]
    pub(crate) fn value(&self) -> f64 {
        let c = self.closest.max(0.0);
        let fraction = if c <= 1.0 {
            0.5 * c
        } else {
            0.5 + 0.49 * (1.0 - 1.0 / c)
        };
        self.score() as f64 + fraction
    }
}
