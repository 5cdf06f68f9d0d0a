//! The fused GPU machine: see [`FusedGpu`].

use super::context::{extent, Context, FORMAT};
use super::shaders;
use crate::machine::{check_run, Machine, Target};
use crate::pass::fuse::{output_targets, Data, Form, FusedProgram, Inst, Ramp, Ref, Shape};
use crate::pass::{Image, Program, TexId};
use crate::rules::Rules;
use crate::wgsl::Spelling;
use crate::Result;
use crate::{GpuError, ProgramError};
use std::fmt::Write;

/// Where a [`FusedGpu`] keeps its tables. The bytes are the same in each; the speed is
/// not: on llvmpipe a fragment shader's loads at per-texel indices run about six times
/// faster from a uniform buffer than from a storage buffer (the hand-written SGI
/// shader of `benches/common/bare_sgi.rs`, 1024x1024, 14 ms against 82 ms), while on a
/// GPU a uniform buffer read at indices that differ across a warp is serialized by
/// its constant cache, so a storage buffer serves there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TableMemory {
    /// One `R8Uint` texture, a table a row: every adapter has it.
    Texture,
    /// One storage buffer, four bytes a word, the lookups that share an index in one
    /// word.
    Storage,
    /// The storage buffer's words in one uniform buffer, where they fit its limit.
    Uniform,
}

impl TableMemory {
    /// The default for an adapter: a uniform buffer on a CPU adapter, a storage buffer
    /// on a GPU.
    pub fn for_adapter(info: &wgpu::AdapterInfo) -> TableMemory {
        match info.device_type {
            wgpu::DeviceType::Cpu => TableMemory::Uniform,
            _ => TableMemory::Storage,
        }
    }

    /// Whether the tables are words in a buffer (storage or uniform).
    fn words(self) -> bool {
        self != TableMemory::Texture
    }
}

/// The WGSL of a plan: `shaders/fused.wgsl` with its declarations and body generated,
/// after `common.wgsl`, for a program of `inputs` inputs, every lookup a table read,
/// its tables in `memory`.
#[cfg(test)]
fn fused_source(plan: &FusedProgram, inputs: usize, memory: TableMemory) -> String {
    specialized_source(
        plan,
        inputs,
        memory,
        (&vec![Form::Table; plan.lookup_count()], &[]),
    )
}

/// The WGSL of a plan, each lookup emitted in its run's [`Form`] (`forms`, one per
/// lookup table: [`Data::forms`]): an identity is its operand, a constant a literal
/// (so the shader compiler drops what only it fed, such as a corner of weight 0), a
/// multiply by a constant byte the rules' multiply by a value read once per texel
/// from the table's row (which the upload fills with the constant). With the tables
/// in a buffer, the lookups that share an index share one word read: up to four
/// tables interleaved, a byte each ([`word_groups`]). Each var with a ramp (`ramps`,
/// one per [`FusedProgram::vars`], or none) is computed from the fragment's position instead
/// of read from its input: a slice's `tex_s` and `tex_t`.
pub(crate) fn specialized_source(
    plan: &FusedProgram,
    inputs: usize,
    memory: TableMemory,
    (forms, ramps): (&[Form], &[Option<Ramp>]),
) -> String {
    let (uniform_row, table2_row) = rows(plan);
    let groups = word_groups(plan);
    let word_base = 64 * table_rows(plan);
    let word_loaded = vec![false; groups.len()];
    let mut decl = String::new();
    for k in 1..inputs {
        let _ = writeln!(
            decl,
            "@group(0) @binding({}) var in{k}: texture_2d<f32>;",
            k + 1
        );
    }
    let _ = writeln!(decl, "struct Out {{");
    for o in 0..plan.outputs().len() {
        let _ = writeln!(decl, "    @location({o}) o{o}: vec4<f32>,");
    }
    let _ = writeln!(decl, "}}");
    // The rules' byte arithmetic, as the soft machine runs it (`fb`).
    decl.push_str(crate::rules::BLEND_BYTES_WGSL);
    if let Some(mul255) = plan.rules().multiply().mul255_wgsl() {
        decl.push_str(mul255);
    }
    let mut body = String::new();
    let mut loaded = vec![false; inputs];
    for (i, &v) in plan.vars().iter().enumerate() {
        if let Some(ramp) = ramps.get(i).copied().flatten() {
            let (axis, k) = match ramp {
                Ramp::X(k) => ("x", k),
                Ramp::Y(k) => ("y", k),
            };
            let _ = writeln!(body, "    let v{v} = (u32(p.{axis}) + {k}u) & 255u;");
            continue;
        }
        let p = usize::from(v) / 4;
        if !std::mem::replace(&mut loaded[p], true) {
            let tex = if p == 0 {
                "src".to_owned()
            } else {
                format!("in{p}")
            };
            let _ = writeln!(body, "    let t{p} = textureLoad({tex}, p, 0);");
        }
        let c = ["x", "y", "z", "w"][usize::from(v) % 4];
        let _ = writeln!(body, "    let v{v} = byte(t{p}.{c});");
    }
    let mut spell = FusedSpelling {
        uniform_row,
        table2_row,
        words: memory.words().then_some((word_base, groups, word_loaded)),
    };
    let live = plan.live(forms);
    let combiners = crate::wgsl::emit_insts(plan, (forms, &live), &mut spell, &mut body);
    let outs: Vec<String> = plan
        .outputs()
        .iter()
        .map(|o| {
            let c: Vec<String> = o
                .iter()
                .map(|&r| format!("to_unit({})", spell.operand(r)))
                .collect();
            format!("vec4<f32>({})", c.join(", "))
        })
        .collect();
    let _ = write!(body, "    return Out({});", outs.join(", "));
    decl.push_str(&crate::wgsl::combiner_fns(plan, &combiners));
    let mut source = shaders::replace_region(shaders::FUSED, "DECLARATIONS", &decl);
    match memory {
        TableMemory::Texture => {}
        TableMemory::Storage => {
            source = shaders::replace_region(
                &source,
                "TABLES",
                &format!("{STORAGE_TABLES}{WORD_TABLES}"),
            );
        }
        TableMemory::Uniform => {
            let vectors = table_words(plan) / 4;
            source = shaders::replace_region(
                &source,
                "TABLES",
                &format!("{}{WORD_TABLES}", uniform_tables(vectors)),
            );
        }
    }
    shaders::module_source(&shaders::replace_region(&source, "BODY", &body))
}

