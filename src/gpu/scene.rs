//! The scene on a GPU: the atlas rasterized by a render pass ([`rasterize_gpu`]) and
//! the mesh rendered in perspective ([`render_gpu`]), `shaders/scene.wgsl`; the CPU
//! forms are in [`crate::scene`].

use super::Context;
use crate::scene::*;
use crate::Result;
use glam::Mat4;

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SceneParams {
    view_projection: [[f32; 4]; 4],
    atlas: [f32; 4],
}

/// A buffer of `contents`, made and filled inside the crate's error scopes (an error
/// reaches this call, never the application's handler). Not mapped at creation:
/// wgpu's `create_buffer_init` panics where the buffer is invalid (past the device's
/// `max_buffer_size`), where `write_buffer` is a validation error.
fn buffer(
    ctx: &Context,
    label: &str,
    contents: &[u8],
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer> {
    ctx.scoped("making a scene buffer", || {
        let size = (contents.len() as u64).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        let buffer = ctx.device().create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(wgpu::COPY_BUFFER_ALIGNMENT),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut padded = contents.to_vec();
        padded.resize(size as usize, 0);
        ctx.queue().write_buffer(&buffer, 0, &padded);
        buffer
    })
}

fn scene_params(ctx: &Context, vp: Mat4, atlas: &Atlas) -> Result<wgpu::Buffer> {
    let params = SceneParams {
        view_projection: vp.to_cols_array_2d(),
        atlas: [atlas.width as f32, atlas.height as f32, 0.0, 0.0],
    };
    let usage = wgpu::BufferUsages::UNIFORM;
    buffer(
        ctx,
        "mpnoise scene params",
        bytemuck::bytes_of(&params),
        usage,
    )
}

fn vertex_buffer(ctx: &Context, label: &str, data: &[f32]) -> Result<wgpu::Buffer> {
    let usage = wgpu::BufferUsages::VERTEX;
    buffer(ctx, label, bytemuck::cast_slice(data), usage)
}

/// The depth format of the textured draw.
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A depth buffer the size of `target`.
fn depth_texture(ctx: &Context, target: &wgpu::Texture) -> wgpu::Texture {
    ctx.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("mpnoise scene depth"),
        size: wgpu::Extent3d {
            width: target.width(),
            height: target.height(),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DEPTH_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    })
}

