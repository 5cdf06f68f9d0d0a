//! Noise at points: the WGSL module of a noise for an application's own shader
//! ([`Noise::wgsl`](crate::Noise::wgsl)) and its CPU twin ([`Sampler`]), with the same
//! bytes on every GPU and CPU.
//!
//! A noise's pass program is a function of each texel's lattice codes `(s, t, r)`,
//! three bytes (the textures hold codes modulo 256). Fused ([`FusedProgram`]) with all three
//! varying, it is a short list of integer instructions over those bytes and tables the
//! crate fills under one rule set. The module is those instructions in WGSL, the
//! tables as constants; the sampler runs the same instructions in Rust. WGSL defines
//! `u32` arithmetic exactly, and the module takes `floor(p 2^b_f)` from the bits of
//! `p` with no float arithmetic, so no adapter's rounding touches a byte.

use crate::fixed::FixedPoint;
use crate::machine::points::{CodeSource, PointBatch};
use crate::machine::Lanes;
use crate::pass::fuse::{output_targets, Data, Form, FusedProgram, Inst, Ref, Shape};
use crate::pass::Blend;
use crate::programs::Inputs;
use crate::rules::Rules;
use crate::slice::{Method, ProgramOptions};
use crate::wgsl::Spelling;
use crate::{ProgramError, Result};
use std::fmt::Write;
use std::sync::{Arc, OnceLock};

/// `|p| 2^b_f` below which an f32 holds every lattice code: [`Sampler::point`]
/// refuses a point past it ([`ProgramError::PointTooLarge`]).
pub const POINT_CODE_LIMIT: f32 = 16_777_216.0;

/// From how many points a batch runs through the fused CPU machine's lanes.
pub const LANES_FROM: usize = 256;

/// From how many points a batch's combiner channels are tabled (a table costs up to
/// 65 536 evaluations, made once per sampler).
const LARGE_BATCH: usize = 1 << 16;

/// One step of a [`Sampler`], over its registers: the three codes, the uniforms, then
/// one register per instruction.
#[derive(Debug, Clone)]
enum Step {
    Lookup {
        table: u32,
        x: u32,
    },
    Blend {
        op: Blend,
        s: u32,
        d: u32,
    },
    Table2 {
        table: u32,
        s: u32,
        d: u32,
    },
    Combine {
        combiner: u16,
        channel: u8,
        inputs: [u32; 8],
    },
}

/// A noise as a function of one point, on the CPU: [`Sampler::code`] and
/// [`Sampler::point`] give the bytes of the noise's WGSL module ([`Sampler::wgsl`]),
/// which are the bytes of the noise's slices where a point is on a slice: the texel
/// `(x, y)` of the slice at `r` is the code `(x, y, floor(r 2^b_f))`.
#[derive(Debug, Clone)]
pub struct Sampler {
    name: String,
    format: FixedPoint,
    plan: FusedProgram,
    data: Data,
    forms: Vec<Form>,
    live: Vec<bool>,
    /// The noise byte.
    root: Ref,
    /// Per input channel the plan reads, the code axis it holds.
    axis: Vec<u8>,
    /// The live instructions, each with its register.
    steps: Vec<(u32, Step)>,
    /// The register the noise is read from.
    out: u32,
    /// The fused machine's batches over this plan, made at the first batch: for
    /// fewer than [`LARGE_BATCH`] points, and from there.
    batches: Arc<[OnceLock<PointBatch>; 2]>,
}

