//! The PixelTransfer pass: `dst = src * scale + bias`, per channel.

use super::context::{same_size, Context, FORMAT};
use super::shaders;
use crate::Result;
use bytemuck::{Pod, Zeroable};

/// Uniforms of `shaders/transfer.wgsl`. Keep in sync with `TransferParams` there.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct TransferParams {
    /// Per-channel scale (R, G, B, A).
    pub scale: [f32; 4],
    /// Per-channel bias (R, G, B, A).
    pub bias: [f32; 4],
}

impl Default for TransferParams {
    /// The identity transfer.
    fn default() -> Self {
        Self::uniform(1.0, 0.0)
    }
}

impl TransferParams {
    /// The same scale and bias on all four channels (the paper's `setPixelTransfer(a, b)`).
    pub fn uniform(scale: f32, bias: f32) -> Self {
        Self {
            scale: [scale; 4],
            bias: [bias; 4],
        }
    }
}

/// A cached render pipeline for the PixelTransfer op.
#[derive(Debug)]
pub struct TransferPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl TransferPass {
    /// Builds the pipeline (once; reuse it for every transfer).
    pub fn new(ctx: &Context) -> Result<Self> {
        let device = ctx.device();
        ctx.scoped("transfer pipeline", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("mpnoise transfer shader"),
                source: wgpu::ShaderSource::Wgsl(shaders::module_source(shaders::TRANSFER).into()),
            });
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise transfer bind group layout"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    },
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: None,
                        },
                        count: None,
                    },
                ],
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("mpnoise transfer pipeline layout"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("mpnoise transfer pipeline"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            });
            Self { pipeline, layout }
        })
    }

    /// Records one transfer pass from `src` into the framebuffer `dst` (same size).
    pub fn encode(
        &self,
        ctx: &Context,
        encoder: &mut wgpu::CommandEncoder,
        src: &wgpu::Texture,
        dst: &wgpu::Texture,
        params: TransferParams,
    ) -> Result<()> {
        same_size(src, dst)?;
        let device = ctx.device();
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mpnoise transfer params"),
            size: std::mem::size_of::<TransferParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue()
            .write_buffer(&uniforms, 0, bytemuck::bytes_of(&params));
        let src_view = src.create_view(&wgpu::TextureViewDescriptor {
            label: Some("mpnoise transfer source view"),
            ..Default::default()
        });
        let dst_view = dst.create_view(&wgpu::TextureViewDescriptor {
            label: Some("mpnoise transfer target view"),
            ..Default::default()
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mpnoise transfer bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&src_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: uniforms.as_entire_binding(),
                },
            ],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("mpnoise transfer pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &dst_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..3, 0..1);
        Ok(())
    }

    /// Draws `src` through the transfer into `framebuffer`, saves the framebuffer
    /// into `saved` with an explicit texture copy, and submits: the paper's
    /// `setPixelTransfer(a, b); blendtex(src); savetex(saved)`.
    pub fn transfer_and_save(
        &self,
        ctx: &Context,
        src: &wgpu::Texture,
        framebuffer: &wgpu::Texture,
        saved: &wgpu::Texture,
        params: TransferParams,
    ) -> Result<()> {
        same_size(src, framebuffer)?;
        same_size(framebuffer, saved)?;
        ctx.scoped("transfer", || -> Result<()> {
            let mut encoder =
                ctx.device()
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("mpnoise transfer encoder"),
                    });
            self.encode(ctx, &mut encoder, src, framebuffer, params)?;
            ctx.encode_copy(&mut encoder, framebuffer, saved)?;
            ctx.queue().submit([encoder.finish()]);
            Ok(())
        })?
    }
}
