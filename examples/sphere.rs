//! Figure 13: noise on a mesh's surface through a solid-texture atlas.
//!
//! ```text
//! cargo run --release --example sphere -- --out DIR [--mesh sphere|torus|FILE.obj] [--size N]
//! ```
//!
//! Builds the mesh, its atlas and its solid coordinates ([`Scene`]), and renders
//! Figure 13 ([`Runner::render_scene`]) on the GPU where one exists, else on the CPU:
//! `figure13a.png` (the solid coordinates on the mesh), `figure13b.png` (its noise) and
//! the two atlases, then one JSON line on stdout (the slices tool's fields). Bad
//! arguments exit with status 2 and one line on stderr; nothing is written then.

#[path = "common/flags.rs"]
mod flags;

use clap::Parser;
use flags::{OnOff, SumArg};
use mpnoise::gpu::Context;
use mpnoise::rules::Rules;
use mpnoise::scene::{Mesh, Scene};
use mpnoise::{Backend, FixedPoint, Noise, Runner};
use serde_json::json;
use std::path::PathBuf;

/// Figure 13: a mesh with noise through a solid-texture atlas.
#[derive(Debug, Parser)]
#[command(name = "sphere")]
struct Args {
    /// The output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The mesh: sphere, torus or FILE.obj.
    #[arg(long, default_value = "sphere", value_parser = |s: &str| (["sphere", "torus"].contains(&s) || s.to_ascii_lowercase().ends_with(".obj")).then(|| s.to_owned()).ok_or(format!("{s:?} is not sphere, torus or a FILE.obj")))]
    mesh: String,
    /// Width and height of the renders in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(16..=4096))]
    size: u32,
    /// Texels per side of each triangle's atlas cell.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(8..=64))]
    cell: u32,
    /// Lattice cells across the mesh's largest side.
    #[arg(long, default_value_t = 8.0)]
    cells: f64,
    /// Fraction bits of the 8-bit coordinates.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=8))]
    frac_bits: u32,
    /// Octaves of a 1/f^beta sum.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    octaves: u32,
    /// The sum's spectral exponent.
    #[arg(long, default_value_t = 1.0)]
    beta: f64,
    /// fbm or turbulence.
    #[arg(long, value_enum, default_value = "fbm")]
    sum: SumArg,
    /// Prune the program to the atlas's covered texels and what they need.
    #[arg(long, value_enum, default_value = "on")]
    prune: OnOff,
    /// Where the programs run: gpu or soft (default: the GPU, else the CPU).
    #[arg(long, value_parser = |s: &str| match s { "gpu" => Ok(true), "soft" => Ok(false), _ => Err(format!("{s:?} is not gpu or soft")) })]
    backend: Option<bool>,
    /// Run the noise program fused into one per-texel function.
    #[arg(long)]
    fused: bool,
    /// Band-limit the octave sum to the atlas's sampling.
    #[arg(long)]
    band_limit: bool,
}

/// The scene and the noise the arguments build, checked before anything is written.
fn prepare(a: &Args) -> Result<(Scene, Noise), String> {
    let e = |e: mpnoise::Error| e.to_string();
    let format = FixedPoint::new(a.frac_bits).map_err(e)?;
    let mesh = match a.mesh.as_str() {
        "sphere" => Mesh::uv_sphere(16, 32),
        "torus" => Mesh::torus(32, 16, 1.0, 0.4),
        obj => Mesh::load_obj(obj.as_ref()),
    };
    let scene = Scene::new(mesh.map_err(e)?, format, a.cells, a.cell).map_err(e)?;
    let noise = Noise::sgi()
        .split(format)
        .octaves(a.octaves)
        .beta(a.beta)
        .sum(a.sum.into())
        .prune(a.prune.on())
        .band_limit(a.band_limit);
    noise.plan(1, 1, 0.0, None).map_err(e)?;
    Ok((scene, noise))
}

fn run(a: Args, (scene, noise): (Scene, Noise)) -> Result<String, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let start = std::time::Instant::now();
    mpnoise::io::check_writable(&a.out).map_err(e)?;
    let backend = match a.fused {
        true => Backend::FusedGpu,
        false => Backend::GPU,
    };
    let cpu = || Runner::cpu(backend.cpu_twin(), Rules::default()).map_err(e);
    let mut runner = match a.backend {
        Some(false) => cpu()?,
        gpu => match Context::new_headless().and_then(|ctx| Runner::gpu(backend, &ctx)) {
            Ok(runner) => runner,
            Err(err) if gpu.is_some() => return Err(err.to_string()),
            Err(err) => {
                eprintln!("notice: {err}; running on the CPU instead");
                cpu()?
            }
        },
    };
    let out = runner.render_scene(&noise, &scene, a.size).map_err(e)?;
    let grey: Vec<u8> = out.noise.noise.iter().flat_map(|&g| [g, g, g]).collect();
    let rgb = |rgba: &[u8]| -> Vec<u8> {
        rgba.chunks_exact(4)
            .flat_map(|t| [t[0], t[1], t[2]])
            .collect()
    };
    let (aw, ah) = (scene.atlas.width, scene.atlas.height);
    let images = [
        ("figure13a.png", a.size, a.size, rgb(&out.solid)),
        ("figure13b.png", a.size, a.size, rgb(&out.textured)),
        ("atlas_coordinates.png", aw, ah, rgb(&out.coords.figure())),
        ("atlas_noise.png", aw, ah, grey),
    ];
    let mut files = Vec::new();
    for (name, w, h, rgb) in images {
        let path = a.out.join(name);
        mpnoise::io::write_png_rgb(&path, w, h, &rgb).map_err(e)?;
        files.push(path.display().to_string());
    }
    let (r, gpu) = (&out.noise, runner.backend().is_gpu());
    Ok(json!({
        "method": "sgi", "mesh": a.mesh, "backend": if gpu { "gpu" } else { "soft" },
        "adapter": runner.adapter(), "rules": runner.rules().map(|r| r.to_string()),
        "triangles": scene.mesh.triangles.len(), "atlas_width": aw, "atlas_height": ah,
        "covered_texels": out.coords.covered(), "width": a.size, "height": a.size,
        "frac_bits": a.frac_bits, "octaves": a.octaves, "beta": a.beta,
        "sum": mpnoise::lattice::Sum::from(a.sum).name(), "fused": a.fused.then_some(8),
        "prune": a.prune.on(), "band_limit": r.band_limit,
        "passes": r.after.passes, "copies": r.after.copies, "texels": r.after.texels,
        "passes_before": r.before.passes, "copies_before": r.before.copies,
        "texels_before": r.before.texels, "rms_lsb": r.error.rms, "max_lsb": r.error.max,
        "files": files, "ms": start.elapsed().as_secs_f64() * 1e3,
    })
    .to_string())
}

fn main() -> std::process::ExitCode {
    flags::main(prepare, run)
}