impl Sampler {
    /// The sampler of `method`'s program with `programs`' options at `format`, under
    /// `rules`: refused, by name, for a reference method and a packed noise.
    pub(crate) fn new(
        name: String,
        (method, format): (Method, FixedPoint),
        programs: &ProgramOptions,
        rules: Rules,
    ) -> Result<Sampler> {
        let noise = method.program(format, programs)?;
        let built = noise.build(1, 1)?;
        if built.packed {
            return Err(ProgramError::NoPointFunction {
                what: name,
                why: "a packed 16.8 noise is three bytes, not one; use the default accumulation",
            }
            .into());
        }
        // Two texels whose codes differ on every axis and from each other, so every
        // code channel varies and none equals another (a luminance input's G and B
        // equal its R, and alpha is 255, everywhere).
        let kind = noise.inputs();
        let images = kind.images(2, 1, &|i| [[0, 0, 0], [1, 2, 3]][i])?;
        let rgba: Vec<&[u8]> = images.iter().map(|i| i.rgba()).collect();
        let shape = Shape::of(&rgba);
        let plan = FusedProgram::new(&built.program, &rules, &shape)?;
        let data = plan.prepare(&shape);
        let forms = data.forms(plan.rules());
        let output = output_targets(&built.program)
            .iter()
            .position(|&t| t == Some(built.noise))
            .unwrap_or(0);
        let root = plan.outputs()[output][0];
        let live = plan.live_for(&forms, [root]);
        let channels = 4 * kind.count() as usize;
        let axis = (0..channels)
            .map(|v| match kind {
                Inputs::Rgb => (v % 4) as u8,
                Inputs::Axes(_) => (v / 4) as u8,
            })
            .collect();
        let mut sampler = Sampler {
            name,
            format,
            plan,
            data,
            forms,
            live,
            root,
            axis,
            steps: Vec::new(),
            out: 0,
            batches: Arc::default(),
        };
        sampler.compile();
        Ok(sampler)
    }

    /// The steps over the registers: codes, uniforms, instructions.
    fn compile(&mut self) {
        let uniforms = self.data.uniforms.len() as u32;
        let reg = |r: Ref| match r {
            Ref::Var(v) => u32::from(self.axis[usize::from(v)]),
            Ref::Uniform(k) => 3 + k,
            Ref::Inst(k) => 3 + uniforms + k,
        };
        let mut steps = Vec::new();
        for (k, inst) in self.plan.insts().iter().enumerate() {
            if !self.live[k] {
                continue;
            }
            let step = match *inst {
                Inst::Lookup { table, x } => Step::Lookup { table, x: reg(x) },
                Inst::Blend { op, s, d } => Step::Blend {
                    op,
                    s: reg(s),
                    d: reg(d),
                },
                Inst::Table2 { table, s, d } => Step::Table2 {
                    table,
                    s: reg(s),
                    d: reg(d),
                },
                Inst::Combine {
                    combiner,
                    channel,
                    inputs,
                } => Step::Combine {
                    combiner,
                    channel,
                    inputs: inputs.map(reg),
                },
            };
            steps.push((3 + uniforms + k as u32, step));
        }
        self.out = reg(self.root);
        self.steps = steps;
    }

    /// The registers a point's evaluation takes.
    fn registers(&self) -> Vec<u8> {
        let mut regs = vec![0u8; 3 + self.data.uniforms.len() + self.plan.insts().len()];
        regs[3..3 + self.data.uniforms.len()].copy_from_slice(&self.data.uniforms);
        regs
    }

