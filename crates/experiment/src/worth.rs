//! The CNN's worth in samples: for PB-CNN at N = k, the N at which PB-Uniform survives as
//! long (restricted mean survival up to the cap), interpolated on log N, with a paired
//! bootstrap interval over games. "PB-CNN at N = k matches PB-Uniform at N ≈ m" is the
//! paper's claim stated without wall clocks.

use crate::survival::{self, Lifetime};
use flappy::splitmix64;
use serde::{Deserialize, Serialize};

/// Where a target value falls on a measured curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Equivalent {
    /// The curve reaches the target at this N (interpolated on log N).
    At(f64),
    /// Already exceeded at the smallest N measured (this one).
    Below(f64),
    /// Never reached up to the largest N measured (this one).
    Beyond(f64),
}

impl Equivalent {
    /// The N, or the end of the axis it lies beyond.
    pub fn value(self) -> f64 {
        match self {
            Equivalent::At(n) | Equivalent::Below(n) | Equivalent::Beyond(n) => n,
        }
    }

    /// "≈ 37", "≤ 1", "> 1024".
    pub fn describe(self) -> String {
        match self {
            Equivalent::At(n) => format!("≈ {}", round_n(n)),
            Equivalent::Below(n) => format!("≤ {}", round_n(n)),
            Equivalent::Beyond(n) => format!("> {}", round_n(n)),
        }
    }
}

fn round_n(n: f64) -> String {
    if n >= 10.0 {
        format!("{n:.0}")
    } else {
        format!("{n:.1}")
    }
}

/// The N at which the curve `ys` (measured at `ns`, ascending) first reaches `target`:
/// linear on log N between the two measured points that bracket it, on the running maximum
/// of `ys` (more plans never hurt in expectation, so a dip from sampling noise must not give
/// two answers).
pub fn equivalent_n(ns: &[f64], ys: &[f64], target: f64) -> Equivalent {
    assert_eq!(ns.len(), ys.len(), "one value per N");
    let Some(&first) = ns.first() else {
        return Equivalent::Beyond(0.0);
    };
    let mut best = f64::NEG_INFINITY;
    let running: Vec<f64> = ys
        .iter()
        .map(|&y| {
            best = best.max(y);
            best
        })
        .collect();
    if target < running[0] {
        return Equivalent::Below(first);
    }
    match running.iter().position(|&y| y >= target) {
        None => Equivalent::Beyond(*ns.last().unwrap_or(&first)),
        Some(0) => Equivalent::At(first),
        Some(i) => {
            let (y0, y1) = (running[i - 1], running[i]);
            let (l0, l1) = (ns[i - 1].ln(), ns[i].ln());
            let f = if y1 > y0 {
                (target - y0) / (y1 - y0)
            } else {
                1.0
            };
            Equivalent::At((l0 + f * (l1 - l0)).exp())
        }
    }
}

/// One row of the worth table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Worth {
    /// Planner mode.
    pub mode: String,
    /// PB-CNN's N.
    pub cnn_n: f64,
    /// PB-CNN's restricted mean survival there.
    pub cnn_rmst: f64,
    /// PB-Uniform's N with the same survival.
    pub uniform_n: Equivalent,
    /// 2.5% bootstrap quantile of that N.
    pub low: f64,
    /// 97.5% bootstrap quantile.
    pub high: f64,
}

impl Worth {
    /// uniform_n / cnn_n.
    pub fn ratio(&self) -> f64 {
        self.uniform_n.value() / self.cnn_n
    }
}

fn rmst(lives: &[Lifetime], cap: f64) -> f64 {
    survival::restricted_mean(&survival::kaplan_meier(lives), cap)
}

