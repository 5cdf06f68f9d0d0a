//! Rayshade 4.0's solid noise (`libtext/noise.c`, Skinner and Kolb, 1991), bit for bit.
//!
//! Everything here is built from first principles: the `drand48` generator, the
//! shuffled 4096-entry hash table, and the 267-entry `RTable` filled from a CRC-16 of
//! the bytes of doubles. Every expression keeps the original's evaluation order, in
//! double precision, with no fused multiply-add, so the results equal those of the C
//! code compiled for x86-64 Linux with glibc to the last bit.
//!
//! # Quirks of the original, kept on purpose
//!
//! - **Truncation, not floor.** `Noise3` adds 1 000 000 to each coordinate and casts
//!   to `int`, which truncates toward zero. For coordinates above -1e6 that is a floor;
//!   below -1e6 the integer part rounds toward zero, the local coordinate `x - ix` is
//!   negative and the lattice cell is mirrored, so the field has a seam at -1e6.
//! - **A 4096-cell period.** `Hash3d` masks each lattice coordinate with `& 0xfff`,
//!   so the field repeats every 4096 cells along each axis (the `RTable` offsets also
//!   depend on the local coordinate, which is periodic too).
//! - **Byte order.** `RTable` is a CRC of the in-memory bytes of three doubles, so the
//!   original gives other tables on a big-endian machine. This port always uses the
//!   little-endian bytes, the machine the reference vectors were made on.
//! - **`RTable` lies in [-1, 1)**, and `Noise3` at a lattice point is `0.5 * R[m]`, so
//!   the output is signed, roughly [-1.1, 1.1], not [0, 1].
//!
//! # Domain
//!
//! The original casts `x + 1e6` to a C `int`, which is defined only while
//! `-2^31 < x + 1e6 < 2^31`, and `ix + 1` only while `ix < 2^31 - 1`:
//! [`Rayshade::DOMAIN`] is the range of each coordinate where both hold. Outside it (and for NaN or an infinity)
//! the functions still return, and return what the original compiled for x86-64
//! gives: its `cvttsd2si` makes the cell's low corner `INT_MIN` and the high corner
//! `INT_MIN + 1`, so the local coordinates are huge and the value is meaningless (an
//! infinity or NaN past about 1e100). [`Rayshade::try_noise3`] refuses such points with
//! [`ProgramError::OutOfDomain`](crate::ProgramError::OutOfDomain) instead.

use glam::DVec3;

/// The offset `Noise3` adds to every coordinate "to ensure entries are positive".
const OFFSET: f64 = 1_000_000.0;
/// Size of the hash table (and the lattice period).
pub const HASH_SIZE: usize = 4096;
/// Size of `RTable`: 256 hash values plus the 11 further entries `DNoise3` reads.
pub const RTABLE_SIZE: usize = 267;

use crate::lattice::Drand48;

/// CRC-16 with the reflected polynomial 0xA001 and initial value 0 (CRC-16/ARC).
pub fn crc16(bytes: &[u8]) -> u16 {
    let table = crc16_table();
    bytes.iter().fold(0u16, |crc, &b| {
        (crc >> 8) ^ table[usize::from((crc ^ u16::from(b)) & 0xff)]
    })
}

fn crc16_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    for (i, slot) in table.iter_mut().enumerate() {
        let mut c = i as u16;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xA001
            } else {
                c >> 1
            };
        }
        *slot = c;
    }
    table
}

/// Rayshade's shuffled hash table: `0..4096`, then `srand48(1)` and for `i` from 4095
/// down to 1 a swap with `j = (int)(drand48() * 4096)` (over the whole table).
pub fn hash_table() -> Vec<u16> {
    let mut table: Vec<u16> = (0..HASH_SIZE as u16).collect();
    let mut rng = Drand48::new(1);
    for i in (1..HASH_SIZE).rev() {
        let j = (rng.next_f64() * HASH_SIZE as f64) as usize;
        table.swap(i, j);
    }
    table
}

/// `Hash3d(a, b, c) = H[H[H[a & 0xfff] ^ (b & 0xfff)] ^ (c & 0xfff)]`, in 0..4096.
///
/// The mask of a negative `i32` takes its two's-complement bits, as C does.
pub fn hash3d(table: &[u16], a: i32, b: i32, c: i32) -> u16 {
    let h = |i: i32| table[(i & 0xfff) as usize] as i32;
    table[(h(h(a) ^ (b & 0xfff)) ^ (c & 0xfff)) as usize]
}