/// How the fused shader reads its operands and tables: uniforms and byte rows from
/// the tables, lookups that share an index from one word where the tables are words.
struct FusedSpelling {
    uniform_row: u32,
    table2_row: u32,
    /// Where the tables are words: the first group's word, the groups, and which
    /// groups' words the body has read.
    words: Option<(u32, Vec<Vec<u32>>, Vec<bool>)>,
}

impl crate::wgsl::Spelling for FusedSpelling {
    fn operand(&self, r: Ref) -> String {
        match r {
            Ref::Var(v) => format!("v{v}"),
            Ref::Uniform(k) => format!("lut({}u, {}u)", self.uniform_row + k / 256, k % 256),
            Ref::Inst(k) => format!("x{k}"),
        }
    }

    fn lookup(&mut self, table: u32, x: Ref, body: &mut String) -> String {
        let x = self.operand(x);
        let Some((word_base, groups, loaded)) = &mut self.words else {
            return format!("lut({table}u, {x})");
        };
        let (g, j) = groups
            .iter()
            .enumerate()
            .find_map(|(g, m)| m.iter().position(|&k| k == table).map(|j| (g, j)))
            .unwrap_or_default();
        if !std::mem::replace(&mut loaded[g], true) {
            let _ = writeln!(
                body,
                "    let w{g} = word({}u + {x});",
                *word_base + 256 * g as u32
            );
        }
        format!("((w{g} >> {}u) & 255u)", 8 * j)
    }

    fn modulate(&self, table: u32, x: &str, _: u8) -> String {
        // The constant is read at run time, so runs that differ in it share a shader.
        format!("mul255({x}, lut({table}u, 0u))")
    }

    fn table2(&self, table: u32, s: &str, d: &str) -> String {
        format!("lut({}u + {s}, {d})", self.table2_row + 256 * table)
    }
}

/// The tables as a storage buffer: the texture's bytes, row by row, four a word, then
/// the word groups.
const STORAGE_TABLES: &str = "@group(0) @binding(1) var<storage, read> tables: array<u32>;

fn word(i: u32) -> u32 {
    return tables[i];
}
";

/// The same words in a uniform buffer of `vectors` vectors (a uniform array's stride
/// is 16 bytes, so four words a vector).
fn uniform_tables(vectors: u32) -> String {
    format!(
        "@group(0) @binding(1) var<uniform> tables: array<vec4<u32>, {vectors}>;

fn word(i: u32) -> u32 {{
    return tables[i >> 2u][i & 3u];
}}
"
    )
}

/// A byte of the table rows, from the words.
const WORD_TABLES: &str = "
fn lut(row: u32, x: u32) -> u32 {
    let i = row * 256u + x;
    return (word(i >> 2u) >> ((i & 3u) * 8u)) & 255u;
}
";

/// The words of a plan's tables in a buffer: the byte rows, four a word, then 256
/// words per word group.
fn table_words(plan: &FusedProgram) -> u32 {
    64 * table_rows(plan) + 256 * word_groups(plan).len() as u32
}

