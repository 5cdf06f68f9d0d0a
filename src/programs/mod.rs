//! Pass programs of the paper, built as [`Program`] data.

pub mod combiner;
pub mod general;
pub mod plane;
pub mod sgi;
pub mod turbulence;

use crate::lattice::{Interp, Octaves};
use crate::pass::combiner::Combiner;
use crate::pass::combiner::{FinalCombiner, Input, Mapping, Portion, Reg, Stage};
use crate::pass::{Blend, Image, Program, Recorder, TexId};
use crate::Result;

/// One of the paper's noise programs, in the one shape every program has: how it takes
/// its coordinates, its passes, its f64 model and its algorithm in f32. The options
/// types of the programs implement it ([`sgi::SgiOptions`], [`general::GeneralOptions`],
/// [`combiner::CombinerOptions`], [`turbulence::TurbulenceOptions`],
/// [`plane::PlaneOptions`]); [`crate::slice`] and [`crate::Noise`] run any of them, on
/// a slice or an atlas, on every machine.
///
/// A new program is one file implementing this trait and one registration
/// (`slice::Method`'s `program`): [`plane`] is the example, 2D noise over (s, t).
pub trait NoiseProgram: std::fmt::Debug {
    /// How it takes its coordinates: by default one luminance texture per axis s, t,
    /// r.
    fn inputs(&self) -> Inputs {
        Inputs::Axes(3)
    }

    /// Its passes over a `width` x `height` framebuffer, and the texture that ends
    /// holding the noise.
    fn build(&self, width: u32, height: u32) -> Result<Built>;

    /// Its f64 model: the value the noise approximates at a texel whose coordinate
    /// codes are `[s, t, r]` (`r` unused by a 2D program), in `[0, 1]` (a packed
    /// noise's `L / 65280`).
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_>;

    /// Its algorithm in f32 with no 8-bit quantization ([`crate::float::Fused32`]),
    /// where the program has one.
    fn float32(&self) -> Option<Fused32Of>;

    /// The mean of an octave's term ([`Octaves::term`]) over the lattice: what a
    /// band-limited octave of a sum of this program adds
    /// ([`OctaveSum::band_limit`](turbulence::OctaveSum::band_limit)).
    fn octave_mean(&self, octaves: &Octaves) -> f64;
}

impl<P: NoiseProgram + ?Sized> NoiseProgram for Box<P> {
    fn inputs(&self) -> Inputs {
        (**self).inputs()
    }

    fn build(&self, width: u32, height: u32) -> Result<Built> {
        (**self).build(width, height)
    }

    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        (**self).model()
    }

    fn float32(&self) -> Option<Fused32Of> {
        (**self).float32()
    }

    fn octave_mean(&self, octaves: &Octaves) -> f64 {
        (**self).octave_mean(octaves)
    }
}

/// The mean of `octaves`' term of `model` over the lattice points of a split with
/// `frac_bits` fraction bits (the codes whose fraction is 0) on `inputs`' axes: at
/// most 64 points a side, evenly spaced, where the lattice has more.
pub(crate) fn lattice_mean(
    model: &dyn Fn([u8; 3]) -> f64,
    frac_bits: u32,
    inputs: Inputs,
    octaves: &Octaves,
) -> f64 {
    let axes = match inputs {
        Inputs::Axes(a) => a,
        Inputs::Rgb => 3,
    };
    let side = (256u32 >> frac_bits.min(8)).max(1);
    let step = (side / 64).max(1) << frac_bits.min(8);
    let codes: Vec<u8> = (0..256u32)
        .step_by(step as usize)
        .map(|c| c as u8)
        .collect();
    let n = codes.len();
    let count = n.pow(axes as u32);
    let total: f64 = (0..count)
        .map(|k| {
            let at = |a: usize| {
                if a < axes {
                    codes[k / n.pow(a as u32) % n]
                } else {
                    0
                }
            };
            octaves.term(model([at(0), at(1), at(2)]))
        })
        .sum();
    total / count as f64
}

/// The op count at the mark `name` of `marks`.
pub(crate) fn find_mark(marks: &[(String, usize)], name: &str) -> Result<usize> {
    marks
        .iter()
        .find(|(n, _)| n == name)
        .map(|&(_, i)| i)
        .ok_or_else(|| {
            let known: Vec<&str> = marks.iter().map(|(n, _)| n.as_str()).collect();
            crate::ProgramError::UnknownMark {
                name: name.to_owned(),
                known: known.join(", "),
            }
            .into()
        })
}

/// Writes the s, t, r codes of row `y` of an image, one per texel (`row(y, codes)`).
pub type RowCodes<'a> = dyn Fn(usize, &mut [[u8; 3]]) + 'a;

/// How a program takes its coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inputs {
    /// One luminance texture per axis: `tex_s`, `tex_t` and (for three) `tex_r`.
    Axes(usize),
    /// One RGB texture with s, t, r in R, G, B (Figure 3's `solid_map`).
    Rgb,
}

