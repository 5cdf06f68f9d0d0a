//! Figure 13: noise on a mesh's surface through a solid-texture atlas.
//!
//! ```text
//! cargo run --release --example sphere -- --out DIR [--mesh sphere|torus|FILE.obj] [--size N]
//! ```
//!
//! Builds the mesh and its atlas, rasterizes the solid coordinates into the atlas (on
//! the GPU where one exists, else on the CPU), runs the noise program over the
//! atlas's covered texels (the `Noise` builder, pruned unless `--prune off`), and
//! renders the mesh textured with the result. Writes `figure13a.png` (the solid
//! coordinates on the mesh, stretched to the full range), `figure13b.png` (its noise)
//! and the two atlases, then one JSON line on stdout (the slices tool's fields).
//! Bad arguments exit with status 2 and one line on stderr; nothing is written then.

#[path = "common/flags.rs"]
mod flags;

use clap::{Parser, ValueEnum};
use flags::{OnOff, SumArg};
use mpnoise::fb::Rules;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine};
use mpnoise::scene::{self, Atlas, Camera, Mesh};
use mpnoise::{FixedPoint, Noise};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// `--mesh`: a built-in mesh or an OBJ file.
#[derive(Debug, Clone, PartialEq, Eq)]
enum MeshArg {
    Sphere,
    Torus,
    Obj(PathBuf),
}

fn parse_mesh(s: &str) -> Result<MeshArg, String> {
    match s {
        "sphere" => Ok(MeshArg::Sphere),
        "torus" => Ok(MeshArg::Torus),
        f if f.to_ascii_lowercase().ends_with(".obj") => Ok(MeshArg::Obj(PathBuf::from(f))),
        _ => Err(format!("{s:?} is not sphere, torus or a FILE.obj")),
    }
}