/// Where the tables live.
#[derive(Debug)]
enum Tables {
    /// An `R8Uint` texture, a table a row.
    Texture(wgpu::Texture),
    /// A storage buffer of the same bytes.
    Buffer(wgpu::Buffer),
}

/// The rows of the tables texture where the uniforms and the two-byte tables start.
/// The lookup tables in groups of at most four that read the same index, in the
/// order the body first reads them: each group is 256 words, entry `x` holding the
/// group's tables at `x`, a byte each (the first lowest), after the byte rows.
pub(crate) fn word_groups(plan: &FusedProgram) -> Vec<Vec<u32>> {
    let mut groups: Vec<(Ref, Vec<u32>)> = Vec::new();
    for inst in plan.insts() {
        if let Inst::Lookup { table, x } = *inst {
            match groups.iter_mut().find(|(r, m)| *r == x && m.len() < 4) {
                Some((_, m)) => m.push(table),
                None => groups.push((x, vec![table])),
            }
        }
    }
    groups.into_iter().map(|(_, m)| m).collect()
}

/// The byte rows of a plan's tables: lookups, uniforms, two-byte tables (at least 1).
fn table_rows(plan: &FusedProgram) -> u32 {
    let (_, table2_row) = rows(plan);
    (table2_row + 256 * plan.table2_count() as u32).max(1)
}

fn rows(plan: &FusedProgram) -> (u32, u32) {
    let lookups = plan.lookup_count() as u32;
    let uniform_rows = (plan.uniform_count() as u32).div_ceil(256);
    (lookups, lookups + uniform_rows)
}

/// Parses and validates generated WGSL with naga; an error quotes the line it is on.
pub fn validate_wgsl(source: &str) -> Result<()> {
    let quote = |offset: Option<usize>, message: String| {
        let (line, text) = match offset {
            Some(o) => {
                let line = source[..o.min(source.len())].matches('\n').count();
                (
                    line + 1,
                    source.lines().nth(line).unwrap_or("").trim().to_owned(),
                )
            }
            None => (0, String::new()),
        };
        GpuError::FusedShader {
            line,
            text,
            message,
        }
    };
    let module = naga::front::wgsl::parse_str(source).map_err(|e| {
        let offset = e
            .labels()
            .next()
            .map(|(span, _)| span.to_range().map_or(0, |r| r.start));
        quote(offset, e.message().to_owned())
    })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| {
        let offset = e
            .spans()
            .next()
            .and_then(|(span, _)| span.to_range())
            .map(|r| r.start);
        quote(offset, e.as_inner().to_string())
    })?;
    Ok(())
}

#[derive(Debug)]
struct Compiled {
    program: Program,
    plan: FusedProgram,
    /// The uniform values and the vars' ramps the tables and pipeline were made for.
    data: Option<PreparedFor>,
    memory: TableMemory,
    pipeline_layout: wgpu::PipelineLayout,
    /// The pipeline and the [`Form::key`]s and ramps it was generated for.
    pipeline: Option<(PipelineKey, wgpu::RenderPipeline)>,
    bind_group: wgpu::BindGroup,
    inputs: Vec<wgpu::Texture>,
    tables: Tables,
    table_rows: u32,
    outputs: Vec<(Option<TexId>, wgpu::Texture)>,
    /// A view of each output, made once.
    output_views: Vec<wgpu::TextureView>,
    /// What each input texture holds (empty: not uploaded yet).
    uploaded: Vec<Vec<u8>>,
}

/// The uniform values and vars' ramps a run's tables and pipeline were made for.
type PreparedFor = (Vec<Option<u8>>, Vec<Option<Ramp>>);

/// What a specialized shader is generated for: its tables' forms' keys and its vars'
/// ramps.
type PipelineKey = (Vec<Form>, Vec<Option<Ramp>>);

/// The most shader pipelines a [`FusedGpu`] keeps between programs (the oldest goes
/// first).
pub const PIPELINE_CACHE: usize = 64;

/// What a [`FusedGpu`] keeps between programs: bind group layouts by (inputs,
/// table memory), and pipelines by (source, outputs, inputs, table memory).
#[derive(Debug, Default)]
struct Cache {
    layouts: Vec<(
        (usize, TableMemory),
        (wgpu::BindGroupLayout, wgpu::PipelineLayout),
    )>,
    pipelines: Vec<((String, usize, usize, TableMemory), wgpu::RenderPipeline)>,
}