    /// The noise byte at the codes in `regs[..3]`.
    fn eval(&self, regs: &mut [u8]) -> u8 {
        let rules = self.plan.rules();
        // The last combiner evaluated: its other channels read the same result.
        let mut last: Option<(u16, [u8; 8], [u8; 4])> = None;
        for (out, step) in &self.steps {
            let r = |i: u32| regs[i as usize];
            let v = match *step {
                Step::Lookup { table, x } => self.data.lookups[table as usize][usize::from(r(x))],
                Step::Blend { op, s, d } => rules.blend(op, r(s), r(d)),
                Step::Table2 { table, s, d } => {
                    self.plan.table2(table)[usize::from(r(s)) << 8 | usize::from(r(d))]
                }
                Step::Combine {
                    combiner,
                    channel,
                    inputs,
                } => {
                    let v = inputs.map(r);
                    let rgba = match last {
                        Some((c, ins, rgba)) if c == combiner && ins == v => rgba,
                        _ => {
                            let rgba = self
                                .plan
                                .combiner(combiner)
                                .eval([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]]);
                            last = Some((combiner, v, rgba));
                            rgba
                        }
                    };
                    rgba[usize::from(channel)]
                }
            };
            regs[*out as usize] = v;
        }
        regs[self.out as usize]
    }

    /// What the sampler computes (the noise's settings).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The split whose fraction bits `b_f` turn a point into codes.
    pub fn format(&self) -> FixedPoint {
        self.format
    }

    /// The rules the bytes follow.
    pub fn rules(&self) -> &Rules {
        self.plan.rules()
    }

    /// The noise byte at lattice codes `c` (each wraps at 256, as the textures hold
    /// codes; a plane noise ignores `c[2]`). Every `i32` is a code, so this cannot
    /// fail.
    pub fn code(&self, c: [i32; 3]) -> u8 {
        let mut regs = self.registers();
        regs[..3].copy_from_slice(&c.map(|c| c as u8));
        self.eval(&mut regs)
    }

    /// The codes of a point, `floor(p 2^b_f)` on each axis (exact: [`floor_code`]);
    /// a typed error for a coordinate that is not finite, or past
    /// [`POINT_CODE_LIMIT`] codes, where an f32 no longer holds every code.
    pub fn codes_of(&self, p: [f32; 3]) -> Result<[i32; 3]> {
        let f = self.format.frac_bits();
        for x in p {
            if !x.is_finite() {
                return Err(ProgramError::NonFinite {
                    what: "point coordinate",
                    value: f64::from(x),
                }
                .into());
            }
            if f64::from(x.abs()) * f64::from(self.format.shift()) >= f64::from(POINT_CODE_LIMIT) {
                return Err(ProgramError::PointTooLarge {
                    value: x,
                    frac_bits: f,
                    period: f64::from(self.format.cells()),
                }
                .into());
            }
        }
        Ok(p.map(|x| floor_code(x, f)))
    }

    /// The noise byte at the point `p`: [`Sampler::code`] of [`Sampler::codes_of`].
    pub fn point(&self, p: [f32; 3]) -> Result<u8> {
        Ok(self.code(self.codes_of(p)?))
    }

    /// [`Sampler::point`] of every point of `points` into `out`, one register file
    /// for all. Every point is checked before any byte is written, so a bad point
    /// leaves `out` as it was.
    pub fn points(&self, points: &[[f32; 3]], out: &mut [u8]) -> Result<()> {
        check_len(points.len(), out.len())?;
        self.check_points(points)?;
        self.fill(&PointCodes(points, self.format.frac_bits()), out);
        Ok(())
    }

    /// [`Sampler::code`] of every code of `codes` into `out`.
    pub fn codes(&self, codes: &[[i32; 3]], out: &mut [u8]) -> Result<()> {
        check_len(codes.len(), out.len())?;
        self.fill(&LatticeCodes(codes), out);
        Ok(())
    }

    /// [`Sampler::codes_of`]'s checks of every point, the first refused one's error.
    /// `|x| 2^b_f` is under [`POINT_CODE_LIMIT`] exactly where `|x|` is under
    /// `POINT_CODE_LIMIT / 2^b_f` (powers of two), and a non-finite `x`'s magnitude
    /// bits order above every finite's: so one pass compares every magnitude's bits,
    /// and only a batch with a refused point is walked point by point.
    fn check_points(&self, points: &[[f32; 3]]) -> Result<()> {
        let limit = (POINT_CODE_LIMIT / self.format.shift() as f32).to_bits();
        // A fold with no early exit and no order between lanes, so it vectorizes.
        let refused = points
            .as_flattened()
            .iter()
            .fold(false, |any, x| any | (x.to_bits() & 0x7fff_ffff >= limit));
        if !refused {
            return Ok(());
        }
        points.iter().try_for_each(|&p| self.codes_of(p).map(drop))
    }

    /// The bytes of `codes`: one at a time below [`LANES_FROM`] points; from there
    /// the fused CPU machine's tiles on one thread, its SIMD lanes and tables, over
    /// the sampler's own plan (the same bytes: the machines' suites hold the fused
    /// machine to the soft one, and the point suites this to [`Sampler::code`]).
    fn fill(&self, codes: &impl CodeSource, out: &mut [u8]) {
        if out.len() < LANES_FROM {
            let mut regs = self.registers();
            let mut planes = [[0u8; LANES_FROM]; 3];
            let n = out.len();
            let [s, t, r] = &mut planes;
            codes.fill(0, [&mut s[..n], &mut t[..n], &mut r[..n]]);
            for (i, o) in out.iter_mut().enumerate() {
                regs[..3].copy_from_slice(&[s[i], t[i], r[i]]);
                *o = self.eval(&mut regs);
            }
            return;
        }
        let large = out.len() >= LARGE_BATCH;
        let batch = self.batches[usize::from(large)].get_or_init(|| {
            PointBatch::new(
                &self.plan,
                self.data.clone(),
                (self.root, &self.axis),
                Lanes::best(),
                large,
            )
        });
        batch.run(&self.plan, codes, out);
    }

    /// The WGSL module of this noise ([`Noise::wgsl`](crate::Noise::wgsl)).
    pub fn wgsl(&self, options: &WgslOptions) -> String {
        let mut spell = ModuleSpelling::new(self);
        let mut body = String::new();
        for (v, &a) in self.axis.iter().enumerate() {
            if self.plan.vars().contains(&(v as u16)) {
                let c = ["x", "y", "z"][usize::from(a)];
                let _ = writeln!(body, "    let v{v} = bitcast<u32>(c.{c}) & 255u;");
            }
        }
        let combiners =
            crate::wgsl::emit_insts(&self.plan, (&self.forms, &self.live), &mut spell, &mut body);
        let _ = writeln!(body, "    return {};", spell.operand(self.root));
        let mut source = String::new();
        if let Some(path) = &options.import_path {
            let _ = writeln!(source, "#define_import_path {path}\n");
        }
        let f = self.format.frac_bits();
        let _ = write!(
            source,
            "// mpnoise {} point module: {}, rules {}.\n// noise_code(c) is the byte at lattice codes c (each wraps at 256); noise(p) is\n// noise_code(floor(p 2^{f})) times the f32 nearest 1/255. Integer arithmetic only.\n\n",
            env!("CARGO_PKG_VERSION"),
            self.name,
            self.plan.rules()
        );
        source.push_str(&spell.tables());
        source.push_str(crate::rules::BLEND_BYTES_WGSL);
        if let Some(mul255) = self.plan.rules().multiply().mul255_wgsl() {
            source.push_str(mul255);
        }
        source.push_str(&crate::wgsl::combiner_fns(&self.plan, &combiners));
        let point =
            crate::wgsl::region(crate::wgsl::POINT, "POINT").replace("FRAC_BITS", &f.to_string());
        let _ = write!(
            source,
            "\nfn noise_code(c: vec3<i32>) -> u32 {{\n{body}}}\n{point}"
        );
        match options.prefix.as_str() {
            "" => source,
            prefix => prefixed(&source, prefix),
        }
    }
}