/// Rayshade's `RTable`: entry `i` is the CRC-16 of the 24 little-endian bytes of the
/// vector `(i, i, i) * 0.12345`, scaled by `2 / 65536` and shifted by -1.
pub fn r_table() -> Vec<f64> {
    (0..RTABLE_SIZE)
        .map(|i| {
            let v = i as f64 * 0.12345;
            let mut bytes = [0u8; 24];
            for chunk in bytes.chunks_exact_mut(8) {
                chunk.copy_from_slice(&v.to_le_bytes());
            }
            f64::from(crc16(&bytes)) * (2.0 / 65536.0) - 1.0
        })
        .collect()
}

/// `SCURVE(a) = a * a * (3 - 2a)`, evaluated as the C macro is.
#[inline]
pub fn scurve(a: f64) -> f64 {
    a * a * (3.0 - 2.0 * a)
}

/// Rayshade's noise functions over its own tables.
#[derive(Debug, Clone)]
pub struct Rayshade {
    hash: Vec<u16>,
    r: Vec<f64>,
}

impl Default for Rayshade {
    fn default() -> Self {
        Self::new()
    }
}

/// Per-axis lattice data shared by `Noise3` and `DNoise3`.
struct Cell {
    i: [i32; 3],
    j: [i32; 3],
    /// Offsets from the low corner (`x - ix`) and the high corner (`x - jx`).
    di: [f64; 3],
    dj: [f64; 3],
    s: [f64; 3],
    t: [f64; 3],
}

/// A C `(int)` cast as x86-64's `cvttsd2si` computes it: truncation toward zero where
/// the result fits, `INT_MIN` (the "integer indefinite") for NaN and out of range.
#[inline]
fn c_int(v: f64) -> i32 {
    // Both bounds are exact doubles; the cast is defined strictly between them.
    if v > -2_147_483_649.0 && v < 2_147_483_648.0 {
        v as i32
    } else {
        i32::MIN
    }
}

impl Cell {
    fn new(p: DVec3) -> Self {
        let x = [p.x + OFFSET, p.y + OFFSET, p.z + OFFSET];
        let i = x.map(c_int);
        // `ix + 1` in C, which wraps on x86-64 where `ix` is INT_MAX (outside DOMAIN).
        let j = i.map(|v| v.wrapping_add(1));
        let di = [0, 1, 2].map(|a| x[a] - f64::from(i[a]));
        let dj = [0, 1, 2].map(|a| x[a] - f64::from(j[a]));
        let s = di.map(scurve);
        let t = s.map(|v| 1.0 - v);
        Self { i, j, di, dj, s, t }
    }

    /// Lattice coordinates, offsets and weights of the corner with high-side mask
    /// `hi` (bit 0: x, bit 1: y, bit 2: z).
    fn corner(&self, hi: [bool; 3]) -> ([i32; 3], [f64; 3], [f64; 3]) {
        let mut c = [0i32; 3];
        let mut d = [0f64; 3];
        let mut w = [0f64; 3];
        for a in 0..3 {
            if hi[a] {
                (c[a], d[a], w[a]) = (self.j[a], self.dj[a], self.s[a]);
            } else {
                (c[a], d[a], w[a]) = (self.i[a], self.di[a], self.t[a]);
            }
        }
        (c, d, w)
    }
}

/// `Noise3`'s corner order: (i,i,i) (j,i,i) (i,j,i) (j,j,i) (i,i,j) (j,i,j) (i,j,j) (j,j,j).
const NOISE3_ORDER: [[bool; 3]; 8] = [
    [false, false, false],
    [true, false, false],
    [false, true, false],
    [true, true, false],
    [false, false, true],
    [true, false, true],
    [false, true, true],
    [true, true, true],
];

/// `DNoise3`'s corner order: (i,i,i) (j,i,i) (j,j,i) (i,j,i) (i,j,j) (j,j,j) (j,i,j) (i,i,j).
const DNOISE3_ORDER: [[bool; 3]; 8] = [
    [false, false, false],
    [true, false, false],
    [true, true, false],
    [false, true, false],
    [false, true, true],
    [true, true, true],
    [true, false, true],
    [false, false, true],
];

impl Rayshade {
    /// Builds both tables as `NoiseInit()` does.
    pub fn new() -> Self {
        Self {
            hash: hash_table(),
            r: r_table(),
        }
    }

    /// The shuffled hash table (4096 entries).
    pub fn hash_table(&self) -> &[u16] {
        &self.hash
    }

    /// `RTable` (267 entries in [-1, 1)).
    pub fn r_table(&self) -> &[f64] {
        &self.r
    }