/// Runs pass programs fused into one draw on a GPU: a whole program as one WGSL fragment shader, byte for byte the
/// multipass run of the same rules.
///
/// The program is fused into a [`FusedProgram`] (see [`fuse`](crate::pass::fuse)) and the plan
/// written as straight-line WGSL from the template `shaders/fused.wgsl`: one `let`
/// per instruction, all in `u32` arithmetic on bytes, the tables in one buffer or
/// texture ([`TableMemory`]: by default a uniform buffer on a CPU adapter, a storage
/// buffer on a GPU, a texture where neither serves), filled per run. One draw computes every output (a colour target each,
/// written as exactly `n / 255`); nothing else is stored. The generated source is
/// validated by naga before a pipeline is made ([`GpuError::FusedShader`] quotes the
/// offending line).
///
/// A fragment stage rather than a compute one: it runs on every backend the crate
/// supports (OpenGL 3.3 has no compute shaders), and its outputs are ordinary
/// textures an application can sample.
#[derive(Debug)]
pub struct FusedGpu {
    ctx: Context,
    rules: Rules,
    memory: TableMemory,
    compiled: Option<Compiled>,
    cache: std::sync::Mutex<Cache>,
    ran: bool,
}

impl Drop for FusedGpu {
    fn drop(&mut self) {
        self.ctx.release(self.compiled.take());
    }
}

impl FusedGpu {
    /// A fused machine on `ctx` with the adapter's probed rules, so its bytes are
    /// the multipass [`GpuMachine`](super::GpuMachine)'s on the same adapter.
    /// [`GpuError::SecondTexture`] where the adapter reads every texture through the
    /// first binding (a fused shader reads at least two).
    ///
    /// The probe's rules may be named or measured. Where it found none,
    /// [`GpuError::UnmatchedRules`] says so: name a rule set ([`FusedGpu::checked`]).
    pub fn new(ctx: &Context) -> Result<Self> {
        let rules = ctx.probe()?.rules()?;
        Self::checked(ctx, rules)
    }

    /// A fused machine on `ctx` computing what an adapter with `rules` would, on any
    /// adapter: its integer arithmetic uses none of the hardware's blending, and it
    /// needs only that the adapter reads and stores exact bytes exactly (the probe
    /// checks every byte: [`GpuError::InexactBytes`] otherwise) and binds a second
    /// texture ([`GpuError::SecondTexture`]).
    pub fn checked(ctx: &Context, rules: Rules) -> Result<Self> {
        let probe = ctx.probe()?;
        if !probe.second_texture {
            return Err(GpuError::SecondTexture {
                adapter: ctx.adapter_name().to_string(),
            }
            .into());
        }
        if !probe.inexact_bytes.is_empty() {
            return Err(GpuError::InexactBytes {
                adapter: probe.adapter.clone(),
                why: probe.inexact_bytes.join("; "),
            }
            .into());
        }
        Ok(Self::with_rules(ctx, rules))
    }

    /// A fused machine on `ctx` computing what an adapter with `rules` would, unchecked
    /// ([`FusedGpu::checked`] checks the adapter first).
    pub fn with_rules(ctx: &Context, rules: Rules) -> Self {
        Self {
            ctx: ctx.clone(),
            rules,
            memory: TableMemory::for_adapter(&ctx.device().adapter_info()),
            compiled: None,
            cache: Default::default(),
            ran: false,
        }
    }

    /// The same machine keeping its tables in `memory` where the adapter allows it: a
    /// uniform buffer where the tables fit its binding limit, else a storage buffer
    /// where the adapter has them, else a texture. The bytes are the same.
    pub fn tables(mut self, memory: TableMemory) -> Self {
        self.memory = memory;
        self.ctx.release(self.compiled.take());
        self
    }

    /// Where the last run's tables were (`None` before a run).
    pub fn table_memory(&self) -> Option<TableMemory> {
        self.compiled.as_ref().map(|c| c.memory)
    }

    /// The rules it computes.
    pub fn rules(&self) -> &Rules {
        &self.rules
    }

    /// The plan of the last run, if any.
    pub fn plan(&self) -> Option<&FusedProgram> {
        self.compiled.as_ref().map(|c| &c.plan)
    }

    /// The texture an output of the last run was drawn into: the application can
    /// sample it or copy it without a readback.
    pub fn texture(&self, target: Target) -> Option<&wgpu::Texture> {
        let want = match target {
            Target::Framebuffer => None,
            Target::Texture(t) => Some(t),
        };
        self.compiled
            .as_ref()
            .filter(|_| self.ran)?
            .outputs
            .iter()
            .find(|(t, _)| *t == want)
            .map(|(_, tex)| tex)
    }

