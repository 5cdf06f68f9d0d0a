//! WGSL text shared by the GPU machines and the point module
//! ([`Noise::wgsl`](crate::Noise::wgsl)): template regions, the register combiners'
//! straight-line code, and the fused instructions of a [`FusedProgram`]. Text only, so it
//! builds without the `gpu` feature.

use crate::pass::combiner::walk::{self, Side};
use crate::pass::combiner::{self, Input, Mapping, Part, Reg, Scale};
use crate::pass::fuse::{Form, FusedProgram, Inst, Ref};
use std::fmt::Write;

/// `shaders/combiner.wgsl`: a draw through the register combiners, interpreting
/// their parameters in integer arithmetic; its `MATH` region is the combiners' byte
/// arithmetic every generated combiner calls.
pub const COMBINER: &str = include_str!("../shaders/combiner.wgsl");

/// `shaders/point.wgsl`: the point module's table reads and point functions
/// ([`Sampler::wgsl`](crate::point::Sampler::wgsl)).
pub const POINT: &str = include_str!("../shaders/point.wgsl");

/// `template` with the text between its `// {marker}` and `// END {marker}` lines
/// (each on a line of its own, indented) replaced by `text`.
#[cfg(feature = "gpu")]
pub fn replace_region(template: &str, marker: &str, text: &str) -> String {
    let open = format!("// {marker}\n");
    let close = format!("// END {marker}");
    let start = template
        .find(&open)
        .map(|i| i + open.len())
        .unwrap_or_else(|| panic!("the template marks {marker}"));
    let end = template[start..]
        .find(&close)
        .map(|i| start + i)
        .unwrap_or_else(|| panic!("the template marks the end of {marker}"));
    // Keep the closing marker's indentation.
    let indent = template[..end].len() - template[..end].trim_end_matches(' ').len();
    format!(
        "{}{}\n{}{}",
        &template[..start],
        text,
        " ".repeat(indent),
        &template[end..]
    )
}

/// The text between `// {marker}` and `// END {marker}` of `template`.
pub fn region<'a>(template: &'a str, marker: &str) -> &'a str {
    let open = format!("// {marker}\n");
    let start = template
        .find(&open)
        .map(|i| i + open.len())
        .unwrap_or_else(|| panic!("the template marks {marker}"));
    let end = template[start..]
        .find(&format!("// END {marker}"))
        .map(|i| start + i)
        .unwrap_or_else(|| panic!("the template marks the end of {marker}"));
    &template[start..end]
}

/// WGSL lines of one combiner setup: each step of the walk bound to a `let`, so every
/// value is named once (`Domain::Value` is its name or a literal).
struct Lines<'a> {
    /// The lines so far.
    body: String,
    /// Values named so far.
    count: usize,
    /// How a constant is spelled.
    constant: &'a dyn Fn(Option<usize>, usize) -> String,
}

impl Lines<'_> {
    /// `expr` bound to a new name.
    fn bind(&mut self, expr: String) -> String {
        let name = format!("v{}", self.count);
        self.count += 1;
        let _ = writeln!(self.body, "    let {name} = {expr};");
        name
    }
}

/// The combiners' 9-bit signed arithmetic in WGSL: every register a `vec4<i32>`, the
/// forms of `rules::combiner` beside their statements.
struct Plain<'a>(Lines<'a>);

impl walk::Domain for Plain<'_> {
    type Value = String;
    type Test = String;
    type Out = String;
    fn texture(&mut self, unit: usize) -> String {
        ["r3", "r4"][unit].to_owned()
    }
    fn zero(&mut self) -> String {
        "vec4<i32>(0)".to_owned()
    }
    fn constant(&mut self, stage: Option<usize>, k: usize, _: [u8; 4]) -> String {
        let spelled = (self.0.constant)(stage, k);
        self.0.bind(spelled)
    }
    fn spares(&mut self, t0: &String) -> [String; 2] {
        [
            self.0.bind(format!("vec4<i32>(0, 0, 0, ({t0}).w)")),
            self.zero(),
        ]
    }
    fn read(&mut self, v: &String, input: Input, last: bool) -> String {
        let r = if last {
            format!("clamp({v}, vec4<i32>(0), vec4<i32>(255))")
        } else {
            v.clone()
        };
        let part = match input.part {
            Part::Rgb => r,
            Part::Alpha => format!("vec4<i32>(({r}).w)"),
            Part::Blue => format!("vec4<i32>(({r}).z)"),
        };
        self.0.bind(combiner::map_input_wgsl(&part, input.mapping))
    }
    fn product(&mut self, a: &String, b: &String, dot: bool, _: Side) -> String {
        let p = self.0.bind(combiner::product_wgsl(a, b));
        if dot {
            self.0.bind(format!("vec4<i32>({p}.x + {p}.y + {p}.z)"))
        } else {
            p
        }
    }
    fn sum(&mut self, a: &String, b: &String, _: Side) -> String {
        self.0.bind(format!("{a} + {b}"))
    }
    fn test(&mut self, spare0: &String) -> String {
        self.0.bind(format!("({spare0}).w >= 128"))
    }
    fn mux(&mut self, test: &String, ab: &String, cd: &String, _: Side) -> String {
        self.0.bind(format!("select({ab}, {cd}, {test})"))
    }
    fn output(&mut self, v: &String, bias_half: bool, scale: Scale, _: Side) -> String {
        self.0.bind(combiner::output_wgsl(v, bias_half, scale))
    }
    fn write(&mut self, _: Reg, old: &String, v: &String, side: Side) -> String {
        self.0.bind(match side {
            Side::Rgb => format!("vec4<i32>(({v}).xyz, ({old}).w)"),
            Side::Alpha => format!("vec4<i32>(({old}).xyz, ({v}).w)"),
        })
    }
    fn invert(&mut self, a: &String) -> String {
        self.0.bind(format!("vec4<i32>(255) - {a}"))
    }
    fn finish(&mut self, rgb: String, alpha: String) -> String {
        let lines = &mut self.0;
        let _ = writeln!(
            lines.body,
            "    let rgb = clamp({rgb}, vec4<i32>(0), vec4<i32>(255));\n    let alpha = clamp(({alpha}).w, 0, 255);"
        );
        std::mem::take(&mut lines.body)
    }
}

