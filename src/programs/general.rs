//! Figure 3 of the paper, the general multipass algorithm, on one RGB texture.
//!
//! `solid_map` holds the s, t, r codes in R, G, B. All three axes are decomposed at
//! once, by the section 4 PixelTransfers on the RGB image: `solid_int = solid_map >>
//! b_f` (the shift right with the same rounding bias as the SGI program),
//! `solid_intpp = solid_int + 1/255`, and `weight = (solid_map - (solid_int << b_f))`
//! scaled by `fracshift`. The weight's luminance images R(), G(), B() (Figure 5, read
//! the other way) are one register-combiner pass each: a dot product with a constant
//! (1, 0, 0), (0, 1, 0) or (0, 0, 1), which is exact. For each corner `k`:
//! - `corner = solid_int`, then `solid_intpp` drawn over it with
//!   `glColorMask(k&1, k&2, k&4)`;
//! - randomized by one CopyPixels through a PixelMap with `sran`, `tran`, `rran` in
//!   R, G, B; the three summed by a combiner dot product with (1, 1, 1), exact as
//!   each is at most 85; the sum through `nran`;
//! - weighted by modulate blends with the R(), G(), B() weights (or `1 -` them) and
//!   added into `tex_noise`.
//!
//! Every step computes what the SGI program computes per axis, so the noise is the SGI
//! program's, byte for byte (tested at every split), in 84 passes and 23 copies
//! instead of 131 and 39.

use super::sgi::{SgiOptions, ShiftRounding};
use crate::fixed::FixedPoint;
use crate::lattice::Interp;
use crate::lattice::{LatticeTables, WeightScale};
use crate::pass::combiner::{Combiner, FinalCombiner, Input, Portion, Reg, Stage};
use crate::pass::{Blend, ColorMask, Image, PixelMap, Program, Recorder, TexId};
use crate::Result;

/// What the general program is built with.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GeneralOptions {
    /// The fixed-point split.
    pub format: FixedPoint,
    /// The lattice tables.
    pub tables: LatticeTables,
    /// `fracshift` or exact weights.
    pub weights: WeightScale,
    /// The bias of the shift right.
    pub rounding: ShiftRounding,
    /// Linear or cubic weights.
    pub interp: Interp,
    /// The 8-bit weights and sum, or packed 16.8 luminance combiners.
    pub accumulate: super::Accumulate,
}

/// The textures of the general program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GeneralTextures {
    /// The input `solid_map`.
    pub solid_map: TexId,
    /// `solid_int`.
    pub int: TexId,
    /// `solid_intpp`.
    pub int_succ: TexId,
    /// The RGB `weight`.
    pub weight: TexId,
    /// Its luminance images R(weight), G(weight), B(weight).
    pub weights: [TexId; 3],
    /// The randomized corner (RGB).
    pub corner: TexId,
    /// The noise sum.
    pub noise: TexId,
}

/// The general program and its textures.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralProgram {
    /// The program.
    pub program: Program,
    /// Its textures.
    pub textures: GeneralTextures,
}

