//! The peers: other crates' noise on the same slice grid, on one thread and on all,
//! and simdnoise head to head with the fused CPU machine.

use super::{repeats, Row, R};
use mpnoise::fb::Rules;
use mpnoise::machine::{FusedMachine, Machine, Target};
use mpnoise::Noise;

/// One timed run of `rows` over the slice grid of `size` on `threads` threads, in
/// seconds: `rows(y0, n)` computes rows `y0 .. y0 + n`.
fn once(size: u32, threads: usize, rows: &(dyn Fn(u32, u32) -> f32 + Sync)) -> f64 {
    let chunk = size.div_ceil(threads as u32);
    let start = std::time::Instant::now();
    std::thread::scope(|s| {
        for y0 in (0..size).step_by(chunk as usize) {
            s.spawn(move || std::hint::black_box(rows(y0, chunk.min(size - y0))));
        }
    });
    start.elapsed().as_secs_f64()
}

/// A peer's M samples/s on the slice grid of `size` (a step of 1/16), on `threads`
/// threads: a warm-up run, one timed run to size the timed runs by, then those (as the
/// rows are timed).
fn peer(size: u32, threads: usize, rows: &(dyn Fn(u32, u32) -> f32 + Sync)) -> f64 {
    once(size, threads, rows);
    let mut best = once(size, threads, rows);
    for _ in 0..repeats(best) {
        best = best.min(once(size, threads, rows));
    }
    f64::from(size * size) / best / 1e6
}

/// simdnoise `gradient_3d` over rows `y0 .. y0 + n` of the slice grid of `size` at
/// `z = 0.5`, summed.
fn simdnoise(size: u32, y0: u32, n: u32) -> f32 {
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
}

/// The fused CPU machine's SGI slice of `size`² at `r = R` against simdnoise
/// `gradient_3d` on the same grid, on one thread and on `threads`, timed in
/// alternation: each of `rounds` rounds runs each of the four once (after a warm-up
/// round), so that all four see the same minutes of a machine whose speed drifts; each
/// speed is the best of the rounds.
pub fn head_to_head(
    rules: &Rules,
    size: u32,
    threads: usize,
    rounds: usize,
) -> Result<Vec<Row>, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let plan = Noise::sgi().plan(size, size, R, Some(rules)).map_err(e)?;
    let sp = &plan.slice;
    let inputs = sp.input_refs();
    let mut machines: Vec<FusedMachine> = [1, threads]
        .map(|t| FusedMachine::with_rules(*rules).threads(t))
        .into();
    let mut best = [f64::INFINITY; 4];
    for round in 0..=rounds {
        for (k, m) in machines.iter_mut().enumerate() {
            let start = std::time::Instant::now();
            m.run(&sp.program, &inputs).map_err(e)?;
            drop(m.read(Target::Texture(sp.noise)).map_err(e)?);
            let fused = start.elapsed().as_secs_f64();
            let simd = once(size, [1, threads][k], &|y0, n| simdnoise(size, y0, n));
            if round > 0 {
                best[2 * k] = best[2 * k].min(fused);
                best[2 * k + 1] = best[2 * k + 1].min(simd);
            }
        }
    }
    let label = |t: usize| format!("cpu ({t} thread{})", if t == 1 { "" } else { "s" });
    Ok([
        ("head to head: sgi fused8", label(1), best[0]),
        ("head to head: simdnoise gradient_3d", label(1), best[1]),
        ("head to head: sgi fused8", label(threads), best[2]),
        (
            "head to head: simdnoise gradient_3d",
            label(threads),
            best[3],
        ),
    ]
    .map(|(program, backend, seconds)| Row {
        program: program.into(),
        backend,
        size,
        msamples: f64::from(size * size) / seconds / 1e6,
        ..Row::default()
    })
    .into())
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
    let simd = |y0: u32, n: u32| simdnoise(size, y0, n);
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
