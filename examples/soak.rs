//! A soak: many runs on each machine, alternating programs and sizes, with
//! `render_into_on` among the GPU runs. Prints one JSON line per machine: the runs,
//! the runs whose bytes differ from the first run of their program, and the resident
//! memory, `memory_bytes` and pipeline count after warm-up and at the end.
//!
//! `cargo run --release --example soak -- --cpu-runs 10000 --gpu-runs 1000`

use clap::Parser;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::{Image, Program};
use mpnoise::programs::turbulence::{self, TurbulenceOptions};
use mpnoise::programs::{combiner, general, sgi};
use mpnoise::Noise;

#[derive(Parser)]
struct Args {
    /// Runs on each CPU machine.
    #[arg(long, default_value_t = 10_000)]
    cpu_runs: usize,
    /// Runs on each GPU machine.
    #[arg(long, default_value_t = 1_000)]
    gpu_runs: usize,
}

/// The programs run in turn: each of the crate's kinds, at three sizes.
fn programs() -> Vec<(Program, Vec<Image>, Target)> {
    let mut out = Vec::new();
    for (i, side) in [8u32, 16, 12].into_iter().enumerate() {
        let r = 5 + 40 * i as u8;
        let s = sgi::program(side, side, &Default::default()).unwrap();
        let inputs = sgi::slice_inputs(side, side, r).unwrap().to_vec();
        out.push((s.program, inputs.clone(), Target::Texture(s.textures.noise)));
        let g = general::program(side, side, &Default::default()).unwrap();
        let input = general::slice_input(side, side, r).unwrap();
        out.push((g.program, vec![input], Target::Texture(g.textures.noise)));
        let c = combiner::program(side, side, &Default::default()).unwrap();
        out.push((c.program, inputs.clone(), Target::Texture(c.textures.noise)));
        let t = turbulence::program(side, side, &TurbulenceOptions::default()).unwrap();
        out.push((t.program, inputs, Target::Texture(t.textures.sum)));
    }
    out
}

/// Resident memory now, in bytes.
fn rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// `runs` runs of `step(i)` (which runs program `i % n` and returns its bytes, its
/// memory_bytes and pipeline count), the figures as one JSON object.
fn soak(
    name: &str,
    runs: usize,
    n: usize,
    mut step: impl FnMut(usize) -> (Vec<u8>, u64, usize),
) -> serde_json::Value {
    let start = std::time::Instant::now();
    let mut first: Vec<Option<Vec<u8>>> = vec![None; n];
    let mut mismatches = 0;
    let warm_up = (3 * n).min(runs);
    let mut warm = (0, 0, 0);
    let (mut memory_max, mut pipelines_max) = (0, 0);
    for i in 0..runs {
        let (bytes, memory, pipelines) = step(i);
        match &first[i % n] {
            Some(f) if *f != bytes => mismatches += 1,
            Some(_) => {}
            None => first[i % n] = Some(bytes),
        }
        if i + 1 == warm_up {
            warm = (rss(), memory_max.max(memory), pipelines_max.max(pipelines));
        }
        memory_max = memory_max.max(memory);
        pipelines_max = pipelines_max.max(pipelines);
    }
    serde_json::json!({
        "machine": name, "runs": runs, "programs": n, "mismatches": mismatches,
        "rss_warm": warm.0, "rss_end": rss(),
        "memory_bytes_warm": warm.1, "memory_bytes_max": memory_max,
        "pipelines_warm": warm.2, "pipelines_max": pipelines_max,
        "seconds": start.elapsed().as_secs_f64(),
    })
}

/// A machine's run of program `i % n`: its bytes, memory_bytes and no pipelines.
fn on(m: &mut dyn Machine, progs: &[(Program, Vec<Image>, Target)], i: usize) -> (Vec<u8>, u64) {
    let (p, inputs, target) = &progs[i % progs.len()];
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(p, &refs).unwrap();
    (m.read(*target).unwrap().into_rgba(), m.memory_bytes())
}

fn main() {
    let a = Args::parse();
    let progs = programs();
    let n = progs.len();
    let cpu: [(&str, Box<dyn Machine>); 2] = [
        ("soft", Box::new(SoftMachine::new())),
        ("fused8 cpu", Box::new(FusedMachine::new())),
    ];
    for (name, mut m) in cpu {
        let line = soak(name, a.cpu_runs, n, |i| {
            let (b, memory) = on(m.as_mut(), &progs, i);
            (b, memory, 0)
        });
        println!("{line}");
    }
    let contexts = Context::all_headless().unwrap_or_else(|e| {
        eprintln!("no GPU adapter ({e}): the GPU machines are not soaked");
        Vec::new()
    });
    for ctx in &contexts {
        let adapter = format!("{}: {}", ctx.backend(), ctx.adapter_name());
        let mut gpu = GpuMachine::new(ctx).unwrap();
        let line = soak(&format!("gpu {adapter}"), a.gpu_runs, n, |i| {
            let (b, m) = on(&mut gpu, &progs, i);
            (b, m, gpu.pipeline_count())
        });
        println!("{line}");
        let mut fused = FusedGpu::new(ctx).unwrap();
        let line = soak(&format!("fused8 gpu {adapter}"), a.gpu_runs, n, |i| {
            let (b, m) = on(&mut fused, &progs, i);
            (b, m, fused.pipeline_count())
        });
        println!("{line}");
        // The application's path: its texture, a machine kept between frames.
        let noises = [Noise::sgi(), Noise::sgi().fused(true), Noise::combiner()];
        let targets: Vec<wgpu::Texture> = [8u32, 16]
            .iter()
            .map(|&side| ctx.create_texture("soak target", side, side).unwrap())
            .collect();
        let mut kept: Vec<_> = noises.iter().map(|z| z.gpu_machine(ctx).unwrap()).collect();
        let k = noises.len() * targets.len();
        let line = soak(&format!("render_into_on {adapter}"), a.gpu_runs, k, |i| {
            let (z, t) = (i % k % noises.len(), i % k / noises.len());
            noises[z]
                .render_into_on(kept[z].as_mut(), ctx, &targets[t], 0.25)
                .unwrap();
            let bytes = ctx.read_texture(&targets[t]).unwrap();
            (bytes, kept[z].memory_bytes(), 0)
        });
        println!("{line}");
    }
}
