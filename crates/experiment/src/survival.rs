//! Scores as survival times. A game's score is how many pipes the bird survived; a game
//! stopped at the score cap is right-censored (it would have gone on), not a score of `cap`.
//! So settings are compared with the tools made for censored data: Kaplan–Meier curves,
//! median survival with a 95% confidence interval, restricted mean survival up to the cap,
//! the log-rank test between curves and, for settings that share seeds, a paired sign test.

use physics::erfc;

/// One game as a survival time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lifetime {
    /// Pipes passed.
    pub time: f64,
    /// True if the game ended in a crash; false if a cap stopped it (censored).
    pub died: bool,
}

impl Lifetime {
    /// A game that scored `score` and crashed unless it reached `cap`.
    pub fn of_score(score: f64, cap: f64) -> Lifetime {
        Lifetime {
            time: score.min(cap),
            died: score < cap,
        }
    }
}

/// One step of a Kaplan–Meier curve: from `time` on, the estimated fraction still alive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Pipes passed.
    pub time: f64,
    /// Ŝ(time): the fraction of games estimated still alive after `time` pipes.
    pub survival: f64,
    /// Greenwood's variance of log Ŝ, Σ d / (n (n − d)) up to `time` (for the interval).
    pub log_var: f64,
    /// Games still at risk just before `time`.
    pub at_risk: usize,
}

/// The Kaplan–Meier estimate: one step per distinct time at which a game died, starting at
/// Ŝ = 1. Censored games leave the risk set without a step.
pub fn kaplan_meier(games: &[Lifetime]) -> Vec<Step> {
    let mut sorted = games.to_vec();
    // Deaths before censorings at the same time: a game censored at t was alive at t.
    sorted.sort_by(|a, b| a.time.total_cmp(&b.time).then(b.died.cmp(&a.died)));
    let mut steps = Vec::new();
    let (mut survival, mut log_var) = (1.0, 0.0);
    let mut at_risk = sorted.len();
    let mut i = 0;
    while i < sorted.len() {
        let t = sorted[i].time;
        let same = sorted[i..].iter().take_while(|g| g.time == t).count();
        let deaths = sorted[i..i + same].iter().filter(|g| g.died).count();
        if deaths > 0 {
            let (n, d) = (at_risk as f64, deaths as f64);
            survival *= 1.0 - d / n;
            if n > d {
                log_var += d / (n * (n - d));
            } else {
                log_var = f64::INFINITY;
            }
            steps.push(Step {
                time: t,
                survival,
                log_var,
                at_risk,
            });
        }
        at_risk -= same;
        i += same;
    }
    steps
}

/// Ŝ(t) of a curve from [`kaplan_meier`].
pub fn survival_at(curve: &[Step], t: f64) -> f64 {
    curve
        .iter()
        .take_while(|s| s.time <= t)
        .last()
        .map_or(1.0, |s| s.survival)
}

/// Median survival and its 95% confidence interval (Brookmeyer–Crowley with the log–log
/// transform). `None` where the curve never falls to (or its band never reaches) one half:
/// the median lies beyond the cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Median {
    /// Smallest time with Ŝ ≤ 0.5.
    pub median: Option<f64>,
    /// The lower end of the CI: the first time at which the band's lower bound falls to 0.5.
    pub lower: Option<f64>,
    /// The upper end of the CI: the first time at which the band's upper bound falls to 0.5
    /// (None: beyond the cap).
    pub upper: Option<f64>,
}

/// The band of Ŝ at one step, from the log–log transform (stays within [0, 1]).
fn band(step: &Step) -> (f64, f64) {
    let s = step.survival;
    if s <= 0.0 || s >= 1.0 || !step.log_var.is_finite() {
        return (s, s);
    }
    let ln_s = s.ln();
    let half = 1.96 * step.log_var.sqrt() / ln_s.abs();
    // ŝ^exp(±z σ / |ln ŝ|): exp(+…) gives the lower bound.
    (s.powf((half).exp()), s.powf((-half).exp()))
}

