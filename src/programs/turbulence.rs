//! 1/f^beta sums of any program's noise: fBm and turbulence (the paper's Figure
//! 1b), 8 bits throughout. [`OctaveSum`] composes over a [`NoiseProgram`] by type, as
//! noise-rs composes its noise functions: `OctaveSum<SgiOptions>` is the paper's sum
//! ([`TurbulenceOptions`]), and the general, combiner and plane programs take octaves
//! the same way.
//!
//! Octave `i` samples the noise at the coordinates scaled by `2^i`. A PixelTransfer
//! scale of 2 would clamp every code above 127 (section 5.2 shows the same for the
//! combiners), so the scaling is a PixelMap, `c -> 2c mod 256`, applied once per
//! octave to the last octave's coordinates: a DrawPixels and a save per input texture
//! (the RGB `solid_map` of the general program keeps its alpha), exact. Each octave
//! runs the whole program (its ops appended again) into its noise texture, over the same
//! textures, and is added into `tex_sum` with its weight `w_i` ([`Octaves::weights`])
//! as a PixelTransfer scale:
//!
//! - fBm: `sum += store(w_i n_i)`. The signed octaves centred on 1/2 need no signed
//!   arithmetic, as the weights add up to 1.
//! - Turbulence: `|2 n - 1| = 2 (max(h - n, 0) + max(n - h, 0))` with `h` the byte 128
//!   (a framebuffer holds no 1/2): two clamped reverse-subtract blends between the
//!   noise and a constant texture `tex_half`, the first saved in `tex_above`, an add,
//!   then `sum += store(2 w_i (..))`.
//!
//! The one refusal is arithmetic: a packed 16.8 noise ([`Accumulate::Packed24`]) is
//! two bytes of one 16-bit value, which the sum's 8-bit blends would add byte by
//! byte ([`crate::ProgramError::PackedUnsupported`]).
//!
//! The 8-bit sum rounds once per octave, so its error against the octaves' model
//! ([`PaperModel::eval_octaves`](crate::reference::PaperModel::eval_octaves) for the
//! SGI program) grows with the octave count while the octaves' own contribution
//! shrinks as `2^(-beta i)`: past the octave whose weight is under an LSB, more
//! octaves add rounding and no detail (measured by `tests/it/turbulence.rs` and the
//! `octaves` example).

use super::sgi::SgiOptions;
use super::{Accumulate, Built, Fused32Of, Inputs, NoiseProgram};
use crate::lattice::{Octaves, Sum};
use crate::pass::{Blend, MapId, PixelMap, Program, Recorder, TexId};
use crate::Result;

/// A 1/f^beta sum of program `P`'s noise.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OctaveSum<P> {
    /// The noise of each octave (for the SGI program: split, tables, weights,
    /// interpolation, hash).
    pub noise: P,
    /// The octaves.
    pub octaves: Octaves,
    /// Band-limiting: octaves from this one on are too fine for the sampling (see
    /// [`Octaves::nyquist_limit`]) and add the byte nearest their term's mean over the
    /// lattice ([`NoiseProgram::octave_mean`]) instead of their noise: a clear and the
    /// weighted add, no noise passes. `None`: every octave is sampled.
    pub band_limit: Option<u32>,
}

/// The paper's sum: octaves of the SGI program.
pub type TurbulenceOptions = OctaveSum<SgiOptions>;

/// The textures of a sum beside its program's own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TurbulenceTextures {
    /// The program's noise texture.
    pub noise: TexId,
    /// The scaled coordinates of the octaves after the first, one per input texture
    /// (`tex_so`, `tex_to`, `tex_ro` for the SGI program).
    pub octave_coords: Vec<TexId>,
    /// The constant byte 128 (turbulence).
    pub half: TexId,
    /// `max(h - n, 0)` of the octave (turbulence).
    pub above: TexId,
    /// The sum, the program's output.
    pub sum: TexId,
}

/// A sum program and its textures.
#[derive(Debug, Clone, PartialEq)]
pub struct TurbulenceProgram {
    /// The program.
    pub program: Program,
    /// Its textures.
    pub textures: TurbulenceTextures,
    /// Per octave, the op count at its end (after `tex_sum` is saved).
    pub octave_ends: Vec<usize>,
}

