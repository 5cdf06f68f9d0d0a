//! The multipass GPU machine: see [`GpuMachine`].

use super::context::{extent, Context, FORMAT};
use super::probed::Facts;
use super::shaders;
use super::shaders::{CombinerParams, DrawParams, LookupParams};
use crate::machine::{check_run, Machine, Target};
use crate::pass::{
    combiner::Combiner, lower, Blend, ColorMask, Draw, Image, Lowered, Program, Shade, Source,
    Step as LoweredStep,
};
use crate::rules::Precision;
use crate::Result;
use crate::{GpuError, ProgramError};
use std::collections::HashMap;
use std::mem::size_of;

/// Which shader an op runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    Transfer,
    Lookup,
    Combine,
    /// A plain draw with [`Blend::Xor`].
    Xor,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct PipelineKey {
    kind: Kind,
    blend: Blend,
    mask: ColorMask,
    /// The generated module of a combiner draw (an index into `combiner_modules`).
    module: usize,
}

/// One draw of a compiled program.
#[derive(Debug, Clone, Copy)]
struct DrawCmd {
    key: PipelineKey,
    bind_group: usize,
    offset: u32,
}

/// One recorded step of a compiled program: a wgpu render pass holding one or more
/// draws (or none: a clear), or a save.
#[derive(Debug)]
enum Step {
    /// Into surface `fb`.
    Pass {
        fb: usize,
        clear: Option<wgpu::Color>,
        draws: Vec<DrawCmd>,
    },
    /// A texture copy between surfaces: a save, or the framebuffer's bytes carried
    /// to the surface that becomes the framebuffer (before a draw that blends onto
    /// them).
    Copy { from: usize, to: usize },
}

/// Where each texture and the framebuffer are while a program compiles: surface
/// indices. With render to texture the framebuffer may share its surface with the
/// texture saved last (`shared`).
struct Surfaces {
    phys: Vec<usize>,
    fb: usize,
    shared: bool,
}

impl Surfaces {
    /// Texture `i` in surface `i`, the framebuffer in the one after them.
    fn new(textures: usize) -> Self {
        Surfaces {
            phys: (0..textures).collect(),
            fb: textures,
            shared: false,
        }
    }

    /// A surface that neither the framebuffer nor a texture is in.
    fn free(&self) -> usize {
        (0..self.phys.len() + 2)
            .find(|s| *s != self.fb && !self.phys.contains(s))
            .unwrap_or(self.fb)
    }

    /// Moves the framebuffer to a free surface, its bytes copied there where `keep`;
    /// the surface it was in.
    fn move_fb(&mut self, keep: bool, steps: &mut Vec<Step>) -> usize {
        let (old, to) = (self.fb, self.free());
        if keep {
            steps.push(Step::Copy { from: old, to });
        }
        (self.fb, self.shared) = (to, false);
        old
    }

    /// The surfaces draw `d` reads (its texture 0, and texture 1 where the shader
    /// reads one: texture 0 fills the binding of a combiner with none), the
    /// framebuffer moved first where the draw must not write onto what it reads: an
    /// exclusive-or reads the framebuffer's bytes in its shader; a draw onto bytes a
    /// texture shares, or of the framebuffer itself (CopyPixels, a ping-pong), draws
    /// into another surface, with the bytes copied there where the blend or the mask
    /// keeps some.
    fn draw_sources(&mut self, d: &Draw, steps: &mut Vec<Step>) -> (usize, Option<usize>) {
        let keeps_bytes = d.blend != Blend::Replace || d.mask != ColorMask::ALL;
        let prior = (d.blend == Blend::Xor).then(|| self.move_fb(d.mask != ColorMask::ALL, steps));
        let src = match d.src {
            Source::Texture(t) => {
                if self.shared {
                    self.move_fb(keeps_bytes, steps);
                }
                self.phys[usize::from(t.0)]
            }
            Source::Framebuffer => self.move_fb(keeps_bytes, steps),
        };
        let tex1 = match (prior, d.shade) {
            (Some(p), _) => Some(p),
            (None, Shade::Combine { tex1, .. }) => {
                Some(tex1.map_or(src, |t| self.phys[usize::from(t.0)]))
            }
            _ => None,
        };
        (src, tex1)
    }
}

