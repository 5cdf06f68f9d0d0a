//! Section 5 of the paper as written: the GeForce2 register-combiner program.
//!
//! Three luminance textures `tex_s`, `tex_t`, `tex_r` hold the 8-bit fixed-point
//! coordinates `c = i << b_f | f`: the integer bits start in the high bits, so that
//! shifts left expose each of them in turn as the bit the combiners' mux tests.
//!
//! # Decomposition (section 5.2), per axis
//! - `tex_afh = c << b_i`: the fraction in the high bits, by `b_i` passes of the
//!   shift-left routine (mux, scale x2);
//! - `tex_afh1 .. tex_afh{b_i}`: shifts right of it, each a modulate with the texel
//!   (0.5, 0.5, 0.5) as the paper does (stored as 128: exact on even bytes, the
//!   ceiling `(u + 1) / 2` on odd ones; every byte shifted here is even but the
//!   ones past `b_i` shifts, reached only where `b_f` does not divide 8 evenly);
//! - `tex_ai = c - f` (f = `tex_afh{b_i}`): the integer part in the high bits, by a
//!   subtract blend;
//! - `tex_af`: the weight, `tex_afh` plus its shifts right by `b_f`, `2 b_f`, ... added:
//!   the fraction's bits replicated, `f * 255 / (2^b_f - 1)` (the paper's `fracshift`
//!   weight) exactly at `b_f = 4`;
//! - `tex_aipp = (tex_ai + 2^b_f) mod 256`: the successor's integer part, one combiner
//!   pass (the sum, and a mux on `tex_ai - (128 - 2^b_f)` that zeroes the one value
//!   that would overflow), so the lattice wraps at `2^b_i` cells.
//!
//! # Randomization (section 5.3), per corner
//! - `for kk in 0..b_i { for axis { random; if kk < b_i - 1 { shift } } }`: each random
//!   pass is `setupblendhibit(ranzero, ranone)` and `blend2tex(tex_comp, tex_corran)`:
//!   stage 1 puts `tex_comp`'s blue into spare0's alpha, stage 2 muxes on it between
//!   the two constant colours (times their alpha, 1/8), and the final combiner adds
//!   `(1 - 1/8) tex_corran`; each shift is the shift-left routine on `tex_comp`. At
//!   `b_f = 4`: 12 randoms + 9 shifts = 21 passes;
//! - the second randomization: the same over the 8 bits of `tex_corran` into
//!   `tex_corranran`, 8 randoms + 7 shifts = 15 passes;
//! - the weights and the sum as in section 4: modulate blends by `tex_af` (or
//!   `1 - tex_af`) and an add into `tex_noise`.
//!
//! The first random pass of a corner blends with black (the final combiner's C is
//! zero) instead of with a cleared `tex_corran`, so no pass is spent on the reset.

use crate::fixed::FixedPoint;
use crate::lattice::CombinerTables;
use crate::pass::combiner::{Combiner, FinalCombiner, Input, Mapping, Portion, Reg, Scale, Stage};
use crate::pass::{Blend, CombinerId, Program, Recorder, TexId};
use crate::ProgramError;
use crate::Result;

/// What the combiner program is built with.
#[derive(Debug, Clone, PartialEq)]
pub struct CombinerOptions {
    /// The fixed-point split (1 to 7 fraction bits).
    pub format: FixedPoint,
    /// The random colours.
    pub tables: CombinerTables,
    /// Cubic weights ([`crate::lattice::Interp::Cubic`]) or linear ones.
    pub interp: crate::lattice::Interp,
    /// General combiner stages per pass: 2 (the GeForce2's, the default: section 5 as
    /// written) or 8 (the GeForce3's, with NV_register_combiners2's per-stage
    /// constants: see [`program`]).
    pub stages: usize,
    /// The weights and sum as in section 4 (8-bit blends), or packed 16.8
    /// luminance combiners.
    pub accumulate: super::Accumulate,
}

impl Default for CombinerOptions {
    fn default() -> Self {
        Self {
            format: FixedPoint::default(),
            tables: CombinerTables::default(),
            interp: crate::lattice::Interp::Linear,
            stages: Combiner::GEFORCE2_STAGES,
            accumulate: super::Accumulate::Blend8,
        }
    }
}

