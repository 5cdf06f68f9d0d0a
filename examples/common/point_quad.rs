//! An application's own pipeline around a point module (`Noise::wgsl`): a quad whose
//! fragment shader calls `noise(p)` at `p = ((x + 1/2) / 16, (y + 1/2) / 16, r)`, into
//! an Rgba8Unorm target. The `shader` example draws it once; the benches time it.

use mpnoise::gpu::Context;

/// The application's shader: a full-screen triangle, and a fragment stage that calls
/// the module's `noise`.
const SHADER: &str = "
struct View {
    r: f32,
}
@group(0) @binding(0) var<uniform> view: View;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    // A product by a power of two is exact: the same point on every adapter.
    let n = noise(vec3<f32>(pos.xy * 0.0625, view.r));
    return vec4<f32>(n, n, n, 1.0);
}
";

/// The quad's pipeline, bindings and target, made once.
pub struct PointQuad {
    ctx: Context,
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    target: wgpu::Texture,
    view: wgpu::TextureView,
    _uniform: wgpu::Buffer,
}

impl PointQuad {
    /// The pipeline of `module` and this file's shader over a `size`² target at `r`.
    pub fn new(ctx: &Context, module: &str, size: u32, r: f32) -> mpnoise::Result<Self> {
        use wgpu::util::DeviceExt;
        let device = ctx.device();
        let source = format!("{module}\n{SHADER}");
        let target = ctx.create_texture_as(
            "point quad target",
            size,
            size,
            wgpu::TextureFormat::Rgba8Unorm,
        )?;
        let (pipeline, bind, uniform) = ctx.scoped("making the point quad", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("point quad module"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            let pipeline = mpnoise::gpu::shaders::fullscreen_pipeline(
                device,
                "point quad pipeline",
                None,
                &module,
                "fs_main",
                wgpu::TextureFormat::Rgba8Unorm.into(),
            );
            // A uniform is 16 bytes at least on every backend.
            let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("point quad view"),
                contents: bytemuck::cast_slice(&[r, 0.0, 0.0, 0.0]),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("point quad bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                }],
            });
            (pipeline, bind, uniform)
        })?;
        let view = target.create_view(&Default::default());
        Ok(PointQuad {
            ctx: ctx.clone(),
            pipeline,
            bind,
            target,
            view,
            _uniform: uniform,
        })
    }

    /// Draws the quad and waits for it.
    pub fn frame(&self) -> mpnoise::Result<()> {
        let device = self.ctx.device();
        self.ctx.scoped("drawing the point quad", || {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("point quad encoder"),
            });
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("point quad pass"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &self.view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.bind, &[]);
                pass.draw(0..3, 0..1);
            }
            self.ctx.queue().submit([encoder.finish()]);
        })?;
        self.ctx.wait()
    }

    /// The target's red channel, rows top to bottom.
    pub fn grey(&self) -> mpnoise::Result<Vec<u8>> {
        let rgba = self.ctx.read_texture(&self.target)?;
        Ok(rgba.chunks_exact(4).map(|t| t[0]).collect())
    }
}
