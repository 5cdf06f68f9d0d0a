//! Fused32 on a GPU ([`Fused32Gpu`]): the algorithm of [`crate::float`] in one draw of
//! `shaders/fused32.wgsl` into an `R32Float` target.

use super::shaders;
use super::Context;
use crate::float::{codes_of, Fused32, Fused32Params};
use crate::pass::Image;
use crate::ProgramError;
use crate::Result;

/// Fused32 on a GPU: one draw of `shaders/fused32.wgsl` into an `R32Float` target.
#[derive(Debug)]
pub struct Fused32Gpu {
    ctx: Context,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    /// The inputs, the target and the bind group of the last size.
    sized: Option<Sized>,
}

#[derive(Debug)]
struct Sized {
    size: (u32, u32),
    inputs: Vec<wgpu::Texture>,
    target: wgpu::Texture,
    bind_group: wgpu::BindGroup,
    /// The corner table it holds ([`Fused32::of_combiner`]; one 0 otherwise), and
    /// its `R32Float` texture, [`CORNER_ROW`] entries a row.
    corners: (Vec<f32>, wgpu::Texture),
}

/// Entries per row of the corner table's texture (`shaders/fused32.wgsl` reads entry
/// `n` at `(n % CORNER_ROW, n / CORNER_ROW)`).
const CORNER_ROW: usize = 2048;

impl Drop for Fused32Gpu {
    fn drop(&mut self) {
        self.ctx.release(self.sized.take());
    }
}

impl Fused32Gpu {
    /// The pipeline on `ctx`'s device.
    pub fn new(ctx: &Context) -> Result<Self> {
        let device = ctx.device();
        ctx.scoped("float32 setup", || {
            let texture = |binding| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise float32 bind group layout"),
                entries: &[
                    texture(0),
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: wgpu::BufferSize::new(
                                size_of::<Fused32Params>() as u64
                            ),
                        },
                        count: None,
                    },
                    texture(2),
                    texture(3),
                    texture(4),
                ],
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("mpnoise float32 pipeline layout"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("mpnoise float32 shader"),
                source: wgpu::ShaderSource::Wgsl(shaders::module_source(shaders::FUSED32).into()),
            });
            let pipeline = shaders::fullscreen_pipeline(
                device,
                "mpnoise float32 pipeline",
                Some(&pipeline_layout),
                &module,
                "fs_main",
                wgpu::ColorTargetState {
                    format: wgpu::TextureFormat::R32Float,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                },
            );
            let params = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("mpnoise float32 params"),
                size: size_of::<Fused32Params>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            Self {
                ctx: ctx.clone(),
                pipeline,
                layout,
                params,
                sized: None,
            }
        })
    }

    fn sized(&mut self, width: u32, height: u32, corners: &[f32]) -> Result<()> {
        if self
            .sized
            .as_ref()
            .is_some_and(|s| s.size == (width, height) && s.corners.0 == corners)
        {
            return Ok(());
        }
        self.ctx.release(self.sized.take());
        let ctx = &self.ctx;
        let inputs = (0..3)
            .map(|k| ctx.create_texture(&format!("mpnoise float32 input {k}"), width, height))
            .collect::<Result<Vec<_>>>()?;
        ctx.check_size(width, height)?;
        let (cw, ch) = (
            corners.len().min(CORNER_ROW) as u32,
            corners.len().div_ceil(CORNER_ROW) as u32,
        );
        let sized = ctx.scoped("float32 target", || {
            let table = ctx.device().create_texture(&wgpu::TextureDescriptor {
                label: Some("mpnoise float32 corner table"),
                size: crate::gpu::context::extent(cw, ch),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            let mut padded = corners.to_vec();
            padded.resize((cw * ch) as usize, 0.0);
            ctx.queue().write_texture(
                table.as_image_copy(),
                bytemuck::cast_slice(&padded),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * cw),
                    rows_per_image: Some(ch),
                },
                crate::gpu::context::extent(cw, ch),
            );
            let table_view = table.create_view(&Default::default());
            let target = ctx.device().create_texture(&wgpu::TextureDescriptor {
                label: Some("mpnoise float32 target"),
                size: crate::gpu::context::extent(width, height),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R32Float,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let views: Vec<wgpu::TextureView> = inputs
                .iter()
                .map(|t| t.create_view(&Default::default()))
                .collect();
            let bind_group = ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("mpnoise float32 bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&views[0]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: self.params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(&views[1]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&views[2]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(&table_view),
                    },
                ],
            });
            (target, bind_group, table)
        })?;
        self.sized = Some(Sized {
            size: (width, height),
            inputs,
            target: sized.0,
            bind_group: sized.1,
            corners: (corners.to_vec(), sized.2),
        });
        Ok(())
    }

    /// The device bytes of the last size's textures and the uniforms.
    pub fn memory_bytes(&self) -> u64 {
        use crate::gpu::machine::texture_bytes;
        self.sized.as_ref().map_or(0, |s| {
            s.inputs.iter().map(texture_bytes).sum::<u64>()
                + texture_bytes(&s.target)
                + texture_bytes(&s.corners.1)
                + self.params.size()
        })
    }

    /// The noise of every texel of a program's inputs (as [`Fused32::run`] takes
    /// them), computed by `algorithm` on the GPU and read back.
    pub fn run(&mut self, algorithm: &Fused32, inputs: &[&Image]) -> Result<Vec<f32>> {
        codes_of(inputs)?;
        let (w, h) = (inputs[0].width(), inputs[0].height());
        self.sized(w, h, algorithm.corners().unwrap_or(&[0.0]))?;
        let ctx = self.ctx.clone();
        let s = self.sized.as_ref().ok_or(ProgramError::NotRun)?;
        let params = algorithm.params(inputs.len() == 1);
        ctx.queue()
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        for (tex, image) in s.inputs.iter().zip(inputs) {
            ctx.upload(tex, image.rgba())?;
        }
        ctx.scoped("float32 run", || {
            let view = s.target.create_view(&Default::default());
            let mut encoder =
                ctx.device()
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("mpnoise float32 encoder"),
                    });
            {
                let mut pass = crate::gpu::machine::begin_pass(
                    &mut encoder,
                    "mpnoise float32 pass",
                    &view,
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                );
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &s.bind_group, &[]);
                pass.draw(0..3, 0..1);
            }
            ctx.queue().submit([encoder.finish()]);
        })?;
        let bytes = ctx.read_texture(&s.target)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}
