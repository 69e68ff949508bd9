//! The probabilistic program's distributions: Dirichlet, Categorical and Gaussian draws on a
//! small fast RNG.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Gamma, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The RNG of every rollout: Xoshiro256++ (fast, 256-bit state, stable across platforms).
pub type FastRng = Xoshiro256PlusPlus;

/// Most actions a [`crate::Simulator`] may have.
pub const MAX_ACTIONS: usize = 8;

/// An RNG for sample `index` of a decision seeded with `seed`: each sample's randomness
/// depends only on these two numbers, never on which thread drew it.
pub fn sample_rng(seed: u64, index: u64) -> FastRng {
    FastRng::seed_from_u64(flappy::splitmix64(
        seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    ))
}

/// A uniform draw in [0, 1) from the top 53 bits.
#[inline(always)]
pub fn uniform(rng: &mut FastRng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A draw of N(mean, std); no RNG use when `std` is 0, so noiseless models cost nothing.
#[inline(always)]
pub fn gaussian(rng: &mut FastRng, mean: f64, std: f64) -> f64 {
    if std > 0.0 {
        let z: f64 = StandardNormal.sample(rng);
        mean + std * z
    } else {
        mean
    }
}

/// θ ~ Dirichlet(α), written into `theta[..alpha.len()]`, via normalised Gamma(α_i, 1) draws.
pub fn dirichlet(rng: &mut FastRng, alpha: &[f64], theta: &mut [f64]) {
    let mut total = 0.0;
    for (a, t) in alpha.iter().zip(theta.iter_mut()) {
        // α_i > 0 is guaranteed by the planner (priors are floored).
        let g = Gamma::new(*a, 1.0).expect("Dirichlet parameter must be positive and finite");
        *t = g.sample(rng);
        total += *t;
    }
    if total > 0.0 && total.is_finite() {
        for t in theta.iter_mut().take(alpha.len()) {
            *t /= total;
        }
    } else {
        // All Gamma draws underflowed (tiny α): fall back to the mean θ = α / Σα.
        let sum: f64 = alpha.iter().sum();
        for (a, t) in alpha.iter().zip(theta.iter_mut()) {
            *t = a / sum;
        }
    }
}

/// θ as cumulative thresholds on a raw 64-bit draw, for [`categorical`]: action i is drawn
/// when `thresholds[i−1] <= r < thresholds[i]`. Integer compares keep the hot loop free of
/// float conversions.
pub fn cumulative(theta: &[f64], thresholds: &mut [u64; MAX_ACTIONS]) {
    let total: f64 = theta.iter().sum();
    let mut acc = 0.0;
    for (i, t) in theta.iter().enumerate() {
        acc += t;
        // 2^64 · acc/total, saturating; the last action takes everything above.
        thresholds[i] = ((acc / total) * 18_446_744_073_709_551_616.0) as u64;
    }
    thresholds[theta.len() - 1] = u64::MAX;
}

/// An action index ~ Categorical(θ) given θ's thresholds over `k` actions.
#[inline(always)]
pub fn categorical(rng: &mut FastRng, thresholds: &[u64; MAX_ACTIONS], k: usize) -> usize {
    let r = rng.next_u64();
    let mut a = 0;
    while a + 1 < k && r >= thresholds[a] {
        a += 1;
    }
    a
}
