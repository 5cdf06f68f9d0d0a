//! Figure 2 value noise, the paper model and the fixed-point format.

use crate::common;
use mpnoise::ProgramError;

use glam::DVec3;
use mpnoise::lattice::Drand48;
use mpnoise::lattice::Interp;
use mpnoise::lattice::{LatticeTables, WeightScale};
use mpnoise::reference::{PaperModel, ValueNoise};
use mpnoise::{Error, FixedPoint};

// ---------------------------------------------------------------- value noise

/// The lattice value from first principles: the hash table of tests/data and the
/// m-th `drand48()` draw after `srand48(1)`.
fn lattice_expected(hash: &[u16], i: i64, j: i64, k: i64) -> f64 {
    let h = |v: i64| hash[(v & 0xfff) as usize] as i64;
    let m = h(h(h(i) ^ (j & 0xfff)) ^ (k & 0xfff)) as usize;
    let mut rng = Drand48::new(1);
    let draws: Vec<f64> = (0..256).map(|_| rng.next_f64()).collect();
    draws[m & 0xff]
}

#[test]
fn value_noise_equals_lattice_values_at_lattice_points() {
    let (hash, _) = common::rayshade_tables();
    for interp in [Interp::Linear, Interp::Cubic] {
        let n = ValueNoise::new(interp);
        for (i, j, k) in [
            (0, 0, 0),
            (1, 2, 3),
            (15, 15, 0),
            (-1, -7, 4),
            (4095, 4096, 8191),
        ] {
            let v = n.noise3(DVec3::new(i as f64, j as f64, k as f64));
            assert_eq!(
                v,
                lattice_expected(&hash, i, j, k),
                "{interp:?} ({i},{j},{k})"
            );
        }
    }
}

#[test]
fn value_noise_interpolates_along_edges_by_w() {
    let (hash, _) = common::rayshade_tables();
    let lin = ValueNoise::new(Interp::Linear);
    let cub = ValueNoise::new(Interp::Cubic);
    let (v0, v1) = (
        lattice_expected(&hash, 3, 5, 2),
        lattice_expected(&hash, 4, 5, 2),
    );
    for u in [0.0, 0.125, 0.25, 0.5, 0.8, 0.999] {
        let p = DVec3::new(3.0 + u, 5.0, 2.0);
        let want_lin = (1.0 - u) * v0 + u * v1;
        let s = 3.0 * u * u - 2.0 * u * u * u;
        let want_cub = (1.0 - s) * v0 + s * v1;
        assert!((lin.noise3(p) - want_lin).abs() < 1e-12, "linear at {u}");
        assert!((cub.noise3(p) - want_cub).abs() < 1e-12, "cubic at {u}");
    }
}

#[test]
fn value_noise_is_continuous_and_in_unit_range() {
    let n = ValueNoise::new(Interp::Cubic);
    let mut rng = Drand48::new(3);
    for _ in 0..2000 {
        let p = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 40.0 - 20.0;
        let v = n.noise3(p);
        assert!((0.0..1.0).contains(&v), "{v} at {p:?}");
        let q = p + DVec3::splat(1e-9);
        assert!((n.noise3(q) - v).abs() < 1e-6);
    }
    // Across a cell face.
    let a = n.noise3(DVec3::new(6.0 - 1e-10, 2.5, 1.5));
    let b = n.noise3(DVec3::new(6.0, 2.5, 1.5));
    assert!((a - b).abs() < 1e-8);
}

// ---------------------------------------------------------------- fixed point