impl Inputs {
    /// The input images of `width` x `height` texels whose codes are `codes(i)`.
    pub fn images(
        self,
        width: u32,
        height: u32,
        codes: &dyn Fn(usize) -> [u8; 3],
    ) -> Result<Vec<Image>> {
        let w = width as usize;
        self.images_by_row(width, height, &|y, row| {
            for (x, c) in row.iter_mut().enumerate() {
                *c = codes(y * w + x);
            }
        })
    }

    /// The input images of `width` x `height` texels, `row(y, codes)` writing the
    /// codes of row `y`.
    pub fn images_by_row(self, width: u32, height: u32, row: &RowCodes<'_>) -> Result<Vec<Image>> {
        let (w, h) = (width as usize, height as usize);
        let count = self.count() as usize;
        let mut rgba: Vec<Vec<u8>> = (0..count).map(|_| vec![255; 4 * w * h]).collect();
        let mut codes = vec![[0u8; 3]; w];
        for y in 0..h {
            row(y, &mut codes);
            for (a, image) in rgba.iter_mut().enumerate() {
                let texels = image[4 * y * w..4 * (y + 1) * w].chunks_exact_mut(4);
                match self {
                    // s, t, r in R, G, B; A stays 255.
                    Inputs::Rgb => texels
                        .zip(&codes)
                        .for_each(|(t, c)| t[..3].copy_from_slice(c)),
                    // Luminance: the axis's code in R, G and B.
                    Inputs::Axes(_) => texels.zip(&codes).for_each(|(t, c)| {
                        t[..3].copy_from_slice(&[c[a]; 3]);
                    }),
                }
            }
        }
        rgba.into_iter()
            .map(|b| Image::new(width, height, b))
            .collect()
    }

    /// How many images.
    pub fn count(self) -> u64 {
        match self {
            Inputs::Rgb => 1,
            Inputs::Axes(a) => a as u64,
        }
    }
}

/// A built program: its ops, the texture holding the noise, and whether that noise is
/// packed 16.8 luminance ([`Accumulate::Packed24`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Built {
    /// The program.
    pub program: Program,
    /// Its noise texture (declared as an output).
    pub noise: TexId,
    /// Whether the noise is packed.
    pub packed: bool,
}

impl Built {
    /// A built program whose noise is packed where `accumulate` packs it.
    pub fn new(program: Program, noise: TexId, accumulate: Accumulate) -> Built {
        Built {
            program,
            noise,
            packed: accumulate == Accumulate::Packed24,
        }
    }
}

/// Which f32 algorithm a program has ([`NoiseProgram::float32`]), built by
/// [`Fused32::of`](crate::float::Fused32::of).
#[derive(Debug, Clone, PartialEq)]
pub enum Fused32Of {
    /// The SGI program's (and the general program's, with the sum hash).
    Sgi(Box<sgi::SgiOptions>),
    /// The combiner program's.
    Combiner(Box<combiner::CombinerOptions>),
}

/// How a program weights its corners and sums them into the noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Accumulate {
    /// The paper's 8-bit modulate and add blends (as written).
    #[default]
    Blend8,
    /// Section 6.1's proposal: packed 16.8 luminance register combiners
    /// ([`Combiner::packed`]) weight and sum in 24 bits, the noise texture packed
    /// (read it with [`crate::pass::combiner::packed_code`]). Four combiner passes
    /// and five saves a corner instead of four blends and a save.
    Packed24,
}

impl Accumulate {
    /// The name the slices tool takes (`--format`).
    pub fn name(self) -> &'static str {
        match self {
            Accumulate::Blend8 => "rgba8",
            Accumulate::Packed24 => "packed24",
        }
    }
}

/// The textures the packed accumulation needs besides the noise: the corner's
/// random value and its running weighted product.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PackedScratch {
    ran: TexId,
    weighted: TexId,
}

impl PackedScratch {
    /// The scratch textures of `p`, declared on first use.
    pub(crate) fn declare(p: &mut Program) -> Self {
        let mut texture = |name: &str| p.find(name).unwrap_or_else(|| p.texture(name));
        Self {
            ran: texture("packed_ran"),
            weighted: texture("packed_weighted"),
        }
    }
}

