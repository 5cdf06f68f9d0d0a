//! Passes per second of each op kind at 256x256, frames per second of the whole SGI
//! program at 64, 256 and 1024 square, on the GPU and soft machines, and the GPU
//! machine's overhead against a bare wgpu loop of the same passes.
//!
//! The GPU benches run when an adapter exists (set `MPNOISE_REQUIRE_GPU=1` to fail
//! instead of skipping them). Each GPU iteration runs the program and waits for it.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mpnoise::gpu::{Context, GpuMachine, GpuOptions, PassGrouping};
use mpnoise::machine::{Machine, SoftMachine};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};
use mpnoise::programs::sgi::{self, SgiOptions};
use std::time::Duration;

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

/// The same passes as `kind_program("transfer")` (one upload, 1 + REPEAT transfer draws
/// into one framebuffer, one submit, a wait), in plain wgpu with everything made once.
struct Bare {
    ctx: Context,
    pipeline: wgpu::RenderPipeline,
    bind_groups: Vec<wgpu::BindGroup>,
    src: wgpu::Texture,
    fb_view: wgpu::TextureView,
    bytes: Vec<u8>,
}

impl Bare {
    fn new(ctx: &Context, img: &Image) -> Self {
        let d = ctx.device();
        let source = mpnoise::gpu::shaders::module_source(mpnoise::gpu::shaders::TRANSFER);
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("bare transfer"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let target = wgpu::ColorTargetState {
            format: wgpu::TextureFormat::Rgba8Unorm,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        };
        let pipeline = mpnoise::gpu::shaders::fullscreen_pipeline(
            d,
            "bare pipeline",
            None,
            &module,
            "fs_main",
            target,
        );
        let src = ctx.create_texture("bare src", SIDE, SIDE).unwrap();
        let fb = ctx.create_texture("bare fb", SIDE, SIDE).unwrap();
        let src_view = src.create_view(&wgpu::TextureViewDescriptor {
            label: Some("bare src view"),
            ..Default::default()
        });
        let mut bind_groups = Vec::new();
        for t in [Transfer::IDENTITY]
            .into_iter()
            .chain(std::iter::repeat_n(Transfer::uniform(0.5, 0.1), REPEAT))
        {
            let params = mpnoise::gpu::DrawParams::new(t);
            let buffer = d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("bare params"),
                size: std::mem::size_of_val(&params) as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            ctx.queue()
                .write_buffer(&buffer, 0, bytemuck::bytes_of(&params));
            bind_groups.push(d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("bare bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&src_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: buffer.as_entire_binding(),
                    },
                ],
            }));
        }
        Self {
            ctx: ctx.clone(),
            pipeline,
            bind_groups,
            src,
            fb_view: fb.create_view(&wgpu::TextureViewDescriptor {
                label: Some("bare fb view"),
                ..Default::default()
            }),
            bytes: img.rgba().to_vec(),
        }
    }

    fn frame(&self) {
        self.ctx.upload(&self.src, &self.bytes).unwrap();
        let mut enc = self
            .ctx
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("bare encoder"),
            });
        for bg in &self.bind_groups {
            let attachments = [Some(wgpu::RenderPassColorAttachment {
                view: &self.fb_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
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
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..3, 0..1);
        }
        self.ctx.queue().submit([enc.finish()]);
        self.ctx
            .device()
            .poll(wgpu::PollType::wait_indefinitely())
            .unwrap();
    }
}

fn overhead(c: &mut Criterion) {
    let Some(ctx) = gpu() else { return };
    let img = input();
    let mut g = c.benchmark_group("overhead 256x256");
    g.throughput(Throughput::Elements(REPEAT as u64 + 1));
    let bare = Bare::new(&ctx, &img);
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

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = overhead, sgi_frames, op_kinds
}
criterion_main!(benches);
