//! Samples per second of the CPU references over one 256x256 slice (b_f = 4, r = 0.5).

#[path = "../examples/common/points.rs"]
mod points;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::DVec3;
use mpnoise::lattice::Interp;
use mpnoise::lattice::{LatticeTables, WeightScale};
use mpnoise::reference::rayshade::Rayshade;
use mpnoise::reference::{PaperModel, ValueNoise};
use mpnoise::FixedPoint;
use std::hint::black_box;

const SIDE: u32 = 256;

fn points() -> Vec<DVec3> {
    (0..SIDE * SIDE)
        .map(|i| DVec3::new(f64::from(i % SIDE) / 16.0, f64::from(i / SIDE) / 16.0, 0.5))
        .collect()
}

fn bench(c: &mut Criterion) {
    let pts = points();
    let mut g = c.benchmark_group("reference 256x256");
    g.throughput(Throughput::Elements(pts.len() as u64));
    let ray = Rayshade::new();
    g.bench_function("rayshade noise3", |b| {
        b.iter(|| pts.iter().map(|&p| ray.noise3(black_box(p))).sum::<f64>())
    });
    for interp in [Interp::Linear, Interp::Cubic] {
        let v = ValueNoise::new(interp);
        g.bench_function(format!("value noise {interp:?}"), |b| {
            b.iter(|| pts.iter().map(|&p| v.noise3(black_box(p))).sum::<f64>())
        });
    }
    let format = FixedPoint::new(4).unwrap();
    let model = PaperModel::new(format, LatticeTables::default(), WeightScale::Fracshift);
    let codes: Vec<[u8; 3]> = (0..SIDE * SIDE)
        .map(|i| [(i % SIDE) as u8, (i / SIDE) as u8, 8])
        .collect();
    g.bench_function("paper model", |b| {
        b.iter(|| {
            codes
                .iter()
                .map(|&c| model.eval_codes(black_box(c)))
                .sum::<f64>()
        })
    });
    g.finish();
}

/// The point sampler's batch call (`Noise::sample_points`, one thread) against
/// noise-rs `Perlin::get` and fastnoise-lite's `get_noise_3d` (Value 3D) on the same
/// 2^20 random points.
fn points_at_random(c: &mut Criterion) {
    use noise::NoiseFn;
    let (pts, pts64) = points::random_points(1 << 20);
    let mut g = c.benchmark_group("points at random");
    g.throughput(Throughput::Elements(pts.len() as u64));
    let sampler = mpnoise::Noise::sgi().sampler().unwrap();
    let mut out = vec![0u8; pts.len()];
    g.bench_function("mpnoise sample_points", |b| {
        b.iter(|| sampler.points(black_box(&pts), &mut out).unwrap())
    });
    let perlin = noise::Perlin::new(1);
    g.bench_function("noise-rs Perlin::get", |b| {
        b.iter(|| pts64.iter().map(|&p| perlin.get(black_box(p))).sum::<f64>())
    });
    let mut value = fastnoise_lite::FastNoiseLite::new();
    value.set_noise_type(Some(fastnoise_lite::NoiseType::Value));
    g.bench_function("fastnoise-lite get_noise_3d", |b| {
        b.iter(|| {
            black_box(&pts)
                .iter()
                .map(|p| value.get_noise_3d(p[0], p[1], p[2]))
                .sum::<f32>()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench, points_at_random
}
criterion_main!(benches);