/// Section 6.1's packed 16.8 luminance in WGSL (`Combiner::packed`): a register as its
/// `u32` reads by part ([`walk::Parts`]), a spare one scalar.
struct Packed<'a>(Lines<'a>);

impl Packed<'_> {
    /// The packed reads of the bytes `r` (a `vec4<i32>`).
    fn parts(r: &str) -> walk::Parts<String> {
        [
            format!("pack({r})"),
            format!("(u32(({r}).w) << 8u)"),
            format!("(u32(({r}).z) << 8u)"),
        ]
    }

    /// `v` on every part.
    fn scalar(v: String) -> walk::Parts<String> {
        [v.clone(), v.clone(), v]
    }
}

impl walk::Domain for Packed<'_> {
    type Value = walk::Parts<String>;
    type Test = ();
    type Out = String;
    fn texture(&mut self, unit: usize) -> walk::Parts<String> {
        Self::parts(["r3", "r4"][unit])
    }
    fn zero(&mut self) -> walk::Parts<String> {
        Self::scalar("0u".to_owned())
    }
    fn constant(&mut self, stage: Option<usize>, k: usize, _: [u8; 4]) -> walk::Parts<String> {
        let spelled = (self.0.constant)(stage, k);
        Self::parts(&self.0.bind(spelled))
    }
    fn spares(&mut self, _: &walk::Parts<String>) -> [walk::Parts<String>; 2] {
        [self.zero(), self.zero()]
    }
    fn read(&mut self, v: &walk::Parts<String>, input: Input, _: bool) -> walk::Parts<String> {
        let l = &v[walk::part_index(input)];
        Self::scalar(self.0.bind(combiner::packed_map_wgsl(l, input.mapping)))
    }
    fn product(&mut self, a: &Self::Value, b: &Self::Value, _: bool, _: Side) -> Self::Value {
        Self::scalar(self.0.bind(format!("packed_product({}, {})", a[0], b[0])))
    }
    fn sum(&mut self, a: &Self::Value, b: &Self::Value, _: Side) -> Self::Value {
        let max = combiner::PACKED_MAX;
        Self::scalar(self.0.bind(format!("min({} + {}, {max}u)", a[0], b[0])))
    }
    fn test(&mut self, _: &Self::Value) {}
    fn mux(&mut self, _: &(), ab: &Self::Value, cd: &Self::Value, side: Side) -> Self::Value {
        self.sum(ab, cd, side)
    }
    fn output(&mut self, v: &Self::Value, _: bool, scale: Scale, _: Side) -> Self::Value {
        Self::scalar(self.0.bind(combiner::packed_scale_wgsl(&v[0], scale)))
    }
    fn write(&mut self, reg: Reg, old: &Self::Value, v: &Self::Value, side: Side) -> Self::Value {
        if walk::packed_lands(reg, side) {
            v.clone()
        } else {
            old.clone()
        }
    }
    fn invert(&mut self, a: &Self::Value) -> Self::Value {
        let inverse = combiner::packed_map_wgsl(&a[0], Mapping::UnsignedInvert);
        Self::scalar(self.0.bind(inverse))
    }
    fn finish(&mut self, rgb: Self::Value, alpha: Self::Value) -> String {
        let (l, g) = (&rgb[0], &alpha[0]);
        let lines = &mut self.0;
        let _ = writeln!(
            lines.body,
            "    let rgb = vec4<i32>(i32({l} >> 16u), i32(({l} >> 8u) & 255u), i32({l} & 255u), 0);\n    let alpha = i32(min({g} >> 8u, 255u));"
        );
        std::mem::take(&mut lines.body)
    }
}

