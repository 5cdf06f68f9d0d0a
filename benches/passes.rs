//! Passes per second of each op kind at 256x256, frames per second of the whole SGI
//! program at 64, 256 and 1024 square and of the register-combiner program at 256x256,
//! on the GPU and soft machines, and the GPU machine's overhead against bare wgpu loops
//! of the same passes (and, for the combiner program, the same copies).
//!
//! The planner's gain (`pruning`): the SGI program at an integer and a fractional r,
//! and the sphere scene's atlas, pruned and not. Volumes (`volumes`): samples per
//! second of a volume of slices on every 8-bit backend. Lanes (`lanes`): the fused CPU
//! machine on each SIMD lane width the CPU has. By hand (`bare_sgi`): the fused GPU
//! machine against the SGI program written as one WGSL shader by hand.
//!
//! The GPU benches run when an adapter exists (set `MPNOISE_REQUIRE_GPU=1` to fail
//! instead of skipping them). Each GPU iteration runs the program and waits for it.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mpnoise::gpu::{Context, GpuMachine, GpuOptions, PassGrouping};
use mpnoise::machine::{Machine, SoftMachine};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};
use mpnoise::programs::combiner::{self, CombinerOptions};
use mpnoise::programs::general::{self, GeneralOptions};
use mpnoise::programs::sgi::{self, SgiOptions};
use std::time::Duration;

#[path = "common/bare_sgi.rs"]
mod bare_sgi;
#[path = "../examples/common/point_quad.rs"]
mod point_quad;

/// Ops per program in the per-kind benches.
const REPEAT: usize = 32;
const SIDE: u32 = 256;

fn gpu() -> Option<Context> {
    match Context::new_headless() {
        Ok(c) => {
            eprintln!("adapter: {} ({})", c.adapter_name(), c.backend());
            Some(c)
        }
        Err(e) if std::env::var("MPNOISE_REQUIRE_GPU").as_deref() == Ok("1") => {
            panic!("MPNOISE_REQUIRE_GPU=1 but {e}")
        }
        Err(e) => {
            eprintln!("GPU benches skipped: {e}");
            None
        }
    }
}

/// The GPU machine with every op in its own wgpu render pass.
fn one_per_op(ctx: &Context) -> GpuMachine {
    GpuMachine::with_options(
        ctx,
        GpuOptions {
            grouping: PassGrouping::OnePerOp,
            ..GpuOptions::default()
        },
    )
    .unwrap()
}