/// The shader a draw runs.
fn kind_of(d: &Draw) -> Kind {
    match d.shade {
        _ if d.blend == Blend::Xor => Kind::Xor,
        Shade::Lookup { .. } => Kind::Lookup,
        Shade::Combine { .. } => Kind::Combine,
        Shade::Copy | Shade::Transfer(_) => Kind::Transfer,
    }
}

/// Every draw's parameters in one uniform buffer's bytes, each at an offset aligned
/// to `align` (a lookup's carry its table), and the offsets in draw order.
fn draw_params(program: &Program, lowered: &Lowered, align: u64) -> (Vec<u8>, Vec<u32>) {
    let mut params: Vec<u8> = Vec::new();
    let mut offsets = Vec::new();
    for step in &lowered.steps {
        let LoweredStep::Draw(d) = step else {
            continue;
        };
        let at = (params.len() as u64).div_ceil(align) * align;
        params.resize(at as usize, 0);
        offsets.push(at as u32);
        if let Shade::Combine { combiner, .. } = d.shade {
            let c = &program.combiners()[usize::from(combiner.0)];
            params.extend_from_slice(bytemuck::bytes_of(&CombinerParams::new(c)));
            continue;
        }
        let (transfer, map) = d.shade.parts();
        let draw = DrawParams::new(transfer);
        match map {
            None => params.extend_from_slice(bytemuck::bytes_of(&draw)),
            Some(m) => {
                let p = LookupParams::new(draw, &program.maps()[usize::from(m.0)]);
                params.extend_from_slice(bytemuck::bytes_of(&p));
            }
        }
    }
    params.resize(params.len().max(16), 0);
    (params, offsets)
}

/// Adds `cmd` to the render pass open on `fb` where draws merge, else to a new one.
fn push_draw(steps: &mut Vec<Step>, fb: usize, cmd: DrawCmd, merge: bool) {
    match steps.last_mut() {
        Some(Step::Pass {
            fb: open, draws, ..
        }) if *open == fb && merge => draws.push(cmd),
        _ => steps.push(Step::Pass {
            fb,
            clear: None,
            draws: vec![cmd],
        }),
    }
}

/// How the GPU machine groups a program's draws into wgpu render passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum PassGrouping {
    /// [`PassGrouping::Merged`] where the adapter's probed rules allow it
    /// ([`Rules::merge_draws`](crate::rules::Rules::merge_draws)), else
    /// [`PassGrouping::OnePerOp`]: the fastest grouping that keeps an 8-bit
    /// framebuffer between draws.
    #[default]
    Auto,
    /// Consecutive draws into the same framebuffer share one wgpu render pass (a clear
    /// starts one). Each op is still its own draw with its own fixed-function state,
    /// blended in order, so the bytes are the same on adapters that store every draw
    /// to the 8-bit target; lavapipe spends about 0.14 ms per render pass at 256x256
    /// even when it draws nothing.
    Merged,
    /// Every op its own wgpu render pass, the most literal reading of the paper.
    OnePerOp,
}

/// Settings of a [`GpuMachine`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct GpuOptions {
    /// How draws are grouped into wgpu render passes.
    pub grouping: PassGrouping,
    /// Render to texture (section 6.2's wish) instead of copying: a save makes the
    /// framebuffer's texture the saved texture, and the next draw that overwrites
    /// every byte renders into a free texture instead, so no bytes move; only where a
    /// draw blends onto (or masks over) the bytes just saved are they copied. The same
    /// bytes as the copy mode (tested); off by default (every save an explicit copy,
    /// as written).
    pub render_to_texture: bool,
    /// The format of the framebuffer and the textures: the paper's 8 bits (the
    /// default), or the precision sweep's floats. Float runs are judged by their error
    /// against the model ([`GpuMachine::read_values`]), not by bytes.
    pub precision: Precision,
    /// Run on 8-bit framebuffers even where the probe found no rule set for the
    /// adapter, so that no soft twin vouches for the bytes (off by default:
    /// [`GpuError::Unverified`] then names the choices).
    pub unverified: bool,
}

/// Where a [`GpuMachine`] learns what it needs of its adapter.
#[derive(Debug, Clone, Copy)]
pub(crate) enum FactsFrom {
    /// Known when the machine is made.
    Known(Facts),
    /// Asked of the adapter when a run first needs them (the probe, once per context).
    Probe(fn(&Context) -> Result<Facts>),
}

