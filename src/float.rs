//! Fused32: the SGI, general and combiner programs' algorithm per texel in `f32`,
//! with no 8-bit quantization at all, on the CPU ([`Float32::run`]) and on a GPU
//! ([`Float32Gpu`], `shaders/float32.wgsl`). The combiner program's is its own model's
//! ([`Float32::of_combiner`]).
//!
//! A pass program cannot simply be run in `f32`: its integer parts *are* the 8-bit
//! stores (a shift right that rounds to a byte), so without quantization it computes
//! something else. What it computes in 8 bits is the paper's algorithm, and that is
//! what this evaluates: integer lattice indices from the codes (the same shifts and
//! successor as the programs), the random value `nran[sran[i] + tran[j] + rran[k]] /
//! 255` (exact), the weights (linear or SCURVE, `fracshift` or exact) and the eight
//! weighted corners in `f32`. Its error against the f64
//! [`PaperModel`](crate::reference::PaperModel) is a few `f32` roundings (tested: under
//! 1e-5 of full scale), against the 8-bit programs' half an LSB and more: the speed and
//! the accuracy the paper's framebuffers gave up.

use crate::gpu::shaders;
use crate::gpu::Context;
use crate::lattice::{Hash, Interp, LatticeTables, WeightScale};
use crate::pass::Image;
use crate::programs::sgi::SgiOptions;
use crate::{Error, FixedPoint, Result};
use bytemuck::{Pod, Zeroable};

/// The algorithm's parameters, and its tables as the `f32` evaluation reads them.
#[derive(Debug, Clone, PartialEq)]
pub struct Float32 {
    format: FixedPoint,
    tables: LatticeTables,
    /// The component tables the hash reads: the sum's or the exclusive-or's.
    components: [[u8; 256]; 3],
    hash: Hash,
    /// The high corner's weight per coordinate code.
    weights: [f32; 256],
    /// The combiner program's corner value per lattice point instead of the hash
    /// ([`Float32::of_combiner`]): `tex_corranran` of the integer parts `(i, j, k)` at
    /// `(i << 2 b_i) | (j << b_i) | k`.
    corners: Option<Vec<f32>>,
}

impl Float32 {
    /// The algorithm with the given split, tables, weight scaling and interpolation.
    pub fn new(
        format: FixedPoint,
        tables: LatticeTables,
        scale: WeightScale,
        interp: Interp,
    ) -> Self {
        let weights = std::array::from_fn(|c| {
            interp.weight(scale.weight(format, format.frac_part(c as u8))) as f32
        });
        Self {
            format,
            components: tables.components().map(|c| *c),
            tables,
            weights,
            hash: Hash::Sum,
            corners: None,
        }
    }

    /// The algorithm of the combiner program built with `options` (its own model,
    /// [`CombinerModel`](crate::reference::CombinerModel)): each corner's value is the
    /// model's `tex_corranran` of the corner's integer parts (successors wrapping at
    /// `2^b_i`, as the program's), tabulated once over the lattice, since its bit tests
    /// of an 8-bit `tex_corran` are the algorithm's own integer step; the weights
    /// (`f / (2^b_f - 1)`, linear or SCURVE) and the sum in `f32`. The eight-stage
    /// program's axis-major bit order where `options.stages` is 8.
    pub fn of_combiner(options: &crate::programs::combiner::CombinerOptions) -> Self {
        use crate::reference::combiner::{BitOrder, CombinerModel};
        let f = options.format;
        let order = if options.stages == crate::pass::Combiner::MAX_STAGES {
            BitOrder::AxisMajor
        } else {
            BitOrder::Interleaved
        };
        let model = CombinerModel::new(f, options.tables.clone(), options.interp).with_order(order);
        let bi = f.int_bits();
        let cells = 1u32 << bi;
        let corners = (0..cells.pow(3))
            .map(|n| {
                let ints = [n >> (2 * bi), n >> bi, n].map(|v| (v & (cells - 1)) as u8);
                model.corranran(ints) as f32
            })
            .collect();
        Self {
            corners: Some(corners),
            ..Self::new(
                f,
                LatticeTables::default(),
                WeightScale::Fracshift,
                options.interp,
            )
        }
    }

