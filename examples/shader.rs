//! Noise in an application's own shader: a wgpu pipeline of this example's own shades
//! a quad with `noise(p)` from `Noise::wgsl` in its fragment shader, and writes the
//! result as an 8-bit grey PNG. The bytes are those of `Noise::sample` at each pixel's
//! point, on every adapter.
//!
//! ```text
//! cargo run --release --example shader -- --out DIR [--size N] [--r R] [--octaves K]
//! ```
//!
//! Pixel `(x, y)` shows the point `((x + 1/2) / 16, (y + 1/2) / 16, r)`. Ends by
//! printing one JSON line on stdout; bad arguments exit with status 2.

#[path = "common/point_quad.rs"]
mod point_quad;

use clap::Parser;
use mpnoise::gpu::Context;
use mpnoise::Noise;
use std::path::PathBuf;

/// Shades a quad with the crate's noise in this example's own fragment shader.
#[derive(Debug, Parser)]
#[command(name = "shader")]
struct Args {
    /// Where `shader.png` goes.
    #[arg(long)]
    out: PathBuf,
    /// Width and height in pixels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=4096))]
    size: u32,
    /// The third coordinate of every point.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    r: f32,
    /// Octaves of fBm.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    octaves: u32,
}

fn main() {
    let args = Args::parse();
    if let Err(e) = run(&args) {
        eprintln!("shader: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    mpnoise::io::check_writable(&args.out)?;
    let noise = Noise::sgi().octaves(args.octaves);
    let ctx = Context::new_headless()?;
    let quad = point_quad::PointQuad::new(&ctx, &noise.wgsl()?, args.size, args.r)?;
    quad.frame()?;
    let grey = quad.grey()?;
    let path = args.out.join("shader.png");
    mpnoise::io::write_png(&path, args.size, args.size, &grey)?;
    println!(
        "{}",
        serde_json::json!({
            "png": path,
            "adapter": ctx.adapter_name(),
            "size": args.size,
            "r": args.r,
            "octaves": args.octaves,
        })
    );
    Ok(())
}