/// A packed combiner setup of one stage `out = A*B + C*D` into spare0, passed out
/// packed, alpha 1.
fn packed_setup(a: Input, b: Input, c: Input, d: Input) -> Combiner {
    Combiner {
        stages: vec![Stage {
            rgb: Portion::sum(a, b, c, d, Reg::Spare0),
            ..Stage::default()
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0).with_alpha(Input::ONE),
        packed: true,
        ..Combiner::default()
    }
}

/// [`weigh_and_add`] in packed 16.8 luminance: the framebuffer's random value is
/// saved, the three weights (as bytes, `1 -` them for the low corner) multiplied
/// together and by it, and the product added into the packed `noise`, each pass a
/// packed combiner draw saved into a texture. Returns the op counts after the
/// first, second and third product.
pub(crate) fn weigh_and_add_packed(
    rec: &mut Recorder,
    hi: [bool; 3],
    weights: [TexId; 3],
    noise: TexId,
    scratch: PackedScratch,
) -> [usize; 3] {
    let weight = |reg: Reg, hi: bool| {
        let w = Input::blue(reg);
        if hi {
            w
        } else {
            w.map(Mapping::UnsignedInvert)
        }
    };
    let packed = Input::rgb;
    let product = |a: Input, b: Input| packed_setup(a, b, Input::ZERO, Input::ZERO);
    let passes = [
        (
            product(weight(Reg::Texture0, hi[0]), weight(Reg::Texture1, hi[1])),
            weights[0],
            weights[1],
            scratch.weighted,
        ),
        (
            product(packed(Reg::Texture0), weight(Reg::Texture1, hi[2])),
            scratch.weighted,
            weights[2],
            scratch.weighted,
        ),
        (
            product(packed(Reg::Texture0), Input::blue(Reg::Texture1)),
            scratch.weighted,
            scratch.ran,
            scratch.weighted,
        ),
        (
            packed_setup(
                packed(Reg::Texture0),
                Input::ONE,
                packed(Reg::Texture1),
                Input::ONE,
            ),
            noise,
            scratch.weighted,
            noise,
        ),
    ];
    rec.savetex(scratch.ran).blend(Blend::Replace);
    let mut after = [0; 3];
    for (i, (setup, tex0, tex1, into)) in passes.into_iter().enumerate() {
        let id = rec.combiner(setup);
        rec.blend2tex(id, tex0, Some(tex1));
        if let Some(a) = after.get_mut(i) {
            *a = rec.len();
        }
        rec.savetex(into);
    }
    after
}

/// Section 4.2 for one axis: `coord` shifted right by `b_f` (with the rounding's
/// bias) and saved as the integer part `int`, shifted back left, subtracted from the
/// coordinate, and the fraction scaled into a weight saved into `weight` (through
/// [`cubic_weight`]).
pub(crate) fn decompose(
    rec: &mut Recorder,
    options: &sgi::SgiOptions,
    coord: TexId,
    int: TexId,
    weight: TexId,
) {
    let f = options.format;
    let shift = f.shift() as f32;
    // Shift right to remove the fractional part, save as the integer part.
    rec.blendtex(coord)
        .set_pixel_transfer(1.0 / shift, options.rounding.bias(f))
        .savetex(int)
        .reset_pixel_transfer();
    // Shift it back left.
    rec.blendtex(int)
        .set_pixel_transfer(shift, 0.0)
        .copy_pixels()
        .reset_pixel_transfer();
    // Subtract it from the coordinate to get the fractional part.
    rec.blend(Blend::Subtract)
        .blendtex(coord)
        .blend(Blend::Replace);
    // Scale the fraction into a normalized weight.
    rec.set_pixel_transfer(options.weight_scale(), 0.0)
        .copy_pixels()
        .reset_pixel_transfer();
    cubic_weight(rec, options.interp, weight);
}

/// The framebuffer holds a weight `u`: save it into `weight`, and for cubic
/// interpolation replace it by `SCURVE(u)` with PixelTransfers: `3/4 - u/2` by a
/// CopyPixels, two modulate blends by `u`, a CopyPixels scaled by 4, saved again.
pub(crate) fn cubic_weight(rec: &mut Recorder, interp: Interp, weight: TexId) {
    rec.savetex(weight);
    if interp == Interp::Cubic {
        rec.set_pixel_transfer(-0.5, 0.75)
            .copy_pixels()
            .reset_pixel_transfer()
            .blend(Blend::Modulate)
            .blendtex(weight)
            .blendtex(weight)
            .blend(Blend::Replace)
            .set_pixel_transfer(4.0, 0.0)
            .savetex(weight)
            .reset_pixel_transfer();
    }
}

/// The framebuffer holds corner `hi`'s random value: weight it by each axis's weight
/// (a modulate blend by `w`, or by `1 - w` for the low corner), add it into `noise` and
/// save that. Returns the op counts after the first, second and third weight, for
/// marks.
pub(crate) fn weigh_and_add<const N: usize>(
    rec: &mut Recorder,
    hi: [bool; N],
    weights: [TexId; N],
    noise: TexId,
) -> [usize; N] {
    let mut after = [0; N];
    for a in 0..N {
        rec.blend(if hi[a] {
            Blend::Modulate
        } else {
            Blend::ModulateInverse
        })
        .blendtex(weights[a]);
        after[a] = rec.len();
    }
    rec.blend(Blend::Add)
        .blendtex(noise)
        .blend(Blend::Replace)
        .savetex(noise);
    after
}