fn check_len(points: usize, out: usize) -> Result<()> {
    if points != out {
        return Err(ProgramError::LengthMismatch {
            what: "points against output bytes",
            a: points,
            b: out,
        }
        .into());
    }
    Ok(())
}

/// `floor(x 2^frac_bits)` as an `i32` (modulo 2^32), exactly, from the bits of `x`:
/// the module's `floor_code`, with no float arithmetic (so a GPU's flush of
/// subnormals or rounding cannot touch it); 0 for a non-finite `x`.
pub fn floor_code(x: f32, frac_bits: u32) -> i32 {
    let bits = x.to_bits();
    let e = (bits >> 23) & 255;
    let m = bits & 0x7f_ffff;
    let (q, inexact) = match e {
        255 => return 0,
        // A subnormal times 2^8 at most is under 1.
        0 => (0u32, m != 0),
        _ => {
            let m = m | 0x80_0000;
            let sh = e as i32 - 150 + frac_bits as i32;
            if sh >= 0 {
                (m.checked_shl(sh as u32).unwrap_or(0), false)
            } else {
                let r = (-sh) as u32;
                match r {
                    32.. => (0, true),
                    _ => (m >> r, m & ((1 << r) - 1) != 0),
                }
            }
        }
    };
    let q = if bits >> 31 == 1 {
        0u32.wrapping_sub(q.wrapping_add(u32::from(inexact)))
    } else {
        q
    };
    q as i32
}

/// [`floor_code`] for `|x| < 2^(24 - frac_bits)` (every point [`Sampler::codes_of`]
/// admits), with no branch: there `floor(x 2^frac_bits)` is the mantissa shifted
/// right by 0 to 31 bits, less one for a negative `x` with bits shifted out. Its loop
/// over a batch vectorizes where the lanes shift each lane by its own count.
#[inline(always)]
pub(crate) fn floor_code_in_range(x: f32, frac_bits: u32) -> i32 {
    let bits = x.to_bits();
    let e = (bits >> 23) & 255;
    let m = (bits & 0x7f_ffff) | (u32::from(e != 0) << 23);
    // A subnormal's scale is the smallest normal's.
    // Wrapping arithmetic throughout: no overflow check stands in the loop's way.
    let r = 150i32
        .wrapping_sub(frac_bits as i32)
        .wrapping_sub(e.max(1) as i32)
        .clamp(0, 31) as u32;
    let q = m >> r;
    let negative = bits >> 31;
    let inexact = u32::from(m & (1u32 << r).wrapping_sub(1) != 0);
    let v = q.wrapping_add(inexact & negative);
    // v, or -v where negative (`0u32.wrapping_sub(negative)` is all ones then).
    let sign = 0u32.wrapping_sub(negative);
    ((v ^ sign).wrapping_sub(sign)) as i32
}

