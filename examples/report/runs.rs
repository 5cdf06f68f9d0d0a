//! The report's runs: the backends of each program, one measured row, the volume row.

use super::{repeats, Row, R};
use mpnoise::gpu::Context;
use mpnoise::rules::Precision;
use mpnoise::{Backend, Noise, Runner};

/// The backends of a program at a size, each pruned or not. The multipass GPU run of
/// the combiner program at 1024 takes seconds a frame on a software adapter.
pub fn backends(name: &str, size: u32, float32: bool) -> Vec<(Backend, bool)> {
    let long = size > 256 && name.starts_with("combiner");
    let gpu = |precision, render_to_texture| Backend::Gpu {
        precision,
        render_to_texture,
    };
    let mut b = vec![(Backend::Soft, false), (Backend::Soft, true)];
    b.extend([1, 0].map(|threads| (Backend::FusedCpu { threads }, true)));
    b.push((Backend::FusedGpu, true));
    if !long {
        b.extend([
            (Backend::GPU, false),
            (gpu(Precision::Unorm8, true), false),
            (Backend::GPU, true),
        ]);
    }
    if size <= 256 && !name.contains("packed") {
        b.extend([Precision::Float16, Precision::Float32].map(|p| (gpu(p, false), false)));
    }
    if float32 {
        b.extend([1, 0].map(|threads| (Backend::Fused32Cpu { threads }, false)));
        b.push((Backend::Fused32Gpu, false));
    }
    b
}

/// The volume row: `depth` slices of `side`² from `r = R`, one lattice code apart, on
/// `b` (the GPU backends into a 3D texture on the device, no readback), in M samples/s
/// of the second of two runs.
pub fn volume(ctx: &Context, b: Backend, side: u32, depth: u32) -> Result<Row, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let (mut runner, noise) = (Runner::gpu(b, ctx).map_err(e)?, Noise::sgi());
    let texture = ctx
        .create_volume_texture("report volume", (side, side, depth))
        .map_err(e)?;
    let mut seconds = 0.0;
    for _ in 0..2 {
        let start = std::time::Instant::now();
        match b.is_gpu() {
            true => drop(runner.render_volume_into(&noise, &texture, R).map_err(e)?),
            false => drop(
                runner
                    .render_volume(&noise, (side, side, depth), R, &mut |_| {})
                    .map_err(e)?,
            ),
        }
        seconds = start.elapsed().as_secs_f64();
    }
    let pruned = if matches!(b, Backend::Gpu { .. }) {
        ", pruned"
    } else {
        ""
    };
    Ok(Row {
        program: format!("sgi volume {depth}x{side}²"),
        backend: format!("{}{pruned}", b.name()),
        size: side,
        msamples: f64::from(side * side * depth) / seconds / 1e6,
        ..Row::default()
    })
}

/// One row of `noise` on `backend` at `size` (and `octaves`, for the scaling table).
pub fn measure(
    ctx: &Context,
    name: &str,
    noise: &Noise,
    (b, prune): (Backend, bool),
    size: u32,
    int: bool,
) -> Result<Row, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let mut runner = Runner::gpu(b, ctx).map_err(e)?;
    let noise = noise.clone().prune(prune);
    let out = runner.render(&noise, size, size, R).map_err(e)?;
    // One timed run (after its warm-up) to size the timed runs by.
    let mut timed = |r: f64| {
        let once = runner.time(&noise, (size, size, r), 1)?;
        let seconds = f64::from(size) * f64::from(size) / (once.msamples_per_s * 1e6);
        let more = runner.time(&noise, (size, size, r), repeats(seconds))?;
        // The best of all the timed runs, the sizing one too (as for the peers).
        Ok::<_, mpnoise::Error>(match more.msamples_per_s >= once.msamples_per_s {
            true => more,
            false => once,
        })
    };
    let t = timed(R).map_err(e)?;
    let t_int = int.then(|| timed(0.0)).transpose().map_err(e)?;
    let multipass = matches!(b, Backend::Soft | Backend::Gpu { .. });
    let pruned = if prune && multipass { ", pruned" } else { "" };
    Ok(Row {
        program: name.into(),
        backend: format!("{}{pruned}", b.name()),
        size,
        msamples: t.msamples_per_s,
        msamples_int: t_int.map(|t| t.msamples_per_s),
        passes: multipass.then_some(out.after.passes),
        copies: multipass.then(|| t.texture_copies.unwrap_or(out.after.copies)),
        memory: Some(t.memory_bytes),
        rms: Some(out.error.rms),
        max: Some(out.error.max),
    })
}
