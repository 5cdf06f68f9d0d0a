//! Speed against error: every pass program on every backend at several sizes, at a
//! fractional `r` (the general case) and beside it an integer one, with scaling
//! tables over size and octaves, beside the CPU crates `noise` (Perlin 3D),
//! `fastnoise-lite` (Value 3D) and `simdnoise` (`gradient_3d`) on the same slices, in
//! one run on one adapter.
//!
//! ```text
//! cargo run --release --example report -- [--quick] [--out docs]
//! ```
//!
//! Writes `speed-vs-error.md` and `speed-vs-error.svg` into `--out` and prints one
//! JSON line per row. Each speed is the best of 3 to 15 runs of the render and
//! readback (as many as fit in about a second) after a warm-up run ([`Runner::time`]). `--quick` measures 64 and 256 only, fewer
//! programs and no scaling tables.

#[path = "../common/plot.rs"]
mod plot;
#[path = "../common/point_quad.rs"]
mod point_quad;
#[path = "../common/points.rs"]
mod points;

mod page;
mod peers;
mod runs;

use runs::{backends, measure, volume};

use clap::Parser;
use mpnoise::gpu::Context;
use mpnoise::programs::Accumulate;
use mpnoise::slice::ProgramOptions;
use mpnoise::{Backend, Noise};
use serde_json::json;
use std::path::PathBuf;

/// Speed against error of every program and backend, with CPU peers.
#[derive(Debug, Parser)]
#[command(name = "report")]
struct Args {
    /// Sizes 64 and 256, fewer programs, no scaling tables.
    #[arg(long)]
    quick: bool,
    /// The folder for speed-vs-error.md and .svg.
    #[arg(long, default_value = "docs")]
    out: PathBuf,
}

/// One measured row: speeds at `r = 0.5` and `r = 0`, and the error at 0.5.
#[derive(Default)]
pub struct Row {
    pub program: String,
    pub backend: String,
    pub size: u32,
    pub msamples: f64,
    pub msamples_int: Option<f64>,
    pub passes: Option<usize>,
    pub copies: Option<usize>,
    pub memory: Option<u64>,
    pub rms: Option<f64>,
    pub max: Option<f64>,
}

/// The fractional slice of every row, and the integer one beside it.
pub const R: f64 = 0.5;

/// Timed runs after the warm-up, from how long one run took: as many as fit in about
/// a second, at least 3 and at most 15 (the speed of this kind of machine drifts
/// between runs; the best of more runs is steadier). Rows and peers alike.
pub fn repeats(seconds_per_run: f64) -> usize {
    ((1.0 / seconds_per_run.max(1e-6)) as usize).clamp(3, 15)
}

/// The programs, and whether their f32 algorithm gets its own rows.
fn programs() -> Vec<(&'static str, Noise, bool)> {
    let mut shared = ProgramOptions::default();
    (shared.sgi.fold_transfers, shared.sgi.share_lookups) = (true, true);
    let packed = Accumulate::Packed24;
    vec![
        ("sgi as written", Noise::sgi(), true),
        ("sgi folded+shared", Noise::sgi().programs(shared), false),
        ("general", Noise::general(), true),
        ("sgi fbm 4 octaves", Noise::sgi().octaves(4), false),
        ("combiner 2 stages", Noise::combiner(), true),
        ("combiner 8 stages", Noise::combiner().stages(8), true),
        ("sgi packed24", Noise::sgi().accumulate(packed), false),
        (
            "combiner 2 stages packed24",
            Noise::combiner().accumulate(packed),
            false,
        ),
    ]
}