/// The soft machine, the GPU machine (merged render passes, the default) and the GPU
/// machine with one render pass per op.
fn machines(ctx: &Option<Context>) -> Vec<(&'static str, Box<dyn Machine>)> {
    let mut v: Vec<(&'static str, Box<dyn Machine>)> = vec![("soft", Box::new(SoftMachine::new()))];
    if let Some(ctx) = ctx {
        v.push(("gpu", Box::new(GpuMachine::new(ctx).unwrap())));
        v.push(("gpu-one-pass-per-op", Box::new(one_per_op(ctx))));
    }
    v
}

fn input() -> Image {
    let l: Vec<u8> = (0..SIDE * SIDE).map(|i| (i * 7 % 256) as u8).collect();
    Image::luminance(SIDE, SIDE, &l).unwrap()
}

/// A program of `REPEAT` ops of one kind (after one draw that fills the framebuffer).
fn kind_program(kind: &str) -> Program {
    let mut p = Program::new(SIDE, SIDE);
    let src = p.input("src");
    let saved = p.texture("saved");
    let table: Vec<u8> = (0..=255u8).rev().collect();
    let map = p.map(PixelMap::luminance(&table).unwrap());
    let draw = |transfer, map, blend| Op::Draw {
        src,
        transfer,
        map,
        blend,
        mask: ColorMask::ALL,
    };
    p.push(draw(Transfer::IDENTITY, None, Blend::Replace));
    let half = Transfer::uniform(0.5, 0.1);
    for _ in 0..REPEAT {
        p.push(match kind {
            "transfer" => draw(half, None, Blend::Replace),
            "lookup" => draw(half, Some(map), Blend::Replace),
            "add" => draw(Transfer::IDENTITY, None, Blend::Add),
            "subtract" => draw(Transfer::IDENTITY, None, Blend::Subtract),
            "modulate" => draw(Transfer::IDENTITY, None, Blend::Modulate),
            "modulate-inverse" => draw(Transfer::IDENTITY, None, Blend::ModulateInverse),
            "masked" => Op::Draw {
                src,
                transfer: half,
                map: None,
                blend: Blend::Add,
                mask: ColorMask::R,
            },
            "copypixels" => Op::CopyPixels {
                transfer: half,
                map: Some(map),
            },
            "clear" => Op::Clear {
                color: [1, 2, 3, 4],
            },
            "save" => Op::Save { dst: saved },
            _ => unreachable!("unknown kind {kind}"),
        });
    }
    p
}

const KINDS: [&str; 10] = [
    "transfer",
    "lookup",
    "add",
    "subtract",
    "modulate",
    "modulate-inverse",
    "masked",
    "copypixels",
    "clear",
    "save",
];

fn op_kinds(c: &mut Criterion) {
    let ctx = gpu();
    let img = input();
    let mut g = c.benchmark_group("op kind 256x256");
    g.throughput(Throughput::Elements(REPEAT as u64));
    for (name, mut m) in machines(&ctx) {
        if name == "gpu" {
            // Per-kind rates are of one render pass per op.
            continue;
        }
        for kind in KINDS {
            let p = kind_program(kind);
            g.bench_with_input(BenchmarkId::new(name, kind), &p, |b, p| {
                b.iter(|| {
                    m.run(p, &[&img]).unwrap();
                    m.finish().unwrap();
                })
            });
        }
    }
    g.finish();
}

fn sgi_frames(c: &mut Criterion) {
    let ctx = gpu();
    let mut g = c.benchmark_group("sgi program");
    g.throughput(Throughput::Elements(1));
    for (name, mut m) in machines(&ctx) {
        for (variant, fold, share) in [
            ("as-written", false, false),
            ("folded", true, false),
            ("folded-shared", true, true),
        ] {
            for side in [64u32, 256, 1024] {
                let o = SgiOptions {
                    fold_transfers: fold,
                    share_lookups: share,
                    ..SgiOptions::default()
                };
                let p = sgi::program(side, side, &o).unwrap();
                eprintln!(
                    "sgi {variant} {side}x{side}: {} passes, {} copies",
                    p.program.passes(),
                    p.program.copies()
                );
                let inputs = sgi::slice_inputs(side, side, 8).unwrap();
                let id = BenchmarkId::new(format!("{name}/{variant}"), side);
                g.bench_with_input(id, &p, |b, p| {
                    b.iter(|| {
                        m.run(&p.program, &[&inputs[0], &inputs[1], &inputs[2]])
                            .unwrap();
                        m.finish().unwrap();
                    })
                });
            }
        }
    }
    g.finish();
}

fn overhead(c: &mut Criterion) {
    let Some(ctx) = gpu() else { return };
    let img = input();
    let mut g = c.benchmark_group("overhead 256x256");
    g.throughput(Throughput::Elements(REPEAT as u64 + 1));
    let bare = BareProgram::new(&ctx, &kind_program("transfer"), &[&img]);
    g.bench_function("bare wgpu", |b| b.iter(|| bare.frame()));
    // The same passes: every op its own render pass, as the bare loop does.
    let mut m = one_per_op(&ctx);
    let p = kind_program("transfer");
    g.bench_function("gpu machine", |b| {
        b.iter(|| {
            m.run(&p, &[&img]).unwrap();
            m.finish().unwrap();
        })
    });
    g.finish();
}

fn combiner_frames(c: &mut Criterion) {
    let ctx = gpu();
    let mut g = c.benchmark_group("combiner program 256x256");
    g.throughput(Throughput::Elements(1));
    let p = combiner::program(SIDE, SIDE, &CombinerOptions::default()).unwrap();
    eprintln!(
        "combiner as-written {SIDE}x{SIDE}: {} passes, {} copies",
        p.program.passes(),
        p.program.copies()
    );
    let inputs = sgi::slice_inputs(SIDE, SIDE, 8).unwrap();
    let ins = [&inputs[0], &inputs[1], &inputs[2]];
    if let Some(ctx) = &ctx {
        let bare = BareProgram::new(ctx, &p.program, &ins);
        g.bench_function("bare wgpu", |b| b.iter(|| bare.frame()));
    }
    let eight = combiner::program(
        SIDE,
        SIDE,
        &CombinerOptions {
            stages: 8,
            ..CombinerOptions::default()
        },
    )
    .unwrap();
    eprintln!(
        "combiner eight stages {SIDE}x{SIDE}: {} passes, {} copies",
        eight.program.passes(),
        eight.program.copies()
    );
    for (name, mut m) in machines(&ctx) {
        for (variant, program) in [("two stages", &p.program), ("eight stages", &eight.program)] {
            // Built once outside the timing, as a program that runs again is.
            m.run(program, &ins).unwrap();
            g.bench_function(format!("{name}/{variant}"), |b| {
                b.iter(|| {
                    m.run(program, &ins).unwrap();
                    m.finish().unwrap();
                })
            });
        }
    }
    g.finish();
}

fn general_frames(c: &mut Criterion) {
    let ctx = gpu();
    let mut g = c.benchmark_group("general program 256x256");
    g.throughput(Throughput::Elements(1));
    let p = general::program(SIDE, SIDE, &GeneralOptions::default()).unwrap();
    eprintln!(
        "general {SIDE}x{SIDE}: {} passes, {} copies",
        p.program.passes(),
        p.program.copies()
    );
    let input = general::slice_input(SIDE, SIDE, 8).unwrap();
    for (name, mut m) in machines(&ctx) {
        m.run(&p.program, &[&input]).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| {
                m.run(&p.program, &[&input]).unwrap();
                m.finish().unwrap();
            })
        });
    }
    g.finish();
}

