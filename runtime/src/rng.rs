//! The one seeded random generator of the project: SplitMix64 (Steele,
//! Lea and Flood, "Fast splittable pseudorandom number generators", 2014),
//! a 64-bit state advanced by a Weyl sequence and mixed by two
//! multiply-xorshift rounds. Small, fast, and the same stream on every
//! platform, so that a seed reproduces a Monte Carlo study, a domain check
//! or a test's random states exactly. Not for cryptography.

/// SplitMix64; see the module documentation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator started from `seed` (any value, 0 included).
    pub const fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number uniform in [0, 1), from the top 53 bits of [`SplitMix64::next_u64`].
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A number uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// An index uniform in 0..n (n > 0), by Lemire's multiply-shift (the
    /// bias is below n/2⁶⁴).
    ///
    /// # Panics
    /// When n is 0.
    pub fn below(&mut self, n: usize) -> usize {
        assert!(n > 0, "SplitMix64::below(0)");
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published reference stream of SplitMix64 from seed 1234567
    /// (the test vector of the reference implementation by Vigna,
    /// prng.di.unimi.it/splitmix64.c, as used by the xoshiro seeding tests).
    #[test]
    fn matches_the_reference_stream() {
        let mut g = SplitMix64::new(1234567);
        let want = [6457827717110365317u64, 3203168211198807973, 9817491932198370423, 4593380528125082431, 16408922859458223821];
        for w in want {
            assert_eq!(g.next_u64(), w);
        }
    }

    #[test]
    fn uniform_numbers_stay_in_range_and_fill_it() {
        let mut g = SplitMix64::new(7);
        let (mut lo, mut hi, mut sum) = (1.0f64, 0.0f64, 0.0);
        for _ in 0..10_000 {
            let x = g.next_f64();
            assert!((0.0..1.0).contains(&x));
            lo = lo.min(x);
            hi = hi.max(x);
            sum += x;
        }
        assert!(lo < 1e-3 && hi > 1.0 - 1e-3, "{lo} {hi}");
        assert!((sum / 10_000.0 - 0.5).abs() < 0.01, "mean {}", sum / 10_000.0);
        let mut counts = [0usize; 3];
        for _ in 0..3000 {
            counts[g.below(3)] += 1;
        }
        assert!(counts.iter().all(|&c| (900..1100).contains(&c)), "{counts:?}");
    }
}
