//! The probabilistic program's distributions: Dirichlet, Categorical and Gaussian draws on a
//! small fast RNG.

use rand::{Rng, TryRng};
use rand_distr::{Distribution, Gamma, StandardNormal};
use std::convert::Infallible;

/// The RNG of every rollout: SplitMix64, one 64-bit word of state. Starting a plan costs one
/// hash of (decision seed, sample index) and a draw costs an add and a mix, which matters
/// because a plan lives only a few steps; SplitMix64 passes BigCrush and is stable across
/// platforms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FastRng {
    state: u64,
}

impl FastRng {
    /// An RNG whose stream is a function of `seed` alone.
    pub fn new(seed: u64) -> FastRng {
        FastRng {
            state: flappy::splitmix64(seed),
        }
    }
}

impl TryRng for FastRng {
    type Error = Infallible;

    #[inline(always)]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.next_u64() >> 32) as u32)
    }

    #[inline(always)]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Ok(z ^ (z >> 31))
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let bytes = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&bytes[..chunk.len()]);
        }
        Ok(())
    }
}

/// Most actions a [`crate::Simulator`] may have.
pub const MAX_ACTIONS: usize = 8;

/// An RNG for sample `index` of a decision seeded with `seed`: each sample's randomness
/// depends only on these two numbers, never on which thread drew it.
#[inline]
pub fn sample_rng(seed: u64, index: u64) -> FastRng {
    FastRng::new(seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03))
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

/// Draws θ ~ Dirichlet(α) by normalised Gamma(α_i, 1) draws. The Gamma distributions are built
/// once per α (α changes only when a plan survives), and α_i = 1, the uniform prior's value,
/// is drawn as Exp(1) = −ln U without the general Gamma sampler.
#[derive(Clone, Debug)]
pub struct Dirichlet {
    gammas: Vec<Option<Gamma<f64>>>,
    mean: Vec<f64>,
}

impl Dirichlet {
    /// The distribution for `alpha` (every entry positive and finite).
    pub fn new(alpha: &[f64]) -> Dirichlet {
        let sum: f64 = alpha.iter().sum();
        Dirichlet {
            gammas: alpha
                .iter()
                .map(|&a| {
                    (a != 1.0).then(|| {
                        Gamma::new(a, 1.0).expect("Dirichlet parameter must be positive and finite")
                    })
                })
                .collect(),
            mean: alpha.iter().map(|a| a / sum).collect(),
        }
    }

    /// θ ~ Dirichlet(α), written into `theta[..α.len()]`.
    pub fn sample(&self, rng: &mut FastRng, theta: &mut [f64]) {
        let mut total = 0.0;
        for (g, t) in self.gammas.iter().zip(theta.iter_mut()) {
            *t = match g {
                Some(g) => g.sample(rng),
                None => -(1.0 - uniform(rng)).ln(),
            };
            total += *t;
        }
        let k = self.mean.len();
        if total > 0.0 && total.is_finite() {
            for t in theta.iter_mut().take(k) {
                *t /= total;
            }
        } else {
            // Every Gamma draw underflowed (tiny α): use the mean θ = α / Σα.
            theta[..k].copy_from_slice(&self.mean);
        }
    }
}

/// θ ~ Dirichlet(α), written into `theta[..alpha.len()]` (builds the distribution each call;
/// loops should keep a [`Dirichlet`]).
pub fn dirichlet(rng: &mut FastRng, alpha: &[f64], theta: &mut [f64]) {
    Dirichlet::new(alpha).sample(rng, theta);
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