/// Points as a batch's codes ([`floor_code_in_range`] at `.1` fraction bits): points
/// that [`Sampler::check_points`] admitted.
struct PointCodes<'a>(&'a [[f32; 3]], u32);

impl CodeSource for PointCodes<'_> {
    #[inline(always)]
    fn fill(&self, start: usize, [s, t, r]: [&mut [u8]; 3]) {
        // Pieces of 64 points: their 192 coordinates in order (one loop the lanes
        // take whole), then each third byte to its axis.
        const PIECE: usize = 64;
        let f = self.1;
        let points = &self.0[start..start + s.len()];
        let mut codes = [0u8; 3 * PIECE];
        let planes = s
            .chunks_mut(PIECE)
            .zip(t.chunks_mut(PIECE))
            .zip(r.chunks_mut(PIECE));
        for (p, ((s, t), r)) in points.chunks(PIECE).zip(planes) {
            let xs = p.as_flattened();
            for (c, &x) in codes.iter_mut().zip(xs) {
                *c = floor_code_in_range(x, f) as u8;
            }
            for (k, c) in codes[..xs.len()].chunks_exact(3).enumerate() {
                (s[k], t[k], r[k]) = (c[0], c[1], c[2]);
            }
        }
    }
}

/// Lattice codes as a batch's codes (each modulo 256).
struct LatticeCodes<'a>(&'a [[i32; 3]]);

impl CodeSource for LatticeCodes<'_> {
    #[inline(always)]
    fn fill(&self, start: usize, [s, t, r]: [&mut [u8]; 3]) {
        let codes = &self.0[start..start + s.len()];
        for (((c, s), t), r) in codes.iter().zip(s).zip(t.iter_mut()).zip(r.iter_mut()) {
            (*s, *t, *r) = (c[0] as u8, c[1] as u8, c[2] as u8);
        }
    }
}

/// Options of a point module ([`Noise::wgsl_with`](crate::Noise::wgsl_with)).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct WgslOptions {
    /// Prefixed to every name the module defines (`noise_code` becomes
    /// `{prefix}noise_code`), so two modules can share one shader.
    pub prefix: String,
    /// Where set, the module begins `#define_import_path {path}`, for Bevy's composer
    /// (naga_oil) to `#import` it.
    pub import_path: Option<String>,
}

/// How the module spells the plan: codes as vars, uniforms as literals, the tables it
/// reads as one constant array of words.
struct ModuleSpelling<'a> {
    sampler: &'a Sampler,
    /// The lookup tables read, in slot order, and each table's slot.
    lookups: Vec<u32>,
    /// The two-byte tables read, likewise.
    tables2: Vec<u32>,
}

impl<'a> ModuleSpelling<'a> {
    fn new(sampler: &'a Sampler) -> Self {
        let mut lookups = Vec::new();
        let mut tables2 = Vec::new();
        for (k, inst) in sampler.plan.insts().iter().enumerate() {
            match *inst {
                Inst::Lookup { table, .. }
                    if sampler.live[k]
                        && sampler.forms[table as usize] == Form::Table
                        && !lookups.contains(&table) =>
                {
                    lookups.push(table);
                }
                Inst::Table2 { table, .. } if sampler.live[k] && !tables2.contains(&table) => {
                    tables2.push(table);
                }
                _ => {}
            }
        }
        ModuleSpelling {
            sampler,
            lookups,
            tables2,
        }
    }