/// The texture format of a [`Precision`].
pub(crate) fn precision_format(precision: Precision) -> wgpu::TextureFormat {
    match precision {
        Precision::Unorm8 => FORMAT,
        Precision::Float16 => wgpu::TextureFormat::Rgba16Float,
        Precision::Float32 => wgpu::TextureFormat::Rgba32Float,
    }
}

/// The GPU objects of one program, made once.
#[derive(Debug)]
struct Compiled {
    program: Program,
    /// The program's textures, in order, then two more: the surfaces that the
    /// textures and the framebuffer live in.
    surfaces: Vec<wgpu::Texture>,
    views: Vec<wgpu::TextureView>,
    bind_groups: Vec<wgpu::BindGroup>,
    steps: Vec<Step>,
    /// Where the framebuffer and each texture are at the end of a run (a run starts
    /// with texture `i` in surface `i`).
    final_fb: usize,
    final_textures: Vec<usize>,
    // Kept alive for the bind groups.
    _params: wgpu::Buffer,
}

/// The most combiner shader modules, and the most render pipelines, a
/// [`GpuMachine`] keeps between programs.
pub const CACHE_LIMIT: usize = 512;

/// Runs pass programs on a wgpu device.
///
/// [`GpuMachine`]: runs a [`Program`] with wgpu, one draw per op of its
/// [lowered](crate::pass::lower) form.
///
/// - one render pipeline per op kind (`transfer.wgsl`, `lookup.wgsl`,
///   `combiner.wgsl`, which reads a second texture) and per
///   fixed-function state (wgpu's `BlendState` for the blend, `ColorWrites` for the
///   mask), created lazily and cached;
/// - every save is an explicit `copy_texture_to_texture`, never elided, unless
///   [`GpuOptions::render_to_texture`] asks for section 6.2's render to texture
///   (a save then renames the framebuffer's texture; the bytes are the same);
/// - `CopyPixels` draws the framebuffer into a second framebuffer texture, which
///   becomes the framebuffer (ping-pong), so it needs no hidden copy;
/// - consecutive draws into one framebuffer share a wgpu render pass where the
///   adapter's probed rules allow it ([`PassGrouping::Auto`]); each op stays its own
///   draw with its own fixed-function state;
/// - a program is compiled once (textures, bind groups, one uniform buffer holding
///   every draw's parameters, a lookup's with its table) and cached while the same
///   program runs again, so the steady path only records passes: one command encoder
///   and one submit per run;
/// - every run starts from a transparent black framebuffer (the lowered program begins
///   with a clear), whatever ran before.
#[derive(Debug)]
pub struct GpuMachine {
    ctx: Context,
    options: GpuOptions,
    /// Per [`Kind`], in its order.
    layouts: [wgpu::BindGroupLayout; 4],
    pipeline_layouts: [wgpu::PipelineLayout; 4],
    /// The transfer and lookup shaders; combiner shaders are generated per setup shape.
    /// The transfer, lookup and exclusive-or shaders.
    modules: [wgpu::ShaderModule; 3],
    /// What it knows of the adapter, or where it learns it.
    facts: FactsFrom,
    /// One generated module per combiner shape (setup without its constants, and
    /// whether it binds texture 1).
    combiner_modules: Vec<((Combiner, bool), wgpu::ShaderModule)>,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    /// The most combiner modules, and pipelines, kept between programs.
    cache_limit: usize,
    compiled: Option<Compiled>,
    ran: bool,
}

fn layout_entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty,
        count: None,
    }
}

fn texture_binding() -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: false },
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    }
}

impl Drop for GpuMachine {
    fn drop(&mut self) {
        self.ctx.release(self.compiled.take());
    }
}

