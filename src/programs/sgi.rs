//! Section 4 of the paper as written: the SGI PixelTransfer/PixelMap program.
//!
//! Three luminance textures `tex_s`, `tex_t`, `tex_r` hold the 8-bit fixed-point
//! coordinates. Each is decomposed (section 4.2) by a shift right by `b_f` (a
//! PixelTransfer scale of `1/shift`, saved as `tex_si`), a shift back left (CopyPixels
//! with scale `shift`), a subtract blend of the original (the fraction) and a
//! `fracshift` scaling into a weight (`tex_sf`). Then for each of the eight corners
//! (section 4.3) the integer parts, biased by `1/255` where the corner takes the
//! successor, index the tables `sran`, `tran`, `rran` by PixelMap; the three are
//! summed by additive blends, re-randomized through `nran` by CopyPixels, weighted by
//! modulate blends with the weights (src or 1 - src) and added into `tex_noise`.
//!
//! The texture `tex_noise` starts black (a clear and a save). Every `savetex` that the
//! paper makes through a PixelTransfer or PixelMap becomes a CopyPixels through it
//! and a plain save (see [`Recorder`]). That makes 131 passes and 39 copies.
//!
//! # The rounding hard case
//!
//! The shift right computes `c * 2^-b_f` and stores it: the store rounds to nearest,
//! so a floor needs a bias. The paper's bias of `-0.5/255` puts every `c` whose
//! fraction is zero exactly on a rounding tie, which round-half-to-even resolves
//! downward for odd integer parts. [`ShiftRounding::Margin`] (the default) uses
//! `(-0.5 + 2^-(b_f + 1)) / 255` instead, halfway between the two values that would
//! break the floor, so every input is at least `2^-(b_f+1)` LSB from a tie.

use crate::fixed::FixedPoint;
use crate::lattice::{LatticeTables, WeightScale};
use crate::pass::planner::fold_transfers;
use crate::pass::{Blend, Image, PixelMap, Program, Recorder, TexId};
use crate::Result;

/// The bias of the shift right that turns the store's rounding into a floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ShiftRounding {
    /// `(-0.5 + 2^-(b_f+1)) / 255`: a floor with a margin from every tie.
    #[default]
    Margin,
    /// The paper's `-0.5 / 255`: inputs with a zero fraction land on exact ties.
    Paper,
    /// No bias (the paper's other listed choice): rounds to nearest, not a floor.
    Zero,
}

impl ShiftRounding {
    /// The PixelTransfer bias for a shift right by `b_f`.
    pub fn bias(self, format: FixedPoint) -> f32 {
        match self {
            Self::Margin => ((-0.5 + 0.5 / f64::from(format.shift())) / 255.0) as f32,
            Self::Paper => -0.5 / 255.0,
            Self::Zero => 0.0,
        }
    }
}

/// What the SGI program is built with.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SgiOptions {
    /// The fixed-point split of the coordinates.
    pub format: FixedPoint,
    /// The lattice tables (the same as [`PaperModel`](crate::reference::PaperModel)'s).
    pub tables: LatticeTables,
    /// `fracshift` (the paper's) or exact weights.
    pub weights: WeightScale,
    /// The bias of the shift right.
    pub rounding: ShiftRounding,
    /// Fold each CopyPixels that follows a plain draw into the draw
    /// ([`fold_transfers`]): 101 passes instead of 131, the same bytes. Off by default,
    /// so the program is the paper's as written.
    pub fold_transfers: bool,
    /// Look each axis's two random components (`random(i)` and `random(i + 1)`) up
    /// once, into six textures, instead of once per corner: the eight corners only
    /// ever use these six, so the noise is the same bytes with 36 passes (18 once
    /// folded) and 18 copies fewer. Off by default (as written).
    pub share_lookups: bool,
    /// Linear weights (as written) or the conclusion's cubic ones.
    pub interp: crate::lattice::Interp,
    /// The paper's summed components (as written) or section 6.3's exclusive-or of
    /// full-range ones ([`Blend::Xor`]): the same pass and copy counts.
    pub hash: crate::lattice::Hash,
    /// The paper's 8-bit weights and sum (as written), or section 6.1's packed 16.8
    /// luminance combiners ([`super::Accumulate::Packed24`]).
    pub accumulate: super::Accumulate,
}

impl SgiOptions {
    /// The paper's model with these tables, weights, interpolation and hash.
    pub fn paper_model(&self) -> crate::reference::PaperModel {
        crate::reference::PaperModel::new(self.format, self.tables.clone(), self.weights)
            .with_interp(self.interp)
            .with_hash(self.hash)
    }

