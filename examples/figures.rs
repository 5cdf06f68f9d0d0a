//! Regenerates the paper's Figures 4, 6, 7, 8 and 9 from the SGI program's real
//! intermediate textures, Figures 11 and 12 from the register-combiner program's, and
//! histograms of both noises (the combiner's also equalized), read back from the
//! machine, into `docs/figures/`.
//!
//! ```text
//! cargo run --release --example figures [-- OUT_DIR]
//! ```
//!
//! Runs on the GPU when there is one, else on the soft machine (they give the same
//! bytes). Intermediate framebuffers are read by running the program up to a named
//! mark ([`SgiProgram::marks`]).

use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::{Image, PixelMap, Program, Recorder, TexId};
use mpnoise::programs::combiner::{self, CombinerOptions};
use mpnoise::programs::sgi::{self, SgiOptions, SgiProgram};
use mpnoise::Result;
use std::path::{Path, PathBuf};

const SIDE: u32 = 256;
const GAP: u32 = 8;
const R_CODE: u8 = 8;

/// A panel: `SIDE * SIDE` RGB texels.
type Panel = Vec<u8>;

fn grey(l: &[u8]) -> Panel {
    l.iter().flat_map(|&v| [v, v, v]).collect()
}

fn rgb(r: &[u8], g: &[u8], b: &[u8]) -> Panel {
    r.iter()
        .zip(g)
        .zip(b)
        .flat_map(|((&r, &g), &b)| [r, g, b])
        .collect()
}

fn write_row(path: &Path, panels: &[Panel]) -> Result<()> {
    let n = panels.len() as u32;
    let width = n * SIDE + (n - 1) * GAP;
    let mut canvas = vec![255u8; (width * SIDE * 3) as usize];
    for (i, p) in panels.iter().enumerate() {
        let x0 = i as u32 * (SIDE + GAP);
        for y in 0..SIDE {
            let src = (y * SIDE * 3) as usize;
            let dst = ((y * width + x0) * 3) as usize;
            canvas[dst..dst + (SIDE * 3) as usize]
                .copy_from_slice(&p[src..src + (SIDE * 3) as usize]);
        }
    }
    mpnoise::io::write_png_rgb(path, width, SIDE, &canvas)?;
    println!("{}", path.display());
    Ok(())
}

struct Run<'a> {
    machine: Box<dyn Machine>,
    sgi: &'a SgiProgram,
    inputs: [Image; 3],
}

