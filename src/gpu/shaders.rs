//! The WGSL sources in `shaders/`, one file per operation kind, each prefixed with
//! `common.wgsl` (the full-screen vertex stage and the bindings every op shares), and
//! [`DrawParams`], the uniforms they read.

use crate::pass::Transfer;
use bytemuck::{Pod, Zeroable};

/// `shaders/common.wgsl`: the vertex stage, source texture and draw parameters every
/// op shares.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// `shaders/transfer.wgsl`: a draw through a PixelTransfer (scale and bias).
pub const TRANSFER: &str = include_str!("../../shaders/transfer.wgsl");

/// `shaders/lookup.wgsl`: a draw through a PixelTransfer and a PixelMap.
pub const LOOKUP: &str = include_str!("../../shaders/lookup.wgsl");

/// `shaders/probe.wgsl`: the probes of [`Rules::probe`](crate::fb::Rules::probe), which
/// pass a texel read's `f32` out bit for bit and store chosen `f32` values.
pub const PROBE: &str = include_str!("../../shaders/probe.wgsl");

/// `shaders/combiner.wgsl`: a draw through the register combiners, interpreting
/// [`CombinerParams`] in integer arithmetic.
pub const COMBINER: &str = include_str!("../../shaders/combiner.wgsl");

/// `shaders/xor.wgsl`: a plain draw with the exclusive-or blend
/// ([`Blend::Xor`](crate::pass::Blend::Xor)), which reads the framebuffer.
pub const XOR: &str = include_str!("../../shaders/xor.wgsl");

/// `shaders/fused.wgsl`: the template of a whole program per texel (see
/// [`FusedGpu`](crate::gpu::FusedGpu)).
pub const FUSED: &str = include_str!("../../shaders/fused.wgsl");

/// `shaders/float32.wgsl`: Fused32, the algorithm in f32 (see
/// [`Float32Gpu`](crate::gpu::Float32Gpu)).
pub const FLOAT32: &str = include_str!("../../shaders/float32.wgsl");

/// `shaders/scene.wgsl`: the atlas rasterization and the textured mesh of Figure 13
/// (see [`scene`](crate::scene)).
pub const SCENE: &str = include_str!("../../shaders/scene.wgsl");

/// One layer of a 3D texture drawn into a 2D target, to read a volume back.
pub const VOLUME: &str = include_str!("../../shaders/volume.wgsl");

/// Every op shader as `(file name, fragment source)`, for validation and caching.
pub const OPS: &[(&str, &str)] = &[
    ("transfer.wgsl", TRANSFER),
    ("lookup.wgsl", LOOKUP),
    ("combiner.wgsl", COMBINER),
    ("xor.wgsl", XOR),
    ("fused.wgsl", FUSED),
    ("float32.wgsl", FLOAT32),
    ("probe.wgsl", PROBE),
    ("scene.wgsl", SCENE),
    ("volume.wgsl", VOLUME),
];

/// The complete module source of an op: the common part, then the op's own.
pub fn module_source(op: &str) -> String {
    format!("{COMMON}\n{op}")
}

/// A render pipeline that draws one full-screen triangle (`vs_main` of
/// `common.wgsl`) with fragment entry point `entry` of `module` into one target of
/// `target`'s format, blend and write mask. `layout: None` derives the layout from the
/// shader.
pub fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: Option<&wgpu::PipelineLayout>,
    module: &wgpu::ShaderModule,
    entry: &str,
    target: wgpu::ColorTargetState,
) -> wgpu::RenderPipeline {
    fullscreen_pipeline_targets(device, label, layout, module, entry, &[Some(target)])
}

/// As [`fullscreen_pipeline`], into several targets at once.
pub fn fullscreen_pipeline_targets(
    device: &wgpu::Device,
    label: &str,
    layout: Option<&wgpu::PipelineLayout>,
    module: &wgpu::ShaderModule,
    entry: &str,
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The uniforms of one draw: `DrawParams` in `shaders/common.wgsl`, defined here once.
/// The test `draw_params_match_the_wgsl` compares every field's name, type and offset
/// with naga's layout of the WGSL struct.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct DrawParams {
    /// PixelTransfer scale per channel (`scale: vec4<f32>`).
    pub scale: [f32; 4],
    /// PixelTransfer bias per channel (`bias: vec4<f32>`).
    pub bias: [f32; 4],
}

impl DrawParams {
    /// A draw through `transfer`.
    pub fn new(transfer: Transfer) -> Self {
        Self {
            scale: transfer.scale,
            bias: transfer.bias,
        }
    }

    /// `(name, WGSL type, byte offset)` of every field, for the layout test.
    pub fn fields() -> [(&'static str, &'static str, usize); 2] {
        [
            (
                "scale",
                "vec4<f32>",
                std::mem::offset_of!(DrawParams, scale),
            ),
            ("bias", "vec4<f32>", std::mem::offset_of!(DrawParams, bias)),
        ]
    }
}