    /// `Hash3d(a, b, c)` over this table.
    pub fn hash3d(&self, a: i32, b: i32, c: i32) -> u16 {
        hash3d(&self.hash, a, b, c)
    }

    #[inline]
    fn incr_sum(&self, m: usize, w: f64, d: [f64; 3]) -> f64 {
        let r = &self.r[m..m + 4];
        w * (r[0] * 0.5 + r[1] * d[0] + r[2] * d[1] + r[3] * d[2])
    }

    /// The coordinates on which the original's arithmetic is defined (see the
    /// [module](self) documentation): each of `x`, `y`, `z` in this range.
    pub const DOMAIN: std::ops::RangeInclusive<f64> = -2_148_483_647.0..=2_146_483_646.0;

    /// [`ProgramError::OutOfDomain`](crate::ProgramError::OutOfDomain) unless every coordinate of `p`
    /// lies in [`Rayshade::DOMAIN`].
    pub fn check(p: DVec3) -> crate::Result<()> {
        match p.to_array().into_iter().find(|v| !Self::DOMAIN.contains(v)) {
            None => Ok(()),
            Some(value) => Err(crate::ProgramError::OutOfDomain {
                what: "Rayshade's noise",
                value,
                min: *Self::DOMAIN.start(),
                max: *Self::DOMAIN.end(),
            }
            .into()),
        }
    }

    /// [`Rayshade::noise3`], refusing points outside [`Rayshade::DOMAIN`].
    pub fn try_noise3(&self, p: DVec3) -> crate::Result<f64> {
        Self::check(p)?;
        Ok(self.noise3(p))
    }

    /// `Noise3(p)`: signed solid noise, about [-1.1, 1.1] (outside
    /// [`Rayshade::DOMAIN`], what the original gives there: see the [module](self)).
    pub fn noise3(&self, p: DVec3) -> f64 {
        let cell = Cell::new(p);
        let mut sum = 0.0;
        for hi in NOISE3_ORDER {
            let (c, d, w) = cell.corner(hi);
            let m = usize::from(self.hash3d(c[0], c[1], c[2]) & 0xff);
            sum += self.incr_sum(m, w[0] * w[1] * w[2], d);
        }
        sum
    }

    /// `DNoise3(p)`: a vector-valued noise; its x component equals `noise3` up to the
    /// order of summation (the corners are visited in another order).
    pub fn dnoise3(&self, p: DVec3) -> DVec3 {
        let cell = Cell::new(p);
        let mut sum = [0.0f64; 3];
        for hi in DNOISE3_ORDER {
            let (c, d, w) = cell.corner(hi);
            let m = usize::from(self.hash3d(c[0], c[1], c[2]) & 0xff);
            let s = w[0] * w[1] * w[2];
            for (k, acc) in sum.iter_mut().enumerate() {
                *acc += self.incr_sum(m + 4 * k, s, d);
            }
        }
        DVec3::from_array(sum)
    }

    /// `Chaos(p, octaves)`: `sum Noise3(p * 2^o) * 2^-o` over `o` in `0..octaves`.
    pub fn chaos(&self, p: DVec3, octaves: u32) -> f64 {
        self.octave_sum(p, octaves, false)
    }

    /// `PAChaos(p, octaves)`: as [`chaos`](Self::chaos) with the absolute value of
    /// each term (Perlin's turbulence).
    pub fn pachaos(&self, p: DVec3, octaves: u32) -> f64 {
        self.octave_sum(p, octaves, true)
    }

    fn octave_sum(&self, p: DVec3, octaves: u32, abs: bool) -> f64 {
        let (mut s, mut t, mut tp) = (1.0, 0.0, p);
        for _ in 0..octaves {
            let term = self.noise3(tp) * s;
            t += if abs { term.abs() } else { term };
            s *= 0.5;
            tp *= 2.0;
        }
        t
    }

    /// `fBm(p, omega, lambda, octaves)`: `sum omega^o * Noise3(p * lambda^o)`.
    pub fn fbm(&self, p: DVec3, omega: f64, lambda: f64, octaves: u32) -> f64 {
        let (mut a, mut o, mut tp) = (0.0, 1.0, p);
        for _ in 0..octaves {
            a += o * self.noise3(tp);
            tp *= lambda;
            o *= omega;
        }
        a
    }

    /// `Marble(p) = pow(0.5 * (sin(8 * Chaos(p, 6) + 7 * p.z) + 1), 0.77)`, in [0, 1].
    pub fn marble(&self, p: DVec3) -> f64 {
        let i = (8.0 * self.chaos(p, 6) + 7.0 * p.z).sin() + 1.0;
        (0.5 * i).powf(0.77)
    }
}