    /// [`ProgramError::FusedTooLarge`] where the program's outputs or inputs exceed
    /// the adapter's colour targets or textures per shader.
    fn check_bindings(&self, outputs: usize, inputs: usize) -> Result<()> {
        let limits = self.ctx.device().limits();
        if outputs > limits.max_color_attachments as usize
            || inputs + 1 > limits.max_sampled_textures_per_shader_stage as usize
        {
            return Err(ProgramError::FusedTooLarge {
                what: format!(
                    "{outputs} outputs and {inputs} inputs (the adapter allows {} colour targets and {} textures per shader)",
                    limits.max_color_attachments,
                    limits.max_sampled_textures_per_shader_stage
                ),
            }.into());
        }
        Ok(())
    }

    /// Where `plan`'s tables go on this adapter (the machine's choice where it fits
    /// the limits, else the next that does), their texture rows and their bytes.
    fn table_memory_for(&self, plan: &FusedProgram) -> Result<(TableMemory, u32, u64)> {
        let limits = self.ctx.device().limits();
        let table_rows = table_rows(plan);
        let word_bytes = 4 * u64::from(table_words(plan));
        let has_storage = limits.max_storage_buffers_per_shader_stage > 0
            && word_bytes <= limits.max_storage_buffer_binding_size;
        let memory = match self.memory {
            TableMemory::Uniform if word_bytes <= limits.max_uniform_buffer_binding_size => {
                TableMemory::Uniform
            }
            TableMemory::Uniform | TableMemory::Storage if has_storage => TableMemory::Storage,
            _ => TableMemory::Texture,
        };
        if memory.words() {
            return Ok((memory, table_rows, word_bytes));
        }
        if table_rows > limits.max_texture_dimension_2d {
            return Err(ProgramError::FusedTooLarge {
                what: format!(
                    "{table_rows} table rows (the adapter allows {})",
                    limits.max_texture_dimension_2d
                ),
            }
            .into());
        }
        Ok((memory, table_rows, u64::from(table_rows) * 256))
    }

