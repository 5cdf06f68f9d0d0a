//! Figure 2's value noise: see [`ValueNoise`].

use super::rayshade::{hash3d, hash_table, scurve};
use crate::lattice::Drand48;
use crate::lattice::Interp;
use glam::DVec3;

/// The interpolant of [`Interp`] applied to a fraction in [0, 1), in the arithmetic of
/// Figure 2: `SCURVE` as Rayshade computes it.
#[inline]
fn interpolant(interp: Interp, u: f64) -> f64 {
    match interp {
        Interp::Cubic => scurve(u),
        Interp::Linear => u,
    }
}

/// Figure 2's value noise.
///
/// The paper's Figure 2: value noise on the integer lattice.
///
/// `noise(s,t,r) = sum_{i,j,k in {0,1}} V(Hash3d(floor s + i, floor t + j, floor r + k)) w(s,i) w(t,j) w(r,k)`
/// with `w(s,1) = S(s - floor s)`, `w(s,0) = 1 - S(s - floor s)`
/// and `S` either Rayshade's `SCURVE` (Figure 2a) or the identity (Figure 2b). The lattice
/// values `V` are 256 `drand48()` draws in [0, 1), picked by `Hash3d & 0xff` with
/// Rayshade's hash table. The output is in [0, 1).
///
/// Unlike Rayshade's `Noise3` this uses a true floor (no +1e6 offset), so the field is
/// the same on both sides of zero and repeats every 4096 cells.
///
/// # Domain
///
/// Every finite point. Only `floor(s) mod 4096` and the fraction matter, and both are
/// exact in f64 at any magnitude (beyond 2^52 every double is an integer, so the
/// fraction is 0), so `1e300` or `-2^31` get the value their lattice cell has. NaN and
/// the infinities have no cell: [`ValueNoise::noise3`] returns NaN for them, as f64's own
/// functions do, and [`ValueNoise::try_noise3`] refuses them with
/// [`ProgramError::NonFinite`](crate::ProgramError::NonFinite).
#[derive(Debug, Clone)]
pub struct ValueNoise {
    hash: Vec<u16>,
    values: [f64; 256],
    interpolation: Interp,
}

impl ValueNoise {
    /// The seed used by [`ValueNoise::new`].
    pub const DEFAULT_SEED: u32 = 1;

    /// Value noise with lattice values from `srand48(1)`.
    pub fn new(interpolation: Interp) -> Self {
        Self::with_seed(interpolation, Self::DEFAULT_SEED)
    }

    /// Value noise with lattice values from `srand48(seed)`.
    pub fn with_seed(interpolation: Interp, seed: u32) -> Self {
        let mut rng = Drand48::new(seed);
        Self {
            hash: hash_table(),
            values: std::array::from_fn(|_| rng.next_f64()),
            interpolation,
        }
    }

    /// The interpolation in use.
    pub fn interpolation(&self) -> Interp {
        self.interpolation
    }

    /// The random value at an integer lattice point, in [0, 1).
    pub fn lattice(&self, i: i64, j: i64, k: i64) -> f64 {
        // Only the low 12 bits matter to Hash3d, so the narrowing is exact.
        let m = hash3d(
            &self.hash,
            (i & 0xfff) as i32,
            (j & 0xfff) as i32,
            (k & 0xfff) as i32,
        );
        self.values[usize::from(m & 0xff)]
    }

    /// [`ValueNoise::noise3`], refusing NaN and infinite coordinates.
    pub fn try_noise3(&self, p: DVec3) -> crate::Result<f64> {
        match p.to_array().into_iter().find(|v| !v.is_finite()) {
            None => Ok(self.noise3(p)),
            Some(value) => Err(crate::ProgramError::NonFinite {
                what: "value-noise coordinate",
                value,
            }
            .into()),
        }
    }

    /// The noise at `p`, in [0, 1) (NaN where a coordinate is not finite).
    pub fn noise3(&self, p: DVec3) -> f64 {
        if !p.is_finite() {
            return f64::NAN;
        }
        let f = p.floor();
        // The cell modulo the period, exact at every magnitude (fmod is exact).
        let period = super::rayshade::HASH_SIZE as f64;
        let base = [f.x, f.y, f.z].map(|v| v.rem_euclid(period) as i64);
        let frac = p - f;
        let w1 = [frac.x, frac.y, frac.z].map(|u| interpolant(self.interpolation, u));
        let mut sum = 0.0;
        for corner in 0..8u32 {
            let mut w = 1.0;
            let mut c = base;
            for a in 0..3 {
                let hi = corner >> a & 1 == 1;
                c[a] += i64::from(hi);
                w *= if hi { w1[a] } else { 1.0 - w1[a] };
            }
            sum += self.lattice(c[0], c[1], c[2]) * w;
        }
        sum
    }
}