    /// The corner table of the combiner program's algorithm, if this is it.
    pub fn corners(&self) -> Option<&[f32]> {
        self.corners.as_deref()
    }

    /// The same algorithm with the sum or the exclusive-or hash.
    pub fn with_hash(mut self, hash: Hash) -> Self {
        self.hash = hash;
        self.components = match hash {
            Hash::Sum => self.tables.components().map(|c| *c),
            Hash::Xor => self.tables.xor_components(),
        };
        self
    }

    /// The algorithm of the SGI (and general) program built with `options`.
    pub fn of_sgi(options: &SgiOptions) -> Self {
        Self::new(
            options.format,
            options.tables.clone(),
            options.weights,
            options.interp,
        )
        .with_hash(options.hash)
    }

    /// The noise in [0, 1] at the point with codes `codes` (s, t, r).
    #[inline]
    pub fn eval_codes(&self, codes: [u8; 3]) -> f32 {
        let bf = self.format.frac_bits();
        if let Some(corners) = &self.corners {
            let bi = self.format.int_bits();
            let wrap = (1u32 << bi) - 1;
            let mut sum = 0.0f32;
            for k in 0..8u32 {
                let mut index = 0usize;
                let mut w = 1.0f32;
                for (a, &c) in codes.iter().enumerate() {
                    let hi = k >> a & 1;
                    let i = ((u32::from(c) >> bf) + hi) & wrap;
                    index = index << bi | i as usize;
                    let u = self.weights[usize::from(c)];
                    w *= if hi == 1 { u } else { 1.0 - u };
                }
                sum += corners[index] * w;
            }
            return sum;
        }
        let ran = &self.components;
        let xor = self.hash == Hash::Xor;
        let mut sum = 0.0f32;
        for k in 0..8u32 {
            let mut index = 0usize;
            let mut w = 1.0f32;
            for a in 0..3 {
                let hi = k >> a & 1;
                let c = u32::from(codes[a]);
                let i = ((c >> bf) + hi).min(255) as usize;
                let r = usize::from(ran[a][i]);
                // The sum saturates as the additive blend does (tables above 85).
                index = if xor { index ^ r } else { (index + r).min(255) };
                let u = self.weights[codes[a] as usize];
                w *= if hi == 1 { u } else { 1.0 - u };
            }
            sum += f32::from(self.tables.nran[index]) / 255.0 * w;
        }
        sum
    }

    /// The noise of every texel of a program's inputs ([`codes_of`]), on `threads`
    /// threads.
    pub fn run(&self, inputs: &[&Image], threads: usize) -> Result<Vec<f32>> {
        let codes = codes_of(inputs)?;
        let mut out = vec![0f32; codes.len()];
        let threads = threads.clamp(1, crate::machine::MAX_THREADS);
        let chunk = codes.len().div_ceil(threads).max(1);
        let work: Vec<_> = out.chunks_mut(chunk).zip(codes.chunks(chunk)).collect();
        crate::machine::parallel(work, threads, |(o, c)| {
            for (o, &c) in o.iter_mut().zip(c) {
                *o = self.eval_codes(c);
            }
        });
        Ok(out)
    }

    /// The host bytes [`Float32::run`] allocates for `texels` texels: their codes and
    /// their values.
    pub fn memory_bytes(texels: usize) -> u64 {
        (texels * (3 + 4)) as u64
    }

    /// The uniforms of [`Float32Gpu`]'s shader.
    pub fn params(&self, general: bool) -> Float32Params {
        let pack = |t: &[u8]| -> Vec<[u32; 4]> {
            t.chunks_exact(4)
                .map(|c| [0, 1, 2, 3].map(|i| u32::from(c[i])))
                .collect()
        };
        let mut ran = [[0u32; 4]; 192];
        for (a, t) in self.components.iter().enumerate() {
            ran[64 * a..64 * (a + 1)].copy_from_slice(&pack(t));
        }
        let mut nran = [[0u32; 4]; 64];
        nran.copy_from_slice(&pack(&self.tables.nran));
        Float32Params {
            weights: std::array::from_fn(|i| std::array::from_fn(|j| self.weights[4 * i + j])),
            ran,
            nran,
            info: [
                self.format.frac_bits(),
                u32::from(general),
                u32::from(self.hash == Hash::Xor),
                u32::from(self.corners.is_some()),
            ],
        }
    }
}