/// The median of `curve` with its 95% interval.
pub fn median(curve: &[Step]) -> Median {
    let first = |pred: &dyn Fn(&Step) -> bool| curve.iter().find(|s| pred(s)).map(|s| s.time);
    Median {
        median: first(&|s| s.survival <= 0.5),
        lower: first(&|s| band(s).0 <= 0.5),
        upper: first(&|s| band(s).1 <= 0.5),
    }
}

/// Restricted mean survival up to `tau`: the area under Ŝ from 0 to `tau`, the mean score had
/// every game been capped at `tau` (what a capped mean estimates without the censoring bias).
pub fn restricted_mean(curve: &[Step], tau: f64) -> f64 {
    let (mut area, mut t, mut s) = (0.0, 0.0, 1.0);
    for step in curve.iter().take_while(|st| st.time <= tau) {
        area += s * (step.time - t);
        t = step.time;
        s = step.survival;
    }
    area + s * (tau - t).max(0.0)
}

/// The log-rank test of two groups: its χ² statistic (1 degree of freedom) and p-value.
pub fn log_rank(a: &[Lifetime], b: &[Lifetime]) -> (f64, f64) {
    let mut times: Vec<f64> = a
        .iter()
        .chain(b)
        .filter(|g| g.died)
        .map(|g| g.time)
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let (mut observed_minus_expected, mut variance) = (0.0, 0.0);
    for t in times {
        let at_risk = |g: &[Lifetime]| g.iter().filter(|x| x.time >= t).count() as f64;
        let deaths = |g: &[Lifetime]| g.iter().filter(|x| x.died && x.time == t).count() as f64;
        let (na, nb) = (at_risk(a), at_risk(b));
        let (da, db) = (deaths(a), deaths(b));
        let (n, d) = (na + nb, da + db);
        if n < 2.0 {
            continue;
        }
        observed_minus_expected += da - d * na / n;
        variance += d * (na / n) * (nb / n) * (n - d) / (n - 1.0);
    }
    if variance <= 0.0 {
        return (0.0, 1.0);
    }
    let chi2 = observed_minus_expected.powi(2) / variance;
    (chi2, chi2_1_p(chi2))
}

/// P(χ²₁ ≥ x) = erfc(√(x/2)).
pub fn chi2_1_p(x: f64) -> f64 {
    erfc((x / 2.0).sqrt())
}

/// A paired comparison of two settings over the same seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// Seeds on which `a` provably outlived `b` (`b` died first).
    pub a_better: usize,
    /// Seeds on which `b` provably outlived `a`.
    pub b_better: usize,
    /// Seeds that do not tell (a tie, or both censored, or the shorter one censored).
    pub undecided: usize,
    /// Two-sided exact sign-test p-value over the decided seeds.
    pub p: f64,
}

/// `lives` as a run stopped at `cap` would have seen them: a game still alive at `cap` is
/// censored there. Settings played to different caps are compared at the lower one.
pub fn censor_at(lives: &[Lifetime], cap: f64) -> Vec<Lifetime> {
    lives
        .iter()
        .map(|l| {
            if l.time >= cap {
                Lifetime {
                    time: cap,
                    died: false,
                }
            } else {
                *l
            }
        })
        .collect()
}

/// How a setting `a` compares with `b` at the 5% level, from the log-rank test and the paired
/// sign test (either may decide; the restricted means give the direction). Both are first
/// censored at `cap` (the lower of their caps when they differ).
pub fn compare(a: &[Lifetime], b: &[Lifetime], cap: f64) -> Comparison {
    let (a, b) = (&censor_at(a, cap)[..], &censor_at(b, cap)[..]);
    let (_, log_rank_p) = log_rank(a, b);
    let paired = (a.len() == b.len()).then(|| paired_sign_test(a, b));
    let paired_p = paired.map_or(1.0, |p| p.p);
    let (ra, rb) = (
        restricted_mean(&kaplan_meier(a), cap),
        restricted_mean(&kaplan_meier(b), cap),
    );
    let significant = log_rank_p < 0.05 || paired_p < 0.05;
    let outcome = if significant && ra > rb {
        Outcome::Better
    } else if significant && ra < rb {
        Outcome::Worse
    } else {
        Outcome::CannotTell
    };
    Comparison {
        outcome,
        log_rank_p,
        paired_p,
    }
}

