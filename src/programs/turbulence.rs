//! 1/f^beta sums of the SGI program's noise: fBm and turbulence (the paper's
//! Figure 1b), 8 bits throughout.
//!
//! Octave `i` samples the noise at the coordinates scaled by `2^i`. A PixelTransfer
//! scale of 2 would clamp every code above 127 (section 5.2 shows the same for the
//! combiners), so the scaling is a PixelMap, `c -> 2c mod 256`, applied once per
//! octave to the last octave's coordinates: a DrawPixels and a save per axis, exact.
//! Each octave runs the whole SGI program ([`sgi`](super::sgi::program)) into `tex_noise`, over
//! the same textures, and is added into `tex_sum` with its weight `w_i`
//! ([`Octaves::weights`]) as a PixelTransfer scale:
//!
//! - fBm: `sum += store(w_i n_i)`. The signed octaves centred on 1/2 need no signed
//!   arithmetic, as the weights add up to 1.
//! - Turbulence: `|2 n - 1| = 2 (max(h - n, 0) + max(n - h, 0))` with `h` the byte 128
//!   (a framebuffer holds no 1/2): two clamped reverse-subtract blends between the
//!   noise and a constant texture `tex_half`, the first saved in `tex_above`, an add,
//!   then `sum += store(2 w_i (..))`.
//!
//! The 8-bit sum rounds once per octave, so its error against
//! [`PaperModel::eval_octaves`](crate::reference::PaperModel::eval_octaves) grows with
//! the octave count while the octaves' own contribution shrinks as `2^(-beta i)`:
//! past the octave whose weight is under an LSB, more octaves add rounding and no
//! detail (measured by `tests/it/turbulence.rs` and the `octaves` example).

use super::sgi::{self, SgiOptions, SgiTextures};
use crate::lattice::{Octaves, Sum};
use crate::pass::{Blend, PixelMap, Program, Recorder, TexId};
use crate::Result;

/// What the sum is built with.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TurbulenceOptions {
    /// The noise of each octave (split, tables, weights, interpolation, hash).
    pub noise: SgiOptions,
    /// The octaves.
    pub octaves: Octaves,
    /// Band-limiting: octaves from this one on are too fine for the sampling (see
    /// [`Octaves::nyquist_limit`]) and add the byte nearest their term's mean over the
    /// lattice ([`Octaves::mean`]) instead of their noise: a clear and the weighted
    /// add, no noise passes. `None`: every octave is sampled.
    pub band_limit: Option<u32>,
}

/// The textures of a sum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TurbulenceTextures {
    /// The SGI program's textures (with the inputs as `coords`).
    pub noise: SgiTextures,
    /// The scaled coordinates of the octaves after the first (`tex_so`, `tex_to`,
    /// `tex_ro`).
    pub octave_coords: [TexId; 3],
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

/// Builds the sum for a `width` x `height` framebuffer; the inputs are the SGI
/// program's `tex_s`, `tex_t`, `tex_r`.
pub fn program(width: u32, height: u32, options: &TurbulenceOptions) -> Result<TurbulenceProgram> {
    let o = &options.octaves;
    o.validate()?;
    if options.noise.accumulate != super::Accumulate::Blend8 {
        return Err(crate::ProgramError::PackedUnsupported {
            what: "an octave sum",
        }
        .into());
    }
    let mut p = Program::new(width, height);
    let axes = ["s", "t", "r"];
    let inputs = axes.map(|a| p.input(&format!("tex_{a}")));
    let mut noise = sgi::declare(&mut p, inputs, &options.noise);
    let octave_coords = axes.map(|a| p.texture(&format!("tex_{a}o")));
    let half = p.texture("tex_half");
    let above = p.texture("tex_above");
    let sum = p.texture("tex_sum");
    let double: Vec<u8> = (0..=255u8).map(|c| Octaves::code(c, 1)).collect();
    let double = p.map(PixelMap::luminance(&double)?);
    if o.sum == Sum::Turbulence {
        Recorder::new(&mut p)
            .section("Figure 1(b) 1/f sum: tex_half = 1/2, for turbulence's |2n - 1|")
            .clear([HALF; 4])
            .savetex(half);
    }
    let mut octave_ends = Vec::new();
    let limit = options.band_limit.unwrap_or(Octaves::MAX);
    let mean = o.mean(&options.noise.tables, options.noise.hash);
    for (i, w) in o.weights().into_iter().enumerate() {
        if i as u32 >= limit {
            let byte = (mean * 255.0).round().clamp(0.0, 255.0) as u8;
            let mut rec = Recorder::new(&mut p);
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
            octave_ends.push(rec.len());
            continue;
        }
        if i > 0 {
            let mut rec = Recorder::new(&mut p);
            rec.section(format!(
                "Figure 1(b) 1/f sum: octave {i} coordinates doubled"
            ));
            for (&from, &to) in noise.coords.iter().zip(&octave_coords) {
                rec.set_pixel_map(double)
                    .draw_pixels(from)
                    .reset_pixel_transfer()
                    .savetex(to);
            }
            noise.coords = octave_coords;
        }
        sgi::record(&mut p, &noise, &options.noise)?;
        let mut rec = Recorder::new(&mut p);
        rec.section(format!(
            "Figure 1(b) 1/f sum: octave {i} weighted into tex_sum"
        ));
        let scale = match o.sum {
            Sum::Fbm => w,
            Sum::Turbulence => {
                // Drawn fresh rather than blended onto the noise just saved, so that
                // rendering to texture needs no copy.
                rec.blendtex(half)
                    .blend(Blend::ReverseSubtract)
                    .blendtex(noise.noise)
                    .blend(Blend::Replace)
                    .savetex(above)
                    .blendtex(noise.noise)
                    .blend(Blend::ReverseSubtract)
                    .blendtex(half)
                    .blend(Blend::Add)
                    .blendtex(above)
                    .blend(Blend::Replace);
                2.0 * w
            }
        };
        rec.set_pixel_transfer(scale as f32, 0.0)
            .copy_pixels()
            .reset_pixel_transfer();
        if i > 0 {
            rec.blend(Blend::Add).blendtex(sum).blend(Blend::Replace);
        }
        rec.savetex(sum);
        octave_ends.push(rec.len());
    }
    noise.coords = inputs;
    p.output(sum);
    Ok(TurbulenceProgram {
        program: p,
        textures: TurbulenceTextures {
            noise,
            octave_coords,
            half,
            above,
            sum,
        },
        octave_ends,
    })
}

impl super::NoiseProgram for TurbulenceOptions {
    fn build(&self, width: u32, height: u32) -> Result<super::Built> {
        let p = program(width, height, self)?;
        Ok(super::Built::new(
            p.program,
            p.textures.sum,
            super::Accumulate::Blend8,
        ))
    }

    /// [`PaperModel::eval_octaves_limited`](crate::reference::PaperModel::eval_octaves_limited):
    /// the octaves' weighted sum, the band-limited ones at their mean.
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        let model = self.noise.paper_model();
        let limit = self.band_limit.unwrap_or(Octaves::MAX);
        let mean = model.octave_mean(&self.octaves);
        let octaves = self.octaves;
        Box::new(move |codes| model.eval_octaves_limited(codes, &octaves, limit, mean))
    }

    /// None: Fused32 computes one octave; a sum rounds once per octave in 8 bits,
    /// and its f32 form would be the octaves' own sum, not this program's.
    fn float32(&self) -> Option<super::Float32Of> {
        None
    }
}