/// The textures of the combiner program, per axis s, t, r where there are three.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CombinerTextures {
    /// The inputs `tex_s`, `tex_t`, `tex_r`.
    pub coords: [TexId; 3],
    /// The integer parts in the high bits, `tex_si`, ...
    pub int: [TexId; 3],
    /// Their successors, `tex_sipp`, ...
    pub int_succ: [TexId; 3],
    /// The weights `tex_sf`, ...
    pub weight: [TexId; 3],
    /// The corner randoms of the first randomization (Figure 11 a).
    pub corran: TexId,
    /// After the second randomization (Figure 11 b).
    pub corranran: TexId,
    /// The noise sum (Figure 12).
    pub noise: TexId,
}

/// Passes and saves of one phase of a program.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Phase {
    /// Its name.
    pub name: String,
    /// Render passes.
    pub passes: usize,
    /// Saves.
    pub saves: usize,
}

/// The combiner program, its textures and its phases.
#[derive(Debug, Clone, PartialEq)]
pub struct CombinerProgram {
    /// The program.
    pub program: Program,
    /// Its textures.
    pub textures: CombinerTextures,
    /// Named points: `corner{k}/corran`, `corner{k}/corranran`, `corner{k}/weighted`.
    pub marks: Vec<(String, usize)>,
    /// Passes and saves per phase, in program order.
    pub phases: Vec<Phase>,
}

impl CombinerProgram {
    /// The op count at a mark ([`ProgramError::UnknownMark`]
    /// names the marks where the program has no `name`).
    pub fn mark(&self, name: &str) -> Result<usize> {
        super::find_mark(&self.marks, name)
    }
}

/// The paper's shift-left routine (section 5.2) on texture 0, as a combiner setup:
/// stage 1 puts texture 0's blue in spare0's alpha and `texture0 - 1/2` in its RGB;
/// stage 2 muxes between texture 0 and that, scaled by 2. Alpha out: 1.
pub fn shift_left() -> Combiner {
    Combiner {
        packed: false,
        stages: vec![
            Stage {
                rgb: Portion::product(Input::rgb(Reg::Texture0), Input::ONE, Reg::Spare0)
                    .with(true, Scale::One),
                alpha: Portion::product(
                    Input::blue(Reg::Texture0),
                    Input::one_alpha(),
                    Reg::Spare0,
                ),
                constants: None,
            },
            Stage {
                rgb: Portion::mux(
                    Input::rgb(Reg::Texture0),
                    Input::ONE,
                    Input::rgb(Reg::Spare0),
                    Input::ONE,
                    Reg::Spare0,
                )
                .with(false, Scale::Two),
                ..Stage::default()
            },
        ],
        final_combiner: FinalCombiner::passing(Reg::Spare0).with_alpha(Input::one_alpha()),
        ..Combiner::default()
    }
}

/// The byte of the texel (0.5, 0.5, 0.5) that the shift right modulates by: 0.5
/// stored to nearest.
pub const HALF_TEXEL: u8 = 128;

