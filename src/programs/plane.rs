//! 2D noise over `(s, t)`: the SGI program (section 4) with two axes and four
//! corners, what a user tiling a 2D texture wants. Two luminance textures `tex_s`,
//! `tex_t`; each is decomposed into its integer part and weight as in section 4.2;
//! each corner looks its two components up in `sran` and `tran` by PixelMap (the
//! successor by a `1/255` bias), adds them (or, with the exclusive-or hash,
//! combines them by section 6.3's blend), re-randomizes through `nran` and adds the
//! weighted value into `tex_noise`: 4 corners instead of 8, 53 passes and 17 copies
//! instead of 131 and 39.
//!
//! Its model is this file's own: the paper's algorithm over the unit square in f64
//! ([`PlaneOptions::model`]), with the same decomposition and tables as
//! [`PaperModel`](crate::reference::PaperModel), two axes and four corners.
//!
//! The packed accumulation is refused ([`ProgramError::ThreeAxesOnly`]): its 24-bit
//! product chain ([`Accumulate::Packed24`](super::Accumulate::Packed24)) multiplies
//! three weights.
//! Fused32 has no 2D algorithm ([`NoiseProgram::float32`] is `None`).

use super::sgi::{SgiOptions, ShiftRounding};
use super::{Built, Fused32Of, Inputs, NoiseProgram};
use crate::fixed::FixedPoint;
use crate::lattice::{Hash, Interp, LatticeTables, WeightScale};
use crate::pass::{Blend, PixelMap, Program, Recorder};
use crate::ProgramError;
use crate::Result;

/// What the 2D program is built with: the SGI program's options that apply to two
/// axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlaneOptions {
    /// The fixed-point split of the coordinates.
    pub format: FixedPoint,
    /// The tables (`sran`, `tran`, `nran`; `rran` is not used).
    pub tables: LatticeTables,
    /// How fractions become weights.
    pub weights: WeightScale,
    /// The shift right's bias.
    pub rounding: ShiftRounding,
    /// Linear or cubic weights.
    pub interp: Interp,
    /// The summed or the exclusive-or hash.
    pub hash: Hash,
    /// Blend8 only (see the module's text).
    pub accumulate: super::Accumulate,
}

const AXES: [&str; 2] = ["s", "t"];

impl From<&SgiOptions> for PlaneOptions {
    /// The 2D program with the SGI program's options that apply to two axes.
    fn from(sgi: &SgiOptions) -> Self {
        PlaneOptions {
            format: sgi.format,
            tables: sgi.tables.clone(),
            weights: sgi.weights,
            rounding: sgi.rounding,
            interp: sgi.interp,
            hash: sgi.hash,
            accumulate: sgi.accumulate,
        }
    }
}

impl PlaneOptions {
    /// The SGI program's scalars for the same options.
    fn sgi(&self) -> SgiOptions {
        SgiOptions {
            format: self.format,
            weights: self.weights,
            rounding: self.rounding,
            interp: self.interp,
            ..SgiOptions::default()
        }
    }

    /// The component tables of the two axes and how they combine.
    fn components(&self) -> ([[u8; 256]; 2], Blend) {
        let t = &self.tables;
        match self.hash {
            Hash::Sum => ([t.sran, t.tran], Blend::Add),
            Hash::Xor => {
                let [s, tt, _] = t.xor_components();
                ([s, tt], Blend::Xor)
            }
        }
    }

