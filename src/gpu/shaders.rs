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

/// `shaders/probe.wgsl`: the probes of [`Context::probe`](crate::gpu::Context::probe), which
/// pass a texel read's `f32` out bit for bit and store chosen `f32` values.
pub const PROBE: &str = include_str!("../../shaders/probe.wgsl");

/// `shaders/combiner.wgsl`: a draw through the register combiners, interpreting
/// [`CombinerParams`] in integer arithmetic.
pub use crate::wgsl::COMBINER;
pub(crate) use crate::wgsl::{combiner_body, replace_region};

/// `shaders/xor.wgsl`: the template of a plain draw that blends in the shader from
/// both textures (the framebuffer read as a texture), its `// BLEND` region filled in
/// by the crate from the rule's statement.
pub const XOR: &str = include_str!("../../shaders/xor.wgsl");

/// The fragment source of a plain draw with the exclusive-or blend
/// ([`Blend::Xor`](crate::pass::Blend::Xor)): [`XOR`] with the blend of the rule's
/// one statement, [`blend_bytes_wgsl`](crate::rules::blend_bytes_wgsl).
pub(crate) fn xor_source() -> String {
    let blend = crate::rules::blend_bytes_wgsl(crate::pass::Blend::Xor, "s", "d");
    replace_region(XOR, "BLEND", &format!("    let v = {blend};"))
}

/// `shaders/fused.wgsl`: the template of a whole program per texel (see
/// [`FusedGpu`](crate::gpu::FusedGpu)).
pub const FUSED: &str = include_str!("../../shaders/fused.wgsl");

/// `shaders/fused32.wgsl`: Fused32, the algorithm in f32 (see
/// [`Fused32Gpu`](crate::gpu::Fused32Gpu)).
pub const FUSED32: &str = include_str!("../../shaders/fused32.wgsl");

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
    ("fused32.wgsl", FUSED32),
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
                [0, 1, 2, 3].map(|c| crate::rules::Rules::EXACT.read(map.table(c)[i]))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The exclusive-or draw's module is the template with the rule's own blend in
    /// place of the template's replace, and it validates.
    #[test]
    fn the_xor_draw_blends_by_the_rules_statement_and_validates() {
        let source = module_source(&xor_source());
        let blend = crate::rules::blend_bytes_wgsl(crate::pass::Blend::Xor, "s", "d");
        assert!(source.contains(&format!("let v = {blend};")), "{source}");
        assert!(!source.contains("let v = s;"), "{source}");
        let module = naga::front::wgsl::parse_str(&source).expect("the module parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .expect("the module validates");
    }
}
