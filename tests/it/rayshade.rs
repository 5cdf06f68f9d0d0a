//! `reference::Rayshade` against the original's tables and test vectors.

use crate::common;

use glam::DVec3;
use mpnoise::lattice::Drand48;
use mpnoise::reference::rayshade::crc16;
use mpnoise::reference::rayshade::Rayshade;

#[test]
fn hash_table_equals_the_original() {
    let (hash, _) = common::rayshade_tables();
    assert_eq!(hash.len(), 4096);
    assert_eq!(Rayshade::new().hash_table(), &hash[..]);
}

#[test]
fn r_table_equals_the_original() {
    let (_, r) = common::rayshade_tables();
    assert_eq!(r.len(), 267);
    let ours = Rayshade::new();
    for (i, (a, b)) in ours.r_table().iter().zip(&r).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "RTable[{i}]: {a} vs {b}");
    }
}

#[test]
fn crc16_check_value() {
    // CRC-16/ARC's catalogued check value for the ASCII bytes "123456789".
    assert_eq!(crc16(b"123456789"), 0xBB3D);
}

#[test]
fn drand48_is_the_posix_lcg() {
    // POSIX: X' = (0x5DEECE66D X + 0xB) mod 2^48, srand48 sets X = seed << 16 | 0x330E.
    let mut r = Drand48::new(0);
    let mut x: u128 = 0x330E;
    for _ in 0..1000 {
        x = (0x5DEECE66D * x + 0xB) % (1u128 << 48);
        assert_eq!(r.next_f64(), x as f64 / 2f64.powi(48));
    }
}

struct Row {
    p: DVec3,
    cols: [f64; 8],
}

const NAMES: [&str; 8] = [
    "noise3",
    "dnoise3_x",
    "dnoise3_y",
    "dnoise3_z",
    "chaos6",
    "pachaos6",
    "fbm",
    "marble",
];

fn rows() -> Vec<Row> {
    let text = std::fs::read_to_string(common::data("vectors.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("x,y,z,noise3,dnoise3_x"), "{header}");
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            assert_eq!(v.len(), 11, "{l}");
            Row {
                p: DVec3::new(v[0], v[1], v[2]),
                cols: std::array::from_fn(|i| v[i + 3]),
            }
        })
        .collect()
}

#[test]
fn every_vector_matches() {
    let n = Rayshade::new();
    let rows = rows();
    assert!(rows.len() > 1800);
    let mut exact = [0usize; 8];
    let mut worst = [0f64; 8];
    for row in &rows {
        let d = n.dnoise3(row.p);
        let ours = [
            n.noise3(row.p),
            d.x,
            d.y,
            d.z,
            n.chaos(row.p, 6),
            n.pachaos(row.p, 6),
            n.fbm(row.p, 0.5, 2.0, 6),
            n.marble(row.p),
        ];
        for i in 0..8 {
            let diff = (ours[i] - row.cols[i]).abs();
            if ours[i].to_bits() == row.cols[i].to_bits() {
                exact[i] += 1;
            }
            worst[i] = worst[i].max(diff);
            // Equal to the bit (the file prints 17 significant digits, enough to
            // round-trip every double); a zero may differ only in its sign.
            assert!(
                ours[i].to_bits() == row.cols[i].to_bits()
                    || (ours[i] == 0.0 && row.cols[i] == 0.0),
                "{} at {:?}: ours {:e} original {:e}",
                NAMES[i],
                row.p,
                ours[i],
                row.cols[i]
            );
        }
    }
    assert_eq!(rows.len(), 1891, "the README counts 1891 vectors");
    for i in 0..8 {
        println!(
            "{:>10}: {}/{} equal to the bit, worst difference {:e}",
            NAMES[i],
            exact[i],
            rows.len(),
            worst[i]
        );
    }
}

#[test]
fn lattice_points_are_half_r() {
    // At a lattice point every corner but (i,i,i) has weight 0 and the offsets are 0.
    let n = Rayshade::new();
    let (hash, r) = common::rayshade_tables();
    let h = |i: i64| hash[(i & 0xfff) as usize] as i64;
    for (x, y, z) in [(0i64, 0i64, 0i64), (3, 5, 7), (4095, 1, 2), (-2, 10, 4096)] {
        let m = (h(h(h(x + 1_000_000) ^ ((y + 1_000_000) & 0xfff)) ^ ((z + 1_000_000) & 0xfff))
            & 0xff) as usize;
        let p = DVec3::new(x as f64, y as f64, z as f64);
        assert_eq!(n.noise3(p), 0.5 * r[m], "{p:?}");
    }
}

#[test]
fn period_is_4096_cells() {
    let n = Rayshade::new();
    for p in [DVec3::new(0.3, 0.6, 0.9), DVec3::new(12.25, 7.5, 100.125)] {
        let q = p + DVec3::new(4096.0, 0.0, 0.0);
        assert!((n.noise3(p) - n.noise3(q)).abs() < 1e-9);
    }
}
