//! What the outcomes of a decision say about each first action, and how it chooses.

use crate::plan::{Outcome, Plan};
use crate::sampling::MAX_ACTIONS;
use crate::{DecisionRule, Fallback, Options};

/// What the outcomes say about each first action.
pub(crate) struct Tally {
    pub(crate) k: usize,
    pub(crate) trials: [u64; MAX_ACTIONS],
    pub(crate) survivors: [u64; MAX_ACTIONS],
    /// Highest value per first action.
    pub(crate) longest: [f64; MAX_ACTIONS],
    /// Sum of scores per first action.
    pub(crate) scores: [u64; MAX_ACTIONS],
    /// `lived[a · (top + 1) + s]`: plans with first action a that scored exactly s.
    pub(crate) lived: Vec<u64>,
    /// Highest score possible: 2 · cap.
    pub(crate) top: usize,
    pub(crate) samples: u64,
    pub(crate) survivors_total: u64,
    pub(crate) plan_steps: u64,
    /// Per first action, the best-scoring plans (score, plan), best first; ties keep the
    /// earlier plan.
    pub(crate) best: Vec<Vec<(f64, Plan)>>,
    pub(crate) keep: usize,
    /// The best plans over all first actions, with their first action fixed and the step
    /// before they first crashed or came close: the parents of refined plans.
    pub(crate) elite: Vec<(f64, (Plan, usize))>,
    /// Per first action, the most noise draws one of its best plans survived
    /// ([`Options::noise_draws`]; None: not checked).
    pub(crate) noisy_survivors: Option<[u64; MAX_ACTIONS]>,
}

impl Tally {
    pub(crate) fn new(k: usize, cap: usize, keep: usize) -> Tally {
        Tally {
            k,
            trials: [0; MAX_ACTIONS],
            survivors: [0; MAX_ACTIONS],
            longest: [0.0; MAX_ACTIONS],
            scores: [0; MAX_ACTIONS],
            lived: vec![0; k * (2 * cap + 1)],
            top: 2 * cap,
            samples: 0,
            survivors_total: 0,
            plan_steps: 0,
            best: vec![Vec::with_capacity(keep + 1); k],
            keep,
            elite: Vec::with_capacity(ELITE + 1),
            noisy_survivors: None,
        }
    }

    // Inline: it runs once per outcome inside the generic search, so it belongs in each
    // simulator's instantiation; as a call, `pbbot bench` moved by 10% with unrelated changes
    // to the binary (whichever codegen unit it landed in).
    #[inline]
    pub(crate) fn absorb(&mut self, o: &Outcome) {
        let a = o.first;
        self.samples += 1;
        self.plan_steps += o.steps as u64 + u64::from(!o.survived);
        let score = o.score();
        self.trials[a] += 1;
        self.scores[a] += score as u64;
        self.longest[a] = self.longest[a].max(o.value());
        self.lived[a * (self.top + 1) + score.min(self.top)] += 1;
        if o.survived {
            self.survivors[a] += 1;
            self.survivors_total += 1;
        }
        keep_best(&mut self.best[a], self.keep, o.value(), o.plan);
        let parent = Plan {
            first: Some(a as u8),
            ..o.plan
        };
        // Where the plan first crashed or came close: a change before it can save it.
        keep_best(&mut self.elite, ELITE, o.value(), (parent, o.clear));
    }

    pub(crate) fn mean_score(&self, a: usize) -> f64 {
        self.scores[a] as f64 / self.trials[a].max(1) as f64
    }

    pub(crate) fn rate(&self, a: usize) -> f64 {
        self.survivors[a] as f64 / self.trials[a].max(1) as f64
    }

    /// The chosen action, and whether no plan survived.
    pub(crate) fn choose(&self, opts: &Options, h: usize) -> (usize, bool) {
        let fell_back = self.survivors_total == 0;
        let by = |value: &dyn Fn(usize) -> [f64; 3]| argmax_by(self.k, value);
        let action = match (opts.decision, fell_back) {
            (DecisionRule::Quantile, _) => {
                let reach = self.quantile_score(opts.quantile.max(1), h);
                by(&|a| {
                    let reached: u64 = self.lived_by(a)[reach..].iter().sum();
                    [
                        reached as f64 / self.trials[a].max(1) as f64,
                        self.mean_score(a),
                        0.0,
                    ]
                })
            }
            (_, true) => match opts.fallback {
                Fallback::Idle => 0,
                Fallback::Longest => by(&|a| [self.longest[a], self.mean_score(a), 0.0]),
            },
            (DecisionRule::Count, false) => by(&|a| [self.survivors[a] as f64, 0.0, 0.0]),
            (DecisionRule::Rate, false) => by(&|a| [self.rate(a), 0.0, 0.0]),
            (DecisionRule::Longest, false) => match &self.noisy_survivors {
                // Of first actions whose best plans tie, the one whose plans the noise spares.
                Some(noisy) => by(&|a| [self.longest[a], noisy[a] as f64, self.rate(a)]),
                None => by(&|a| [self.longest[a], self.rate(a), 0.0]),
            },
        };
        (action, fell_back)
    }

    /// Plans with first action `a` by score.
    pub(crate) fn lived_by(&self, a: usize) -> &[u64] {
        &self.lived[a * (self.top + 1)..(a + 1) * (self.top + 1)]
    }

    /// H*: the highest score that at least `k` plans reached, at most 2h (carried plans may
    /// have run longer than h; they count as reaching 2h).
    pub(crate) fn quantile_score(&self, k: usize, h: usize) -> usize {
        let best = (2 * h).min(self.top);
        let mut at_least: u64 = (0..self.k)
            .map(|a| self.lived_by(a)[best..].iter().sum::<u64>())
            .sum();
        let mut score = best;
        while at_least < k as u64 && score > 0 {
            score -= 1;
            at_least += (0..self.k).map(|a| self.lived_by(a)[score]).sum::<u64>();
        }
        score
    }
}

/// Plans kept as parents for refinement.
pub(crate) const ELITE: usize = 16;

/// Inserts (value, plan) into `best` (sorted best first, at most `keep` long) if it belongs.
pub(crate) fn keep_best<T>(best: &mut Vec<(f64, T)>, keep: usize, score: f64, plan: T) {
    if best.len() < keep || best.last().is_some_and(|(s, _)| score > *s) {
        let at = best.partition_point(|(s, _)| *s >= score);
        best.insert(at, (score, plan));
        best.truncate(keep);
    }
}

/// The action whose `value` is largest, compared lexicographically; ties go to the lowest
/// index (action 0, "do nothing").
fn argmax_by(k: usize, value: &dyn Fn(usize) -> [f64; 3]) -> usize {
    let mut best = 0;
    let mut best_value = value(0);
    for a in 1..k {
        let v = value(a);
        // Plain compares: a NaN never wins.
        let mut wins = false;
        for (x, y) in v.iter().zip(&best_value) {
            if x != y {
                wins = x > y;
                break;
            }
        }
        if wins {
            best = a;
            best_value = v;
        }
    }
    best
}

/// Index of the largest value; ties go to the lowest index (action 0, "do nothing").
pub fn argmax(values: &[f64]) -> usize {
    argmax_by(values.len(), &|i| [values[i], 0.0, 0.0])
}
