//! Dumps slices of a noise method as 8-bit grey PNG and f32 EXR.
//!
//! ```text
//! cargo run --release --example slices -- --method M --backend B --size N --r R --frac-bits F --out DIR [--volume K]
//! ```
//!
//! With no `--method` it runs the SGI pass program on the GPU, falling back to the soft
//! machine (with a notice on stderr) where no adapter exists. `--adapter NAME` picks
//! the adapter by a part of its name (as `MPNOISE_ADAPTER` does); `--rules NAME` the
//! rule set of the CPU machines and the fused GPU machine (default `exact` on the CPU,
//! the adapter's own on the GPU), or `probed` for the adapter's. Ends by
//! printing one JSON line on stdout. Bad arguments exit with status 2 and one line on
//! stderr; nothing is written then.

#[path = "common/flags.rs"]
mod flags;

use clap::Parser;
use flags::{HashArg, InterpArg, OnOff, SumArg};
use indicatif::ProgressBar;
use mpnoise::gpu::Context;
use mpnoise::lattice::{Hash, Interp, Sum};
use mpnoise::programs::Accumulate;
use mpnoise::rules::{Precision, Rules};
use mpnoise::slice::{Method, ProgramOptions};
use mpnoise::{Backend, FixedPoint, Noise, Runner};
use serde_json::json;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Slices of a noise method as 8-bit grey PNG and f32 EXR, and one JSON line.
#[derive(Debug, Parser)]
#[command(name = "slices")]
struct Args {
    /// References rayshade, value-cubic, value-linear, model; programs sgi, general, combiner, plane.
    #[arg(long, default_value = "sgi", value_parser = |s: &str| Method::named(s).ok_or(format!("{s:?} is not a method")))]
    method: Method,
    /// Where a pass program runs: gpu or soft (default: the GPU, else the CPU).
    #[arg(long, value_parser = |s: &str| match s { "gpu" => Ok(true), "soft" => Ok(false), _ => Err(format!("{s:?} is not gpu or soft")) })]
    backend: Option<bool>,
    /// The GPU adapter whose `backend: name` contains NAME.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    /// The CPU machines' rule set: lavapipe, softpipe, exact, half-up, or probed.
    #[arg(long, value_name = "NAME", default_value = "exact", value_parser = |s: &str| match s { "probed" => Ok(RulesArg(None)), s => Rules::named(s).map(|r| RulesArg(Some(r))).map_err(|e| e.to_string()) })]
    rules: RulesArg,
    /// The SGI program: as-written (131 passes), folded (101) or shared (83).
    #[arg(long, default_value = "as-written", value_parser = |s: &str| match s { "as-written" => Ok((false, false)), "folded" => Ok((true, false)), "shared" => Ok((true, true)), _ => Err(format!("{s:?} is not as-written, folded or shared")) })]
    variant: (bool, bool),
    /// The corner weights: linear, or the conclusion's cubic.
    #[arg(long, value_enum, default_value = "linear")]
    interp: InterpArg,
    /// General combiner stages per pass of the combiner program: 2 or 8.
    #[arg(long, default_value_t = 2, value_parser = |s: &str| ["2", "8"].contains(&s).then(|| s.parse::<usize>().unwrap_or(2)).ok_or(format!("{s:?} is not 2 or 8")))]
    stages: usize,
    /// Width and height in pixels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=i64::from(mpnoise::limits::MAX_SIDE)))]
    size: u32,
    /// The solid coordinate r of the (first) slice.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    r: f64,
    /// Fraction bits of the 8-bit coordinates.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=8))]
    frac_bits: u32,
    /// The output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// How many slices, stepping r by 2^-b_f.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=4096))]
    volume: u32,
    /// Fused: 8 (every op's 8-bit result, the multipass bytes) or 32 (the algorithm in f32).
    #[arg(long, value_parser = |s: &str| ["8", "32"].contains(&s).then(|| s.parse::<u32>().unwrap_or(8)).ok_or(format!("{s:?} is not 8 or 32")))]
    fused: Option<u32>,
    /// `off`: render to texture (section 6.2) on the multipass GPU machine.
    #[arg(long, value_enum, default_value = "on")]
    copies: OnOff,
    /// rgba8 (the paper's), rgba16f, rgba32f (multipass GPU), packed24 (section 6.1).
    #[arg(long, default_value = "rgba8", value_parser = parse_format)]
    format: (Precision, Accumulate, &'static str),
    /// How a lattice point's component randoms combine: sum or xor (section 6.3).
    #[arg(long, value_enum, default_value = "sum")]
    hash: HashArg,
    /// Octaves of a 1/f^beta sum (1: the noise itself).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    octaves: u32,
    /// The sum's spectral exponent: octave i has amplitude 2^(-beta i).
    #[arg(long, default_value_t = 1.0)]
    beta: f64,
    /// How the octaves combine: fbm or turbulence.
    #[arg(long, value_enum, default_value = "fbm")]
    sum: SumArg,
    /// Prune the program for the slice (the same bytes): on or off.
    #[arg(long, value_enum, default_value = "on")]
    prune: OnOff,
    /// Band-limit the octave sum: octaves above Nyquist add their mean (other bytes).
    #[arg(long)]
    band_limit: bool,
}

/// A rule set, or `None` for the adapter's probed one.
#[derive(Debug, Clone, Copy)]
struct RulesArg(Option<Rules>);

fn parse_format(s: &str) -> Result<(Precision, Accumulate, &'static str), String> {
    Ok(match s {
        "rgba8" => (Precision::Unorm8, Accumulate::Blend8, "rgba8"),
        "rgba16f" => (Precision::Float16, Accumulate::Blend8, "rgba16f"),
        "rgba32f" => (Precision::Float32, Accumulate::Blend8, "rgba32f"),
        "packed24" => (Precision::Unorm8, Accumulate::Packed24, "packed24"),
        _ => return Err(format!("{s:?} is not rgba8, rgba16f, rgba32f or packed24")),
    })
}

/// The backend the flags name, and whether a missing GPU falls back to the CPU.
fn backend(a: &Args) -> Result<(Backend, bool), String> {
    let (rtt, (precision, accumulate, _)) = (a.copies == OnOff::Off, a.format);
    let b = match (a.fused, a.backend != Some(false)) {
        (None, true) => Backend::Gpu {
            precision,
            render_to_texture: rtt,
        },
        (None, false) => Backend::Soft,
        (Some(8), true) => Backend::FusedGpu,
        (Some(8), false) => Backend::FusedCpu { threads: 0 },
        (_, true) => Backend::Fused32Gpu,
        (_, false) => Backend::Fused32Cpu { threads: 0 },
    };
    if (rtt || precision != Precision::Unorm8) && !matches!(b, Backend::Gpu { .. }) {
        return Err("--copies off and --format rgba16f|rgba32f run on the multipass GPU machine: drop --fused and --backend soft".into());
    }
    if accumulate == Accumulate::Packed24 && b.is_float() {
        return Err("--format packed24 is an 8-bit format: drop --fused 32".into());
    }
    let fallback =
        a.backend.is_none() && a.adapter.is_none() && !rtt && precision == Precision::Unorm8;
    Ok((b, fallback))
}

/// The runner of `backend`: on the adapter (a CPU backend as its twin where the rules
/// are `probed`), else on the CPU where `fallback` allows.
fn runner(a: &Args, backend: Backend, fallback: bool) -> Result<Runner, String> {
    let cpu = |b: Backend| Runner::cpu(b, a.rules.0.unwrap_or_default()).map_err(|e| e.to_string());
    if !backend.is_gpu() && a.rules.0.is_some() {
        return cpu(backend);
    }
    let ctx = match &a.adapter {
        Some(name) => Context::named(name),
        None => Context::new_headless(),
    };
    // The fused GPU machine computes any rule set; the multipass one the adapter's.
    let rules = a.rules.0.filter(|_| backend == Backend::FusedGpu);
    match ctx.and_then(|ctx| Runner::gpu_with(backend, &ctx, rules, false)) {
        Ok(r) => Ok(r),
        Err(e) if fallback && backend.is_gpu() => {
            eprintln!("notice: {e}; running on the CPU instead");
            cpu(backend.cpu_twin())
        }
        Err(e) => Err(e.to_string()),
    }
}

fn noise(a: &Args, format: FixedPoint) -> Noise {
    let mut programs = ProgramOptions::default();
    (programs.sgi.fold_transfers, programs.sgi.share_lookups) = a.variant;
    Noise::of_method(a.method)
        .programs(programs)
        .accumulate(a.format.1)
        .interp(a.interp.into())
        .hash(a.hash.into())
        .stages(a.stages)
        .octaves(a.octaves)
        .beta(a.beta)
        .sum(a.sum.into())
        .split(format)
        .prune(a.prune.on())
        .band_limit(a.band_limit)
}

/// Checks what clap cannot: every slice's r wraps into the 8-bit format exactly, and
/// the flags name one backend.
fn check(a: &Args) -> Result<(FixedPoint, Backend, bool), String> {
    let format = FixedPoint::new(a.frac_bits).map_err(|e| e.to_string())?;
    let last = a.r + f64::from(a.volume - 1) / f64::from(format.shift());
    for r in [a.r, last] {
        format.encode_wrapping(r).map_err(|e| format!("--r: {e}"))?;
    }
    let sum = a.octaves > 1 || a.sum == SumArg::Turbulence;
    if !a.method.is_program() && (a.fused.is_some() || a.format.2 != "rgba8" || sum) {
        return Err("--fused, --format, --octaves and --sum are for the pass programs".into());
    }
    let (backend, fallback) = backend(a)?;
    Ok((format, backend, fallback))
}

type Checked = (FixedPoint, Backend, bool);

fn run(a: Args, (format, backend, fallback): Checked) -> Result<String, String> {
    let e = |e: mpnoise::Error| e.to_string();
    mpnoise::io::check_writable(&a.out).map_err(e)?;
    let noise = noise(&a, format);
    let mut runner = match a.method.is_program() {
        true => runner(&a, backend, fallback)?,
        false => Runner::cpu(Backend::Soft, Rules::default()).map_err(e)?,
    };
    let start = std::time::Instant::now();
    let bar = (a.volume > 1 && std::io::stderr().is_terminal())
        .then(|| ProgressBar::new(a.volume.into()));
    let size = (a.size, a.size, a.volume);
    let mut tick = |_| bar.iter().for_each(|b| b.inc(1));
    let v = runner
        .render_volume(&noise, size, a.r, &mut tick)
        .map_err(e)?;
    let mut files = Vec::new();
    for (k, s) in v.slices.iter().enumerate() {
        let stem = match a.volume {
            1 => a.method.name().to_string(),
            _ => format!("{}_r{k:04}", a.method.name()),
        };
        let paths = mpnoise::io::write_slice(&a.out, &stem, s).map_err(e)?;
        files.extend(paths.map(|p| p.display().to_string()));
    }
    match bar {
        Some(bar) => bar.finish(),
        None if a.volume > 1 => eprintln!("{}/{} slices", a.volume, a.volume),
        None => {}
    }
    const TIMED_RUNS: usize = 3;
    let program = a.method.is_program();
    let timing = program.then(|| runner.time(&noise, (a.size, a.size, a.r), TIMED_RUNS));
    let timing = timing.transpose().map_err(e)?;
    // Fused32 runs no pass program; the references have no error but the model's 0.
    // Passes and copies per program run (a CPU machine runs a stack of a volume's
    // slices as one), texels per slice; Fused32 runs no pass program.
    let float = matches!(backend, Backend::Fused32Cpu { .. } | Backend::Fused32Gpu);
    let cost = Some(v.cost).filter(|_| program && !float);
    let per = |n: usize| n as u64 / u64::from(v.cost.runs.max(1));
    let (rms, max) = match a.method {
        _ if program => {
            let error = noise.volume_error(&v, a.r).map_err(e)?;
            (Some(error.rms), Some(error.max))
        }
        Method::Model => (Some(0.0), Some(0.0)),
        _ => (None, None),
    };
    let line = json!({
        "method": a.method.name(),
        "backend": match (program, runner.backend().is_gpu()) { (false, _) => "cpu", (_, true) => "gpu", _ => "soft" },
        "adapter": format!("{}: {}", runner.backend().name(), runner.adapter()),
        "rules": runner.rules().map(|r| r.to_string()),
        "width": a.size, "height": a.size, "r": a.r, "frac_bits": format.frac_bits(),
        "interp": Interp::from(a.interp).name(), "stages": a.stages,
        "fused": a.fused, "render_to_texture": a.copies == OnOff::Off,
        "format": a.format.2, "hash": Hash::from(a.hash).name(),
        "msamples_per_s": timing.map(|t| t.msamples_per_s), "timed_runs": timing.map(|_| TIMED_RUNS),
        "samples_per_run": timing.map(|_| u64::from(a.size).pow(2)), "seconds_per_run": timing.map(|t| t.seconds),
        "passes": cost.map(|c| per(c.after.passes)), "copies": cost.map(|c| per(c.after.copies)),
        "texels": cost.map(|c| c.after.texels / u64::from(a.volume)),
        "passes_before": cost.map(|c| per(c.before.passes)), "copies_before": cost.map(|c| per(c.before.copies)),
        "texels_before": cost.map(|c| c.before.texels / u64::from(a.volume)),
        "prune": a.prune.on(), "band_limit": cost.and_then(|c| c.band_limit),
        "octaves": a.octaves, "beta": a.beta, "sum": Sum::from(a.sum).name(),
        "rms_lsb": rms, "max_lsb": max, "files": files,
        "ms": start.elapsed().as_secs_f64() * 1e3,
    });
    Ok(line.to_string())
}

fn main() -> std::process::ExitCode {
    flags::main(check, run)
}