impl GpuMachine {
    /// A machine on `ctx`'s device with the default options: the shaders and layouts
    /// are made here, the pipelines when first needed.
    /// A machine with the given options, knowing the adapter from `facts` (the
    /// probe's own machines know what the probe has measured so far; the public
    /// constructors, beside the probe, ask it).
    pub(crate) fn with_facts(ctx: &Context, options: GpuOptions, facts: FactsFrom) -> Result<Self> {
        let device = ctx.device();
        if options.precision == Precision::Float32
            && !device
                .features()
                .contains(wgpu::Features::FLOAT32_BLENDABLE)
        {
            return Err(GpuError::MissingFeature {
                feature: "FLOAT32_BLENDABLE",
                what: "blending into Rgba32Float",
                adapter: ctx.adapter_name().to_owned(),
            }
            .into());
        }
        ctx.scoped("GPU machine setup", || {
            let params = wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: true,
                min_binding_size: wgpu::BufferSize::new(size_of::<DrawParams>() as u64),
            };
            let lookup_params = wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: true,
                min_binding_size: wgpu::BufferSize::new(size_of::<LookupParams>() as u64),
            };
            let transfer = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise transfer bind group layout"),
                entries: &[layout_entry(0, texture_binding()), layout_entry(1, params)],
            });
            let lookup = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise lookup bind group layout"),
                entries: &[
                    layout_entry(0, texture_binding()),
                    layout_entry(1, lookup_params),
                ],
            });
            let combiner_params = wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: true,
                min_binding_size: wgpu::BufferSize::new(size_of::<CombinerParams>() as u64),
            };
            let combine = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise combiner bind group layout"),
                entries: &[
                    layout_entry(0, texture_binding()),
                    layout_entry(1, combiner_params),
                    layout_entry(2, texture_binding()),
                ],
            });
            let xor = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mpnoise xor bind group layout"),
                entries: &[
                    layout_entry(0, texture_binding()),
                    layout_entry(1, params),
                    layout_entry(2, texture_binding()),
                ],
            });
            let pipeline_layout = |label, layout: &wgpu::BindGroupLayout| {
                device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: &[Some(layout)],
                    immediate_size: 0,
                })
            };
            let module = |label, source: &str| {
                device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(label),
                    source: wgpu::ShaderSource::Wgsl(shaders::module_source(source).into()),
                })
            };
            Self {
                ctx: ctx.clone(),
                options,
                pipeline_layouts: [
                    pipeline_layout("mpnoise transfer pipeline layout", &transfer),
                    pipeline_layout("mpnoise lookup pipeline layout", &lookup),
                    pipeline_layout("mpnoise combiner pipeline layout", &combine),
                    pipeline_layout("mpnoise xor pipeline layout", &xor),
                ],
                layouts: [transfer, lookup, combine, xor],
                modules: [
                    module("mpnoise transfer shader", shaders::TRANSFER),
                    module("mpnoise lookup shader", shaders::LOOKUP),
                    module("mpnoise xor shader", &shaders::xor_source()),
                ],
                facts,
                combiner_modules: Vec::new(),
                pipelines: HashMap::new(),
                cache_limit: CACHE_LIMIT,
                compiled: None,
                ran: false,
            }
        })
    }

    /// The device context.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// The options.
    pub fn options(&self) -> GpuOptions {
        self.options
    }

    /// How many wgpu render passes the last program run records.
    pub fn render_passes(&self) -> usize {
        self.compiled.as_ref().map_or(0, |c| {
            c.steps
                .iter()
                .filter(|s| matches!(s, Step::Pass { .. }))
                .count()
        })
    }

    /// The GPU texture behind a target of the last run, for an application to sample
    /// directly (no readback): `Rgba8Unorm`, usable as a texture binding and as a copy
    /// source. `None` before a run or for an undeclared texture. The machine reuses it
    /// when the same program runs again.
    pub fn texture(&self, target: Target) -> Option<&wgpu::Texture> {
        let c = self.compiled.as_ref().filter(|_| self.ran)?;
        match target {
            Target::Framebuffer => Some(&c.surfaces[c.final_fb]),
            Target::Texture(t) => c
                .final_textures
                .get(usize::from(t.0))
                .map(|&s| &c.surfaces[s]),
        }
    }

    /// The texture of a target of the last run, or why there is none.
    fn target_texture(&self, target: Target) -> Result<&wgpu::Texture> {
        if !self.ran {
            return Err(ProgramError::NotRun.into());
        }
        self.texture(target)
            .ok_or_else(|| ProgramError::UnknownTarget {
                index: match target {
                    Target::Texture(t) => usize::from(t.0),
                    Target::Framebuffer => 0,
                },
                textures: self.compiled.as_ref().map_or(0, |c| c.final_textures.len()),
            })
            .map_err(Into::into)
    }

    /// A texture or the framebuffer as the last run left it, as values: the bytes
    /// over 255 for [`Precision::Unorm8`], the stored floats otherwise.
    pub fn read_values(&self, target: Target) -> Result<Vec<[f32; 4]>> {
        let texture = self.target_texture(target)?;
        let raw = self.ctx.read_texture(texture)?;
        let values: Vec<f32> = match self.options.precision {
            Precision::Unorm8 => raw.iter().map(|&b| f32::from(b) / 255.0).collect(),
            Precision::Float16 => raw
                .chunks_exact(2)
                .map(|b| super::context::f16_value(u16::from_le_bytes([b[0], b[1]])))
                .collect(),
            Precision::Float32 => bytemuck::pod_collect_to_vec(&raw),
        };
        Ok(values
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect())
    }

    /// How many texture copies the last program run records: one per save, or with
    /// [`GpuOptions::render_to_texture`] only those a blend onto saved bytes needs.
    pub fn texture_copies(&self) -> usize {
        self.compiled.as_ref().map_or(0, |c| {
            c.steps
                .iter()
                .filter(|s| matches!(s, Step::Copy { .. }))
                .count()
        })
    }

    /// How many render pipelines the machine holds now.
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    /// How many generated combiner shader modules the machine holds now.
    pub fn combiner_module_count(&self) -> usize {
        self.combiner_modules.len()
    }

    /// The same machine keeping at most `limit` combiner modules and `limit`
    /// pipelines between programs ([`CACHE_LIMIT`] by default): past it, the next
    /// program compiled starts both caches afresh. One program may need more; it gets
    /// them.
    pub fn with_cache_limit(mut self, limit: usize) -> Self {
        self.cache_limit = limit;
        self
    }

    /// What the machine knows of the adapter.
    fn facts(&self, ctx: &Context) -> Result<Facts> {
        match self.facts {
            FactsFrom::Known(facts) => Ok(facts),
            FactsFrom::Probe(ask) => ask(ctx),
        }
    }

    /// The index of the generated module of `combiner`'s shape, made when first needed.
    fn combiner_module(&mut self, combiner: &Combiner, tex1: bool) -> usize {
        let key = (combiner.shape(), tex1);
        if let Some(i) = self.combiner_modules.iter().position(|(k, _)| *k == key) {
            return i;
        }
        let module = self
            .ctx
            .device()
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("mpnoise combiner shader"),
                source: wgpu::ShaderSource::Wgsl(shaders::combiner_source(&key.0, tex1).into()),
            });
        self.combiner_modules.push((key, module));
        self.combiner_modules.len() - 1
    }

    fn pipeline(&mut self, key: PipelineKey) {
        if self.pipelines.contains_key(&key) {
            return;
        }
        let k = key.kind as usize;
        let label = format!(
            "mpnoise {:?} pipeline, blend {:?}, mask {:04b}",
            key.kind, key.blend, key.mask.0
        );
        let pipeline = shaders::fullscreen_pipeline(
            self.ctx.device(),
            &label,
            Some(&self.pipeline_layouts[k]),
            match key.kind {
                Kind::Combine => &self.combiner_modules[key.module].1,
                Kind::Xor => &self.modules[2],
                _ => &self.modules[k],
            },
            "fs_main",
            wgpu::ColorTargetState {
                format: precision_format(self.options.precision),
                blend: crate::rules::blend_state(key.blend),
                write_mask: wgpu::ColorWrites::from_bits_truncate(u32::from(key.mask.0)),
            },
        );
        self.pipelines.insert(key, pipeline);
    }

    /// Bounded caches: a long-lived machine that meets ever new combiner shapes
    /// starts them afresh (the program compiled last holds none of them by then).
    fn trim_caches(&mut self) {
        let limit = self.cache_limit;
        if self.combiner_modules.len() > limit || self.pipelines.len() > limit {
            self.combiner_modules.clear();
            self.pipelines.clear();
        }
    }

    /// The program's textures and the two framebuffers, as surfaces, with their views.
    fn surfaces(&self, program: &Program) -> Result<(Vec<wgpu::Texture>, Vec<wgpu::TextureView>)> {
        let (w, h) = (program.width(), program.height());
        let labels: Vec<String> = program
            .textures()
            .iter()
            .map(|t| format!("mpnoise texture {}", t.name))
            .chain((0..2).map(|k| format!("mpnoise framebuffer {k}")))
            .collect();
        let format = precision_format(self.options.precision);
        let surfaces = labels
            .iter()
            .map(|l| self.ctx.create_texture_as(l, w, h, format))
            .collect::<Result<Vec<_>>>()?;
        let views = surfaces
            .iter()
            .zip(&labels)
            .map(|(t, l)| {
                t.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(&format!("{l} view")),
                    ..Default::default()
                })
            })
            .collect();
        Ok((surfaces, views))
    }

    /// [`GpuError::SecondTexture`] for a program whose draws read two textures on an
    /// adapter whose second texture reads the first.
    fn check_second_texture(&self, lowered: &Lowered) -> Result<()> {
        let two_textures = lowered.steps.iter().any(|s| {
            matches!(
                s,
                LoweredStep::Draw(d) if matches!(d.shade, Shade::Combine { tex1: Some(_), .. })
                    || d.blend == Blend::Xor
            )
        });
        if two_textures && !self.facts(&self.ctx)?.second_texture {
            return Err(GpuError::SecondTexture {
                adapter: self.ctx.adapter_name().to_string(),
            }
            .into());
        }
        Ok(())
    }

    /// The bind group of a draw of `kind` reading surfaces `src` and `tex1`, its
    /// parameters in `params` (at the draw's dynamic offset).
    fn bind_group(
        &self,
        kind: Kind,
        views: &[wgpu::TextureView],
        (src, tex1): (usize, Option<usize>),
        params: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let size = match kind {
            Kind::Transfer | Kind::Xor => size_of::<DrawParams>(),
            Kind::Lookup => size_of::<LookupParams>(),
            Kind::Combine => size_of::<CombinerParams>(),
        };
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&views[src]),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: params,
                    offset: 0,
                    size: wgpu::BufferSize::new(size as u64),
                }),
            },
        ];
        if let Some(t) = tex1 {
            entries.push(wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&views[t]),
            });
        }
        self.ctx
            .device()
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("mpnoise draw bind group"),
                layout: &self.layouts[kind as usize],
                entries: &entries,
            })
    }

    /// The pipeline of draw `d` of `program`, made when first needed.
    fn draw_pipeline(&mut self, program: &Program, d: &Draw, kind: Kind) -> PipelineKey {
        let module = match d.shade {
            Shade::Combine { combiner, tex1 } => self.combiner_module(
                &program.combiners()[usize::from(combiner.0)],
                tex1.is_some(),
            ),
            _ => 0,
        };
        let key = PipelineKey {
            kind,
            blend: d.blend,
            mask: d.mask,
            module,
        };
        self.pipeline(key);
        key
    }

    fn compile(&mut self, program: &Program) -> Result<Compiled> {
        self.trim_caches();
        let ctx = self.ctx.clone();
        let lowered = lower(program);
        self.check_second_texture(&lowered)?;
        let merge = match self.options.grouping {
            PassGrouping::Merged => true,
            PassGrouping::OnePerOp => false,
            PassGrouping::Auto => self.facts(&ctx)?.merge_draws,
        };
        let (surfaces, views) = self.surfaces(program)?;
        let align = u64::from(ctx.device().limits().min_uniform_buffer_offset_alignment);
        let (params, offsets) = draw_params(program, &lowered, align);
        let params_buffer = ctx.device().create_buffer(&wgpu::BufferDescriptor {
            label: Some("mpnoise draw parameters"),
            size: params.len() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut at = Surfaces::new(program.textures().len());
        let mut steps = Vec::with_capacity(lowered.steps.len());
        let mut bind_groups = Vec::new();
        let mut draw = 0usize;
        for step in &lowered.steps {
            let d = match *step {
                LoweredStep::Clear(color) => {
                    if at.shared {
                        at.move_fb(false, &mut steps);
                    }
                    let c = |i: usize| f64::from(color[i]) / 255.0;
                    let (r, g, b, a) = (c(0), c(1), c(2), c(3));
                    let clear = Some(wgpu::Color { r, g, b, a });
                    steps.push(Step::Pass {
                        fb: at.fb,
                        clear,
                        draws: Vec::new(),
                    });
                    continue;
                }
                LoweredStep::Save(dst) if self.options.render_to_texture => {
                    at.phys[usize::from(dst.0)] = at.fb;
                    at.shared = true;
                    continue;
                }
                LoweredStep::Save(dst) => {
                    let to = at.phys[usize::from(dst.0)];
                    steps.push(Step::Copy { from: at.fb, to });
                    continue;
                }
                LoweredStep::Draw(d) => d,
            };
            let sources = at.draw_sources(&d, &mut steps);
            let kind = kind_of(&d);
            bind_groups.push(self.bind_group(kind, &views, sources, &params_buffer));
            let cmd = DrawCmd {
                key: self.draw_pipeline(program, &d, kind),
                bind_group: bind_groups.len() - 1,
                offset: offsets[draw],
            };
            push_draw(&mut steps, at.fb, cmd, merge);
            draw += 1;
        }
        ctx.queue().write_buffer(&params_buffer, 0, &params);
        Ok(Compiled {
            program: program.clone(),
            surfaces,
            views,
            bind_groups,
            steps,
            final_fb: at.fb,
            final_textures: at.phys,
            _params: params_buffer,
        })
    }

    fn record(&self, c: &Compiled) -> wgpu::CommandBuffer {
        let mut encoder =
            self.ctx
                .device()
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("mpnoise program encoder"),
                });
        for step in &c.steps {
            match step {
                Step::Pass { fb, clear, draws } => {
                    let load = clear.map_or(wgpu::LoadOp::Load, wgpu::LoadOp::Clear);
                    let mut pass = begin_pass(&mut encoder, "mpnoise pass", &c.views[*fb], load);
                    for d in draws {
                        pass.set_pipeline(&self.pipelines[&d.key]);
                        pass.set_bind_group(0, &c.bind_groups[d.bind_group], &[d.offset]);
                        pass.draw(0..3, 0..1);
                    }
                }
                Step::Copy { from, to } => {
                    copy(&mut encoder, &c.surfaces[*from], &c.surfaces[*to]);
                }
            }
        }
        encoder.finish()
    }
}

