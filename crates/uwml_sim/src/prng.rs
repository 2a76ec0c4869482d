//! A seeded, `no_std`, allocation-free pseudo-random number generator for the emulated bench.
//!
//! The bench effects of `paper-experiment` (velocity noise, docs/scenarios.md) must be reproducible: the
//! same seed gives bit-identical runs on every machine. [`Xoshiro256StarStar`] (Blackman & Vigna,
//! "Scrambled linear pseudorandom number generators", ACM TOMS 2021) is small, fast, passes
//! BigCrush, and is fully specified by its 256-bit state; that state is seeded from a `u64` with
//! SplitMix64, the seeding procedure its authors recommend (a seed of 0 is therefore fine).
//! Normal variates use the Box–Muller transform with `libm`, so results do not depend on a
//! platform `libm` or on `std`.

/// One step of SplitMix64 (Steele, Lea & Flood 2014): advances `state` and returns 64 random bits.
/// Used to expand a `u64` seed into the 256-bit xoshiro state.
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The xoshiro256** generator: 256 bits of state, period 2²⁵⁶ − 1.
///
/// The state (`s`) is plain data and `Copy`, so a run can be snapshotted and replayed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
    /// A second normal variate left over from the last Box–Muller pair (`None` when empty).
    spare_normal: Option<u64>,
}

impl Xoshiro256StarStar {
    /// A generator seeded from `seed` by SplitMix64 (every `u64`, including 0, is a valid seed).
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Self {
            s,
            spare_normal: None,
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// A uniform variate in `[0, 1)` with 53 random bits (the upper bits, which are the best
    /// ones of xoshiro256**).
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal variate N(0, 1) by the Box–Muller transform. Variates come in pairs;
    /// the second is kept for the next call, so the stream is deterministic for a given seed.
    pub fn next_normal(&mut self) -> f64 {
        if let Some(bits) = self.spare_normal.take() {
            return f64::from_bits(bits);
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.next_f64();
        let u2 = self.next_f64();
        let r = libm::sqrt(-2.0 * libm::log(u1));
        let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * u2);
        self.spare_normal = Some((r * s).to_bits());
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // Reference output of the published SplitMix64 for seed 1234567.
        let mut s = 1234567u64;
        assert_eq!(splitmix64(&mut s), 6457827717110365317);
        assert_eq!(splitmix64(&mut s), 3203168211198807973);
    }

    #[test]
    fn xoshiro_reference_values() {
        // Reference: the authors' C code with state s = {1, 2, 3, 4}.
        let mut g = Xoshiro256StarStar {
            s: [1, 2, 3, 4],
            spare_normal: None,
        };
        assert_eq!(g.next_u64(), 11520);
        assert_eq!(g.next_u64(), 0);
        assert_eq!(g.next_u64(), 1509978240);
        assert_eq!(g.next_u64(), 1215971899390074240);
    }

    #[test]
    fn same_seed_same_stream_and_moments() {
        let mut a = Xoshiro256StarStar::seed_from_u64(7);
        let mut b = Xoshiro256StarStar::seed_from_u64(7);
        let mut c = Xoshiro256StarStar::seed_from_u64(8);
        let n = 200_000;
        let (mut sum, mut sum2, mut differ) = (0.0, 0.0, false);
        for _ in 0..n {
            let x = a.next_normal();
            assert_eq!(x.to_bits(), b.next_normal().to_bits());
            differ |= x != c.next_normal();
            sum += x;
            sum2 += x * x;
        }
        assert!(differ);
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
        for _ in 0..1000 {
            let u = a.next_f64();
            assert!((0.0..1.0).contains(&u));
        }
    }
}