    /// The PixelTransfer scale that turns a fraction code into a weight:
    /// `fracshift = 255 / (2^b_f - 1)`, or `255 / 2^b_f` for exact weights; 0 at
    /// `b_f = 0`, where there is no fraction.
    pub fn weight_scale(&self) -> f32 {
        let f = self.format;
        match (f.frac_bits(), self.weights) {
            (0, _) => 0.0,
            (_, WeightScale::Fracshift) => (255.0 / f64::from(f.frac_mask())) as f32,
            (_, WeightScale::Exact) => (255.0 / f64::from(f.shift())) as f32,
        }
    }
}

/// The textures of the SGI program, per axis s, t, r.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SgiTextures {
    /// The inputs `tex_s`, `tex_t`, `tex_r`.
    pub coords: [TexId; 3],
    /// The integer parts `tex_si`, `tex_ti`, `tex_ri`.
    pub int: [TexId; 3],
    /// The weights `tex_sf`, `tex_tf`, `tex_rf`.
    pub weight: [TexId; 3],
    /// The corner's random components `tex_sin`, `tex_tin`, `tex_rin` (as written,
    /// overwritten by every corner); with shared lookups, those of the integer parts.
    pub random: [TexId; 3],
    /// With shared lookups, the components of the successors (`tex_sin1`, ...);
    /// otherwise the same textures as `random`.
    pub random_succ: [TexId; 3],
    /// The accumulated noise `tex_noise`.
    pub noise: TexId,
}

/// The SGI program and its textures.
#[derive(Debug, Clone, PartialEq)]
pub struct SgiProgram {
    /// The program.
    pub program: Program,
    /// Its textures.
    pub textures: SgiTextures,
    /// Named points of the program, as the number of ops run by then, for showing
    /// the framebuffer there: `corner{k}/sum` (the three random components added),
    /// `corner{k}/random` (after `nran`), `corner{k}/weighted_st` (after the s and t
    /// weights) and `corner{k}/weighted` (after all three).
    pub marks: Vec<(String, usize)>,
}

impl SgiProgram {
    /// The op count at a mark ([`ProgramError::UnknownMark`](crate::ProgramError::UnknownMark)
    /// names the marks where the program has no `name`).
    pub fn mark(&self, name: &str) -> Result<usize> {
        super::find_mark(&self.marks, name)
    }
}

const AXES: [&str; 3] = ["s", "t", "r"];

/// Builds the program for a `width` x `height` framebuffer.
pub fn program(width: u32, height: u32, options: &SgiOptions) -> Result<SgiProgram> {
    let mut p = Program::new(width, height);
    let coords = AXES.map(|a| p.input(&format!("tex_{a}")));
    let textures = declare(&mut p, coords, options);
    let mut marks = record(&mut p, &textures, options)?;
    if options.fold_transfers {
        let (folded, positions) = fold_transfers(&p);
        p = folded;
        for (_, at) in &mut marks {
            *at = positions[*at];
        }
    }
    p.output(textures.noise);
    Ok(SgiProgram {
        program: p,
        textures,
        marks,
    })
}

/// Declares the textures of one noise evaluation over `coords` in `p`.
pub(crate) fn declare(p: &mut Program, coords: [TexId; 3], options: &SgiOptions) -> SgiTextures {
    let int = AXES.map(|a| p.texture(&format!("tex_{a}i")));
    let weight = AXES.map(|a| p.texture(&format!("tex_{a}f")));
    let random = AXES.map(|a| p.texture(&format!("tex_{a}in")));
    let random_succ = if options.share_lookups {
        AXES.map(|a| p.texture(&format!("tex_{a}in1")))
    } else {
        random
    };
    let noise = p.texture("tex_noise");
    SgiTextures {
        coords,
        int,
        weight,
        random,
        random_succ,
        noise,
    }
}