/// The bytes of a texture's one mip level.
pub(crate) fn texture_bytes(t: &wgpu::Texture) -> u64 {
    let texel = t.format().block_copy_size(None).unwrap_or(4);
    u64::from(t.width()) * u64::from(t.height()) * u64::from(texel)
}

/// The whole of `src` into `dst` (one size): the explicit copy of every save.
fn copy(encoder: &mut wgpu::CommandEncoder, src: &wgpu::Texture, dst: &wgpu::Texture) {
    encoder.copy_texture_to_texture(
        src.as_image_copy(),
        dst.as_image_copy(),
        extent(src.width(), src.height()),
    );
}

pub(crate) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    view: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPass<'e> {
    let attachments = [Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load,
            store: wgpu::StoreOp::Store,
        },
    })];
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

impl Machine for GpuMachine {
    fn memory_bytes(&self) -> u64 {
        self.compiled.as_ref().map_or(0, |c| {
            c.surfaces.iter().map(texture_bytes).sum::<u64>() + c._params.size()
        })
    }

    fn describe(&self) -> String {
        format!("gpu ({})", self.ctx.adapter_name())
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        // A rejected run leaves nothing to read, not the previous run's bytes.
        self.ran = false;
        check_run(program, inputs)?;
        self.ctx.check_size(program.width(), program.height())?;
        let ctx = self.ctx.clone();
        let two_textures = program
            .ops()
            .iter()
            .any(|op| matches!(op, crate::pass::Op::Combine { tex1: Some(_), .. }));
        if matches!(self.facts, FactsFrom::Probe(_))
            && (self.options.grouping == PassGrouping::Auto || two_textures)
        {
            // Learnt before the run's scope: a compile reads the facts, and on OpenGL
            // a scope holds the device's turn, which another thread's probe needs.
            self.facts(&ctx)?;
        }
        ctx.scoped("program run", || -> Result<()> {
            if self.compiled.as_ref().map(|c| &c.program) != Some(program) {
                self.compiled = None;
                self.compiled = Some(self.compile(program)?);
            }
            let c = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
            for (tex, image) in program.inputs().into_iter().zip(inputs) {
                ctx.upload(&c.surfaces[usize::from(tex.0)], image.rgba())?;
            }
            let commands = self.record(c);
            ctx.queue().submit([commands]);
            Ok(())
        })??;
        self.ran = true;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.ctx.wait()
    }

    fn read(&mut self, target: Target) -> Result<Image> {
        let texture = self.target_texture(target)?;
        let (w, h) = (texture.width(), texture.height());
        if self.options.precision == Precision::Unorm8 {
            return Image::new(w, h, self.ctx.read_texture(texture)?);
        }
        // Float targets: each value stored as the nearest byte.
        let bytes = self
            .read_values(target)?
            .iter()
            .flatten()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round_ties_even() as u8)
            .collect();
        Image::new(w, h, bytes)
    }
}