/// The worth rows for one mode: `cnn` and `uniform` are (N, lifetimes in game order) sorted
/// by N, all with the same games (game k has the same seed everywhere); `cap` is their cap.
/// The interval resamples games with replacement `resamples` times, the same games for every
/// setting (seeded by `seed`).
pub fn worth(
    mode: &str,
    cnn: &[(f64, Vec<Lifetime>)],
    uniform: &[(f64, Vec<Lifetime>)],
    cap: f64,
    resamples: usize,
    seed: u64,
) -> Vec<Worth> {
    let ns: Vec<f64> = uniform.iter().map(|(n, _)| *n).collect();
    let games = uniform
        .iter()
        .chain(cnn)
        .map(|(_, l)| l.len())
        .min()
        .unwrap_or(0);
    let u_rmst: Vec<f64> = uniform.iter().map(|(_, l)| rmst(l, cap)).collect();
    // The resampled game indices, shared by every setting.
    let draws: Vec<Vec<usize>> = (0..resamples)
        .map(|b| {
            (0..games)
                .map(|j| {
                    let h = splitmix64(seed ^ splitmix64(((b as u64) << 32) | j as u64));
                    (h % games.max(1) as u64) as usize
                })
                .collect()
        })
        .collect();
    let pick = |l: &[Lifetime], idx: &[usize]| -> Vec<Lifetime> {
        idx.iter().filter_map(|&i| l.get(i).copied()).collect()
    };
    let u_boot: Vec<Vec<f64>> = draws
        .iter()
        .map(|idx| {
            uniform
                .iter()
                .map(|(_, l)| rmst(&pick(l, idx), cap))
                .collect()
        })
        .collect();
    cnn.iter()
        .map(|(k, lives)| {
            let target = rmst(lives, cap);
            let point = equivalent_n(&ns, &u_rmst, target);
            let mut boot: Vec<f64> = draws
                .iter()
                .zip(&u_boot)
                .map(|(idx, u)| equivalent_n(&ns, u, rmst(&pick(lives, idx), cap)).value())
                .collect();
            boot.sort_by(f64::total_cmp);
            let q = |p: f64| {
                if boot.is_empty() {
                    point.value()
                } else {
                    boot[((boot.len() - 1) as f64 * p).round() as usize]
                }
            };
            Worth {
                mode: mode.into(),
                cnn_n: *k,
                cnn_rmst: target,
                uniform_n: point,
                low: q(0.025),
                high: q(0.975),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ns() -> Vec<f64> {
        (0..=10).map(|k| f64::from(1u32 << k)).collect()
    }

    #[test]
    fn interpolation_recovers_a_synthetic_curve() {
        // y = 10·log2 N: PB-CNN at k with the survival PB-Uniform has at 4k is worth 4×.
        let ns = ns();
        let ys: Vec<f64> = ns.iter().map(|n| 10.0 * n.log2()).collect();
        for k in [1.0f64, 3.0, 16.0, 100.0, 256.0] {
            let target = 10.0 * (4.0 * k).log2();
            match equivalent_n(&ns, &ys, target) {
                Equivalent::At(m) => assert!((m - 4.0 * k).abs() < 1e-9 * m, "{k}: {m}"),
                other => panic!("{k}: {other:?}"),
            }
        }
        assert_eq!(equivalent_n(&ns, &ys, -1.0), Equivalent::Below(1.0));
        assert_eq!(equivalent_n(&ns, &ys, 0.0), Equivalent::At(1.0));
        assert_eq!(equivalent_n(&ns, &ys, 101.0), Equivalent::Beyond(1024.0));
        // A dip: the running maximum decides, so the first N that reached 20 (N = 4) wins.
        let dip = [0.0, 10.0, 20.0, 5.0, 30.0];
        assert_eq!(equivalent_n(&ns[..5], &dip, 20.0), Equivalent::At(4.0));
        // The running best is 20 up to N = 8 and 30 at N = 16: 25 is halfway on log N, √128.
        match equivalent_n(&ns[..5], &dip, 25.0) {
            Equivalent::At(m) => assert!((m - 128f64.sqrt()).abs() < 1e-9, "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn worth_of_identical_settings_is_one_and_its_interval_covers_it() {
        // PB-Uniform survives 2·log2(N)+noise pipes per game; PB-CNN at k plays exactly the
        // games of PB-Uniform at 4k.
        let lives = |n: f64| -> Vec<Lifetime> {
            (0..20)
                .map(|g| Lifetime {
                    time: (2.0 * n.log2() + f64::from(g % 5)).floor(),
                    died: true,
                })
                .collect()
        };
        let uniform: Vec<(f64, Vec<Lifetime>)> = ns().into_iter().map(|n| (n, lives(n))).collect();
        let cnn: Vec<(f64, Vec<Lifetime>)> = [2.0, 8.0, 64.0]
            .into_iter()
            .map(|k| (k, lives(4.0 * k)))
            .collect();
        let rows = worth("paper", &cnn, &uniform, 1000.0, 200, 3);
        assert_eq!(rows.len(), 3);
        for r in &rows {
            let m = r.uniform_n.value();
            assert!((m / (4.0 * r.cnn_n) - 1.0).abs() < 1e-6, "{r:?}");
            assert!((r.ratio() - 4.0).abs() < 1e-6);
            assert!(r.low <= m && m <= r.high, "{r:?}");
        }
        // Same seed, same interval.
        assert_eq!(rows, worth("paper", &cnn, &uniform, 1000.0, 200, 3));
    }
}