    /// The bind group layout of `inputs` textures and tables in `memory` (binding 0
    /// the first input, 1 the tables, the other inputs after them) and its pipeline
    /// layout, made once per pair and kept.
    fn layouts(
        &self,
        inputs: usize,
        memory: TableMemory,
    ) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
        let key = (inputs, memory);
        let mut cache = self.cache();
        if let Some((_, l)) = cache.layouts.iter().find(|(k, _)| *k == key) {
            return l.clone();
        }
        let texture = |sample_type| wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        };
        let buffer = |ty| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let entries: Vec<wgpu::BindGroupLayoutEntry> = (0..inputs.max(1) as u32 + 1)
            .map(|binding| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: match (binding, memory) {
                    (1, TableMemory::Storage) => {
                        buffer(wgpu::BufferBindingType::Storage { read_only: true })
                    }
                    (1, TableMemory::Uniform) => buffer(wgpu::BufferBindingType::Uniform),
                    (1, TableMemory::Texture) => texture(wgpu::TextureSampleType::Uint),
                    _ => texture(wgpu::TextureSampleType::Float { filterable: false }),
                },
                count: None,
            })
            .collect();
        let device = self.ctx.device();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mpnoise fused bind group layout"),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mpnoise fused pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        cache
            .layouts
            .push((key, (layout.clone(), pipeline_layout.clone())));
        (layout, pipeline_layout)
    }

    /// The tables' buffer or texture, `bytes` long (`rows` rows of a texture).
    fn make_tables(&self, memory: TableMemory, rows: u32, bytes: u64) -> Tables {
        let device = self.ctx.device();
        if !memory.words() {
            return Tables::Texture(device.create_texture(&wgpu::TextureDescriptor {
                label: Some("mpnoise fused tables"),
                size: extent(256, rows),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R8Uint,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            }));
        }
        let usage = match memory {
            TableMemory::Uniform => wgpu::BufferUsages::UNIFORM,
            _ => wgpu::BufferUsages::STORAGE,
        };
        Tables::Buffer(device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mpnoise fused tables"),
            size: bytes,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }))
    }

    /// The bind group of `inputs` (binding 0 and from 2) and `tables` (binding 1).
    fn bind_group(
        &self,
        layout: &wgpu::BindGroupLayout,
        inputs: &[wgpu::Texture],
        tables: &Tables,
    ) -> wgpu::BindGroup {
        let views: Vec<wgpu::TextureView> = inputs
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let table_view = match tables {
            Tables::Texture(t) => Some(t.create_view(&Default::default())),
            Tables::Buffer(_) => None,
        };
        let entries: Vec<wgpu::BindGroupEntry> = (0..views.len() + 1)
            .map(|binding| wgpu::BindGroupEntry {
                binding: binding as u32,
                resource: match (binding, tables, &table_view) {
                    (0, ..) => wgpu::BindingResource::TextureView(&views[0]),
                    (1, Tables::Buffer(b), _) => b.as_entire_binding(),
                    (1, _, Some(v)) => wgpu::BindingResource::TextureView(v),
                    (b, ..) => wgpu::BindingResource::TextureView(&views[b - 1]),
                },
            })
            .collect();
        self.ctx
            .device()
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("mpnoise fused bind group"),
                layout,
                entries: &entries,
            })
    }

    fn compile(&self, program: &Program, shape: &Shape) -> Result<Compiled> {
        let ctx = &self.ctx;
        let plan = FusedProgram::new(program, &self.rules, shape)?;
        let inputs = program.inputs().len();
        let targets = output_targets(program);
        self.check_bindings(targets.len(), inputs)?;
        let (memory, table_rows, table_bytes) = self.table_memory_for(&plan)?;
        let (w, h) = (program.width(), program.height());
        ctx.scoped("fused program setup", || {
            let (layout, pipeline_layout) = self.layouts(inputs, memory);
            // A program of no inputs binds one texel in binding 0.
            let input_textures = (0..inputs.max(1))
                .map(|k| {
                    let name = program
                        .inputs()
                        .get(k)
                        .map_or("none".to_owned(), |&t| program.name(t).to_owned());
                    let (tw, th) = if k < inputs { (w, h) } else { (1, 1) };
                    ctx.create_texture(&format!("mpnoise fused input {name}"), tw, th)
                })
                .collect::<Result<Vec<_>>>()?;
            let tables = self.make_tables(memory, table_rows, table_bytes);
            let outputs = targets
                .iter()
                .map(|&t| {
                    let name = t.map_or("framebuffer", |t| program.name(t));
                    let label = format!("mpnoise fused output {name}");
                    Ok((t, ctx.create_texture(&label, w, h)?))
                })
                .collect::<Result<Vec<_>>>()?;
            let bind_group = self.bind_group(&layout, &input_textures, &tables);
            Ok(Compiled {
                program: program.clone(),
                data: None,
                plan,
                memory,
                pipeline_layout,
                pipeline: None,
                bind_group,
                inputs: input_textures,
                tables,
                table_rows,
                output_views: outputs
                    .iter()
                    .map(|(_, t)| t.create_view(&Default::default()))
                    .collect(),
                outputs,
                uploaded: vec![Vec::new(); inputs],
            })
        })?
    }

    /// The pipeline of the shader specialized for `forms` ([`specialized_source`]).
    /// Kept between programs, bounded by [`PIPELINE_CACHE`]: a machine that alternates
    /// between programs makes each shader once.
    fn pipeline(
        &self,
        c: &Compiled,
        forms: &[Form],
        ramps: &[Option<Ramp>],
    ) -> Result<wgpu::RenderPipeline> {
        let source =
            specialized_source(&c.plan, c.program.inputs().len(), c.memory, (forms, ramps));
        let key = (source, c.outputs.len(), c.program.inputs().len(), c.memory);
        if let Some((_, p)) = self.cache().pipelines.iter().find(|(k, _)| *k == key) {
            return Ok(p.clone());
        }
        let pipeline = self.make_pipeline(c, &key.0)?;
        let mut cache = self.cache();
        if cache.pipelines.len() >= PIPELINE_CACHE {
            cache.pipelines.remove(0);
        }
        cache.pipelines.push((key, pipeline.clone()));
        Ok(pipeline)
    }

    fn cache(&self) -> std::sync::MutexGuard<'_, Cache> {
        self.cache
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// How many pipelines the machine keeps now.
    pub fn pipeline_count(&self) -> usize {
        self.cache().pipelines.len()
    }

    fn make_pipeline(&self, c: &Compiled, source: &str) -> Result<wgpu::RenderPipeline> {
        validate_wgsl(source)?;
        let device = self.ctx.device();
        self.ctx.scoped("fused pipeline", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("mpnoise fused shader"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            let targets_state: Vec<Option<wgpu::ColorTargetState>> = c
                .outputs
                .iter()
                .map(|_| {
                    Some(wgpu::ColorTargetState {
                        format: FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })
                })
                .collect();
            shaders::fullscreen_pipeline_targets(
                device,
                "mpnoise fused pipeline",
                Some(&c.pipeline_layout),
                &module,
                "fs_main",
                &targets_state,
            )
        })
    }

    fn upload_tables(&self, c: &Compiled, data: &Data, forms: &[Form]) -> Result<()> {
        let (uniform_row, table2_row) = rows(&c.plan);
        let rows_total = c.table_rows as usize;
        let groups = if c.memory.words() {
            word_groups(&c.plan)
        } else {
            Vec::new()
        };
        let mut bytes = vec![0u8; 256 * rows_total + 1024 * groups.len()];
        for (k, t) in data.lookups.iter().enumerate() {
            let row = &mut bytes[256 * k..256 * (k + 1)];
            match forms.get(k) {
                // The shader reads the constant from the row.
                Some(Form::Modulate(c)) => row.fill(*c),
                _ => row.copy_from_slice(t),
            }
        }
        for (g, members) in groups.iter().enumerate() {
            let words = &mut bytes[256 * rows_total + 1024 * g..][..1024];
            for (j, &k) in members.iter().enumerate() {
                for (x, &v) in data.lookups[k as usize].iter().enumerate() {
                    words[4 * x + j] = v;
                }
            }
        }
        let u0 = 256 * uniform_row as usize;
        bytes[u0..u0 + data.uniforms.len()].copy_from_slice(&data.uniforms);
        for t in 0..c.plan.table2_count() {
            let at = 256 * (table2_row as usize + 256 * t);
            bytes[at..at + 65536].copy_from_slice(c.plan.table2(t as u32));
        }
        self.ctx.scoped("fused tables upload", || match &c.tables {
            Tables::Texture(t) => self.ctx.queue().write_texture(
                t.as_image_copy(),
                &bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(256),
                    rows_per_image: Some(rows_total as u32),
                },
                extent(256, rows_total as u32),
            ),
            Tables::Buffer(b) => self.ctx.queue().write_buffer(b, 0, &bytes),
        })
    }
}