/// Records one noise evaluation of `textures.coords` into `textures.noise` (which it
/// clears first); the framebuffer ends holding the noise. Returns the marks.
pub(crate) fn record(
    p: &mut Program,
    textures: &SgiTextures,
    options: &SgiOptions,
) -> Result<Vec<(String, usize)>> {
    let SgiTextures {
        coords,
        int,
        weight,
        random,
        random_succ,
        noise,
    } = *textures;
    let t = &options.tables;
    let (ran, combine) = match options.hash {
        crate::lattice::Hash::Sum => (t.components().map(|c| *c), Blend::Add),
        crate::lattice::Hash::Xor => (t.xor_components(), Blend::Xor),
    };
    let ran = [
        p.map(PixelMap::luminance(&ran[0])?),
        p.map(PixelMap::luminance(&ran[1])?),
        p.map(PixelMap::luminance(&ran[2])?),
    ];
    let nran = p.map(PixelMap::luminance(&t.nran)?);

    let packed = (options.accumulate == super::Accumulate::Packed24)
        .then(|| super::PackedScratch::declare(p));
    let mut marks = Vec::new();
    let mut rec = Recorder::new(p);
    // Initialize texture noise = black.
    rec.section("§3 Figure 3: initialize texture noise = black")
        .clear([0, 0, 0, 0])
        .savetex(noise);
    for a in 0..3 {
        rec.section(format!(
            "§4.2 Logical shift operations: {} integer part, fraction and weight{}",
            ["s", "t", "r"][a],
            if options.interp == crate::lattice::Interp::Cubic {
                " (§7's cubic SCURVE)"
            } else {
                ""
            }
        ));
        super::decompose(&mut rec, options, coords[a], int[a], weight[a]);
    }
    // tex_ain = random(ai) or random(ai + 1), into `into[a]`.
    let lookup = |rec: &mut Recorder, a: usize, succ: bool, into: TexId| {
        rec.blendtex(int[a])
            .set_pixel_transfer(1.0, if succ { 1.0 / 255.0 } else { 0.0 })
            .set_pixel_map(ran[a])
            .savetex(into)
            .reset_pixel_transfer();
    };
    if options.share_lookups {
        rec.section("§4.3 Random value synthesis: each axis's PixelMap lookups, once");
        for a in 0..3 {
            lookup(&mut rec, a, false, random[a]);
            lookup(&mut rec, a, true, random_succ[a]);
        }
    }
    for k in 0..8u32 {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        let component = |a: usize| if hi[a] { random_succ[a] } else { random[a] };
        rec.section(match options.hash {
            crate::lattice::Hash::Sum => {
                format!("§4.3 Random value synthesis: corner {k}, lookups, sum, nran")
            }
            crate::lattice::Hash::Xor => {
                format!("§6.3 Logical blend modes: corner {k}, lookups, exclusive-or, nran")
            }
        });
        if !options.share_lookups {
            for a in 0..3 {
                lookup(&mut rec, a, hi[a], random[a]);
            }
        }
        // Add them up (or exclusive-or them) into a single random number.
        rec.blendtex(component(0))
            .blend(combine)
            .blendtex(component(1))
            .blendtex(component(2))
            .blend(Blend::Replace);
        marks.push((format!("corner{k}/sum"), rec.len()));
        // One more randomization, in place.
        rec.set_pixel_map(nran).copy_pixels().reset_pixel_transfer();
        marks.push((format!("corner{k}/random"), rec.len()));
        // Weight by the fractional parts (or their complements), add into the noise
        // sum and keep track of it.
        rec.section(match packed {
            Some(_) => format!("§6.1 Limited precision: corner {k} weighted and summed in packed 16.8 combiners"),
            None => format!("§4.3 Random value synthesis: corner {k} weighted by the fractional parts, added into noise"),
        });
        let weighted = match packed {
            Some(scratch) => super::weigh_and_add_packed(&mut rec, hi, weight, noise, scratch),
            None => super::weigh_and_add(&mut rec, hi, weight, noise),
        };
        marks.push((format!("corner{k}/weighted_st"), weighted[1]));
        marks.push((format!("corner{k}/weighted"), weighted[2]));
    }
    Ok(marks)
}

/// The three coordinate textures of a slice: pixel `(x, y)` holds the codes
/// `s = x mod 256`, `t = y mod 256` (so `s = x 2^-b_f`, wrapping at `2^b_i`) and the
/// constant `r_code`.
pub fn slice_inputs(width: u32, height: u32, r_code: u8) -> Result<[Image; 3]> {
    let n = width as usize * height as usize;
    let s: Vec<u8> = (0..n).map(|i| (i % width as usize) as u8).collect();
    let t: Vec<u8> = (0..n).map(|i| (i / width as usize) as u8).collect();
    let r = vec![r_code; n];
    Ok([
        Image::luminance(width, height, &s)?,
        Image::luminance(width, height, &t)?,
        Image::luminance(width, height, &r)?,
    ])
}

impl super::NoiseProgram for SgiOptions {
    fn build(&self, width: u32, height: u32) -> Result<super::Built> {
        let p = program(width, height, self)?;
        Ok(super::Built::new(
            p.program,
            p.textures.noise,
            self.accumulate,
        ))
    }

    /// [`PaperModel`](crate::reference::PaperModel) with the program's tables,
    /// weights, interpolation and hash; a packed program's keeps the weights its
    /// 8-bit textures store.
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        let model = self
            .paper_model()
            .with_byte_weights(self.accumulate == super::Accumulate::Packed24);
        Box::new(move |codes| model.eval_codes(codes))
    }

    fn float32(&self) -> Option<super::Fused32Of> {
        Some(super::Fused32Of::Sgi(Box::new(self.clone())))
    }

    /// [`Octaves::mean`](crate::lattice::Octaves::mean) of the program's tables and
    /// hash.
    fn octave_mean(&self, octaves: &crate::lattice::Octaves) -> f64 {
        self.paper_model().octave_mean(octaves)
    }
}