/// The uniforms of a draw through a PixelMap: `LookupParams` in `shaders/lookup.wgsl`,
/// the draw's [`DrawParams`] followed by its table: entry `i` of channel `c` as the f32
/// `table[c][i] / 255` (correctly rounded), which every store rule stores as the byte.
/// (One uniform buffer and one texture per pipeline: OpenGL 3.3 drivers such as
/// softpipe were seen to read a second resource of a kind through the first's slot.)
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LookupParams {
    /// The transfer before the lookup (`draw: DrawParams`).
    pub draw: DrawParams,
    /// The table (`entries: array<vec4<f32>, 256>`).
    pub entries: [[f32; 4]; 256],
}

impl LookupParams {
    /// A draw through `draw`'s transfer, then `map`.
    pub fn new(draw: DrawParams, map: &crate::pass::PixelMap) -> Self {
        Self {
            draw,
            entries: std::array::from_fn(|i| {
                [0, 1, 2, 3].map(|c| crate::fb::Rules::EXACT.read(map.table(c)[i]))
            }),
        }
    }

    /// `(name, WGSL type, byte offset)` of every field, for the layout test.
    pub fn fields() -> [(&'static str, &'static str, usize); 2] {
        [
            (
                "draw",
                "DrawParams",
                std::mem::offset_of!(LookupParams, draw),
            ),
            (
                "entries",
                "array<vec4<f32>, 256>",
                std::mem::offset_of!(LookupParams, entries),
            ),
        ]
    }
}

/// The uniforms of a register-combiner draw: `CombinerParams` in
/// `shaders/combiner.wgsl`. The setup itself is compiled into the draw's shader
/// ([`combiner_source`]); only its constants vary between draws that share one.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct CombinerParams {
    /// The final combiner's constant colours (`constants: array<vec4<i32>, 2>`).
    pub constants: [[i32; 4]; 2],
    /// Stage `s`'s constant colours at `2 s` and `2 s + 1`, the unused stages zero
    /// (`stage_constants: array<vec4<i32>, 16>`).
    pub stage_constants: [[i32; 4]; 16],
}

impl CombinerParams {
    /// The constants of `combiner`.
    pub fn new(combiner: &crate::pass::combiner::Combiner) -> Self {
        let constants = |c: [[u8; 4]; 2]| c.map(|v| v.map(i32::from));
        let mut stage_constants = [[0; 4]; 16];
        for (s, stage) in combiner.stages.iter().enumerate() {
            let [k0, k1] = constants(stage.constants.unwrap_or(combiner.constants));
            stage_constants[2 * s] = k0;
            stage_constants[2 * s + 1] = k1;
        }
        Self {
            constants: constants(combiner.constants),
            stage_constants,
        }
    }

    /// `(name, WGSL type, byte offset)` of every field, for the layout test.
    pub fn fields() -> [(&'static str, &'static str, usize); 2] {
        use std::mem::offset_of;
        [
            (
                "constants",
                "array<vec4<i32>, 2>",
                offset_of!(CombinerParams, constants),
            ),
            (
                "stage_constants",
                "array<vec4<i32>, 16>",
                offset_of!(CombinerParams, stage_constants),
            ),
        ]
    }
}

/// The WGSL module of a register-combiner setup: `shaders/combiner.wgsl` with its
/// `// BODY` replaced by straight-line code for `combiner`'s stages and final combiner
/// (constants from [`CombinerParams`]), after `common.wgsl`. Setups that differ only in
/// their constants share a module.
pub fn combiner_source(combiner: &crate::pass::combiner::Combiner, tex1: bool) -> String {
    use std::fmt::Write;
    let mut body = String::new();
    let _ = writeln!(body, "    var r3 = byte(textureLoad(src, p, 0));");
    if tex1 {
        let _ = writeln!(body, "    var r4 = byte(textureLoad(tex1, p, 0));");
    } else {
        let _ = writeln!(body, "    var r4 = vec4<i32>(0);");
    }
    body.push_str(&combiner_body(combiner, &|stage, k| match stage {
        Some(s) => format!("params.stage_constants[{}]", 2 * s + k),
        None => format!("params.constants[{k}]"),
    }));
    let _ = write!(
        body,
        "    return vec4<f32>(vec4<i32>(rgb.xyz, alpha)) / 255.0;"
    );
    module_source(&replace_region(COMBINER, "BODY", &body))
}

/// `template` with the text between its `// {marker}` and `// END {marker}` lines
/// (each on a line of its own, indented) replaced by `text`.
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
    let start = template.find(&open).map_or(0, |i| i + open.len());
    let end = template[start..]
        .find(&format!("// END {marker}"))
        .map_or(template.len(), |i| start + i);
    &template[start..end]
}

/// [`combiner_body`] of a packed setup (section 6.1, `Combiner::packed`): the spares
/// are u32 scalars, every input a scalar read and mapped, and `rgb` the packed bytes.
fn packed_body(
    combiner: &crate::pass::combiner::Combiner,
    constant: &dyn Fn(Option<usize>, usize) -> String,
) -> String {
    use crate::pass::combiner::{Input, Mapping, Part, Reg};
    use std::fmt::Write;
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
    use std::fmt::Write;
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