/// A combiner pass: the dot product of texture 0's RGB with `weights` (bytes) on every
/// channel, alpha 1.
pub fn dot(weights: [u8; 3]) -> Combiner {
    Combiner {
        packed: false,
        constants: [[weights[0], weights[1], weights[2], 0], [0; 4]],
        stages: vec![Stage {
            rgb: Portion {
                dot_ab: true,
                ..Portion::product(
                    Input::rgb(Reg::Texture0),
                    Input::rgb(Reg::Constant0),
                    Reg::Spare0,
                )
            },
            ..Stage::default()
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0).with_alpha(Input::one_alpha()),
    }
}

/// Builds the program for a `width` x `height` framebuffer.
pub fn program(width: u32, height: u32, options: &GeneralOptions) -> Result<GeneralProgram> {
    let f = options.format;
    // The SGI program's scalars, from the same options.
    let sgi = SgiOptions {
        format: f,
        weights: options.weights,
        rounding: options.rounding,
        ..SgiOptions::default()
    };
    let mut p = Program::new(width, height);
    let solid_map = p.input("solid_map");
    let int = p.texture("solid_int");
    let int_succ = p.texture("solid_intpp");
    let weight = p.texture("weight");
    let weights = ["R", "G", "B"].map(|c| p.texture(&format!("{c}(weight)")));
    let corner = p.texture("corner");
    let noise = p.texture("tex_noise");
    let packed = (options.accumulate == super::Accumulate::Packed24)
        .then(|| super::PackedScratch::declare(&mut p));
    let t = &options.tables;
    let ran = p.map(PixelMap::new(&t.sran, &t.tran, &t.rran, &t.nran)?);
    let nran = p.map(PixelMap::luminance(&t.nran)?);
    let select = [[255, 0, 0], [0, 255, 0], [0, 0, 255]].map(|w| p.combiner(dot(w)));
    let sum = p.combiner(dot([255; 3]));
    let shift = f.shift() as f32;

    let mut rec = Recorder::new(&mut p);
    rec.section("§3 Figure 3: initialize texture noise = black")
        .clear([0, 0, 0, 0])
        .savetex(noise);
    rec.section("§3 Figure 3: solid_int, solid_intpp and weight");
    // solid_int = solid_map >> b_f; solid_intpp = solid_int + 1/255.
    rec.blendtex(solid_map)
        .set_pixel_transfer(1.0 / shift, options.rounding.bias(f))
        .savetex(int)
        .reset_pixel_transfer();
    rec.blendtex(int)
        .set_pixel_transfer(1.0, 1.0 / 255.0)
        .savetex(int_succ)
        .reset_pixel_transfer();
    // weight = (solid_map - (solid_int << b_f)) * fracshift.
    rec.blendtex(int)
        .set_pixel_transfer(shift, 0.0)
        .copy_pixels()
        .reset_pixel_transfer()
        .blend(Blend::Subtract)
        .blendtex(solid_map)
        .blend(Blend::Replace)
        .set_pixel_transfer(sgi.weight_scale(), 0.0)
        .savetex(weight)
        .reset_pixel_transfer();
    // R(weight), G(weight), B(weight).
    rec.section(if options.interp == crate::lattice::Interp::Cubic {
        "§3 Figure 3: R(weight), G(weight), B(weight), §7's cubic SCURVE"
    } else {
        "§3 Figure 3: R(weight), G(weight), B(weight)"
    });
    for c in 0..3 {
        rec.blend2tex(select[c], weight, None);
        super::cubic_weight(&mut rec, options.interp, weights[c]);
    }
    for k in 0..8u32 {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        rec.section(format!(
            "§3 Figure 3: corner {k}, masked overwrite and randomize"
        ));
        rec.blendtex(int)
            .color_mask(ColorMask::new(hi[0], hi[1], hi[2], false))
            .blendtex(int_succ)
            .color_mask(ColorMask::ALL)
            .set_pixel_map(ran)
            .savetex(corner)
            .reset_pixel_transfer();
        rec.blend2tex(sum, corner, None)
            .set_pixel_map(nran)
            .copy_pixels()
            .reset_pixel_transfer();
        rec.section(match packed {
            Some(_) => format!(
                "§6.1 Limited precision: corner {k} weighted and summed in packed 16.8 combiners"
            ),
            None => format!("§3 Figure 3: corner {k} weighted, noise += corner"),
        });
        match packed {
            Some(scratch) => super::weigh_and_add_packed(&mut rec, hi, weights, noise, scratch),
            None => super::weigh_and_add(&mut rec, hi, weights, noise),
        };
    }
    p.output(noise);
    Ok(GeneralProgram {
        program: p,
        textures: GeneralTextures {
            solid_map,
            int,
            int_succ,
            weight,
            weights,
            corner,
            noise,
        },
    })
}

/// The `solid_map` of a slice: pixel `(x, y)` holds the codes `s = x mod 256` in R,
/// `t = y mod 256` in G and `r_code` in B (alpha 255).
pub fn slice_input(width: u32, height: u32, r_code: u8) -> Result<Image> {
    let rgba = (0..height)
        .flat_map(|y| (0..width).flat_map(move |x| [x as u8, y as u8, r_code, 255]))
        .collect();
    Image::new(width, height, rgba)
}

impl From<&SgiOptions> for GeneralOptions {
    /// The general program with the SGI program's arithmetic (its tables, weights,
    /// rounding, interpolation and accumulation; the general program has only the
    /// sum hash).
    fn from(sgi: &SgiOptions) -> Self {
        GeneralOptions {
            format: sgi.format,
            tables: sgi.tables.clone(),
            weights: sgi.weights,
            rounding: sgi.rounding,
            interp: sgi.interp,
            accumulate: sgi.accumulate,
        }
    }
}

impl GeneralOptions {
    /// The SGI program's options with the same arithmetic (the sum hash).
    fn as_sgi(&self) -> SgiOptions {
        SgiOptions {
            format: self.format,
            tables: self.tables.clone(),
            weights: self.weights,
            rounding: self.rounding,
            interp: self.interp,
            hash: crate::lattice::Hash::Sum,
            accumulate: self.accumulate,
            ..SgiOptions::default()
        }
    }
}

impl super::NoiseProgram for GeneralOptions {
    fn inputs(&self) -> super::Inputs {
        super::Inputs::Rgb
    }

    fn build(&self, width: u32, height: u32) -> Result<super::Built> {
        let p = program(width, height, self)?;
        Ok(super::Built::new(
            p.program,
            p.textures.noise,
            self.accumulate,
        ))
    }

    /// The SGI program's model: the same algorithm, with the sum hash.
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        let sgi = self.as_sgi();
        let model = sgi
            .paper_model()
            .with_byte_weights(sgi.accumulate == super::Accumulate::Packed24);
        Box::new(move |codes| model.eval_codes(codes))
    }

    fn float32(&self) -> Option<super::Fused32Of> {
        Some(super::Fused32Of::Sgi(Box::new(self.as_sgi())))
    }

    /// The SGI program's, with the sum hash.
    fn octave_mean(&self, octaves: &crate::lattice::Octaves) -> f64 {
        self.as_sgi().paper_model().octave_mean(octaves)
    }
}
