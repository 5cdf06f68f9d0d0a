//! The SGI program written by hand as one fragment shader (`shaders/bench/bare_sgi.wgsl`),
//! the calibration point of the fused GPU machine: the benches time both on one slice,
//! render and readback, and a test checks that the hand-written shader gives the
//! program's bytes (so the two do the same work).

use mpnoise::gpu::Context;
use mpnoise::lattice::LatticeTables;

/// The shader's source.
pub const SOURCE: &str = include_str!("../../shaders/bench/bare_sgi.wgsl");

/// The hand-written SGI slice: `side` x `side` texels at an r code, on one context.
pub struct BareSgi {
    ctx: Context,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    target: wgpu::Texture,
    view: wgpu::TextureView,
    _buffers: [wgpu::Buffer; 2],
}

impl BareSgi {
    /// The pipeline, its tables (`tables`' four) and a `width` x `height` target.
    pub fn new(ctx: &Context, tables: &LatticeTables, width: u32, height: u32, r_code: u8) -> Self {
        use wgpu::util::DeviceExt;
        let d = ctx.device();
        let words: Vec<u32> = tables
            .components()
            .into_iter()
            .chain([&tables.nran])
            .flat_map(|t| t.iter().map(|&b| u32::from(b)))
            .collect();
        let table_buffer = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bare sgi tables"),
            contents: bytemuck::cast_slice(&words),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let params = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bare sgi params"),
            contents: bytemuck::cast_slice(&[u32::from(r_code), 0, 0, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("bare sgi shader"),
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
        });
        let pipeline = mpnoise::gpu::shaders::fullscreen_pipeline_targets(
            d,
            "bare sgi pipeline",
            None,
            &module,
            "fs_main",
            &[Some(wgpu::ColorTargetState {
                format: wgpu::TextureFormat::Rgba8Unorm,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        );
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bare sgi bind group"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: table_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
            ],
        });
        let target = ctx
            .create_texture("bare sgi target", width, height)
            .expect("bare sgi target");
        let view = target.create_view(&wgpu::TextureViewDescriptor {
            label: Some("bare sgi target view"),
            ..Default::default()
        });
        Self {
            ctx: ctx.clone(),
            pipeline,
            bind_group,
            target,
            view,
            _buffers: [table_buffer, params],
        }
    }

    /// One frame: the draw, then the readback of its RGBA bytes.
    pub fn frame(&self) -> Vec<u8> {
        let mut enc = self
            .ctx
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("bare sgi encoder"),
            });
        {
            let attachments = [Some(wgpu::RenderPassColorAttachment {
                view: &self.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })];
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("bare sgi pass"),
                color_attachments: &attachments,
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        self.ctx.queue().submit([enc.finish()]);
        self.ctx
            .read_texture(&self.target)
            .expect("bare sgi readback")
    }
}