/// The verdict of [`compare`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// `a` survives longer, significantly.
    Better,
    /// `a` dies sooner, significantly.
    Worse,
    /// No significant difference at this number of games and this cap.
    CannotTell,
}

/// [`compare`]'s verdict and the p-values behind it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// The verdict.
    pub outcome: Outcome,
    /// The log-rank test's p-value.
    pub log_rank_p: f64,
    /// The paired sign test's p-value (1 when the settings have different game counts).
    pub paired_p: f64,
}

/// The sign test on per-seed outcomes: game k of each setting has the same seed, so each seed
/// is one comparison; a seed counts for the setting that provably lived longer.
pub fn paired_sign_test(a: &[Lifetime], b: &[Lifetime]) -> Paired {
    let (mut a_better, mut b_better, mut undecided) = (0, 0, 0);
    for (x, y) in a.iter().zip(b) {
        if x.time > y.time && y.died {
            a_better += 1;
        } else if y.time > x.time && x.died {
            b_better += 1;
        } else {
            undecided += 1;
        }
    }
    Paired {
        a_better,
        b_better,
        undecided,
        p: sign_test_p(a_better, b_better),
    }
}

/// Two-sided exact binomial p-value of `k` successes against `m` (p = ½).
fn sign_test_p(k: usize, m: usize) -> f64 {
    let n = k + m;
    if n == 0 {
        return 1.0;
    }
    let lo = k.min(m);
    // P(X ≤ lo) for X ~ Bin(n, ½), summed in logs to stay finite for large n.
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0; // ln C(n, 0)
    let mut tail = 0.0;
    for i in 0..=lo {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_choose + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn died(t: f64) -> Lifetime {
        Lifetime {
            time: t,
            died: true,
        }
    }
    fn censored(t: f64) -> Lifetime {
        Lifetime {
            time: t,
            died: false,
        }
    }

    #[test]
    fn kaplan_meier_matches_a_hand_computed_curve() {
        // Deaths at 1, 3, 3; censored at 2 and 4 (6 games, one more death at 5).
        let games = [
            died(1.0),
            censored(2.0),
            died(3.0),
            died(3.0),
            censored(4.0),
            died(5.0),
        ];
        let km = kaplan_meier(&games);
        let s: Vec<(f64, f64)> = km.iter().map(|s| (s.time, s.survival)).collect();
        // 1: 5/6; 3: 5/6 · (1 − 2/4) = 5/12; 5: 5/12 · (1 − 1/1) = 0.
        assert_eq!(s.len(), 3);
        assert!((s[0].1 - 5.0 / 6.0).abs() < 1e-12);
        assert!((s[1].1 - 5.0 / 12.0).abs() < 1e-12);
        assert_eq!(s[2], (5.0, 0.0));
        assert_eq!(km[1].at_risk, 4);
        // Greenwood: 1/(6·5) + 2/(4·2).
        assert!((km[1].log_var - (1.0 / 30.0 + 2.0 / 8.0)).abs() < 1e-12);
        assert_eq!(survival_at(&km, 0.5), 1.0);
        assert_eq!(survival_at(&km, 2.5), 5.0 / 6.0);
        assert_eq!(median(&km).median, Some(3.0));
    }

    #[test]
    fn without_censoring_the_restricted_mean_is_the_mean() {
        let scores = [3.0, 7.0, 7.0, 12.0, 40.0];
        let games: Vec<Lifetime> = scores
            .iter()
            .map(|&s| Lifetime::of_score(s, 100.0))
            .collect();
        let km = kaplan_meier(&games);
        let mean = scores.iter().sum::<f64>() / 5.0;
        assert!((restricted_mean(&km, 100.0) - mean).abs() < 1e-9);
        // Capped at 10, every game counts as min(score, 10).
        let capped: f64 = scores.iter().map(|s| s.min(10.0)).sum::<f64>() / 5.0;
        assert!((restricted_mean(&km, 10.0) - capped).abs() < 1e-9);
    }

    #[test]
    fn games_at_the_cap_are_censored_and_keep_the_median_open() {
        let games: Vec<Lifetime> = [1000.0, 1000.0, 1000.0, 50.0]
            .iter()
            .map(|&s| Lifetime::of_score(s, 1000.0))
            .collect();
        assert!(!games[0].died && games[3].died);
        let km = kaplan_meier(&games);
        assert_eq!(km.len(), 1);
        let m = median(&km);
        assert_eq!((m.median, m.upper), (None, None));
        assert!((restricted_mean(&km, 1000.0) - (50.0 + 0.75 * 950.0)).abs() < 1e-9);
    }

    #[test]
    fn the_median_interval_brackets_the_median() {
        let games: Vec<Lifetime> = (1..=40).map(|i| died(i as f64)).collect();
        let m = median(&kaplan_meier(&games));
        let (lo, mid, hi) = (m.lower.unwrap(), m.median.unwrap(), m.upper.unwrap());
        assert!(lo < mid && mid < hi, "{lo} {mid} {hi}");
        assert_eq!(mid, 20.0);
    }

    #[test]
    fn log_rank_separates_different_curves_and_not_equal_ones() {
        let short: Vec<Lifetime> = (1..=20).map(|i| died(i as f64)).collect();
        let long: Vec<Lifetime> = (1..=20).map(|i| died(10.0 * i as f64)).collect();
        let (chi2, p) = log_rank(&short, &long);
        assert!(chi2 > 10.0 && p < 0.01, "{chi2} {p}");
        let (chi2, p) = log_rank(&short, &short);
        assert!(chi2.abs() < 1e-12 && (p - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_chi_square_tail_matches_known_values() {
        // χ²₁ = 3.841 is the 5% point.
        assert!((chi2_1_p(3.841_459) - 0.05).abs() < 1e-5);
    }

    #[test]
    fn compare_needs_significance_and_takes_the_direction_from_the_restricted_means() {
        let short: Vec<Lifetime> = (1..=20).map(|i| died(i as f64)).collect();
        let capped: Vec<Lifetime> = (0..20).map(|_| censored(100.0)).collect();
        assert_eq!(compare(&capped, &short, 100.0).outcome, Outcome::Better);
        assert_eq!(compare(&short, &capped, 100.0).outcome, Outcome::Worse);
        // Every game at the cap on both sides: nothing separates them.
        assert_eq!(
            compare(&capped, &capped, 100.0).outcome,
            Outcome::CannotTell
        );
        // Interleaved lifetimes: the curves cannot be told apart.
        let odd: Vec<Lifetime> = (0..10).map(|i| died((2 * i + 1) as f64)).collect();
        let even: Vec<Lifetime> = (0..10).map(|i| died((2 * i + 2) as f64)).collect();
        let c = compare(&odd, &even, 100.0);
        assert!(c.log_rank_p > 0.5, "{c:?}");
    }

    #[test]
    fn the_paired_sign_test_counts_only_what_each_seed_proves() {
        let a = [died(10.0), censored(100.0), died(5.0), censored(100.0)];
        let b = [died(3.0), died(40.0), died(9.0), censored(100.0)];
        let r = paired_sign_test(&a, &b);
        assert_eq!((r.a_better, r.b_better, r.undecided), (2, 1, 1));
        // 10 wins of 10: p = 2 · 2⁻¹⁰.
        let wins: Vec<Lifetime> = (0..10).map(|_| censored(100.0)).collect();
        let losses: Vec<Lifetime> = (0..10).map(|_| died(1.0)).collect();
        let r = paired_sign_test(&wins, &losses);
        assert!((r.p - 2.0 / 1024.0).abs() < 1e-12);
        assert_eq!(sign_test_p(3, 3), 1.0);
    }
}