fn run(a: &Args) -> Result<(), String> {
    let ctx = Context::new_headless().map_err(|e| e.to_string())?;
    let rules = ctx
        .probe()
        .map_err(|e| e.to_string())?
        .rules
        .ok_or("the adapter's rules are not known")?;
    let adapter = format!("{} ({})", ctx.adapter_name(), ctx.backend());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let sizes: &[u32] = if a.quick {
        &[64, 256]
    } else {
        &[64, 256, 1024]
    };
    let mut rows = Vec::new();
    let emit = |row: Row, rows: &mut Vec<Row>| {
        let j = json!({"program": row.program, "backend": row.backend, "size": row.size, "msamples_per_s": row.msamples, "msamples_per_s_integer_r": row.msamples_int, "passes": row.passes, "copies": row.copies, "memory_bytes": row.memory, "rms_lsb": row.rms, "max_lsb": row.max, "adapter": adapter, "rules": rules.to_string()});
        println!("{j}");
        rows.push(row);
    };
    let progs = programs();
    for &size in sizes {
        for (name, noise, float32) in progs.iter().take(if a.quick { 3 } else { progs.len() }) {
            for b in backends(name, size, *float32) {
                emit(measure(&ctx, name, noise, b, size, true)?, &mut rows);
            }
        }
        peers::peers(size, threads)
            .into_iter()
            .for_each(|r| emit(r, &mut rows));
    }
    let best = [
        (Backend::FusedCpu { threads: 1 }, true),
        (Backend::FusedCpu { threads: 0 }, true),
        (Backend::FusedGpu, true),
        (Backend::GPU, true),
    ];
    // Scaling: over size, and over octaves at 256²; a volume of 256 slices.
    let mut scaling = Vec::new();
    let depth = if a.quick { 16 } else { 256 };
    for &(b, _) in best.iter().chain(&[(Backend::Soft, true)]) {
        scaling.push(volume(&ctx, b, 256, depth)?);
    }
    let cases = [64, 256, 1024, 4096]
        .map(|s| (1, s))
        .into_iter()
        .chain((1..=8).map(|o| (o, 256)));
    for (octaves, size) in cases.filter(|_| !a.quick) {
        let (name, noise) = (format!("sgi fbm {octaves}"), Noise::sgi().octaves(octaves));
        for &b in &best {
            scaling.push(measure(&ctx, &name, &noise, b, size, false)?);
        }
    }
    // The fused CPU machine over threads: 1, 2, 4, ... up to every thread.
    let mut counts: Vec<usize> = (0..)
        .map(|k| 1usize << k)
        .take_while(|&t| t < threads)
        .collect();
    counts.push(threads);
    let mut over_threads = Vec::new();
    let thread_sizes: &[u32] = if a.quick { &[256] } else { &[1024, 4096] };
    for &size in thread_sizes {
        for &t in &counts {
            let b = (Backend::FusedCpu { threads: t }, true);
            let row = measure(&ctx, "sgi as written", &Noise::sgi(), b, size, false)?;
            emit(row, &mut over_threads);
        }
    }
    // simdnoise against the fused CPU machine in alternating runs.
    let mut duel = Vec::new();
    for &size in sizes.iter().filter(|&&s| s >= 256) {
        for row in peers::head_to_head(&rules, size, threads, 15)? {
            emit(row, &mut duel);
        }
    }
    // Noise in an application's own shader, and at points on the CPU.
    let points = peers::points(&ctx, &rules, *sizes.last().unwrap_or(&256))?;
    for row in &points {
        println!(
            "{}",
            json!({"program": row.program, "backend": row.backend, "size": row.size, "msamples_per_s": row.msamples, "adapter": adapter})
        );
    }
    let cpu = cpu_name();
    let head = page::Head {
        quick: a.quick,
        adapter: &adapter,
        rules: &rules.to_string(),
        threads,
        sizes,
        cpu: (&cpu, mpnoise::machine::Lanes::best().name()),
    };
    let md = page::markdown(&head, &rows, &scaling, &duel, (&points, &over_threads));
    std::fs::create_dir_all(&a.out).map_err(|e| e.to_string())?;
    mpnoise::io::write_atomic(&a.out.join("speed-vs-error.md"), |w| {
        w.write_all(md.as_bytes())
    })
    .map_err(|e| e.to_string())?;
    let size = *sizes.last().unwrap_or(&256);
    let group = |b: &str| b.split([',', '(']).next().unwrap_or(b).trim().to_string();
    let points: Vec<plot::Point> = rows
        .iter()
        .filter(|r| r.size == size && r.rms.is_some())
        .map(|r| plot::Point {
            group: group(&r.backend),
            msamples: r.msamples,
            rms: r.rms.unwrap_or(0.0),
        })
        .collect();
    let peers: Vec<(String, f64)> = rows
        .iter()
        .filter(|r| r.size == size && r.rms.is_none())
        .map(|r| (format!("{}, {}", r.program, r.backend), r.msamples))
        .collect();
    let title = format!("Speed against error at {size}², r = {R}, on {adapter}");
    plot::speed_vs_error(&a.out.join("speed-vs-error.svg"), &title, &points, &peers)
}

/// The CPU's model name from `/proc/cpuinfo`, else its architecture.
fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, name)| name.trim().to_string())
        })
        .unwrap_or_else(|| format!("an {} CPU", std::env::consts::ARCH))
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
