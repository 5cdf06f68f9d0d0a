//! The paper's Figures 4, 6 to 9 (the SGI program's own textures, each read after the
//! program runs up to a named mark), 11 and 12 (the combiner program's) and histograms
//! of both noises, from the GPU where there is one (else the soft machine, the same
//! bytes), into `docs/figures/`: `cargo run --release --example figures [-- OUT_DIR]`.

#[path = "common/plot.rs"]
mod plot;

use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::{Image, PixelMap, Program, Recorder, TexId};
use mpnoise::programs::combiner::{self, CombinerOptions};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::Result;
use std::path::{Path, PathBuf};

const SIDE: u32 = 256;
const GAP: u32 = 8;

fn grey(l: &[u8]) -> Vec<u8> {
    l.iter().flat_map(|&v| [v, v, v]).collect()
}

fn rgb(c: &[Vec<u8>]) -> Vec<u8> {
    (0..c[0].len())
        .flat_map(|i| [c[0][i], c[1][i], c[2][i]])
        .collect()
}

/// Panels of `SIDE` x `SIDE` RGB texels side by side, `GAP` white texels apart.
fn write_row(path: &Path, panels: &[Vec<u8>]) -> Result<()> {
    let n = panels.len() as u32;
    let (row, width) = ((SIDE * 3) as usize, n * SIDE + (n - 1) * GAP);
    let mut canvas = vec![255u8; (width * SIDE * 3) as usize];
    for (i, p) in panels.iter().enumerate() {
        for y in 0..SIDE as usize {
            let dst = (y * width as usize + i * (SIDE + GAP) as usize) * 3;
            canvas[dst..dst + row].copy_from_slice(&p[y * row..(y + 1) * row]);
        }
    }
    mpnoise::io::write_png_rgb(path, width, SIDE, &canvas)?;
    println!("{}", path.display());
    Ok(())
}

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("docs/figures"), PathBuf::from);
    mpnoise::io::check_writable(&out)?;
    let mut m: Box<dyn Machine> = match mpnoise::gpu::Context::new_headless() {
        Ok(ctx) => Box::new(mpnoise::gpu::GpuMachine::new(&ctx)?),
        Err(e) => {
            eprintln!("notice: {e}; running on the soft machine instead");
            Box::new(SoftMachine::new())
        }
    };
    eprintln!("machine: {}", m.describe());
    let options = SgiOptions::default();
    let sgi = sgi::program(SIDE, SIDE, &options)?;
    let inputs = sgi::slice_inputs(SIDE, SIDE, 8)?;
    let ins = [&inputs[0], &inputs[1], &inputs[2]];
    // Channel R of a texture (or the framebuffer) after the first `ops` ops of `p`.
    let mut read = |p: &Program, ops: usize, tex: Option<TexId>| -> Result<Vec<u8>> {
        m.run(&p.prefix(ops), &ins)?;
        m.read(tex.map_or(Target::Framebuffer, Target::Texture))?
            .channel(0)
    };
    let (t, all) = (sgi.textures, sgi.program.ops().len());
    let p = &sgi.program;

    // Figure 4: solid_map, the integer parts shifted back left for contrast, the weights.
    let shift = |v: Vec<u8>| -> Vec<u8> {
        v.iter()
            .map(|&b| b << options.format.frac_bits().min(7))
            .collect()
    };
    let mut axes = |tex: [TexId; 3], f: &dyn Fn(Vec<u8>) -> Vec<u8>| -> Result<Vec<u8>> {
        let c: Vec<Vec<u8>> = tex
            .iter()
            .map(|&x| read(p, all, Some(x)).map(f))
            .collect::<Result<_>>()?;
        Ok(rgb(&c))
    };
    let fig4 = [
        axes(t.coords, &|v| v)?,
        axes(t.int, &shift)?,
        axes(t.weight, &|v| v)?,
    ];
    write_row(&out.join("fig4.png"), &fig4)?;

    let mut at = |mark: &str, tex| read(p, sgi.mark(mark)?, tex);
    // Figure 6: random(s), random(t), their sum (with random(r)), re-randomized.
    let fig6 = [
        at("corner0/sum", Some(t.random[0]))?,
        at("corner0/sum", Some(t.random[1]))?,
        at("corner0/sum", None)?,
        at("corner0/random", None)?,
    ];
    write_row(&out.join("fig6.png"), &fig6.map(|v| grey(&v)))?;

    // Figure 7: the random values of the four (s, t) corners; Figure 8: the same,
    // scaled by the s and t weights.
    for (fig, stage) in [("fig7", "random"), ("fig8", "weighted_st")] {
        let corners: Vec<Vec<u8>> = (0..4)
            .map(|k| at(&format!("corner{k}/{stage}"), None).map(|v| grey(&v)))
            .collect::<Result<_>>()?;
        write_row(&out.join(format!("{fig}.png")), &corners)?;
    }

    // Figure 9: the noise.
    let noise = read(p, all, Some(t.noise))?;
    write_row(&out.join("fig9.png"), &[grey(&noise)])?;

    // Figures 11 and 12: the register-combiner program's corner randoms of corner 0
    // before and after the second randomization, and its noise.
    let comb = combiner::program(SIDE, SIDE, &CombinerOptions::default())?;
    let (c, ct) = (&comb.program, comb.textures);
    let at = comb.mark("corner0/corranran")?;
    let fig11 = [
        read(c, at, Some(ct.corran))?,
        read(c, at, Some(ct.corranran))?,
    ];
    write_row(&out.join("fig11.png"), &fig11.map(|v| grey(&v)))?;
    let comb_noise = read(c, c.ops().len(), Some(ct.noise))?;
    write_row(&out.join("fig12.png"), &[grey(&comb_noise)])?;

    // Histograms: the combiner noise, the same equalized by a PixelMap built from its
    // measured distribution (run on the machine), and the SGI noise.
    let mut eq = Program::new(SIDE, SIDE);
    let src = eq.input("tex_noise");
    let map = eq.map(PixelMap::equalizing(&comb_noise));
    Recorder::new(&mut eq)
        .blendtex(src)
        .set_pixel_map(map)
        .copy_pixels();
    m.run(&eq, &[&Image::luminance(SIDE, SIDE, &comb_noise)?])?;
    let equalized = m.read(Target::Framebuffer)?.channel(0)?;
    let panels = [
        ("combiner program's noise", &comb_noise[..]),
        ("the same, equalized by a PixelMap", &equalized[..]),
        ("SGI program's noise", &noise[..]),
    ];
    let path = out.join("histograms.svg");
    plot::histograms(&path, &panels).map_err(|message| mpnoise::IoError::Write {
        path: path.display().to_string(),
        message,
    })?;
    println!("{}", path.display());
    Ok(())
}
