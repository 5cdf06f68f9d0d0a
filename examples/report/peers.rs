//! The peers: other crates' noise on the same slice grid, on one thread and on all.

use super::{repeats, Row};

/// A peer's M samples/s on the slice grid of `size` (a step of 1/16), on `threads`
/// threads: `rows(y0, n)` computes rows `y0 .. y0 + n`.
fn peer(size: u32, threads: usize, rows: &(dyn Fn(u32, u32) -> f32 + Sync)) -> f64 {
    let chunk = size.div_ceil(threads as u32);
    let mut best = f64::INFINITY;
    for k in 0..=repeats(size) {
        let start = std::time::Instant::now();
        std::thread::scope(|s| {
            for y0 in (0..size).step_by(chunk as usize) {
                s.spawn(move || std::hint::black_box(rows(y0, chunk.min(size - y0))));
            }
        });
        if k > 0 {
            best = best.min(start.elapsed().as_secs_f64());
        }
    }
    f64::from(size * size) / best / 1e6
}

pub fn peers(size: u32, threads: usize) -> Vec<Row> {
    let perlin = noise::Perlin::new(0);
    let mut value = fastnoise_lite::FastNoiseLite::new();
    value.set_noise_type(Some(fastnoise_lite::NoiseType::Value));
    let point = |f: &(dyn Fn(f32, f32) -> f32 + Sync), y0: u32, n: u32| {
        (y0..y0 + n)
            .flat_map(|y| (0..size).map(move |x| (x as f32 / 16.0, y as f32 / 16.0)))
            .map(|(x, y)| f(x, y))
            .sum::<f32>()
    };
    let f_perlin =
        |x: f32, y: f32| noise::NoiseFn::get(&perlin, [f64::from(x), f64::from(y), 0.5]) as f32;
    let f_value = |x: f32, y: f32| value.get_noise_3d(x * 16.0, y * 16.0, 8.0);
    let simd = |y0: u32, n: u32| {
        let grid = simdnoise::NoiseBuilder::gradient_3d_offset(
            0.0,
            size as usize,
            y0 as f32,
            n as usize,
            0.5,
            1,
        )
        .with_freq(1.0 / 16.0)
        .generate();
        grid.0.iter().sum::<f32>()
    };
    let mut out = Vec::new();
    for t in [1, threads] {
        let backend = format!("cpu ({t} thread{})", if t == 1 { "" } else { "s" });
        let rows: [(&str, f64); 3] = [
            (
                "noise Perlin 3D",
                peer(size, t, &|y0, n| point(&f_perlin, y0, n)),
            ),
            (
                "fastnoise-lite Value 3D",
                peer(size, t, &|y0, n| point(&f_value, y0, n)),
            ),
            ("simdnoise gradient_3d", peer(size, t, &simd)),
        ];
        out.extend(rows.map(|(program, msamples)| Row {
            program: program.into(),
            backend: backend.clone(),
            size,
            msamples,
            ..Row::default()
        }));
    }
    out
}