/// A pass program's lowered steps in plain wgpu, everything made once: one render pass
/// per draw (combiner or plain texture draws only), one copy per save, one submit and a
/// wait per frame; the shaders and uniforms are the crate's.
struct BareProgram {
    ctx: Context,
    textures: Vec<wgpu::Texture>,
    fb: wgpu::Texture,
    fb_view: wgpu::TextureView,
    steps: Vec<BareStep>,
    inputs: Vec<(usize, Vec<u8>)>,
    _buffers: Vec<wgpu::Buffer>,
}

enum BareStep {
    Clear,
    Draw(wgpu::RenderPipeline, wgpu::BindGroup),
    Save(usize),
}

impl BareProgram {
    fn new(ctx: &Context, program: &Program, inputs: &[&Image]) -> Self {
        use mpnoise::gpu::shaders::{self, CombinerParams, DrawParams};
        use mpnoise::pass::{lower, Shade, Source, Step};
        let d = ctx.device();
        let (w, h) = (program.width(), program.height());
        let textures: Vec<wgpu::Texture> = program
            .textures()
            .iter()
            .map(|t| ctx.create_texture(&t.name, w, h).unwrap())
            .collect();
        let views: Vec<wgpu::TextureView> = textures
            .iter()
            .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()))
            .collect();
        let fb = ctx.create_texture("bare fb", w, h).unwrap();
        let module = |src: &str| {
            d.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("bare shader"),
                source: wgpu::ShaderSource::Wgsl(shaders::module_source(src).into()),
            })
        };
        let transfer = module(shaders::TRANSFER);
        let mut combine_modules: std::collections::HashMap<String, wgpu::ShaderModule> =
            Default::default();
        let mut pipelines = std::collections::HashMap::new();
        // `source`: a combiner draw's generated module source, else the transfer draw.
        let mut pipeline = |source: Option<String>, blend: Blend| {
            let key = (source.clone(), blend);
            let m = source.map(|src| {
                combine_modules
                    .entry(src.clone())
                    .or_insert_with(|| {
                        d.create_shader_module(wgpu::ShaderModuleDescriptor {
                            label: Some("bare combiner shader"),
                            source: wgpu::ShaderSource::Wgsl(src.into()),
                        })
                    })
                    .clone()
            });
            pipelines
                .entry(key)
                .or_insert_with(|| {
                    use wgpu::{BlendFactor as F, BlendOperation as O};
                    let comp = |s, t, o| wgpu::BlendComponent {
                        src_factor: s,
                        dst_factor: t,
                        operation: o,
                    };
                    let c = match blend {
                        // The benched programs have no exclusive-or draws.
                        Blend::Replace | Blend::Xor => None,
                        Blend::Add => Some(comp(F::One, F::One, O::Add)),
                        Blend::Subtract => Some(comp(F::One, F::One, O::Subtract)),
                        Blend::ReverseSubtract => Some(comp(F::One, F::One, O::ReverseSubtract)),
                        Blend::Modulate => Some(comp(F::Zero, F::Src, O::Add)),
                        Blend::ModulateInverse => Some(comp(F::Zero, F::OneMinusSrc, O::Add)),
                    };
                    shaders::fullscreen_pipeline(
                        d,
                        "bare pipeline",
                        None,
                        m.as_ref().unwrap_or(&transfer),
                        "fs_main",
                        wgpu::ColorTargetState {
                            format: wgpu::TextureFormat::Rgba8Unorm,
                            blend: c.map(|c| wgpu::BlendState { color: c, alpha: c }),
                            write_mask: wgpu::ColorWrites::ALL,
                        },
                    )
                })
                .clone()
        };
        let mut buffers = Vec::new();
        let mut steps = Vec::new();
        for step in lower(program).steps {
            match step {
                Step::Clear(_) => steps.push(BareStep::Clear),
                Step::Save(t) => steps.push(BareStep::Save(usize::from(t.0))),
                Step::Draw(dr) => {
                    let Source::Texture(t0) = dr.src else {
                        panic!("the bare loop draws textures only")
                    };
                    let (bytes, tex1, source) = match dr.shade {
                        Shade::Combine { combiner, tex1 } => {
                            let c = &program.combiners()[usize::from(combiner.0)];
                            let p = CombinerParams::new(c);
                            let source = shaders::combiner_source(&c.shape(), tex1.is_some());
                            (bytemuck::bytes_of(&p).to_vec(), tex1, Some(source))
                        }
                        Shade::Lookup { .. } => panic!("the bare loop draws no PixelMaps"),
                        shade => {
                            let p = DrawParams::new(shade.parts().0);
                            (bytemuck::bytes_of(&p).to_vec(), None, None)
                        }
                    };
                    let buffer = d.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("bare params"),
                        size: bytes.len() as u64,
                        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    });
                    ctx.queue().write_buffer(&buffer, 0, &bytes);
                    let pipe = pipeline(source, dr.blend);
                    let mut entries = vec![
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&views[usize::from(t0.0)]),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: buffer.as_entire_binding(),
                        },
                    ];
                    if let Some(t1) = tex1 {
                        entries.push(wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&views[usize::from(t1.0)]),
                        });
                    }
                    let bg = d.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("bare bind group"),
                        layout: &pipe.get_bind_group_layout(0),
                        entries: &entries,
                    });
                    buffers.push(buffer);
                    steps.push(BareStep::Draw(pipe, bg));
                }
            }
        }
        let inputs = program
            .inputs()
            .into_iter()
            .zip(inputs)
            .map(|(t, img)| (usize::from(t.0), img.rgba().to_vec()))
            .collect();
        Self {
            ctx: ctx.clone(),
            fb_view: fb.create_view(&wgpu::TextureViewDescriptor::default()),
            fb,
            textures,
            steps,
            inputs,
            _buffers: buffers,
        }
    }

    fn frame(&self) {
        for (t, bytes) in &self.inputs {
            self.ctx.upload(&self.textures[*t], bytes).unwrap();
        }
        let mut enc = self
            .ctx
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("bare encoder"),
            });
        for step in &self.steps {
            let load = match step {
                BareStep::Save(t) => {
                    let size = wgpu::Extent3d {
                        width: self.fb.width(),
                        height: self.fb.height(),
                        depth_or_array_layers: 1,
                    };
                    enc.copy_texture_to_texture(
                        self.fb.as_image_copy(),
                        self.textures[*t].as_image_copy(),
                        size,
                    );
                    continue;
                }
                BareStep::Clear => wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                BareStep::Draw(..) => wgpu::LoadOp::Load,
            };
            let attachments = [Some(wgpu::RenderPassColorAttachment {
                view: &self.fb_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load,
                    store: wgpu::StoreOp::Store,
                },
            })];
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("bare pass"),
                color_attachments: &attachments,
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let BareStep::Draw(pipe, bg) = step {
                pass.set_pipeline(pipe);
                pass.set_bind_group(0, bg, &[]);
                pass.draw(0..3, 0..1);
            }
        }
        self.ctx.queue().submit([enc.finish()]);
        self.ctx
            .device()
            .poll(wgpu::PollType::wait_indefinitely())
            .unwrap();
    }
}