    /// The program over a `width` x `height` framebuffer.
    pub fn program(&self, width: u32, height: u32) -> Result<Built> {
        if self.accumulate != super::Accumulate::Blend8 {
            return Err(ProgramError::ThreeAxesOnly {
                what: "the packed 16.8 accumulation",
            }
            .into());
        }
        let mut p = Program::new(width, height);
        let coords = AXES.map(|a| p.input(&format!("tex_{a}")));
        let int = AXES.map(|a| p.texture(&format!("tex_{a}i")));
        let weight = AXES.map(|a| p.texture(&format!("tex_{a}f")));
        let random = AXES.map(|a| p.texture(&format!("tex_{a}in")));
        let noise = p.texture("tex_noise");
        let (ran, combine) = self.components();
        let ran = [
            p.map(PixelMap::luminance(&ran[0])?),
            p.map(PixelMap::luminance(&ran[1])?),
        ];
        let nran = p.map(PixelMap::luminance(&self.tables.nran)?);
        let sgi = self.sgi();
        let mut rec = Recorder::new(&mut p);
        rec.section("§3 Figure 3: initialize texture noise = black")
            .clear([0, 0, 0, 0])
            .savetex(noise);
        for a in 0..2 {
            rec.section(format!(
                "§4.2 Logical shift operations: {} integer part, fraction and weight",
                AXES[a]
            ));
            super::decompose(&mut rec, &sgi, coords[a], int[a], weight[a]);
        }
        for k in 0..4u32 {
            let hi = [k & 1 != 0, k & 2 != 0];
            rec.section(format!(
                "§4.3 Random value synthesis: corner {k} of the square, lookups, combine, nran"
            ));
            for a in 0..2 {
                rec.blendtex(int[a])
                    .set_pixel_transfer(1.0, if hi[a] { 1.0 / 255.0 } else { 0.0 })
                    .set_pixel_map(ran[a])
                    .savetex(random[a])
                    .reset_pixel_transfer();
            }
            rec.blendtex(random[0])
                .blend(combine)
                .blendtex(random[1])
                .blend(Blend::Replace);
            rec.set_pixel_map(nran).copy_pixels().reset_pixel_transfer();
            rec.section(format!(
                "§4.3 Random value synthesis: corner {k} weighted by the fractional parts, added into noise"
            ));
            super::weigh_and_add(&mut rec, hi, weight, noise);
        }
        p.output(noise);
        Ok(Built {
            program: p,
            noise,
            packed: false,
        })
    }

    /// The model: at codes `(s, t)`, the sum over the square's four corners of
    /// `nran[combine(sran[s_i], tran[t_i])] / 255` weighted by `u(s) u(t)` (or their
    /// complements), in f64, where `s_i` is the code's integer part or its successor
    /// (`+ 1`, saturating, as the program's bias of `1/255` forms it) and `u` the
    /// fraction as [`WeightScale`] scales it, through `SCURVE` for cubic: the
    /// decomposition of [`PaperModel`](crate::reference::PaperModel), two axes.
    pub fn model(&self) -> impl Fn([u8; 3]) -> f64 + '_ {
        let f = self.format;
        let (ran, combine) = self.components();
        move |codes: [u8; 3]| {
            let part = |c: u8| {
                let int = f.int_part(c);
                let u = self.interp.weight(self.weights.weight(f, f.frac_part(c)));
                (int, int.saturating_add(1), u)
            };
            let axes = [part(codes[0]), part(codes[1])];
            (0..4u32)
                .map(|k| {
                    let mut weight = 1.0;
                    let mut component = [0u8; 2];
                    for a in 0..2 {
                        let (int, succ, u) = axes[a];
                        let hi = k >> a & 1 == 1;
                        component[a] = ran[a][usize::from(if hi { succ } else { int })];
                        weight *= if hi { u } else { 1.0 - u };
                    }
                    let index = match combine {
                        Blend::Xor => component[0] ^ component[1],
                        _ => component[0].saturating_add(component[1]),
                    };
                    weight * f64::from(self.tables.nran[usize::from(index)]) / 255.0
                })
                .sum()
        }
    }
}

impl NoiseProgram for PlaneOptions {
    fn inputs(&self) -> Inputs {
        Inputs::Axes(2)
    }

    fn build(&self, width: u32, height: u32) -> Result<Built> {
        self.program(width, height)
    }

    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        Box::new(PlaneOptions::model(self))
    }

    /// None: Fused32's algorithm is written over the cube's eight corners.
    fn float32(&self) -> Option<Fused32Of> {
        None
    }

    /// The term of the model over the plane's lattice points.
    fn octave_mean(&self, octaves: &crate::lattice::Octaves) -> f64 {
        let model = NoiseProgram::model(self);
        super::lattice_mean(&*model, self.format.frac_bits(), self.inputs(), octaves)
    }
}
