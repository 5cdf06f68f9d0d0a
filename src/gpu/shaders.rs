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

/// Every op shader as `(file name, fragment source)`, for validation and caching.
pub const OPS: &[(&str, &str)] = &[
    ("transfer.wgsl", TRANSFER),
    ("lookup.wgsl", LOOKUP),
    ("probe.wgsl", PROBE),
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
            targets: &[Some(target)],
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
