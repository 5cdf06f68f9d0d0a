//! WGSL text shared by the GPU machines and the point module
//! ([`Noise::wgsl`](crate::Noise::wgsl)): template regions, the register combiners'
//! straight-line code, and the fused instructions of a [`Plan`]. Text only, so it
//! builds without the `gpu` feature.

use crate::pass::fuse::{Form, Inst, Plan, Ref};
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

/// [`combiner_body`] of a packed setup (section 6.1, `Combiner::packed`): the spares
/// are u32 scalars, every input a scalar read and mapped, and `rgb` the packed bytes.
fn packed_body(
    combiner: &crate::pass::combiner::Combiner,
    constant: &dyn Fn(Option<usize>, usize) -> String,
) -> String {
    use crate::pass::combiner::{Input, Mapping, Part, Reg};
    let input = |i: Input| {
        let bytes = match i.reg {
            Reg::Zero => None,
            Reg::Constant0 => Some("k0"),
            Reg::Constant1 => Some("k1"),
            Reg::Texture0 => Some("r3"),
            Reg::Texture1 => Some("r4"),
            Reg::Spare0 => return map(i.mapping, "r5".to_owned()),
            Reg::Spare1 => return map(i.mapping, "r6".to_owned()),
        };
        let l = match (bytes, i.part) {
            (None, _) => "0u".to_owned(),
            (Some(r), Part::Rgb) => format!("pack({r})"),
            (Some(r), Part::Alpha) => format!("(u32({r}.w) << 8u)"),
            (Some(r), Part::Blue) => format!("(u32({r}.z) << 8u)"),
        };
        map(i.mapping, l)
    };
    fn map(mapping: Mapping, l: String) -> String {
        crate::pass::combiner::packed_map_wgsl(&l, mapping)
    }
    let mut body = String::new();
    let _ = writeln!(body, "    var r5 = 0u;");
    let _ = writeln!(body, "    var r6 = 0u;");
    for (s, stage) in combiner.stages.iter().enumerate() {
        let p = &stage.rgb;
        let _ = writeln!(body, "    {{");
        let _ = writeln!(body, "        let k0 = {};", constant(Some(s), 0));
        let _ = writeln!(body, "        let k1 = {};", constant(Some(s), 1));
        let _ = writeln!(
            body,
            "        let ab = packed_product({}, {});",
            input(p.a),
            input(p.b)
        );
        let _ = writeln!(
            body,
            "        let cd = packed_product({}, {});",
            input(p.c),
            input(p.d)
        );
        let _ = writeln!(body, "        let s3 = min(ab + cd, 16777215u);");
        for (out, v) in p.outputs().iter().zip(["ab", "cd", "s3"]) {
            let r = match out {
                Some(Reg::Spare0) => "r5",
                Some(Reg::Spare1) => "r6",
                _ => continue,
            };
            let scaled = crate::pass::combiner::packed_scale_wgsl(v, p.scale);
            let _ = writeln!(body, "        {r} = {scaled};");
        }
        let _ = writeln!(body, "    }}");
    }
    let f = &combiner.final_combiner;
    let _ = writeln!(body, "    let k0 = {};", constant(None, 0));
    let _ = writeln!(body, "    let k1 = {};", constant(None, 1));
    let _ = writeln!(body, "    let fa = {};", input(f.a));
    let _ = writeln!(
        body,
        "    let l = min(packed_product(fa, {}) + packed_product({}, {}) + {}, 16777215u);",
        input(f.b),
        crate::pass::combiner::packed_map_wgsl("fa", Mapping::UnsignedInvert),
        input(f.c),
        input(f.d)
    );
    let _ = writeln!(
        body,
        "    let rgb = vec4<i32>(i32(l >> 16u), i32((l >> 8u) & 255u), i32(l & 255u), 0);"
    );
    let _ = writeln!(
        body,
        "    let alpha = i32(min({} >> 8u, 255u));",
        input(f.g)
    );
    body
}