    /// The tables read, one array of words each, four bytes a word (the first
    /// lowest), and the function that picks a byte of a word.
    fn tables(&self) -> String {
        let mut s = String::new();
        let tables = self
            .lookups
            .iter()
            .map(|&t| ("lut", &self.sampler.data.lookups[t as usize][..]));
        let tables2 = self
            .tables2
            .iter()
            .map(|&t| ("lut2_", &self.sampler.plan.table2(t)[..]));
        let mut slot = [0usize; 2];
        for (name, bytes) in tables.chain(tables2) {
            let k = &mut slot[usize::from(name != "lut")];
            let words: Vec<String> = bytes
                .chunks_exact(4)
                .map(|w| format!("0x{:08x}u", u32::from_le_bytes([w[0], w[1], w[2], w[3]])))
                .collect();
            let _ = writeln!(
                s,
                "{TABLE_DECL} {name}{k}: array<u32, {n}> = array<u32, {n}>(",
                n = words.len()
            );
            for line in words.chunks(8) {
                let _ = writeln!(s, "    {},", line.join(", "));
            }
            s.push_str(");\n\n");
            *k += 1;
        }
        if !s.is_empty() {
            s.push_str(crate::wgsl::region(crate::wgsl::POINT, "TABLES"));
        }
        s
    }
}

const TABLE_DECL: &str = "var<private>";

impl Spelling for ModuleSpelling<'_> {
    fn operand(&self, r: Ref) -> String {
        match r {
            Ref::Var(v) => format!("v{v}"),
            Ref::Uniform(k) => format!("{}u", self.sampler.data.uniforms[k as usize]),
            Ref::Inst(k) => format!("x{k}"),
        }
    }

    fn lookup(&mut self, table: u32, x: Ref, _: &mut String) -> String {
        let slot = self.lookups.iter().position(|&t| t == table).unwrap_or(0);
        let x = self.operand(x);
        format!("word_byte(lut{slot}[{x} >> 2u], {x})")
    }

    fn modulate(&self, _: u32, x: &str, c: u8) -> String {
        format!("mul255({x}, {c}u)")
    }

    fn table2(&self, table: u32, s: &str, d: &str) -> String {
        let slot = self.tables2.iter().position(|&t| t == table).unwrap_or(0);
        format!("word_byte(lut2_{slot}[({s} << 6u) | ({d} >> 2u)], {d})")
    }
}

/// `source` with `prefix` before every name it defines (`fn`, `const`, `struct`,
/// `alias` and `var<private>`).
fn prefixed(source: &str, prefix: &str) -> String {
    let words = |s: &str| -> Vec<(usize, usize)> {
        let b = s.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_alphabetic() || b[i] == b'_' {
                let start = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                out.push((start, i));
            } else {
                i += 1;
            }
        }
        out
    };
    let spans = words(source);
    let defined: std::collections::HashSet<&str> = spans
        .windows(2)
        .filter(|w| {
            // `var<private> name` ends its qualifier with `private`.
            matches!(
                &source[w[0].0..w[0].1],
                "fn" | "const" | "struct" | "alias" | "private"
            )
        })
        .map(|w| &source[w[1].0..w[1].1])
        .collect();
    let mut out = String::with_capacity(source.len() + 64 * defined.len());
    let mut at = 0;
    for (start, end) in spans {
        // Not a directive's words (`#define_import_path`).
        if defined.contains(&source[start..end]) && !source[..start].ends_with('#') {
            out.push_str(&source[at..start]);
            out.push_str(prefix);
            out.push_str(&source[start..end]);
            at = end;
        }
    }
    out.push_str(&source[at..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `floor_code_in_range` is `floor_code` on every exponent below each split's
    /// limit, both signs, the mantissas at its edges and random ones, and the values
    /// next to the limit.
    #[test]
    fn floor_code_in_range_is_floor_code_below_the_limit() {
        let mut state = 0x1357_9bdfu32;
        let mut mantissas = vec![0u32, 1, 2, 3, 0x7f_ffff, 0x7f_fffe, 0x40_0000, 0x3f_ffff];
        for _ in 0..400 {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            mantissas.push(state & 0x7f_ffff);
        }
        for f in 0..=8u32 {
            let limit = POINT_CODE_LIMIT / (1u32 << f) as f32;
            let top = limit.to_bits() >> 23;
            for e in 0..top {
                for &m in &mantissas {
                    for sign in [0, 1u32 << 31] {
                        let x = f32::from_bits(sign | e << 23 | m);
                        assert_eq!(floor_code_in_range(x, f), floor_code(x, f), "{x:e} at {f}");
                    }
                }
            }
            for x in [limit.next_down(), -limit.next_down()] {
                assert_eq!(floor_code_in_range(x, f), floor_code(x, f), "{x:e} at {f}");
            }
        }
    }
}
