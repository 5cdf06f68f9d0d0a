//! Random points for the point sampler's speed (the report and the benches): the same
//! points in f32 for mpnoise and in f64 for noise-rs.

/// `n` points in [-32, 32)^3 from a fixed xorshift seed, and the same in f64.
pub fn random_points(n: usize) -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
    let mut state = 0x2545_f491u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state >> 8) as f32 / (1 << 24) as f32 * 64.0 - 32.0
    };
    let pts: Vec<[f32; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
    let pts64 = pts.iter().map(|p| p.map(f64::from)).collect();
    (pts, pts64)
}