/// The byte that stands for 1/2 in the turbulence's absolute value.
pub const HALF: u8 = 128;

/// Builds the sum for a `width` x `height` framebuffer; the inputs are the
/// program's ([`NoiseProgram::inputs`]).
pub fn program<P: NoiseProgram>(
    width: u32,
    height: u32,
    options: &OctaveSum<P>,
) -> Result<TurbulenceProgram> {
    sum_program(
        width,
        height,
        &options.noise,
        &options.octaves,
        options.band_limit,
    )
}

fn sum_program(
    width: u32,
    height: u32,
    noise: &dyn NoiseProgram,
    o: &Octaves,
    band_limit: Option<u32>,
) -> Result<TurbulenceProgram> {
    o.validate()?;
    let built = noise.build(width, height)?;
    if built.packed {
        return Err(crate::ProgramError::PackedUnsupported {
            what: "an octave sum",
        }
        .into());
    }
    let inner = &built.program;
    let mut p = Program::new(width, height);
    let mut t = declare(&mut p, &built, noise)?;
    if o.sum == Sum::Turbulence {
        Recorder::new(&mut p)
            .section("Figure 1(b) 1/f sum: tex_half = 1/2, for turbulence's |2n - 1|")
            .clear([HALF; 4])
            .savetex(t.textures.half);
    }
    let mut octave_ends = Vec::new();
    let limit = band_limit.unwrap_or(Octaves::MAX);
    let mean = noise.octave_mean(o);
    let mut coords = t.inputs.clone();
    for (i, w) in o.weights()?.into_iter().enumerate() {
        if i as u32 >= limit {
            octave_ends.push(record_mean(&mut p, i, w, mean, t.textures.sum));
            continue;
        }
        if i > 0 {
            record_doubled(&mut p, i, &coords, &t.textures.octave_coords, t.double);
            coords.clone_from(&t.textures.octave_coords);
        }
        for (input, &c) in inner.inputs().iter().zip(&coords) {
            t.bind[usize::from(input.0)] = c;
        }
        p.append(inner, &t.bind, &format!(" (octave {i})"));
        octave_ends.push(record_weighted(&mut p, (i, w), o.sum, &t.textures));
    }
    p.output(t.textures.sum);
    Ok(TurbulenceProgram {
        program: p,
        textures: t.textures,
        octave_ends,
    })
}

/// What an octave sum declares beside its noise program's textures.
struct Declared {
    /// The noise program's textures, as the sum's (its inputs rebound per octave).
    bind: Vec<TexId>,
    /// The sum's inputs: the noise program's.
    inputs: Vec<TexId>,
    textures: TurbulenceTextures,
    /// The PixelMap `c -> 2c mod 256` that doubles an octave's coordinates.
    double: MapId,
}

/// Declares in `p` the textures of `built` (the noise program's), the octave
/// coordinates, `tex_half`, `tex_above` and `tex_sum`, and the doubling map.
fn declare(p: &mut Program, built: &Built, noise: &dyn NoiseProgram) -> Result<Declared> {
    let inner = &built.program;
    let bind: Vec<TexId> = inner
        .textures()
        .iter()
        .map(|t| match t.input {
            true => p.input(&t.name),
            false => p.texture(&t.name),
        })
        .collect();
    let inputs: Vec<TexId> = inner
        .inputs()
        .iter()
        .map(|t| bind[usize::from(t.0)])
        .collect();
    let octave_coords: Vec<TexId> = inputs
        .iter()
        .map(|&t| {
            let name = format!("{}o", p.name(t));
            p.texture(&name)
        })
        .collect();
    let (half, above, sum) = (
        p.texture("tex_half"),
        p.texture("tex_above"),
        p.texture("tex_sum"),
    );
    let double: Vec<u8> = (0..=255u8).map(|c| Octaves::code(c, 1)).collect();
    let double = p.map(match noise.inputs() {
        Inputs::Rgb => {
            let alpha: Vec<u8> = (0..=255u8).collect();
            PixelMap::new(&double, &double, &double, &alpha)?
        }
        Inputs::Axes(_) => PixelMap::luminance(&double)?,
    });
    let noise = bind[usize::from(built.noise.0)];
    Ok(Declared {
        bind,
        inputs,
        textures: TurbulenceTextures {
            noise,
            octave_coords,
            half,
            above,
            sum,
        },
        double,
    })
}