impl MeshArg {
    fn name(&self) -> String {
        match self {
            Self::Sphere => "sphere".into(),
            Self::Torus => "torus".into(),
            Self::Obj(p) => p.display().to_string(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    Gpu,
    Soft,
}

/// Figure 13: a mesh with noise through a solid-texture atlas.
#[derive(Debug, Parser)]
#[command(name = "sphere")]
struct Args {
    /// The output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The mesh: sphere, torus or FILE.obj.
    #[arg(long, default_value = "sphere", value_parser = parse_mesh)]
    mesh: MeshArg,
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
    /// Where the programs run (default: the GPU, else the CPU).
    #[arg(long, value_enum)]
    backend: Option<Backend>,
    /// Run the noise program fused into one per-texel function.
    #[arg(long)]
    fused: bool,
    /// Band-limit the octave sum to the atlas's sampling.
    #[arg(long)]
    band_limit: bool,
}

/// What the arguments build, checked before anything is written.
struct Prepared {
    mesh: Mesh,
    codes: Vec<[u8; 3]>,
    atlas: Atlas,
    noise: Noise,
}

fn prepare(a: &Args) -> Result<Prepared, String> {
    let e = |e: mpnoise::Error| e.to_string();
    if !(a.beta.is_finite() && a.beta >= 0.0) {
        return Err(format!("--beta {} is not a finite number >= 0", a.beta));
    }
    let format = FixedPoint::new(a.frac_bits).map_err(e)?;
    let mesh = match &a.mesh {
        MeshArg::Sphere => Mesh::uv_sphere(16, 32),
        MeshArg::Torus => Mesh::torus(32, 16, 1.0, 0.4),
        MeshArg::Obj(path) => Mesh::load_obj(path),
    }
    .map_err(e)?;
    let codes = scene::vertex_codes(&mesh, format, a.cells).map_err(e)?;
    let atlas = Atlas::new(&mesh, a.cell).map_err(e)?;
    let noise = Noise::sgi()
        .split(format)
        .octaves(a.octaves)
        .beta(a.beta)
        .sum(a.sum.into())
        .prune(a.prune.on())
        .band_limit(a.band_limit);
    noise.plan(1, 1, 0.0, None).map_err(e)?;
    Ok(Prepared {
        mesh,
        codes,
        atlas,
        noise,
    })
}

fn run(a: &Args, p: Prepared) -> Result<String, String> {
    let e = |e: mpnoise::Error| e.to_string();
    let start = Instant::now();
    let Prepared {
        mesh,
        codes,
        atlas,
        noise,
    } = p;
    std::fs::create_dir_all(&a.out)
        .map_err(|err| format!("cannot create output folder {}: {err}", a.out.display()))?;
    let ctx = match a.backend {
        Some(Backend::Soft) => None,
        Some(Backend::Gpu) => Some(Context::new_headless().map_err(e)?),
        None => match Context::new_headless() {
            Ok(c) => Some(c),
            Err(err) => {
                eprintln!("notice: {err}; running on the CPU instead");
                None
            }
        },
    };
    let camera = Camera::framing(&mesh);
    let (coords, backend, adapter, rules, result, renders) = match &ctx {
        Some(ctx) => {
            let coords =
                mpnoise::gpu::scene::rasterize_gpu(ctx, &mesh, &atlas, &codes).map_err(e)?;
            let rules = ctx.probe().map_err(e)?.rules;
            let mut m: Box<dyn Machine> = if a.fused {
                Box::new(FusedGpu::new(ctx).map_err(e)?)
            } else {
                Box::new(GpuMachine::new(ctx).map_err(e)?)
            };
            let result = noise
                .render_atlas(m.as_mut(), rules.as_ref(), &coords)
                .map_err(e)?;
            let noise_rgba = grey_rgba(&result.noise);
            let a13 = mpnoise::gpu::scene::render_gpu(
                ctx,
                &mesh,
                &atlas,
                &coords.figure(),
                a.size,
                &camera,
            )
            .map_err(e)?;
            let b13 =
                mpnoise::gpu::scene::render_gpu(ctx, &mesh, &atlas, &noise_rgba, a.size, &camera)
                    .map_err(e)?;
            (
                coords,
                "gpu",
                ctx.adapter_name().to_owned(),
                rules,
                result,
                (a13, b13),
            )
        }
        None => {
            let coords = scene::rasterize(&mesh, &atlas, &codes).map_err(e)?;
            let rules = Rules::default();
            let mut m: Box<dyn Machine> = if a.fused {
                Box::new(FusedMachine::with_rules(rules))
            } else {
                Box::new(SoftMachine::with_rules(rules))
            };
            let result = noise
                .render_atlas(m.as_mut(), Some(&rules), &coords)
                .map_err(e)?;
            let noise_rgba = grey_rgba(&result.noise);
            let a13 = scene::render(&mesh, &atlas, &coords.figure(), a.size, &camera).map_err(e)?;
            let b13 = scene::render(&mesh, &atlas, &noise_rgba, a.size, &camera).map_err(e)?;
            let adapter = m.describe();
            (coords, "soft", adapter, Some(rules), result, (a13, b13))
        }
    };
    let rgb = |rgba: &[u8]| -> Vec<u8> {
        rgba.chunks_exact(4)
            .flat_map(|t| [t[0], t[1], t[2]])
            .collect()
    };
    let mut files = Vec::new();
    let mut write = |name: &str, w: u32, h: u32, rgba: &[u8]| -> Result<(), String> {
        let path = a.out.join(name);
        mpnoise::io::write_png_rgb(&path, w, h, &rgb(rgba)).map_err(e)?;
        files.push(path.display().to_string());
        Ok(())
    };
    write("figure13a.png", a.size, a.size, &renders.0)?;
    write("figure13b.png", a.size, a.size, &renders.1)?;
    write(
        "atlas_coordinates.png",
        atlas.width,
        atlas.height,
        &coords.figure(),
    )?;
    write(
        "atlas_noise.png",
        atlas.width,
        atlas.height,
        &grey_rgba(&result.noise),
    )?;
    Ok(json!({
        "method": "sgi",
        "mesh": a.mesh.name(),
        "backend": backend,
        "adapter": adapter,
        "rules": rules.map(|r| r.to_string()),
        "triangles": mesh.triangles.len(),
        "atlas_width": atlas.width,
        "atlas_height": atlas.height,
        "covered_texels": coords.covered(),
        "width": a.size,
        "height": a.size,
        "frac_bits": a.frac_bits,
        "octaves": a.octaves,
        "beta": a.beta,
        "sum": format!("{:?}", a.sum).to_lowercase(),
        "fused": a.fused.then_some(8),
        "prune": a.prune.on(),
        "band_limit": result.band_limit,
        "passes": result.after.passes,
        "copies": result.after.copies,
        "texels": result.after.texels,
        "passes_before": result.before.passes,
        "copies_before": result.before.copies,
        "texels_before": result.before.texels,
        "rms_lsb": result.error.rms,
        "max_lsb": result.error.max,
        "files": files,
        "ms": start.elapsed().as_secs_f64() * 1e3,
    })
    .to_string())
}

fn grey_rgba(grey: &[u8]) -> Vec<u8> {
    grey.iter().flat_map(|&g| [g, g, g, 255]).collect()
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(err) if !err.use_stderr() => {
            print!("{err}");
            return ExitCode::SUCCESS;
        }
        Err(err) => {
            let text = err.to_string();
            let first = text.lines().next().unwrap_or("error: bad arguments").trim();
            let first = first.strip_prefix("error: ").unwrap_or(first);
            eprintln!("error: {first}; see --help");
            return ExitCode::from(2);
        }
    };
    let prepared = match prepare(&args) {
        Ok(p) => p,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    match run(&args, prepared) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