#[test]
fn invalid_splits_are_typed_errors() {
    for bad in [9, 10, 32, u32::MAX] {
        match FixedPoint::new(bad) {
            Err(e @ Error::Program(ProgramError::InvalidSplit { .. })) => {
                assert!(e.to_string().contains("0..=8"))
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert_eq!(FixedPoint::all().count(), 9);
}

#[test]
fn every_code_round_trips_at_every_split() {
    for f in FixedPoint::all() {
        for code in 0..=255u8 {
            let s = f.decode(code);
            assert_eq!(f.encode(s).unwrap(), code);
            assert_eq!(f.encode_wrapping(s + f64::from(f.cells())).unwrap(), code);
            let (i, fr) = (f.int_part(code), f.frac_part(code));
            assert_eq!(
                (u16::from(i) << f.frac_bits()) | u16::from(fr),
                u16::from(code)
            );
            assert!(u32::from(i) < f.cells());
            assert_eq!(s, f64::from(i) + f64::from(fr) / f64::from(f.shift()));
        }
    }
}

#[test]
fn encode_rejects_what_8_bits_cannot_hold() {
    let f = FixedPoint::new(4).unwrap();
    assert_eq!(f.max_value(), 15.9375);
    assert!(matches!(
        f.encode(16.0),
        Err(Error::Program(ProgramError::CoordinateOutOfRange { .. }))
    ));
    assert!(matches!(
        f.encode(-0.01),
        Err(Error::Program(ProgramError::CoordinateOutOfRange { .. }))
    ));
    assert!(matches!(
        f.encode(f64::NAN),
        Err(Error::Program(ProgramError::NonFinite { .. }))
    ));
    assert!(matches!(
        f.encode_wrapping(f64::INFINITY),
        Err(Error::Program(ProgramError::NonFinite { .. }))
    ));
    assert_eq!(f.encode_wrapping(-1.0 / 16.0).unwrap(), 255);
    assert_eq!(f.encode_wrapping(16.5).unwrap(), 8);
    // b_f = 8: no integer part; b_f = 0: no fraction.
    let f8 = FixedPoint::new(8).unwrap();
    assert_eq!((f8.int_part(200), f8.frac_part(200)), (0, 200));
    let f0 = FixedPoint::new(0).unwrap();
    assert_eq!((f0.int_part(200), f0.frac_part(200)), (200, 0));
}

// ---------------------------------------------------------------- paper model

#[test]
fn tables_are_deterministic_and_in_range() {
    let a = LatticeTables::new(5);
    assert_eq!(a, LatticeTables::new(5));
    assert_ne!(a, LatticeTables::new(6));
    for t in a.components() {
        assert!(t.iter().all(|&c| c <= 85));
        // Uniform over 0..=85: both ends are reached and the mean is near 42.5.
        assert!(t.contains(&0) || t.contains(&1));
        let mean = t.iter().map(|&c| f64::from(c)).sum::<f64>() / 256.0;
        assert!((mean - 42.5).abs() < 6.0, "{mean}");
    }
    let mean = a.nran.iter().map(|&c| f64::from(c)).sum::<f64>() / 256.0;
    assert!((mean - 127.5).abs() < 16.0, "{mean}");
}

/// The model written out once more, straight from Figure 3 and section 4.
fn figure3(model: &PaperModel, codes: [u8; 3]) -> f64 {
    let f = model.format();
    let t = model.tables();
    let bf = f.frac_bits();
    let mut noise = 0.0;
    for k in 0..8 {
        let mut idx = [0usize; 3];
        let mut w = 1.0;
        for a in 0..3 {
            let int = (codes[a] as usize) >> bf;
            let frac = codes[a] as usize - (int << bf);
            let weight = match (bf, model.scale()) {
                (0, _) => 0.0,
                (_, WeightScale::Fracshift) => frac as f64 / ((1usize << bf) - 1) as f64,
                (_, WeightScale::Exact) => frac as f64 / (1usize << bf) as f64,
            };
            let hi = k & (1 << a) != 0;
            idx[a] = if hi { (int + 1).min(255) } else { int };
            w *= if hi { weight } else { 1.0 - weight };
        }
        let sum = t.sran[idx[0]] as usize + t.tran[idx[1]] as usize + t.rran[idx[2]] as usize;
        noise += w * t.nran[sum] as f64 / 255.0;
    }
    noise
}

#[test]
fn model_matches_figure3_at_every_split_and_scale() {
    for f in FixedPoint::all() {
        for scale in [WeightScale::Fracshift, WeightScale::Exact] {
            let m = PaperModel::new(f, LatticeTables::default(), scale);
            let mut rng = Drand48::new(f.frac_bits() + 11);
            for _ in 0..3000 {
                let codes = [0; 3].map(|_: u8| (rng.next_f64() * 256.0) as u8);
                let (a, b) = (m.eval_codes(codes), figure3(&m, codes));
                assert!(
                    (a - b).abs() < 1e-12,
                    "{f:?} {scale:?} {codes:?}: {a} vs {b}"
                );
                assert!((0.0..=1.0).contains(&a));
            }
        }
    }
}

#[test]
fn corner_weights_sum_to_one() {
    for f in FixedPoint::all() {
        for scale in [WeightScale::Fracshift, WeightScale::Exact] {
            let m = PaperModel::new(f, LatticeTables::default(), scale);
            for c in 0..=255u8 {
                let codes = [c, c.wrapping_mul(7), c.wrapping_add(100)];
                let total: f64 = (0..8).map(|k| m.corner(k, codes).1).sum();
                assert!((total - 1.0).abs() < 1e-12, "{f:?} {scale:?} {codes:?}");
            }
        }
    }
}

#[test]
fn fracshift_gives_the_largest_fraction_full_weight() {
    for f in FixedPoint::all().filter(|f| f.frac_bits() > 0) {
        let m = PaperModel::new(f, LatticeTables::default(), WeightScale::Fracshift);
        let d = m.decompose(f.frac_mask());
        assert_eq!(d.weight, 1.0, "{f:?}");
        let e = PaperModel::new(f, LatticeTables::default(), WeightScale::Exact);
        assert!(e.decompose(f.frac_mask()).weight < 1.0);
    }
}

#[test]
fn edge_splits() {
    let t = LatticeTables::default();
    // b_f = 0: no fraction, the noise is the lattice value of corner 0 itself.
    let m0 = PaperModel::new(
        FixedPoint::new(0).unwrap(),
        t.clone(),
        WeightScale::Fracshift,
    );
    for c in 0..=255u8 {
        let codes = [c, 255 - c, c / 2];
        let want = f64::from(t.lattice_code(codes[0], codes[1], codes[2])) / 255.0;
        assert_eq!(m0.eval_codes(codes), want);
        // The successor of 255 clamps, as the 8-bit bias does.
        assert_eq!(m0.decompose(255).succ, 255);
    }
    // b_f = 8: no integer part, every point is in cell 0.
    let m8 = PaperModel::new(FixedPoint::new(8).unwrap(), t, WeightScale::Fracshift);
    for c in 0..=255u8 {
        let d = m8.decompose(c);
        assert_eq!((d.int, d.succ, d.frac), (0, 1, c));
    }
}

#[test]
fn one_octave_does_not_tile_at_bf4() {
    let f = FixedPoint::new(4).unwrap();
    let m = PaperModel::new(f, LatticeTables::default(), WeightScale::Fracshift);
    // The successor indices reach 16: an axis reads entries 0..=16.
    let reached: std::collections::BTreeSet<u8> = (0..=255u8)
        .flat_map(|c| {
            let d = m.decompose(c);
            [d.int, d.succ]
        })
        .collect();
    assert_eq!(reached, (0..=16).collect());
    // Code 255 (s = 15.9375, weight 1 on the successor) is the value at entry 16, which is
    // not the value at entry 0 where the next tile starts.
    let t = m.tables();
    let at_255 = m.eval_codes([255, 0, 0]);
    assert_eq!(at_255, f64::from(t.lattice_code(16, 0, 0)) / 255.0);
    assert_ne!(t.lattice_code(16, 0, 0), t.lattice_code(0, 0, 0));
}

#[test]
fn model_eval_wraps_coordinates() {
    let f = FixedPoint::new(4).unwrap();
    let m = PaperModel::new(f, LatticeTables::default(), WeightScale::Exact);
    let p = DVec3::new(3.25, 7.5, 0.0625);
    assert_eq!(
        m.eval(p).unwrap(),
        m.eval(p + DVec3::new(16.0, -32.0, 48.0)).unwrap()
    );
    assert!(m.eval(DVec3::new(f64::NAN, 0.0, 0.0)).is_err());
}