/// The planner's gain: the SGI program at 256x256 at an integer r (code 48, where
/// four corners weigh nothing) and a fractional one (code 56), pruned and not, on the
/// soft and GPU machines (each pruned for its own rules); and the sphere scene's
/// atlas noise pruned (to its covered texels) and not. Each prints its passes and
/// texels before and after.
fn pruning(c: &mut Criterion) {
    use mpnoise::pass::fuse::Shape;
    use mpnoise::pass::planner::prune;
    use mpnoise::rules::Rules;
    use mpnoise::scene::{self, Atlas, Mesh};
    let ctx = gpu();
    let mut g = c.benchmark_group("pruning 256x256");
    g.throughput(Throughput::Elements(1));
    let mut runs: Vec<(&'static str, Box<dyn Machine>, Rules)> =
        vec![("soft", Box::new(SoftMachine::new()), Rules::default())];
    if let Some(ctx) = &ctx {
        let rules = ctx
            .probe()
            .unwrap()
            .rules
            .expect("the adapter's rules are known");
        runs.push(("gpu", Box::new(GpuMachine::new(ctx).unwrap()), rules));
    }
    let p = sgi::program(SIDE, SIDE, &SgiOptions::default())
        .unwrap()
        .program;
    for (name, m, rules) in &mut runs {
        for (r_name, r) in [("integer-r", 48u8), ("fractional-r", 56)] {
            let inputs = sgi::slice_inputs(SIDE, SIDE, r).unwrap();
            let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
            let pruned = prune(&p, rules, &Shape::of(&rgba), &[]).unwrap();
            eprintln!(
                "sgi {r_name}: {} passes, {} copies; pruned {} and {}",
                pruned.before.passes,
                pruned.before.copies,
                pruned.after.passes,
                pruned.after.copies
            );
            for (variant, program) in [("as-written", &p), ("pruned", &pruned.program)] {
                g.bench_function(format!("{name}/sgi/{r_name}/{variant}"), |b| {
                    b.iter(|| {
                        m.run(program, &[&inputs[0], &inputs[1], &inputs[2]])
                            .unwrap();
                        m.finish().unwrap();
                    })
                });
            }
        }
        let mesh = Mesh::uv_sphere(16, 32).unwrap();
        let atlas = Atlas::new(&mesh, 16).unwrap();
        let codes = scene::vertex_codes(&mesh, mpnoise::FixedPoint::default(), 8.0).unwrap();
        let coords = scene::rasterize(&mesh, &atlas, &codes).unwrap();
        for (variant, on) in [("whole-atlas", false), ("pruned", true)] {
            let noise = mpnoise::Noise::sgi().prune(on);
            let out = noise
                .render_atlas(m.as_mut(), Some(rules), &coords)
                .unwrap();
            eprintln!(
                "sphere atlas {}x{} {variant}: {} passes over {} texels",
                atlas.width, atlas.height, out.after.passes, out.after.texels
            );
            g.bench_function(format!("{name}/sphere-atlas/{variant}"), |b| {
                b.iter(|| {
                    noise
                        .render_atlas(m.as_mut(), Some(rules), &coords)
                        .unwrap()
                })
            });
        }
    }
    g.finish();
}

/// Volumes: 16 slices of 64x64 from `r = 0.5` of the SGI program, one lattice code
/// apart, on every 8-bit backend: the CPU ones into memory (`Runner::render_volume`),
/// the GPU ones into a 3D texture on the device (`Runner::render_volume_into`, no
/// readback). Throughput in samples.
fn volumes(c: &mut Criterion) {
    use mpnoise::{Backend, Noise, Runner};
    let ctx = gpu();
    let (side, depth) = (64, 16);
    let noise = Noise::sgi();
    let mut g = c.benchmark_group("volume 16x64x64");
    g.throughput(Throughput::Elements(u64::from(side * side * depth)));
    let rules = mpnoise::rules::Rules::LAVAPIPE;
    for b in [
        Backend::Soft,
        Backend::FusedCpu { threads: 1 },
        Backend::FusedCpu { threads: 0 },
    ] {
        let mut runner = Runner::cpu(b, rules).unwrap();
        g.bench_function(b.name(), |bench| {
            bench.iter(|| {
                runner
                    .render_volume(&noise, (side, side, depth), 0.5, &mut |_| {})
                    .unwrap()
            })
        });
    }
    if let Some(ctx) = &ctx {
        let texture = ctx
            .create_volume_texture("bench volume", (side, side, depth))
            .unwrap();
        for b in [Backend::GPU, Backend::FusedGpu] {
            let mut runner = Runner::gpu(b, ctx).unwrap();
            g.bench_function(b.name(), |bench| {
                bench.iter(|| runner.render_volume_into(&noise, &texture, 0.5).unwrap())
            });
        }
    }
    g.finish();
}

/// The fused CPU machine on each lane width the CPU has (the lower ones forced), on
/// one thread and on every core: the SGI slice of 1024x1024 at `r = 0.5`, pruned.
fn lanes(c: &mut Criterion) {
    use mpnoise::machine::{FusedMachine, Lanes, Target};
    let rules = mpnoise::rules::Rules::LAVAPIPE;
    let side = 1024;
    let plan = mpnoise::Noise::sgi()
        .plan(side, side, 0.5, Some(&rules))
        .unwrap();
    let sp = &plan.slice;
    let mut g = c.benchmark_group("fused8 cpu lanes 1024x1024 r=0.5");
    g.throughput(Throughput::Elements(u64::from(side * side)));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for lanes in Lanes::available() {
        for threads in [1, cores] {
            let mut m = FusedMachine::with_rules(rules)
                .threads(threads)
                .lanes(lanes);
            g.bench_function(format!("{}/{threads} threads", lanes.name()), |b| {
                b.iter(|| {
                    m.run(&sp.program, &sp.input_refs()).unwrap();
                    m.read(Target::Texture(sp.noise)).unwrap()
                })
            });
        }
    }
    g.finish();
}

/// The fused GPU machine against the SGI program written by hand (`bare_sgi.rs`), one
/// 256x256 and one 1024x1024 slice at `r = 0.5`, each a draw and its readback.
fn bare_sgi(c: &mut Criterion) {
    use mpnoise::gpu::FusedGpu;
    use mpnoise::machine::Target;
    let Some(ctx) = gpu() else { return };
    let mut g = c.benchmark_group("sgi by hand r=0.5");
    for side in [256u32, 1024] {
        g.throughput(Throughput::Elements(u64::from(side * side)));
        let bare = bare_sgi::BareSgi::new(&ctx, &SgiOptions::default().tables, side, side, 8);
        g.bench_function(BenchmarkId::new("bare wgsl", side), |b| {
            b.iter(|| bare.frame())
        });
        let mut m = FusedGpu::new(&ctx).unwrap();
        let plan = mpnoise::Noise::sgi()
            .plan(side, side, 0.5, Some(m.rules()))
            .unwrap();
        let sp = &plan.slice;
        g.bench_function(BenchmarkId::new("fused8 gpu", side), |b| {
            b.iter(|| {
                m.run(&sp.program, &sp.input_refs()).unwrap();
                m.read(Target::Texture(sp.noise)).unwrap()
            })
        });
    }
    g.finish();
}

/// The point module (`Noise::wgsl`) in an application's own fragment shader against
/// the fused GPU machine, one 1024x1024 SGI slice at `r = 0.5`, each a draw and its
/// readback.
fn point_module(c: &mut Criterion) {
    use mpnoise::gpu::FusedGpu;
    use mpnoise::machine::Target;
    let Some(ctx) = gpu() else { return };
    let side = 1024u32;
    let noise = mpnoise::Noise::sgi();
    let mut g = c.benchmark_group("point module 1024x1024 r=0.5");
    g.throughput(Throughput::Elements(u64::from(side * side)));
    let quad = point_quad::PointQuad::new(&ctx, &noise.wgsl().unwrap(), side, 0.5).unwrap();
    g.bench_function("module in a fragment shader", |b| {
        b.iter(|| {
            quad.frame().unwrap();
            quad.grey().unwrap()
        })
    });
    let mut m = FusedGpu::new(&ctx).unwrap();
    let plan = noise.plan(side, side, 0.5, Some(m.rules())).unwrap();
    let sp = &plan.slice;
    g.bench_function("fused8 gpu", |b| {
        b.iter(|| {
            m.run(&sp.program, &sp.input_refs()).unwrap();
            m.read(Target::Texture(sp.noise)).unwrap()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = overhead, sgi_frames, combiner_frames, general_frames, op_kinds, pruning, volumes, lanes, bare_sgi, point_module
}
criterion_main!(benches);
