//! The peers: other crates' noise on the same slice grid, on one thread and on all,
//! and simdnoise head to head with the fused CPU machine.

use super::{point_quad, repeats, Row, R};
use mpnoise::machine::{FusedMachine, Machine, Target};
use mpnoise::rules::Rules;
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

/// The best time of `f` in seconds, as the rows are timed: a warm-up run, one run to
/// size the timed runs by, then those.
fn best_of(f: &mut dyn FnMut() -> Result<(), String>) -> Result<f64, String> {
    let mut timed = || -> Result<f64, String> {
        let start = std::time::Instant::now();
        f()?;
        Ok(start.elapsed().as_secs_f64())
    };
    timed()?;
    let mut best = timed()?;
    for _ in 0..repeats(best) {
        best = best.min(timed()?);
    }
    Ok(best)
}

/// The best time of each of `runs` over `rounds` rounds after a warm-up round, each
/// round running each once in turn.
fn alternating<const N: usize>(
    rounds: usize,
    mut runs: [&mut dyn FnMut() -> Result<(), String>; N],
) -> Result<[f64; N], String> {
    let mut best = [f64::INFINITY; N];
    for round in 0..=rounds {
        for (b, run) in best.iter_mut().zip(runs.iter_mut()) {
            let start = std::time::Instant::now();
            run()?;
            if round > 0 {
                *b = b.min(start.elapsed().as_secs_f64());
            }
        }
    }
    Ok(best)
}

/// Noise in an application's own shader and on the CPU at points: the point module
/// (`Noise::wgsl`) in a fragment shader against the fused GPU machine on one SGI slice
/// of `size`² at `r = R` (a draw and its readback each), and `Sampler::points` on one
/// thread against noise-rs `Perlin::get` and fastnoise-lite's `get_noise_3d` (Value
/// 3D) on the same 2^20 random points, in alternating rounds.
pub fn points(ctx: &mpnoise::gpu::Context, rules: &Rules, size: u32) -> Result<Vec<Row>, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let noise = Noise::sgi();
    let quad =
        point_quad::PointQuad::new(ctx, &noise.wgsl().map_err(e)?, size, R as f32).map_err(e)?;
    let module = best_of(&mut || {
        quad.frame().map_err(e)?;
        quad.grey().map(drop).map_err(e)
    })?;
    let mut m = mpnoise::gpu::FusedGpu::checked(ctx, *rules).map_err(e)?;
    let plan = noise.plan(size, size, R, Some(rules)).map_err(e)?;
    let sp = &plan.slice;
    let fused = best_of(&mut || {
        m.run(&sp.program, &sp.input_refs()).map_err(e)?;
        m.read(Target::Texture(sp.noise)).map(drop).map_err(e)
    })?;
    let (pts, pts64) = super::points::random_points(1 << 20);
    let sampler = noise.sampler().map_err(e)?;
    let mut out = vec![0u8; pts.len()];
    let perlin = noise::Perlin::new(0);
    let mut value = fastnoise_lite::FastNoiseLite::new();
    value.set_noise_type(Some(fastnoise_lite::NoiseType::Value));
    // The three in alternating rounds, as the head to head: they share the minutes of
    // a machine whose speed drifts.
    let [sampled, perlin_time, value_time] = alternating(
        15,
        [
            &mut || sampler.points(&pts, &mut out).map_err(e),
            &mut || {
                let sum: f64 = pts64.iter().map(|&p| noise::NoiseFn::get(&perlin, p)).sum();
                std::hint::black_box(sum);
                Ok(())
            },
            &mut || {
                let sum: f32 = pts
                    .iter()
                    .map(|p| value.get_noise_3d(p[0], p[1], p[2]))
                    .sum();
                std::hint::black_box(sum);
                Ok(())
            },
        ],
    )?;
    let row = |program: &str, backend: &str, size: u32, seconds: f64| Row {
        program: program.into(),
        backend: backend.into(),
        size,
        msamples: f64::from(size * size) / seconds / 1e6,
        ..Row::default()
    };
    Ok(vec![
        row("sgi point module in a fragment shader", "gpu", size, module),
        row("sgi as written", "fused8 gpu", size, fused),
        row(
            "sgi sample_points, 2^20 random points",
            "cpu (1 thread)",
            1024,
            sampled,
        ),
        row(
            "noise Perlin::get, the same points",
            "cpu (1 thread)",
            1024,
            perlin_time,
        ),
        row(
            "fastnoise-lite Value 3D get_noise_3d, the same points",
            "cpu (1 thread)",
            1024,
            value_time,
        ),
    ])
}