/// Straight-line WGSL for `combiner`'s general stages and final combiner, over the
/// registers `r3` (texture 0) and `r4` (texture 1) as `vec4<i32>` bytes, ending with
/// `rgb` and `alpha`; `constant(stage, k)` spells constant `k` of a stage (`None`:
/// the final combiner's).
pub fn combiner_body(
    combiner: &crate::pass::combiner::Combiner,
    constant: &dyn Fn(Option<usize>, usize) -> String,
) -> String {
    use crate::pass::combiner::{Input, Part, Portion, Reg, Third};
    let reg = |r: Reg| match r {
        Reg::Zero => "vec4<i32>(0)",
        Reg::Constant0 => "k0",
        Reg::Constant1 => "k1",
        Reg::Texture0 => "r3",
        Reg::Texture1 => "r4",
        Reg::Spare0 => "r5",
        Reg::Spare1 => "r6",
    };
    let input = |i: Input, clamp: bool| {
        let r = if clamp {
            format!("clamp({}, vec4<i32>(0), vec4<i32>(255))", reg(i.reg))
        } else {
            reg(i.reg).to_string()
        };
        let part = match i.part {
            Part::Rgb => r,
            Part::Alpha => format!("vec4<i32>(({r}).w)"),
            Part::Blue => format!("vec4<i32>(({r}).z)"),
        };
        crate::pass::combiner::map_input_wgsl(&part, i.mapping)
    };
    if combiner.packed {
        return packed_body(combiner, constant);
    }
    let mut body = String::new();
    let _ = writeln!(body, "    var r5 = vec4<i32>(0, 0, 0, r3.w);");
    let _ = writeln!(body, "    var r6 = vec4<i32>(0);");
    for (s, stage) in combiner.stages.iter().enumerate() {
        let _ = writeln!(body, "    {{");
        let _ = writeln!(body, "        let k0 = {};", constant(Some(s), 0));
        let _ = writeln!(body, "        let k1 = {};", constant(Some(s), 1));
        let _ = writeln!(body, "        let test = r5.w >= 128;");
        let mut writes = String::new();
        for (name, portion) in [("c", &stage.rgb), ("a", &stage.alpha)] {
            let p: &Portion = portion;
            let outs = [p.ab, p.cd, p.third];
            if outs.iter().all(Option::is_none) {
                continue;
            }
            for (v, x, y, dot) in [("ab", p.a, p.b, p.dot_ab), ("cd", p.c, p.d, p.dot_cd)] {
                let prod = crate::pass::combiner::product_wgsl(&input(x, false), &input(y, false));
                let _ = if dot {
                    writeln!(
                        body,
                        "        let {name}{v}p = {prod};\n        let {name}{v} = vec4<i32>({name}{v}p.x + {name}{v}p.y + {name}{v}p.z);"
                    )
                } else {
                    writeln!(body, "        let {name}{v} = {prod};")
                };
            }
            let third = match p.kind {
                Third::Sum => format!("{name}ab + {name}cd"),
                Third::Mux => format!("select({name}ab, {name}cd, test)"),
            };
            let _ = writeln!(body, "        let {name}3 = {third};");
            for (out, v) in outs.iter().zip(["ab", "cd", "3"]) {
                if let Some(r) = out {
                    let r = reg(*r);
                    let value = crate::pass::combiner::output_wgsl(
                        &format!("{name}{v}"),
                        p.bias_half,
                        p.scale,
                    );
                    let _ = if name == "c" {
                        writeln!(writes, "        {r} = vec4<i32>(({value}).xyz, {r}.w);")
                    } else {
                        writeln!(writes, "        {r}.w = ({value}).w;")
                    };
                }
            }
        }
        body.push_str(&writes);
        let _ = writeln!(body, "    }}");
    }
    let f = &combiner.final_combiner;
    let _ = writeln!(body, "    let k0 = {};", constant(None, 0));
    let _ = writeln!(body, "    let k1 = {};", constant(None, 1));
    let _ = writeln!(body, "    let fa = {};", input(f.a, true));
    // The final combiner: A B + (1 - A) C + D, clamped to a byte (`Combiner::eval`).
    let _ = writeln!(
        body,
        "    let rgb = clamp({} + {} + {}, vec4<i32>(0), vec4<i32>(255));",
        crate::pass::combiner::product_wgsl("fa", &input(f.b, true)),
        crate::pass::combiner::product_wgsl("vec4<i32>(255) - fa", &input(f.c, true)),
        input(f.d, true)
    );
    let _ = writeln!(
        body,
        "    let alpha = clamp(({}).w, 0, 255);",
        input(f.g, true)
    );
    body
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
    plan: &Plan,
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
                crate::fb::blend_bytes_wgsl(op, &spell.operand(s), &spell.operand(d))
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
pub(crate) fn combiner_fns(plan: &Plan, combiners: &[u16]) -> String {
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
