//! Rules measured on an adapter, where no named candidate fits: a read as the f32 each
//! byte reads as, a store or a map index as the least value that gives each byte, a
//! modulate and its inverse as their tables of every byte pair.
//!
//! A table is held once for the process ([`Measured`]): tables equal in content are
//! the same value, so [`Rules`](super::Rules) stays `Copy` and two rule sets compare
//! by identity. The pool grows by one entry per distinct table, a few per adapter.

use std::sync::{Mutex, OnceLock};

/// A measured table, held once for the process (see the [module](self)).
#[derive(Debug)]
pub struct Measured<T: 'static>(&'static T);

impl<T> Clone for Measured<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Measured<T> {}

impl<T> PartialEq for Measured<T> {
    fn eq(&self, other: &Self) -> bool {
        // Interned: equal content is the same allocation.
        std::ptr::eq(self.0, other.0)
    }
}

impl<T> Eq for Measured<T> {}

impl<T> std::hash::Hash for Measured<T> {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        std::ptr::hash(self.0, state);
    }
}

impl<T> std::ops::Deref for Measured<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.0
    }
}

/// The pool of one kind of table.
type Pool<T> = OnceLock<Mutex<Vec<&'static T>>>;

fn intern<T: PartialEq + Send + Sync>(pool: &'static Pool<T>, value: T) -> Measured<T> {
    let mut v = pool
        .get_or_init(Mutex::default)
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(&t) = v.iter().find(|t| ***t == value) {
        return Measured(t);
    }
    let t: &'static T = Box::leak(Box::new(value));
    v.push(t);
    Measured(t)
}

/// A measured texel read: the bits of the f32 that byte `c` reads as.
#[derive(Debug, PartialEq, Eq)]
pub struct ReadTable {
    /// `f32::to_bits` of the value byte `c` reads as, at index `c`.
    pub bits: [u32; 256],
}

impl ReadTable {
    /// The table, held once.
    pub fn measured(bits: [u32; 256]) -> Measured<ReadTable> {
        static POOL: Pool<ReadTable> = OnceLock::new();
        intern(&POOL, ReadTable { bits })
    }

    /// The value byte `c` reads as.
    #[inline]
    pub fn value(&self, c: u8) -> f32 {
        f32::from_bits(self.bits[usize::from(c)])
    }
}

/// A measured rounding of values in [0, 1] to bytes that never decreases: entry `k`
/// is the least f32 that gives byte `k + 1` or more (a store, or a PixelMap index).
#[derive(Debug, PartialEq, Eq)]
pub struct Thresholds {
    /// `f32::to_bits` of the least value giving `k + 1` or more, at index `k`, in
    /// increasing order.
    pub least: [u32; 255],
}

impl Thresholds {
    /// The thresholds, held once.
    pub fn measured(least: [u32; 255]) -> Measured<Thresholds> {
        static POOL: Pool<Thresholds> = OnceLock::new();
        intern(&POOL, Thresholds { least })
    }

    /// The thresholds of a rounding to bytes that `round` gives for many values at
    /// once (on an adapter: one draw a call): the 255 boundaries bisected together
    /// over [0, 1], about 30 calls. Positive floats order as their bits, so each
    /// boundary is the least bits that give its byte; `round` must never decrease on
    /// [0, 1], which the probe checks afterwards against values it chose.
    pub fn bisect<E>(mut round: impl FnMut(&[f32]) -> Result<Vec<u8>, E>) -> Result<[u32; 255], E> {
        let mut lo = [0u32; 255];
        let mut hi = [1f32.to_bits(); 255];
        while lo.iter().zip(&hi).any(|(l, h)| l < h) {
            let mid: Vec<u32> = lo.iter().zip(&hi).map(|(&l, &h)| l + (h - l) / 2).collect();
            let values: Vec<f32> = mid.iter().map(|&b| f32::from_bits(b)).collect();
            let got = round(&values)?;
            for k in 0..255 {
                if lo[k] >= hi[k] {
                    continue;
                }
                match got.get(k).is_some_and(|&b| usize::from(b) > k) {
                    true => hi[k] = mid[k],
                    false => lo[k] = mid[k] + 1,
                }
            }
        }
        Ok(lo)
    }

    /// The byte for `v`, already clamped to [0, 1] and not NaN.
    #[inline]
    pub fn byte(&self, v: f32) -> u8 {
        self.least.partition_point(|&t| f32::from_bits(t) <= v) as u8
    }
}

/// A measured modulate: the blend unit's `s * d / 255` and `(255 - s) * d / 255` for
/// every source byte `s` and destination byte `d`, at index `s << 8 | d`.
#[derive(Debug, PartialEq, Eq)]
pub struct ModulateTable {
    /// The modulate.
    pub product: Box<[u8; 1 << 16]>,
    /// The modulate by `1 - source`.
    pub inverse: Box<[u8; 1 << 16]>,
}

impl ModulateTable {
    /// The tables, held once.
    pub fn measured(product: Box<[u8; 1 << 16]>, inverse: Box<[u8; 1 << 16]>) -> Measured<Self> {
        static POOL: Pool<ModulateTable> = OnceLock::new();
        intern(&POOL, ModulateTable { product, inverse })
    }

    /// Both tables of a modulate given as two functions of `(s, d)`.
    pub fn of(product: impl Fn(u8, u8) -> u8, inverse: impl Fn(u8, u8) -> u8) -> Measured<Self> {
        let table = |f: &dyn Fn(u8, u8) -> u8| {
            let mut t = Box::new([0u8; 1 << 16]);
            for (i, e) in t.iter_mut().enumerate() {
                *e = f((i >> 8) as u8, i as u8);
            }
            t
        };
        Self::measured(table(&product), table(&inverse))
    }

    /// The modulate of `s` onto `d`.
    #[inline]
    pub fn product(&self, s: u8, d: u8) -> u8 {
        self.product[usize::from(s) << 8 | usize::from(d)]
    }

    /// The modulate by `1 - s` onto `d`.
    #[inline]
    pub fn inverse(&self, s: u8, d: u8) -> u8 {
        self.inverse[usize::from(s) << 8 | usize::from(d)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_tables_are_one_value_and_thresholds_give_the_rounding() {
        let a = ReadTable::measured(std::array::from_fn(|c| (c as f32 / 255.0).to_bits()));
        let b = ReadTable::measured(std::array::from_fn(|c| (c as f32 / 255.0).to_bits()));
        let c = ReadTable::measured(std::array::from_fn(|c| (c as f32 * 2.0).to_bits()));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let round = |v: f32| (v * 255.0).round_ties_even() as u8;
        let least =
            Thresholds::bisect(|v| Ok::<_, ()>(v.iter().map(|&x| round(x)).collect())).unwrap();
        let t = Thresholds::measured(least);
        for bits in (0..=1f32.to_bits()).step_by(9973) {
            let v = f32::from_bits(bits);
            assert_eq!(t.byte(v), round(v), "{v:e}");
        }
        for k in 0..255u16 {
            let tie = ((f64::from(k) + 0.5) / 255.0) as f32;
            for v in [tie.next_down(), tie, tie.next_up()] {
                assert_eq!(t.byte(v), round(v), "{v:e}");
            }
        }
    }
}