/// The pipeline of entry points `vs`/`fs` of `module` over vertices of `attributes`
/// (`stride` bytes apart) into a `format` target, with a depth test where `depth`.
fn scene_pipeline(
    ctx: &Context,
    label: &str,
    (module, vs, fs): (&wgpu::ShaderModule, &str, &str),
    (attributes, stride): (&[wgpu::VertexAttribute], u64),
    depth: bool,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    ctx.device()
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: None,
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: stride,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes,
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth.then_some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// Draws `vertices` (floats, `layout` per vertex) with entry points `vs`/`fs` of
/// `shaders/scene.wgsl` into `target`, with an optional depth buffer and the atlas
/// `texture` bound, then waits.
#[allow(clippy::too_many_arguments)]
fn draw_scene(
    ctx: &Context,
    label: &str,
    (vs, fs): (&str, &str),
    attributes: &[wgpu::VertexAttribute],
    stride: u64,
    vertices: &wgpu::Buffer,
    count: u32,
    params: &wgpu::Buffer,
    texture: Option<&wgpu::Texture>,
    target: &wgpu::Texture,
) -> Result<()> {
    let device = ctx.device();
    ctx.scoped("drawing the scene", || {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mpnoise scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                crate::gpu::shaders::module_source(crate::gpu::shaders::SCENE).into(),
            ),
        });
        let depth = texture.map(|_| depth_texture(ctx, target));
        let stages = (&module, vs, fs);
        let vertex = (attributes, stride);
        let pipeline = scene_pipeline(ctx, label, stages, vertex, depth.is_some(), target.format());
        let view = texture.map(|t| t.create_view(&Default::default()));
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 1,
            resource: params.as_entire_binding(),
        }];
        if let Some(v) = &view {
            entries.push(wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(v),
            });
        }
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let target_view = target.create_view(&Default::default());
        let depth_view = depth.as_ref().map(|d| d.create_view(&Default::default()));
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(if texture.is_some() {
                            wgpu::Color::BLACK
                        } else {
                            wgpu::Color::TRANSPARENT
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: depth_view.as_ref().map(|v| {
                    wgpu::RenderPassDepthStencilAttachment {
                        view: v,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.draw(0..count, 0..1);
        }
        ctx.queue().submit([encoder.finish()]);
    })?;
    ctx.wait()
}

/// The GPU rasterization of the solid coordinates into the atlas: one render pass
/// drawing every chart's rasterized triangle with its colours (the codes over 255,
/// extended affinely to the margin) into an `Rgba8Unorm` target cleared to
/// transparent, read back; covered texels are those with alpha 255.
pub fn rasterize_gpu(
    ctx: &Context,
    mesh: &Mesh,
    atlas: &Atlas,
    codes: &[[u8; 3]],
) -> Result<Coordinates> {
    check_codes(mesh, codes)?;
    let mut data = Vec::with_capacity(atlas.charts.len() * 15);
    for (t, chart) in atlas.charts.iter().enumerate() {
        let vc = triangle_codes(mesh, codes, t);
        for v in chart.raster {
            let c = colour_at(chart, vc, dvec(v));
            data.extend([v.x, v.y]);
            data.extend(c.map(|x| (x / 255.0) as f32));
        }
    }
    let vertices = vertex_buffer(ctx, "mpnoise atlas vertices", &data)?;
    let params = scene_params(ctx, Mat4::IDENTITY, atlas)?;
    let target = ctx.create_texture("mpnoise solid coordinate atlas", atlas.width, atlas.height)?;
    draw_scene(
        ctx,
        "mpnoise atlas rasterization",
        ("vs_atlas", "fs_atlas"),
        &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x3],
        20,
        &vertices,
        3 * atlas.charts.len() as u32,
        &params,
        None,
        &target,
    )?;
    let rgba = ctx.read_texture(&target)?;
    Ok(Coordinates {
        width: atlas.width,
        height: atlas.height,
        codes: rgba.chunks_exact(4).map(|t| [t[0], t[1], t[2]]).collect(),
        coverage: rgba.chunks_exact(4).map(|t| t[3] == 255).collect(),
    })
}

/// [`render`] on the GPU: the mesh drawn with a depth buffer into a `size` x `size`
/// `Rgba8Unorm` target cleared to black, sampling the atlas `texture` (RGBA texels)
/// at the nearest texel, read back.
pub fn render_gpu(
    ctx: &Context,
    mesh: &Mesh,
    atlas: &Atlas,
    texture: &[u8],
    size: u32,
    camera: &Camera,
) -> Result<Vec<u8>> {
    check_render(mesh, atlas, texture, size)?;
    let mut data = Vec::with_capacity(mesh.triangles.len() * 15);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for (k, &i) in tri.iter().enumerate() {
            let p = mesh.positions[i as usize];
            let uv = atlas.charts[t].corners[k];
            data.extend([p.x, p.y, p.z, uv.x, uv.y]);
        }
    }
    let vertices = vertex_buffer(ctx, "mpnoise mesh vertices", &data)?;
    let params = scene_params(ctx, camera.view_projection(), atlas)?;
    let atlas_texture = ctx.create_texture("mpnoise noise atlas", atlas.width, atlas.height)?;
    ctx.upload(&atlas_texture, texture)?;
    let target = ctx.create_texture("mpnoise mesh render", size, size)?;
    draw_scene(
        ctx,
        "mpnoise mesh render",
        ("vs_mesh", "fs_mesh"),
        &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2],
        20,
        &vertices,
        3 * mesh.triangles.len() as u32,
        &params,
        Some(&atlas_texture),
        &target,
    )?;
    ctx.read_texture(&target)
}