/// Straight-line WGSL for `combiner`'s general stages and final combiner, over the
/// registers `r3` (texture 0) and `r4` (texture 1) as `vec4<i32>` bytes, ending with
/// `rgb` and `alpha`; `constant(stage, k)` spells constant `k` of a stage (`None`:
/// the final combiner's). The one walk over the setup (`pass::combiner::walk`) in
/// the plain or the packed arithmetic.
pub fn combiner_body(
    combiner: &crate::pass::combiner::Combiner,
    constant: &dyn Fn(Option<usize>, usize) -> String,
) -> String {
    let lines = Lines {
        body: String::new(),
        count: 0,
        constant,
    };
    if combiner.packed {
        walk::walk(combiner, &mut Packed(lines))
    } else {
        walk::walk(combiner, &mut Plain(lines))
    }
}

/// How a generator spells what the fused instructions read: its operands and tables
/// ([`emit_insts`]).
pub(crate) trait Spelling {
    /// An operand: an input channel, a uniform or an earlier instruction's result.
    fn operand(&self, r: Ref) -> String;
    /// Lookup `table` of [`Form::Table`] at `x`; may first write lines to `body`
    /// (a word read that later lookups share).
    fn lookup(&mut self, table: u32, x: Ref, body: &mut String) -> String;
    /// Lookup `table` of [`Form::Modulate`] of constant `c` at the byte `x`.
    fn modulate(&self, table: u32, x: &str, c: u8) -> String;
    /// Two-byte table `table` at `(s, d)`.
    fn table2(&self, table: u32, s: &str, d: &str) -> String;
}

/// The live instructions of `plan` (`live`, one per instruction) as WGSL lines,
/// `let x{k} = ...;`, each lookup in its run's `forms`, combiner channels with the same
/// inputs sharing one evaluation; returns the combiners they call ([`combiner_fns`]).
pub(crate) fn emit_insts(
    plan: &FusedProgram,
    (forms, live): (&[Form], &[bool]),
    spell: &mut dyn Spelling,
    body: &mut String,
) -> Vec<u16> {
    let mut combiners: Vec<u16> = Vec::new();
    let mut evaluated: Vec<(u16, [Ref; 8])> = Vec::new();
    for (k, inst) in plan.insts().iter().enumerate() {
        if !live[k] {
            continue;
        }
        let value = match *inst {
            Inst::Lookup { table, x } => match forms.get(table as usize).copied() {
                Some(Form::Identity) => spell.operand(x),
                Some(Form::Const(c)) => format!("{c}u"),
                Some(Form::Modulate(c)) => spell.modulate(table, &spell.operand(x), c),
                Some(Form::Table) | None => spell.lookup(table, x, body),
            },
            Inst::Blend { op, s, d } => {
                crate::rules::blend_bytes_wgsl(op, &spell.operand(s), &spell.operand(d))
            }
            Inst::Table2 { table, s, d } => {
                spell.table2(table, &spell.operand(s), &spell.operand(d))
            }
            Inst::Combine {
                combiner,
                channel,
                inputs,
            } => {
                if !combiners.contains(&combiner) {
                    combiners.push(combiner);
                }
                let e = match evaluated.iter().position(|e| *e == (combiner, inputs)) {
                    Some(e) => e,
                    None => {
                        let args = |half: &[Ref]| {
                            half.iter()
                                .map(|&r| format!("i32({})", spell.operand(r)))
                                .collect::<Vec<_>>()
                                .join(", ")
                        };
                        let _ = writeln!(
                            body,
                            "    let e{} = comb{combiner}(vec4<i32>({}), vec4<i32>({}));",
                            evaluated.len(),
                            args(&inputs[..4]),
                            args(&inputs[4..])
                        );
                        evaluated.push((combiner, inputs));
                        evaluated.len() - 1
                    }
                };
                format!("u32(e{e}.{})", ["x", "y", "z", "w"][usize::from(channel)])
            }
        };
        let _ = writeln!(body, "    let x{k} = {value};");
    }
    combiners
}

/// The functions `comb{c}` of `combiners` (setups of `plan`, constants as literals),
/// after the combiners' byte arithmetic; empty for none.
pub(crate) fn combiner_fns(plan: &FusedProgram, combiners: &[u16]) -> String {
    let mut decl = String::new();
    if combiners.is_empty() {
        return decl;
    }
    decl.push_str(region(COMBINER, "MATH"));
    for &c in combiners {
        let setup = plan.combiner(c);
        let literal = |k: [u8; 4]| format!("vec4<i32>({}, {}, {}, {})", k[0], k[1], k[2], k[3]);
        let stages = combiner_body(setup, &|stage, k| match stage {
            Some(s) => literal(setup.stages[s].constants.unwrap_or(setup.constants)[k]),
            None => literal(setup.constants[k]),
        });
        let _ = writeln!(
            decl,
            "fn comb{c}(t0: vec4<i32>, t1: vec4<i32>) -> vec4<i32> {{\n    var r3 = t0;\n    var r4 = t1;\n{stages}    return vec4<i32>(rgb.xyz, alpha);\n}}"
        );
    }
    decl
}