impl Machine for FusedGpu {
    fn memory_bytes(&self) -> u64 {
        use super::machine::texture_bytes;
        self.compiled.as_ref().map_or(0, |c| {
            let tables = u64::from(c.table_rows) * 256;
            c.inputs.iter().map(texture_bytes).sum::<u64>()
                + c.outputs.iter().map(|(_, t)| texture_bytes(t)).sum::<u64>()
                + tables
        })
    }

    fn describe(&self) -> String {
        format!(
            "fused8 gpu ({}, {} rules)",
            self.ctx.adapter_name(),
            self.rules
        )
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        // A rejected run leaves nothing to read, not the previous run's bytes.
        self.ran = false;
        check_run(program, inputs)?;
        self.ctx.check_size(program.width(), program.height())?;
        let shape = Shape::of_images(inputs);
        let compiled = self.compiled.as_ref().map(|c| (&c.program, &c.plan));
        if crate::machine::fused::stale(compiled, program, &shape) {
            self.ctx.release(self.compiled.take());
            self.compiled = Some(self.compile(program, &shape)?);
        }
        let c = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
        let values = shape.values();
        let ramps: Vec<Option<Ramp>> = c
            .plan
            .vars()
            .iter()
            .map(|&v| shape.ramp(usize::from(v)))
            .collect();
        if c.data.as_ref().map(|(v, r)| (v, r)) != Some((&values, &ramps)) {
            let data = c.plan.prepare(&shape);
            let forms = data.forms(&self.rules);
            let keys: PipelineKey = (forms.iter().map(|f| f.key()).collect(), ramps.clone());
            let pipeline = match &c.pipeline {
                Some((k, _)) if *k == keys => None,
                _ => Some(self.pipeline(c, &forms, &ramps)?),
            };
            self.upload_tables(c, &data, &forms)?;
            if let Some(c) = self.compiled.as_mut() {
                c.data = Some((values, ramps.clone()));
                if let Some(p) = pipeline {
                    c.pipeline = Some((keys, p));
                }
            }
        }
        let c = self.compiled.as_mut().ok_or(ProgramError::NotRun)?;
        // Only inputs the shader reads (not those it computes), and only when they
        // changed.
        for (p, (tex, image)) in c.inputs.iter().zip(inputs).enumerate() {
            let read = (c.plan.vars().iter().zip(&ramps))
                .any(|(&v, r)| usize::from(v) / 4 == p && r.is_none());
            if read
                && c.uploaded
                    .get(p)
                    .is_none_or(|u| u.as_slice() != image.rgba())
            {
                self.ctx.upload(tex, image.rgba())?;
                if let Some(u) = c.uploaded.get_mut(p) {
                    u.clear();
                    u.extend_from_slice(image.rgba());
                }
            }
        }
        let c = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
        let (_, pipeline) = c.pipeline.as_ref().ok_or(ProgramError::NotRun)?;
        let ctx = &self.ctx;
        ctx.scoped("fused program run", || {
            let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = c
                .output_views
                .iter()
                .map(|view| {
                    Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            let mut encoder =
                ctx.device()
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("mpnoise fused encoder"),
                    });
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("mpnoise fused pass"),
                    color_attachments: &attachments,
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &c.bind_group, &[]);
                pass.draw(0..3, 0..1);
            }
            ctx.queue().submit([encoder.finish()]);
        })?;
        self.ran = true;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.ctx.wait()
    }

    fn read(&mut self, target: Target) -> Result<Image> {
        if !self.ran {
            return Err(ProgramError::NotRun.into());
        }
        let texture = self
            .texture(target)
            .ok_or_else(|| crate::machine::not_an_output(target))?;
        let rgba = self.ctx.read_texture(texture)?;
        Image::new(texture.width(), texture.height(), rgba)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pass::fuse::{Inst, Shape};
    use crate::programs::sgi::{self, SgiOptions};

    /// The generated shader is specialized per run: at an integer `r` four corners of
    /// eight drop out (identity and constant tables), at a fractional one the r
    /// weights' tables become multiplies; on the storage-buffer path the lookups that
    /// share an index share one word read: 6 reads per texel against 22 lookups.
    #[test]
    fn the_shader_is_specialized_per_run() {
        let p = sgi::program(64, 64, &SgiOptions::default()).unwrap();
        let reads = |src: &str| src.lines().filter(|l| l.starts_with("    let w")).count();
        let lut_calls = |src: &str| src.matches("lut(").count();
        for (r, want_identity, want_const, want_modulate) in [(0u8, 4, 4, 0), (77, 0, 0, 8)] {
            let inputs = sgi::slice_inputs(64, 64, r).unwrap();
            let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
            let shape = Shape::of(&rgba);
            let plan = FusedProgram::new(&p.program, &Rules::LAVAPIPE, &shape).unwrap();
            let lookups = plan
                .insts()
                .iter()
                .filter(|i| matches!(i, Inst::Lookup { .. }))
                .count();
            assert_eq!(lookups, 22);
            let forms = plan.prepare(&shape).forms(&Rules::LAVAPIPE);
            let count = |f: fn(&Form) -> bool| forms.iter().filter(|x| f(x)).count();
            assert_eq!(count(|f| *f == Form::Identity), want_identity, "r {r}");
            assert_eq!(count(|f| matches!(f, Form::Const(_))), want_const, "r {r}");
            assert_eq!(
                count(|f| matches!(f, Form::Modulate(_))),
                want_modulate,
                "r {r}"
            );
            let generic = fused_source(&plan, 3, TableMemory::Storage);
            let special = specialized_source(&plan, 3, TableMemory::Storage, (&forms, &[]));
            validate_wgsl(&special).unwrap();
            // The uniform buffer holds the same words: the same reads.
            let uniform = specialized_source(&plan, 3, TableMemory::Uniform, (&forms, &[]));
            validate_wgsl(&uniform).unwrap();
            assert_eq!(reads(&uniform), reads(&special), "r {r}");
            // 6 indices shared by the corners, and each corner's weighted product.
            assert_eq!(reads(&generic), 14, "r {r}");
            assert_eq!(reads(&special), 6, "r {r}");
            // The texture path: one lut() per table lookup left, plus the template's.
            let textured = specialized_source(&plan, 3, TableMemory::Texture, (&forms, &[]));
            let tables = count(|f| *f == Form::Table);
            assert_eq!(tables, 22 - want_identity - want_const - want_modulate);
            assert!(
                lut_calls(&textured) < lut_calls(&fused_source(&plan, 3, TableMemory::Texture))
                    || r != 0
            );
        }
    }

    /// A var that is a ramp is computed from the fragment's position: a slice's
    /// shader reads no input texture.
    #[test]
    fn ramps_replace_the_input_reads() {
        let p = sgi::program(64, 64, &SgiOptions::default()).unwrap();
        let inputs = sgi::slice_inputs(64, 64, 8).unwrap();
        let shape = Shape::of_images(&[&inputs[0], &inputs[1], &inputs[2]]);
        let plan = FusedProgram::new(&p.program, &Rules::LAVAPIPE, &shape).unwrap();
        let forms = plan.prepare(&shape).forms(&Rules::LAVAPIPE);
        let ramps: Vec<Option<Ramp>> = plan
            .vars()
            .iter()
            .map(|&v| shape.ramp(usize::from(v)))
            .collect();
        assert!(ramps.iter().all(Option::is_some), "{ramps:?}");
        let memory = TableMemory::Uniform;
        let with = specialized_source(&plan, 3, memory, (&forms, &ramps));
        let without = specialized_source(&plan, 3, memory, (&forms, &[]));
        validate_wgsl(&with).unwrap();
        assert_eq!(with.matches("textureLoad(").count(), 0);
        assert!(with.contains("(u32(p.x) + 0u) & 255u"), "{with}");
        assert!(with.contains("(u32(p.y) + 0u) & 255u"), "{with}");
        assert_eq!(without.matches("textureLoad(").count(), 2);
    }
}