impl Run<'_> {
    /// Channel R of a texture and of the framebuffer after the first `ops` ops.
    fn at(&mut self, ops: usize, tex: Option<TexId>) -> Result<Vec<u8>> {
        let p = self.sgi.program.prefix(ops);
        let i = &self.inputs;
        self.machine.run(&p, &[&i[0], &i[1], &i[2]])?;
        let target = tex.map_or(Target::Framebuffer, Target::Texture);
        self.machine.read(target)?.channel(0)
    }

    fn at_mark(&mut self, mark: &str, tex: Option<TexId>) -> Result<Vec<u8>> {
        let ops = self.sgi.mark(mark).ok_or_else(|| {
            mpnoise::Error::Program(mpnoise::ProgramError::UnknownMark {
                name: mark.to_owned(),
                known: self
                    .sgi
                    .marks
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        })?;
        self.at(ops, tex)
    }
}

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("docs/figures"), PathBuf::from);
    std::fs::create_dir_all(&out).map_err(|e| {
        mpnoise::Error::Io(mpnoise::IoError::Write {
            path: out.display().to_string(),
            message: e.to_string(),
        })
    })?;
    let options = SgiOptions::default();
    let sgi = sgi::program(SIDE, SIDE, &options)?;
    let machine: Box<dyn Machine> = match mpnoise::gpu::Context::new_headless() {
        Ok(ctx) => Box::new(mpnoise::gpu::GpuMachine::new(&ctx)?),
        Err(e) => {
            eprintln!("notice: {e}; running on the soft machine instead");
            Box::new(SoftMachine::new())
        }
    };
    eprintln!("machine: {}", machine.describe());
    let mut run = Run {
        machine,
        sgi: &sgi,
        inputs: sgi::slice_inputs(SIDE, SIDE, R_CODE)?,
    };
    let t = sgi.textures;
    let all = sgi.program.ops().len();
    let shift = |v: Vec<u8>| -> Vec<u8> {
        v.iter()
            .map(|&b| b << options.format.frac_bits().min(7))
            .collect()
    };

    // Figure 4: solid_map, the integer parts shifted back left for contrast, the weights.
    let c: Vec<Vec<u8>> = (0..3)
        .map(|a| run.at(all, Some(t.coords[a])))
        .collect::<Result<_>>()?;
    let int: Vec<Vec<u8>> = (0..3)
        .map(|a| run.at(all, Some(t.int[a])).map(shift))
        .collect::<Result<_>>()?;
    let w: Vec<Vec<u8>> = (0..3)
        .map(|a| run.at(all, Some(t.weight[a])))
        .collect::<Result<_>>()?;
    write_row(
        &out.join("fig4.png"),
        &[
            rgb(&c[0], &c[1], &c[2]),
            rgb(&int[0], &int[1], &int[2]),
            rgb(&w[0], &w[1], &w[2]),
        ],
    )?;

    // Figure 6: random(s), random(t), their sum (with random(r)), re-randomized.
    let sin = run.at_mark("corner0/sum", Some(t.random[0]))?;
    let tin = run.at_mark("corner0/sum", Some(t.random[1]))?;
    let sum = run.at_mark("corner0/sum", None)?;
    let ran = run.at_mark("corner0/random", None)?;
    write_row(
        &out.join("fig6.png"),
        &[grey(&sin), grey(&tin), grey(&sum), grey(&ran)],
    )?;

    // Figure 7: the random values of the four (s, t) corners.
    let corners: Vec<Panel> = (0..4)
        .map(|k| {
            run.at_mark(&format!("corner{k}/random"), None)
                .map(|v| grey(&v))
        })
        .collect::<Result<_>>()?;
    write_row(&out.join("fig7.png"), &corners)?;

    // Figure 8: the same, scaled by the s and t weights.
    let weighted: Vec<Panel> = (0..4)
        .map(|k| {
            run.at_mark(&format!("corner{k}/weighted_st"), None)
                .map(|v| grey(&v))
        })
        .collect::<Result<_>>()?;
    write_row(&out.join("fig8.png"), &weighted)?;

    // Figure 9: the noise.
    let noise = run.at(all, Some(t.noise))?;
    write_row(&out.join("fig9.png"), &[grey(&noise)])?;

    // Figures 11 and 12: the register-combiner program's corner randoms of corner 0
    // before and after the second randomization, and its noise.
    let comb = combiner::program(SIDE, SIDE, &CombinerOptions::default())?;
    let m = &mut run.machine;
    let i = &run.inputs;
    let ins = [&i[0], &i[1], &i[2]];
    let at = comb
        .mark("corner0/corranran")
        .unwrap_or(comb.program.ops().len());
    m.run(&comb.program.prefix(at), &ins)?;
    let corran = m.read(Target::Texture(comb.textures.corran))?.channel(0)?;
    let corranran = m
        .read(Target::Texture(comb.textures.corranran))?
        .channel(0)?;
    write_row(&out.join("fig11.png"), &[grey(&corran), grey(&corranran)])?;
    m.run(&comb.program, &ins)?;
    let comb_noise = m.read(Target::Texture(comb.textures.noise))?.channel(0)?;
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
    write_row(
        &out.join("histograms.png"),
        &[
            histogram(&comb_noise),
            histogram(&equalized),
            histogram(&noise),
        ],
    )?;
    Ok(())
}

/// A 16-bin histogram panel (bin `b` holds bytes `16 b ..= 16 b + 15`): bar heights
/// are shares of the texels, a quarter of them full height, black on white.
fn histogram(v: &[u8]) -> Panel {
    let mut counts = [0u64; 16];
    for &b in v {
        counts[usize::from(b >> 4)] += 1;
    }
    let full = (v.len() as u64 / 4).max(1);
    let mut panel = vec![255u8; (SIDE * SIDE * 3) as usize];
    for x in 0..SIDE {
        let n = counts[(x / 16) as usize];
        let h = (n * u64::from(SIDE) / full).min(u64::from(SIDE)) as u32;
        if x % 16 == 15 {
            continue;
        }
        for y in SIDE - h..SIDE {
            let at = ((y * SIDE + x) * 3) as usize;
            panel[at..at + 3].fill(0);
        }
    }
    panel
}
