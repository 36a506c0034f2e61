//! A small self-contained pseudo-random generator (SplitMix64) and seed mixing.
//!
//! Every random choice of the sensitivity module (scrambling matrices, digital shifts, Morris
//! trajectories, bootstrap resamples) draws from its own stream `stream(seed, tag, index)`, so
//! results depend only on the seed and on *what* is drawn, never on the order in which threads
//! happen to run. There is no global RNG.

/// SplitMix64 (Steele, Lea & Flood 2014): 64-bit state, passes BigCrush, trivially seedable.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

#[inline]
fn fmix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Mixes two words into one well-scrambled word (not symmetric in its arguments).
#[inline]
pub(crate) fn mix(a: u64, b: u64) -> u64 {
    fmix(fmix(a.wrapping_add(GOLDEN)) ^ b.wrapping_mul(GOLDEN).rotate_left(17))
}

/// The generator for draw family `tag` (a constant per purpose) and item `index` of a seed.
pub(crate) fn stream(seed: u64, tag: u64, index: u64) -> SplitMix64 {
    SplitMix64::new(mix(mix(seed, tag), index))
}

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        fmix(self.0)
    }

    /// Uniform integer in `0..n` (`n > 0`) by Lemire's multiply-shift; the bias, below
    /// `n / 2^64`, is immaterial here.
    #[inline]
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        debug_assert!(n > 0);
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }

    /// A fair coin.
    #[inline]
    pub(crate) fn coin(&mut self) -> bool {
        self.next_u64() >> 63 == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<u64> = (0..4).map(|_| stream(7, 1, 0).next_u64()).collect();
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(stream(7, 1, 0).next_u64(), stream(7, 1, 1).next_u64());
        assert_ne!(stream(7, 1, 0).next_u64(), stream(7, 2, 0).next_u64());
        assert_ne!(stream(7, 1, 0).next_u64(), stream(8, 1, 0).next_u64());
        let mut r = SplitMix64::new(1);
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            counts[r.below(3) as usize] += 1;
        }
        assert!(counts.iter().all(|&c| (9_500..10_500).contains(&c)), "{counts:?}");
    }
}