/// Octave `i`, above the band limit, as the term's `mean` weighted by `w` and added
/// into `sum`; the ops recorded.
fn record_mean(p: &mut Program, i: usize, w: f64, mean: f64, sum: TexId) -> usize {
    let byte = (mean * 255.0).round().clamp(0.0, 255.0) as u8;
    let mut rec = Recorder::new(p);
    rec.section(format!(
        "Figure 1(b) 1/f sum: octave {i} band-limited, its mean added"
    ))
    .clear([byte; 4])
    .set_pixel_transfer(w as f32, 0.0)
    .copy_pixels()
    .reset_pixel_transfer()
    .blend(Blend::Add)
    .blendtex(sum)
    .blend(Blend::Replace)
    .savetex(sum);
    rec.len()
}

/// Octave `i`'s coordinates `to`: the last octave's `from` through the doubling map.
fn record_doubled(p: &mut Program, i: usize, from: &[TexId], to: &[TexId], double: MapId) {
    let mut rec = Recorder::new(p);
    rec.section(format!(
        "Figure 1(b) 1/f sum: octave {i} coordinates doubled"
    ));
    for (&from, &to) in from.iter().zip(to) {
        rec.set_pixel_map(double)
            .draw_pixels(from)
            .reset_pixel_transfer()
            .savetex(to);
    }
}

/// Octave `i`'s noise (fBm) or `|2n - 1|` (turbulence), weighted by `w` and added
/// into `tex_sum`; the ops recorded.
fn record_weighted(
    p: &mut Program,
    (i, w): (usize, f64),
    sum: Sum,
    t: &TurbulenceTextures,
) -> usize {
    let mut rec = Recorder::new(p);
    rec.section(format!(
        "Figure 1(b) 1/f sum: octave {i} weighted into tex_sum"
    ));
    let (noise, half) = (t.noise, t.half);
    let scale = match sum {
        Sum::Fbm => {
            rec.draw_pixels(noise);
            w
        }
        Sum::Turbulence => {
            // Drawn fresh rather than blended onto the noise just saved, so that
            // rendering to texture needs no copy.
            rec.blendtex(half)
                .blend(Blend::ReverseSubtract)
                .blendtex(noise)
                .blend(Blend::Replace)
                .savetex(t.above)
                .blendtex(noise)
                .blend(Blend::ReverseSubtract)
                .blendtex(half)
                .blend(Blend::Add)
                .blendtex(t.above)
                .blend(Blend::Replace);
            2.0 * w
        }
    };
    rec.set_pixel_transfer(scale as f32, 0.0)
        .copy_pixels()
        .reset_pixel_transfer();
    if i > 0 {
        rec.blend(Blend::Add).blendtex(t.sum).blend(Blend::Replace);
    }
    rec.savetex(t.sum);
    rec.len()
}

impl<P: NoiseProgram> NoiseProgram for OctaveSum<P> {
    fn inputs(&self) -> Inputs {
        self.noise.inputs()
    }

    fn build(&self, width: u32, height: u32) -> Result<Built> {
        let p = sum_program(width, height, &self.noise, &self.octaves, self.band_limit)?;
        Ok(Built::new(p.program, p.textures.sum, Accumulate::Blend8))
    }

    /// The octaves' weighted sum of the program's model at the scaled codes
    /// ([`Octaves::combine_limited`]), the band-limited ones at their mean.
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        let model = self.noise.model();
        let limit = self.band_limit.unwrap_or(Octaves::MAX);
        let mean = self.noise.octave_mean(&self.octaves);
        let octaves = self.octaves;
        Box::new(move |codes| {
            octaves.combine_limited(|i| model(codes.map(|c| Octaves::code(c, i))), limit, mean)
        })
    }

    /// None: Fused32 computes one octave; a sum rounds once per octave in 8 bits,
    /// and its f32 form would be the octaves' own sum, not this program's.
    fn float32(&self) -> Option<Fused32Of> {
        None
    }

    /// A sum of sums: the term's mean over its model at a grid of 32 codes a side.
    fn octave_mean(&self, octaves: &Octaves) -> f64 {
        super::lattice_mean(&*self.model(), 3, self.inputs(), octaves)
    }
}