/// The shift right: a modulate of texture 0 by the (0.5, 0.5, 0.5) texel.
pub fn shift_right() -> Combiner {
    Combiner {
        packed: false,
        constants: [[HALF_TEXEL; 4], [0; 4]],
        stages: vec![Stage {
            rgb: Portion::product(
                Input::rgb(Reg::Texture0),
                Input::rgb(Reg::Constant0),
                Reg::Spare0,
            ),
            ..Stage::default()
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0).with_alpha(Input::one_alpha()),
    }
}

/// `(texture0 + 2^b_f) mod 256` for texture 0 a multiple of `2^b_f`: the sum, and a
/// mux that zeroes it where `texture0 - (128 - 2^b_f)` reaches 1/2, i.e. where
/// texture 0 is `256 - 2^b_f`.
pub fn wrap_increment(frac_bits: u32) -> Combiner {
    let step = 1u8 << frac_bits;
    let threshold = 128 - step;
    Combiner {
        packed: false,
        constants: [[step; 4], [threshold; 4]],
        stages: vec![
            Stage {
                rgb: Portion::sum(
                    Input::rgb(Reg::Texture0),
                    Input::ONE,
                    Input::rgb(Reg::Constant0),
                    Input::ONE,
                    Reg::Spare0,
                ),
                alpha: Portion::sum(
                    Input::blue(Reg::Texture0),
                    Input::one_alpha(),
                    Input::alpha(Reg::Constant1).map(Mapping::SignedNegate),
                    Input::one_alpha(),
                    Reg::Spare0,
                ),
                constants: None,
            },
            Stage {
                rgb: Portion::mux(
                    Input::rgb(Reg::Spare0),
                    Input::ONE,
                    Input::ZERO,
                    Input::ZERO,
                    Reg::Spare0,
                ),
                ..Stage::default()
            },
        ],
        final_combiner: FinalCombiner::passing(Reg::Spare0).with_alpha(Input::one_alpha()),
    }
}

/// `setupblendhibit(ranzero, ranone)`: luminance `zero` or `one` (alpha
/// [`CombinerTables::ALPHA`]) by the high bit of texture 0's blue, blended over
/// texture 1 (over black with `over_tex1` false).
pub fn blend_hi_bit(zero: u8, one: u8, over_tex1: bool) -> Combiner {
    let a = CombinerTables::ALPHA;
    Combiner {
        packed: false,
        constants: [[zero, zero, zero, a], [one, one, one, a]],
        stages: vec![
            Stage {
                alpha: Portion::product(
                    Input::blue(Reg::Texture0),
                    Input::one_alpha(),
                    Reg::Spare0,
                ),
                ..Stage::default()
            },
            Stage {
                rgb: Portion::mux(
                    Input::rgb(Reg::Constant0),
                    Input::alpha(Reg::Constant0),
                    Input::rgb(Reg::Constant1),
                    Input::alpha(Reg::Constant1),
                    Reg::Spare0,
                ),
                ..Stage::default()
            },
        ],
        final_combiner: FinalCombiner {
            a: Input::alpha(Reg::Constant0),
            b: Input::ZERO,
            c: if over_tex1 {
                Input::rgb(Reg::Texture1)
            } else {
                Input::ZERO
            },
            d: Input::rgb(Reg::Spare0),
            g: Input::one_alpha(),
        },
    }
}

const AXES: [&str; 3] = ["s", "t", "r"];

impl CombinerTextures {
    /// Declares the textures both variants of the program share, inputs first.
    fn declare(p: &mut Program) -> Self {
        let coords = AXES.map(|a| p.input(&format!("tex_{a}")));
        Self {
            coords,
            int: AXES.map(|a| p.texture(&format!("tex_{a}i"))),
            int_succ: AXES.map(|a| p.texture(&format!("tex_{a}ipp"))),
            weight: AXES.map(|a| p.texture(&format!("tex_{a}f"))),
            corran: p.texture("tex_corran"),
            corranran: p.texture("tex_corranran"),
            noise: p.texture("tex_noise"),
        }
    }
}

/// Counts passes and saves of the ops recorded since the last call, as a phase.
struct Phases {
    at: usize,
    list: Vec<Phase>,
    /// The packed accumulation's textures, where it is packed.
    packed: Option<super::PackedScratch>,
}

impl Phases {
    /// The phases of a program that starts by clearing `noise` to black.
    fn start(p: &mut Program, noise: TexId, accumulate: super::Accumulate) -> Phases {
        let packed =
            (accumulate == super::Accumulate::Packed24).then(|| super::PackedScratch::declare(p));
        Recorder::new(p).clear([0, 0, 0, 0]).savetex(noise);
        let mut phases = Phases {
            at: 0,
            list: Vec::new(),
            packed,
        };
        phases.close("initialize tex_noise", p);
        phases
    }

    /// Corner `k`'s end, once `tex_corranran` holds its random value: the mark after
    /// the second randomization, then the weights and the sum into the noise.
    fn weigh_corner(
        &mut self,
        p: &mut Program,
        k: u32,
        t: &CombinerTextures,
        marks: &mut Vec<(String, usize)>,
    ) {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        marks.push((format!("corner{k}/corranran"), p.ops().len()));
        self.close(&format!("corner {k}: second randomization"), p);
        let mut rec = Recorder::new(p);
        rec.blendtex(t.corranran);
        let weighted = match self.packed {
            Some(scratch) => super::weigh_and_add_packed(&mut rec, hi, t.weight, t.noise, scratch),
            None => super::weigh_and_add(&mut rec, hi, t.weight, t.noise),
        };
        marks.push((format!("corner{k}/weighted"), weighted[2]));
        self.close(&format!("corner {k}: weights and sum"), p);
    }

    /// The finished program, its noise declared as the output.
    fn finish(
        self,
        mut p: Program,
        textures: CombinerTextures,
        marks: Vec<(String, usize)>,
    ) -> CombinerProgram {
        p.output(textures.noise);
        CombinerProgram {
            program: p,
            textures,
            marks,
            phases: self.list,
        }
    }

    fn close(&mut self, name: &str, p: &mut Program) {
        let section = if name.starts_with("initialize") {
            "§3 Figure 3"
        } else if name == "decomposition" {
            "§5.2 Logical shift operations"
        } else if name.contains("weights") {
            "§3 Figure 3 in combiners"
        } else {
            "§5.3 Random value synthesis"
        };
        p.name_section(self.at, format!("{section}: {name}"));
        let ops = &p.ops()[self.at..];
        let passes = ops.iter().filter(|o| o.is_pass()).count();
        self.list.push(Phase {
            name: name.to_owned(),
            passes,
            saves: ops.len() - passes,
        });
        self.at = p.ops().len();
    }
}

/// A combiner draw of `c` from `tex0` (and `tex1`), saved into `into`.
fn pass(p: &mut Program, c: Combiner, tex0: TexId, tex1: Option<TexId>, into: TexId) {
    let id: CombinerId = p.combiner(c);
    Recorder::new(p).blend2tex(id, tex0, tex1).savetex(into);
}

/// Builds the program for a `width` x `height` framebuffer.
///
/// With eight stages per pass the same arithmetic is packed into fewer passes:
/// - the shift chains of the decomposition run in registers, up to four shifts left or
///   eight shifts right a pass, saved only where a value is needed;
/// - `tex_ai` is one combiner pass (texture 0 minus texture 1), and it and `tex_aipp`
///   carry their value in alpha too;
/// - a random bit takes two stages: the mux on spare0's alpha picks the colour into
///   spare1 while the alpha portion shifts spare0's alpha, then the colour is blended
///   into the accumulating register, so four bits fit a pass; the shifted bits leave
///   in the output's alpha where a pass continues them, the blend in its RGB;
/// - so the first randomization goes axis by axis (all of s's bits, then t's, then
///   r's) instead of bit by bit: the same twelve blends in another order, which
///   [`CombinerModel`](crate::reference::CombinerModel) follows with
///   [`BitOrder::AxisMajor`](crate::reference::BitOrder::AxisMajor).
pub fn program(width: u32, height: u32, options: &CombinerOptions) -> Result<CombinerProgram> {
    let f = options.format;
    let (bf, bi) = (f.frac_bits(), f.int_bits());
    if bf == 0 || bi == 0 {
        return Err(ProgramError::CombinerSplit { frac_bits: bf }.into());
    }
    match options.stages {
        Combiner::GEFORCE2_STAGES => {}
        Combiner::MAX_STAGES => return program_eight(width, height, options),
        stages => {
            return Err(ProgramError::CombinerStages {
                stages,
                max: Combiner::MAX_STAGES,
            }
            .into())
        }
    }
    let mut p = Program::new(width, height);
    let textures = CombinerTextures::declare(&mut p);
    let CombinerTextures {
        coords,
        int,
        int_succ,
        weight,
        corran,
        corranran,
        noise,
    } = textures;
    let frac_hi = AXES.map(|a| p.texture(&format!("tex_{a}fh")));
    // Shifts right of frac_hi, by 1 ..= the largest needed.
    let deepest = bi.max((7 / bf) * bf);
    let shifted: Vec<[TexId; 3]> = (1..=deepest)
        .map(|k| AXES.map(|a| p.texture(&format!("tex_{a}fh{k}"))))
        .collect();
    let comp = AXES.map(|a| p.texture(&format!("tex_comp{a}")));
    let corran_shifted = p.texture("tex_corransh");
    let mut phases = Phases::start(&mut p, noise, options.accumulate);

    for a in 0..3 {
        for k in 0..bi {
            let from = if k == 0 { coords[a] } else { frac_hi[a] };
            pass(&mut p, shift_left(), from, None, frac_hi[a]);
        }
        for k in 0..deepest as usize {
            let from = if k == 0 {
                frac_hi[a]
            } else {
                shifted[k - 1][a]
            };
            pass(&mut p, shift_right(), from, None, shifted[k][a]);
        }
        let frac = shifted[bi as usize - 1][a];
        let mut rec = Recorder::new(&mut p);
        rec.blendtex(frac)
            .blend(Blend::Subtract)
            .blendtex(coords[a])
            .blend(Blend::Replace)
            .savetex(int[a]);
        rec.blendtex(frac_hi[a]).blend(Blend::Add);
        for j in (bf..=7).step_by(bf as usize) {
            rec.blendtex(shifted[j as usize - 1][a]);
        }
        rec.blend(Blend::Replace);
        super::cubic_weight(&mut rec, options.interp, weight[a]);
        pass(&mut p, wrap_increment(bf), int[a], None, int_succ[a]);
    }
    phases.close("decomposition", &mut p);

    let t = &options.tables;
    let mut marks = Vec::new();
    for k in 0..8u32 {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        let mut cur = [0, 1, 2].map(|a| if hi[a] { int_succ[a] } else { int[a] });
        let mut first = true;
        for kk in 0..bi as usize {
            for a in 0..3 {
                let (zero, one) = t.first[a][kk];
                let tex1 = (!first).then_some(corran);
                pass(
                    &mut p,
                    blend_hi_bit(zero, one, !first),
                    cur[a],
                    tex1,
                    corran,
                );
                first = false;
                if kk + 1 < bi as usize {
                    pass(&mut p, shift_left(), cur[a], None, comp[a]);
                    cur[a] = comp[a];
                }
            }
        }
        marks.push((format!("corner{k}/corran"), p.ops().len()));
        phases.close(&format!("corner {k}: randomize"), &mut p);
        let mut cur = corran;
        for bit in 0..8 {
            let (zero, one) = t.second[bit];
            let tex1 = (bit > 0).then_some(corranran);
            pass(
                &mut p,
                blend_hi_bit(zero, one, bit > 0),
                cur,
                tex1,
                corranran,
            );
            if bit < 7 {
                pass(&mut p, shift_left(), cur, None, corran_shifted);
                cur = corran_shifted;
            }
        }
        phases.weigh_corner(&mut p, k, &textures, &mut marks);
    }
    Ok(phases.finish(p, textures, marks))
}

/// The shift left of register `r` into spare0 in two stages: the paper's routine on
/// any register (stage 1 puts `r`'s blue in spare0's alpha and `r - 1/2` in spare1).
fn shift_left_stages(r: Reg) -> [Stage; 2] {
    [
        Stage {
            rgb: Portion::product(Input::rgb(r), Input::ONE, Reg::Spare1).with(true, Scale::One),
            alpha: Portion::product(Input::blue(r), Input::one_alpha(), Reg::Spare0),
            constants: None,
        },
        Stage {
            rgb: Portion::mux(
                Input::rgb(r),
                Input::ONE,
                Input::rgb(Reg::Spare1),
                Input::ONE,
                Reg::Spare0,
            )
            .with(false, Scale::Two),
            ..Stage::default()
        },
    ]
}

/// The shift right of register `r` into spare0: a modulate by the 0.5 texel.
fn shift_right_stage(r: Reg) -> [Stage; 1] {
    [Stage {
        rgb: Portion::product(Input::rgb(r), Input::rgb(Reg::Constant0), Reg::Spare0),
        constants: Some([[HALF_TEXEL; 4], [0; 4]]),
        ..Stage::default()
    }]
}

/// One random bit in two stages, the bit the top of spare0's alpha: the colour
/// `ranzero` or `ranone` (times alpha 1/8) into spare1 while spare1's alpha takes
/// `spare0.a - 1/2`; then `acc = spare1 + (1 - 1/8) acc` while spare0's alpha shifts.
fn bit_stages(zero: u8, one: u8, acc: Reg) -> [Stage; 2] {
    let a = CombinerTables::ALPHA;
    let constants = Some([[zero, zero, zero, a], [one, one, one, a]]);
    [
        Stage {
            rgb: Portion::mux(
                Input::rgb(Reg::Constant0),
                Input::alpha(Reg::Constant0),
                Input::rgb(Reg::Constant1),
                Input::alpha(Reg::Constant1),
                Reg::Spare1,
            ),
            alpha: Portion::product(Input::alpha(Reg::Spare0), Input::one_alpha(), Reg::Spare1)
                .with(true, Scale::One),
            constants,
        },
        Stage {
            rgb: Portion::sum(
                Input::rgb(Reg::Spare1),
                Input::ONE,
                Input::rgb(acc),
                Input::alpha(Reg::Constant0).map(Mapping::UnsignedInvert),
                acc,
            ),
            alpha: Portion::mux(
                Input::alpha(Reg::Spare0),
                Input::one_alpha(),
                Input::alpha(Reg::Spare1),
                Input::one_alpha(),
                Reg::Spare0,
            )
            .with(false, Scale::Two),
            constants,
        },
    ]
}

/// A pass of `stages` from `tex0` (and `tex1`) through `final_combiner`, saved.
fn fused(
    p: &mut Program,
    stages: Vec<Stage>,
    final_combiner: FinalCombiner,
    (tex0, tex1): (TexId, Option<TexId>),
    into: TexId,
) {
    let c = Combiner {
        packed: false,
        stages,
        final_combiner,
        ..Combiner::default()
    };
    pass(p, c, tex0, tex1, into);
}

/// `steps` steps of a chain in registers from `src`, each `make(register)` (texture 0
/// for a pass's first step, spare0 after), at most eight stages a pass; after `k`
/// steps the value is saved into the texture `saves` names for `k` (and into
/// `scratch` where a pass must end elsewhere). Values leave with their blue in alpha.
fn chain<const N: usize>(
    p: &mut Program,
    src: TexId,
    steps: usize,
    make: impl Fn(Reg) -> [Stage; N],
    saves: &[(usize, TexId)],
    scratch: TexId,
) {
    let out = FinalCombiner::passing(Reg::Spare0).with_alpha(Input::blue(Reg::Spare0));
    let mut from = src;
    let mut done = 0;
    while done < steps {
        let mut stages = Vec::new();
        let mut k = done;
        while k < steps && stages.len() + N <= Combiner::MAX_STAGES {
            let r = if k == done {
                Reg::Texture0
            } else {
                Reg::Spare0
            };
            stages.extend(make(r));
            k += 1;
            if saves.iter().any(|&(at, _)| at == k) {
                break;
            }
        }
        let into = saves
            .iter()
            .find(|&&(at, _)| at == k)
            .map_or(scratch, |&(_, t)| t);
        fused(p, stages, out, (from, None), into);
        from = into;
        done = k;
    }
}

/// The randomization of `bits` (highest first) of `src`'s value, which its alpha
/// holds, blended onto `acc_in` (black for `None`) into `into`: four bits a pass, a
/// continued pass reading the blend from texture 0's RGB and the bits from its alpha.
/// The last pass outputs the blend in RGB and its blue in alpha.
fn randomize(
    p: &mut Program,
    src: TexId,
    colours: &[(u8, u8)],
    acc_in: Option<TexId>,
    into: TexId,
    scratch: TexId,
) {
    let per_pass = Combiner::MAX_STAGES / 2;
    let chunks: Vec<&[(u8, u8)]> = colours.chunks(per_pass).collect();
    let mut from = (src, acc_in);
    for (i, chunk) in chunks.iter().enumerate() {
        let acc = if i == 0 { Reg::Texture1 } else { Reg::Texture0 };
        let stages = chunk
            .iter()
            .flat_map(|&(zero, one)| bit_stages(zero, one, acc))
            .collect();
        let last = i + 1 == chunks.len();
        let out = FinalCombiner::passing(acc).with_alpha(if last {
            Input::blue(acc)
        } else {
            Input::alpha(Reg::Spare0)
        });
        let to = if last { into } else { scratch };
        fused(p, stages, out, from, to);
        from = (to, None);
    }
}

/// The eight-stage program (see [`program`]).
fn program_eight(width: u32, height: u32, options: &CombinerOptions) -> Result<CombinerProgram> {
    let f = options.format;
    let (bf, bi) = (f.frac_bits(), f.int_bits());
    let mut p = Program::new(width, height);
    let textures = CombinerTextures::declare(&mut p);
    let CombinerTextures {
        coords,
        int,
        int_succ,
        weight,
        corran,
        corranran,
        noise,
    } = textures;
    let frac_hi = AXES.map(|a| p.texture(&format!("tex_{a}fh")));
    let deepest = bi.max((7 / bf) * bf) as usize;
    // The shifts right that are used: by b_i (the fraction) and by multiples of b_f.
    let mut needed: Vec<usize> = (1..=deepest)
        .filter(|&k| k == bi as usize || k % bf as usize == 0)
        .collect();
    needed.dedup();
    let shifted: Vec<(usize, [TexId; 3])> = needed
        .iter()
        .map(|&k| (k, AXES.map(|a| p.texture(&format!("tex_{a}fh{k}")))))
        .collect();
    let scratch = p.texture("tex_scratch");
    let mut phases = Phases::start(&mut p, noise, options.accumulate);
    let value_out = FinalCombiner::passing(Reg::Spare0).with_alpha(Input::blue(Reg::Spare0));
    for a in 0..3 {
        chain(
            &mut p,
            coords[a],
            bi as usize,
            shift_left_stages,
            &[(bi as usize, frac_hi[a])],
            scratch,
        );
        let saves: Vec<(usize, TexId)> = shifted.iter().map(|&(k, t)| (k, t[a])).collect();
        chain(
            &mut p,
            frac_hi[a],
            deepest,
            shift_right_stage,
            &saves,
            scratch,
        );
        let at = |k: usize| shifted.iter().find(|&&(j, _)| j == k).map(|&(_, t)| t[a]);
        let frac = at(bi as usize).ok_or(ProgramError::CombinerSplit { frac_bits: bf })?;
        // tex_ai = c - f, in one pass.
        let minus = Stage {
            rgb: Portion::sum(
                Input::rgb(Reg::Texture0),
                Input::ONE,
                Input::rgb(Reg::Texture1).map(Mapping::SignedNegate),
                Input::ONE,
                Reg::Spare0,
            ),
            ..Stage::default()
        };
        fused(
            &mut p,
            vec![minus],
            value_out,
            (coords[a], Some(frac)),
            int[a],
        );
        let mut rec = Recorder::new(&mut p);
        rec.blendtex(frac_hi[a]).blend(Blend::Add);
        for j in (bf as usize..=7).step_by(bf as usize) {
            if let Some(t) = at(j) {
                rec.blendtex(t);
            }
        }
        rec.blend(Blend::Replace);
        super::cubic_weight(&mut rec, options.interp, weight[a]);
        let wrap = Combiner {
            packed: false,
            final_combiner: value_out,
            ..wrap_increment(bf)
        };
        pass(&mut p, wrap, int[a], None, int_succ[a]);
    }
    phases.close("decomposition", &mut p);

    let t = &options.tables;
    let mut marks = Vec::new();
    for k in 0..8u32 {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        for a in 0..3 {
            let src = if hi[a] { int_succ[a] } else { int[a] };
            let acc = (a > 0).then_some(corran);
            randomize(
                &mut p,
                src,
                &t.first[a][..bi as usize],
                acc,
                corran,
                scratch,
            );
        }
        marks.push((format!("corner{k}/corran"), p.ops().len()));
        phases.close(&format!("corner {k}: randomize"), &mut p);
        randomize(&mut p, corran, &t.second, None, corranran, scratch);
        phases.weigh_corner(&mut p, k, &textures, &mut marks);
    }
    Ok(phases.finish(p, textures, marks))
}

impl super::NoiseProgram for CombinerOptions {
    fn build(&self, width: u32, height: u32) -> Result<super::Built> {
        let p = program(width, height, self)?;
        Ok(super::Built::new(
            p.program,
            p.textures.noise,
            self.accumulate,
        ))
    }

    /// [`CombinerModel`](crate::reference::CombinerModel): the first randomization
    /// in the combiners' integers, in the bit order of the stage count.
    fn model(&self) -> Box<dyn Fn([u8; 3]) -> f64 + '_> {
        let order = if self.stages == Combiner::MAX_STAGES {
            crate::reference::BitOrder::AxisMajor
        } else {
            crate::reference::BitOrder::Interleaved
        };
        let model =
            crate::reference::CombinerModel::new(self.format, self.tables.clone(), self.interp)
                .with_order(order);
        Box::new(move |codes| model.eval_codes(codes))
    }

    fn float32(&self) -> Option<super::Fused32Of> {
        Some(super::Fused32Of::Combiner(Box::new(self.clone())))
    }

    /// The term of the model over the lattice points.
    fn octave_mean(&self, octaves: &crate::lattice::Octaves) -> f64 {
        let model = self.model();
        super::lattice_mean(&*model, self.format.frac_bits(), self.inputs(), octaves)
    }
}