/// The coordinate codes (s, t, r) of each texel of a program's inputs: the R of three
/// images (the SGI program's `tex_s`, `tex_t`, `tex_r`) or R, G and B of one (the
/// general program's `solid_map`). [`Error::InputCount`] otherwise.
pub fn codes_of(inputs: &[&Image]) -> Result<Vec<[u8; 3]>> {
    match inputs {
        [one] => Ok(one
            .rgba()
            .chunks_exact(4)
            .map(|t| [t[0], t[1], t[2]])
            .collect()),
        [s, t, r] => {
            for i in [t, r] {
                if (i.width(), i.height()) != (s.width(), s.height()) {
                    return Err(Error::SizeMismatch {
                        a_width: s.width(),
                        a_height: s.height(),
                        b_width: i.width(),
                        b_height: i.height(),
                    });
                }
            }
            Ok(s.rgba()
                .chunks_exact(4)
                .zip(t.rgba().chunks_exact(4))
                .zip(r.rgba().chunks_exact(4))
                .map(|((a, b), c)| [a[0], b[0], c[0]])
                .collect())
        }
        _ => Err(Error::InputCount {
            expected: 3,
            got: inputs.len(),
            names: "tex_s, tex_t, tex_r (or one RGB solid_map)".into(),
        }),
    }
}

/// The uniforms of `shaders/float32.wgsl`, defined here once; the test
/// `float32_params_match_the_wgsl` compares the fields with naga's layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Float32Params {
    /// The high corner's weight per code (`weights: array<vec4<f32>, 64>`).
    pub weights: [[f32; 4]; 64],
    /// `sran`, `tran`, `rran` (`ran: array<vec4<u32>, 192>`).
    pub ran: [[u32; 4]; 192],
    /// `nran` (`nran: array<vec4<u32>, 64>`).
    pub nran: [[u32; 4]; 64],
    /// `b_f`, 1 for one RGB input, 1 for the exclusive-or hash, 1 for the combiner
    /// program's corner table (`info: vec4<u32>`).
    pub info: [u32; 4],
}

impl Float32Params {
    /// `(name, WGSL type, byte offset)` of every field, for the layout test.
    pub fn fields() -> [(&'static str, &'static str, usize); 4] {
        use std::mem::offset_of;
        [
            (
                "weights",
                "array<vec4<f32>, 64>",
                offset_of!(Float32Params, weights),
            ),
            (
                "ran",
                "array<vec4<u32>, 192>",
                offset_of!(Float32Params, ran),
            ),
            (
                "nran",
                "array<vec4<u32>, 64>",
                offset_of!(Float32Params, nran),
            ),
            ("info", "vec4<u32>", offset_of!(Float32Params, info)),
        ]
    }
}

/// Fused32 on a GPU: one draw of `shaders/float32.wgsl` into an `R32Float` target.
#[derive(Debug)]
pub struct Float32Gpu {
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
    /// The corner table it holds ([`Float32::of_combiner`]; one 0 otherwise), and
    /// its `R32Float` texture, [`CORNER_ROW`] entries a row.
    corners: (Vec<f32>, wgpu::Texture),
}

/// Entries per row of the corner table's texture (`shaders/float32.wgsl` reads entry
/// `n` at `(n % CORNER_ROW, n / CORNER_ROW)`).
const CORNER_ROW: usize = 2048;

impl Float32Gpu {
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
                                size_of::<Float32Params>() as u64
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
                source: wgpu::ShaderSource::Wgsl(shaders::module_source(shaders::FLOAT32).into()),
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
                size: size_of::<Float32Params>() as u64,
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
        self.sized = None;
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

    /// The noise of every texel of a program's inputs (as [`Float32::run`] takes
    /// them), computed by `algorithm` on the GPU and read back.
    pub fn run(&mut self, algorithm: &Float32, inputs: &[&Image]) -> Result<Vec<f32>> {
        codes_of(inputs)?;
        let (w, h) = (inputs[0].width(), inputs[0].height());
        self.sized(w, h, algorithm.corners().unwrap_or(&[0.0]))?;
        let ctx = self.ctx.clone();
        let s = self.sized.as_ref().ok_or(Error::NotRun)?;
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
