//! Dumps slices of a noise method as 8-bit grey PNG and f32 EXR.
//!
//! ```text
//! cargo run --release --example slices -- --method M --backend B --size N --r R --frac-bits F --out DIR [--volume K]
//! ```
//!
//! `--variant` picks how the SGI program is built: `as-written` (the paper's listing,
//! 131 passes), `folded` (101) or `shared` (83); all give the same bytes.
//! With no `--method` it runs the SGI pass program on the GPU, falling back to the soft
//! machine (with a notice on stderr) where no adapter exists. `--adapter NAME` picks
//! the GPU adapter by a part of its name (as `MPNOISE_ADAPTER` does); `--rules NAME`
//! the soft machine's rule set (`lavapipe`, `softpipe`, `exact`, `half-up`; default
//! `exact`), or `probed` for the rules probed on the adapter. Ends by printing one JSON
//! line on stdout. Bad arguments exit with status 2 and one line on stderr; nothing is
//! written then.

#[path = "common/flags.rs"]
mod flags;

use clap::{Parser, ValueEnum};
use flags::{HashArg, InterpArg, OnOff, SumArg};
use indicatif::{ProgressBar, ProgressStyle};
use mpnoise::accuracy::LsbError;
use mpnoise::fb::Precision;
use mpnoise::fb::Rules;
use mpnoise::gpu::Float32Gpu;
use mpnoise::gpu::{Context, GpuMachine, GpuOptions};
use mpnoise::lattice::Octaves;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::optimize::Cost;
use mpnoise::programs::combiner::CombinerOptions;
use mpnoise::programs::sgi::SgiOptions;
use mpnoise::programs::Accumulate;
use mpnoise::slice::{self, Method, SliceSpec};
use mpnoise::FixedPoint;
use mpnoise::Noise;
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// `--method`: a [`Method`] by its name.
fn parse_method(name: &str) -> Result<Method, String> {
    Method::named(name).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL
            .iter()
            .chain(&[Method::Plane])
            .map(|m| m.name())
            .collect();
        format!("{name:?} is not a method: {}", names.join(", "))
    })
}

/// Where a pass program runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Backend {
    Gpu,
    Soft,
}

/// How the SGI program is built (all give the same bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Variant {
    /// The paper's listing: 131 passes.
    AsWritten,
    /// CopyPixels folded into the draws before them: 101 passes.
    Folded,
    /// Folded, and each axis's random components looked up once: 83 passes.
    Shared,
}

/// Slices of a noise method as 8-bit grey PNG and f32 EXR, and one JSON line.
#[derive(Debug, Parser)]
#[command(name = "slices")]
struct Args {
    /// The method: rayshade, value-cubic, value-linear, model (references), or the
    /// pass programs sgi, general, combiner, plane (2D noise over s and t).
    #[arg(long, default_value = "sgi", value_parser = parse_method)]
    method: Method,
    /// Where a pass program runs (default: the GPU, else the soft machine).
    #[arg(long, value_enum)]
    backend: Option<Backend>,
    /// The GPU adapter whose `backend: name` contains NAME.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    /// The soft machine's rule set: lavapipe, softpipe, exact, half-up, or probed (the
    /// adapter's).
    #[arg(long, value_name = "NAME", default_value = "exact", value_parser = parse_rules)]
    rules: RulesArg,
    /// How the SGI program is built.
    #[arg(long, value_enum, default_value = "as-written")]
    variant: Variant,
    /// How the pass programs weight the corners: linear, or the conclusion's cubic.
    #[arg(long, value_enum, default_value = "linear")]
    interp: InterpArg,
    /// General combiner stages per pass of the combiner program: 2 (the GeForce2's) or
    /// 8 (the GeForce3's).
    #[arg(long, default_value_t = 2, value_parser = parse_stages)]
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
    /// Run the pass program fused into one per-texel function on the chosen backend:
    /// 8 keeps every op's 8-bit result (the multipass bytes), 32 computes the SGI and
    /// general programs' algorithm in f32 with no quantization; absent: multipass.
    #[arg(long, value_parser = parse_fused)]
    fused: Option<u32>,
    /// `on`: every save an explicit texture copy (as written); `off`: render to
    /// texture (section 6.2), the same bytes with the copies left out (the multipass
    /// GPU machine only).
    #[arg(long, value_enum, default_value = "on")]
    copies: OnOff,
    /// The framebuffer format: rgba8 (the paper's), rgba16f or rgba32f (the precision
    /// sweep on the multipass GPU machine, judged by the error against the model), or
    /// packed24 (section 6.1: the weights and sum in packed 16.8 luminance combiners
    /// over rgba8, on every machine; judged against its own model).
    #[arg(long, value_enum, default_value = "rgba8")]
    format: FormatArg,
    /// How the SGI program combines a lattice point's component randoms: sum (the
    /// paper's additive blends) or xor (section 6.3's exclusive-or blend).
    #[arg(long, value_enum, default_value = "sum")]
    hash: HashArg,
    /// Octaves of a 1/f^beta sum of the sgi program (1: the noise itself).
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
    /// Band-limit the octave sum: octaves above the slice's Nyquist limit add their
    /// mean instead of aliasing (changes the bytes; judged against its own model).
    #[arg(long)]
    band_limit: bool,
}

/// `--format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FormatArg {
    Rgba8,
    Rgba16f,
    Rgba32f,
    Packed24,
}

impl FormatArg {
    fn precision(self) -> Precision {
        match self {
            Self::Rgba8 | Self::Packed24 => Precision::Unorm8,
            Self::Rgba16f => Precision::Float16,
            Self::Rgba32f => Precision::Float32,
        }
    }

    /// A float format of the precision sweep.
    fn is_float(self) -> bool {
        matches!(self, Self::Rgba16f | Self::Rgba32f)
    }

    fn accumulate(self) -> Accumulate {
        match self {
            Self::Packed24 => Accumulate::Packed24,
            _ => Accumulate::Blend8,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Packed24 => Accumulate::Packed24.name(),
            f => f.precision().name(),
        }
    }
}

fn parse_fused(s: &str) -> Result<u32, String> {
    match s {
        "8" => Ok(8),
        "32" => Ok(32),
        _ => Err(format!(
            "{s:?} is not 8 (every op's 8-bit result) or 32 (f32, no quantization)"
        )),
    }
}

fn parse_stages(s: &str) -> Result<usize, String> {
    match s {
        "2" => Ok(2),
        "8" => Ok(8),
        _ => Err(format!("{s:?} is not 2 or 8")),
    }
}

/// A named rule set, or the adapter's probed one (`None`).
#[derive(Debug, Clone, Copy)]
struct RulesArg(Option<Rules>);

fn parse_rules(name: &str) -> Result<RulesArg, String> {
    match name {
        "probed" => Ok(RulesArg(None)),
        name => Rules::named(name)
            .map(|r| RulesArg(Some(r)))
            .map_err(|e| e.to_string()),
    }
}

/// Checks what clap cannot: every slice's r wraps into the 8-bit format exactly.
fn check(a: &Args) -> Result<FixedPoint, String> {
    let format = FixedPoint::new(a.frac_bits).map_err(|e| e.to_string())?;
    if a.fused == Some(32) && !a.method.is_program() {
        return Err("--fused 32 computes the sgi, general and combiner programs only".into());
    }
    if a.format.is_float()
        && (a.fused.is_some() || a.backend == Some(Backend::Soft) || !a.method.is_program())
    {
        return Err("--format rgba16f|rgba32f runs a pass program on the multipass GPU machine only; drop --fused and --backend soft".into());
    }
    if !(a.beta.is_finite() && a.beta >= 0.0) {
        return Err(format!("--beta {} is not a finite number >= 0", a.beta));
    }
    let sum = a.octaves > 1 || a.sum == SumArg::Turbulence;
    if sum && a.method != Method::Sgi {
        return Err("--octaves and --sum turbulence sum octaves of the sgi program only".into());
    }
    if a.format == FormatArg::Packed24 && (a.fused == Some(32) || !a.method.is_program()) {
        return Err("--format packed24 weights and sums a pass program in packed combiners: drop --fused 32, use the sgi, general or combiner method".into());
    }
    if sum && (a.fused == Some(32) || a.format != FormatArg::Rgba8) {
        return Err("--octaves and --sum turbulence run on 8-bit framebuffers: drop --fused 32 and --format".into());
    }
    if a.hash == HashArg::Xor && !matches!(a.method, Method::Sgi | Method::Plane) {
        return Err("--hash xor builds the sgi and plane programs only".into());
    }
    if a.copies == OnOff::Off && (a.fused.is_some() || a.backend == Some(Backend::Soft)) {
        return Err("--copies off renders to texture on the multipass GPU machine only; drop --fused and --backend soft".into());
    }
    let last = a.r + f64::from(a.volume - 1) / f64::from(format.shift());
    for r in [a.r, last] {
        format.encode_wrapping(r).map_err(|e| format!("--r: {e}"))?;
    }
    Ok(format)
}

fn prepare_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create output folder {}: {e}", dir.display()))?;
    // Probe that it is writable before any rendering.
    let probe = dir.join(format!(".slices-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| format!("cannot write into {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// The headless context `--adapter` (or `MPNOISE_ADAPTER`) names, else the best one.
fn context(adapter: &Option<String>) -> mpnoise::Result<Context> {
    match adapter {
        Some(name) => Context::named(name),
        None => Context::new_headless(),
    }
}

/// What a pass program runs on: the machine, its backend name, the adapter and the
/// rule set it follows (`None` where no probe matched one).
type Chosen = (Box<dyn Machine>, &'static str, String, Option<Rules>);

fn soft(rules: Rules, fused: bool) -> Chosen {
    let m: Box<dyn Machine> = if fused {
        Box::new(FusedMachine::with_rules(rules))
    } else {
        Box::new(SoftMachine::with_rules(rules))
    };
    let d = m.describe();
    (m, "soft", d, Some(rules))
}

fn machine(a: &Args) -> Result<Chosen, String> {
    let probed = |ctx: &Context| -> Result<Rules, String> {
        let probe = ctx.probe().map_err(|e| e.to_string())?;
        probe.rules.ok_or_else(|| {
            let why = probe.differences.join("; ");
            format!("the rules of {} are not known: {why}", probe.adapter)
        })
    };
    if a.backend == Some(Backend::Soft) {
        let rules = match a.rules.0 {
            Some(r) => r,
            None => probed(&context(&a.adapter).map_err(|e| e.to_string())?)?,
        };
        return Ok(soft(rules, a.fused.is_some()));
    }
    let gpu = context(&a.adapter).and_then(|ctx| {
        let m: Box<dyn Machine> = match a.fused {
            Some(_) => Box::new(mpnoise::gpu::FusedGpu::new(&ctx)?),
            None => Box::new(mpnoise::gpu::GpuMachine::with_options(
                &ctx,
                mpnoise::gpu::GpuOptions {
                    render_to_texture: a.copies == OnOff::Off,
                    ..Default::default()
                },
            )?),
        };
        Ok((ctx, m))
    });
    match gpu {
        Ok((ctx, m)) => {
            let rules = ctx.probe().ok().and_then(|p| p.rules);
            Ok((m, "gpu", ctx.adapter_name().to_owned(), rules))
        }
        Err(e)
            if a.backend == Some(Backend::Gpu) || a.adapter.is_some() || a.copies == OnOff::Off =>
        {
            Err(e.to_string())
        }
        Err(e) => {
            eprintln!("notice: {e}; running on the soft machine instead");
            Ok(soft(a.rules.0.unwrap_or_default(), a.fused.is_some()))
        }
    }
}

/// A bar on a terminal; elsewhere one line at the end.
fn progress(total: u32) -> Option<ProgressBar> {
    if total < 2 || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(u64::from(total));
    if let Ok(style) = ProgressStyle::with_template("[{bar:30}] {pos}/{len} slices") {
        bar.set_style(style.progress_chars("#>."));
    }
    Some(bar)
}

fn programs(sgi: &SgiOptions, a: &Args) -> slice::ProgramOptions {
    slice::ProgramOptions {
        sgi: sgi.clone(),
        combiner: CombinerOptions {
            interp: sgi.interp,
            stages: a.stages,
            accumulate: sgi.accumulate,
            ..CombinerOptions::default()
        },
        octaves: Octaves {
            count: a.octaves,
            beta: a.beta,
            sum: a.sum.into(),
        },
        band_limit: None,
    }
}

/// The pass-program run: the [`Noise`] builder of the arguments.
fn noise(a: &Args, sgi: &SgiOptions, format: FixedPoint) -> Result<Noise, String> {
    Ok(Noise::of_method(a.method)
        .map_err(|e| e.to_string())?
        .split(format)
        .programs(programs(sgi, a))
        .prune(a.prune == OnOff::On)
        .band_limit(a.band_limit))
}

/// Million samples per second of the render and readback alone: the best of three
/// runs after a warm-up run (which makes the pipelines and tables), of the program
/// as it runs (pruned where it is).
/// Runs after a warm-up that the speed figure takes the fastest of.
const TIMED_RUNS: u32 = 3;

/// The fastest of [`TIMED_RUNS`] runs of `once` after one warm-up, in seconds.
fn fastest(mut once: impl FnMut() -> mpnoise::Result<()>) -> Result<f64, String> {
    let mut best = f64::INFINITY;
    for k in 0..=TIMED_RUNS {
        let start = Instant::now();
        once().map_err(|e| e.to_string())?;
        if k > 0 {
            best = best.min(start.elapsed().as_secs_f64());
        }
    }
    Ok(best)
}

/// The fastest run of a slice's program on `m` with its readback, in seconds.
fn throughput(m: &mut dyn Machine, sp: &slice::SliceProgram) -> Result<f64, String> {
    fastest(|| {
        m.run(&sp.program, &sp.input_refs())?;
        m.read(Target::Texture(sp.noise)).map(drop)
    })
}

/// Fused32 on the GPU (as `machine` picks one), or `None` for the CPU; with the
/// backend's name and description.
fn float_backend(a: &Args) -> Result<(Option<Float32Gpu>, &'static str, String), String> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpu = (None, "soft", format!("fused32 cpu ({threads} threads)"));
    if a.backend == Some(Backend::Soft) {
        return Ok(cpu);
    }
    match context(&a.adapter).and_then(|ctx| Ok((Float32Gpu::new(&ctx)?, ctx))) {
        Ok((g, ctx)) => Ok((Some(g), "gpu", ctx.adapter_name().to_owned())),
        Err(e) if a.backend == Some(Backend::Gpu) || a.adapter.is_some() => Err(e.to_string()),
        Err(e) => {
            eprintln!("notice: {e}; running on the CPU instead");
            Ok(cpu)
        }
    }
}

fn float_on(gpu: &mut Option<Float32Gpu>) -> slice::FloatBackend<'_> {
    match gpu {
        Some(g) => slice::FloatBackend::Gpu(g),
        None => {
            slice::FloatBackend::Cpu(std::thread::available_parallelism().map_or(1, |n| n.get()))
        }
    }
}

/// As [`throughput`], for Fused32: the f32 evaluation and its readback alone.
/// The fastest Fused32 run of the slice's algorithm (the one [`slice::render_float`]
/// runs), in seconds.
fn throughput_float(
    gpu: &mut Option<Float32Gpu>,
    spec: &SliceSpec,
    programs: &slice::ProgramOptions,
) -> Result<f64, String> {
    let (sp, algorithm) = slice::float_program(spec, programs).map_err(|e| e.to_string())?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    fastest(|| {
        match gpu {
            Some(g) => g.run(&algorithm, &sp.input_refs())?,
            None => algorithm.run(&sp.input_refs(), threads)?,
        };
        Ok(())
    })
}

fn run(a: Args, format: FixedPoint) -> Result<String, String> {
    prepare_dir(&a.out)?;
    let method = a.method;
    let float = a.fused == Some(32);
    let mut float_gpu = None;
    // The precision sweep: the multipass GPU machine on a float format.
    let mut sweep = None;
    let (mut m, backend, adapter, rules) = if a.format.is_float() {
        let ctx = context(&a.adapter).map_err(|e| e.to_string())?;
        let options = GpuOptions {
            precision: a.format.precision(),
            render_to_texture: a.copies == OnOff::Off,
            ..GpuOptions::default()
        };
        sweep = Some(GpuMachine::with_options(&ctx, options).map_err(|e| e.to_string())?);
        let m: Box<dyn Machine> = Box::new(SoftMachine::new());
        (m, "gpu", ctx.adapter_name().to_owned(), None)
    } else if float {
        let (g, backend, adapter) = float_backend(&a)?;
        float_gpu = g;
        let m: Box<dyn Machine> = Box::new(SoftMachine::new());
        (m, backend, adapter, None)
    } else if method.is_program() {
        machine(&a)?
    } else {
        let m: Box<dyn Machine> = Box::new(SoftMachine::new());
        (m, "cpu", "reference".to_owned(), None)
    };
    let mut sgi = SgiOptions {
        interp: a.interp.into(),
        accumulate: a.format.accumulate(),
        ..SgiOptions::default()
    };
    sgi.hash = a.hash.into();
    (sgi.fold_transfers, sgi.share_lookups) = match a.variant {
        Variant::AsWritten => (false, false),
        Variant::Folded => (true, false),
        Variant::Shared => (true, true),
    };
    let mut error = LsbError::default();
    let (mut passes, mut copies) = (0, 0);
    // The program's cost as built and as run (pruned), over the slice.
    let (mut before, mut after) = (Cost::default(), Cost::default());
    let mut band_limit = None;
    let builder = if method.is_program() {
        Some(noise(&a, &sgi, format)?)
    } else {
        None
    };
    let start = Instant::now();
    let mut files = Vec::new();
    let step = 1.0 / f64::from(format.shift());
    let bar = progress(a.volume);
    for k in 0..a.volume {
        let spec = SliceSpec {
            method,
            width: a.size,
            height: a.size,
            r: a.r + f64::from(k) * step,
            format,
        };
        let s = if let Some(gpu) = &mut sweep {
            let (s, stats) =
                slice::render_values(&spec, gpu, &programs(&sgi, &a)).map_err(|e| e.to_string())?;
            error.merge(&stats.error);
            (passes, copies) = (stats.passes, stats.copies);
            before = Cost {
                passes,
                copies,
                texels: (passes + copies) as u64 * u64::from(a.size) * u64::from(a.size),
            };
            after = before;
            s
        } else if float {
            let (s, e) = slice::render_float(&spec, &programs(&sgi, &a), float_on(&mut float_gpu))
                .map_err(|e| e.to_string())?;
            error.merge(&e);
            s
        } else {
            if let Some(builder) = &builder {
                let r = builder
                    .render_on(m.as_mut(), rules.as_ref(), a.size, a.size, spec.r)
                    .map_err(|e| e.to_string())?;
                error.merge(&r.error);
                (passes, copies) = (r.after.passes, r.after.copies);
                (before, after) = (r.before, r.after);
                band_limit = r.band_limit;
                r.slice
            } else {
                slice::render(&spec).map_err(|e| e.to_string())?
            }
        };
        let stem = if a.volume == 1 {
            method.name().to_string()
        } else {
            format!("{}_r{k:04}", method.name())
        };
        let png = a.out.join(format!("{stem}.png"));
        let exr = a.out.join(format!("{stem}.exr"));
        mpnoise::io::write_png(&png, s.width, s.height, &s.grey).map_err(|e| e.to_string())?;
        mpnoise::io::write_exr(&exr, s.width, s.height, &s.values).map_err(|e| e.to_string())?;
        files.push(png.display().to_string());
        files.push(exr.display().to_string());
        if let Some(bar) = &bar {
            bar.inc(1);
        }
    }
    match bar {
        Some(bar) => bar.finish(),
        None if a.volume > 1 => eprintln!("{}/{} slices", a.volume, a.volume),
        None => {}
    }
    // The speed: the fastest of TIMED_RUNS runs of the slice at r (not the volume),
    // readback included, as samples (texels) per second.
    let seconds = if method.is_program() {
        let spec = SliceSpec {
            method,
            width: a.size,
            height: a.size,
            r: a.r,
            format,
        };
        let programs = programs(&sgi, &a);
        let e = |e: mpnoise::Error| e.to_string();
        Some(if let Some(gpu) = &mut sweep {
            let sp = slice::slice_program(&spec, &programs)
                .map_err(e)?
                .ok_or("not a program")?;
            throughput(gpu, &sp)?
        } else if float {
            throughput_float(&mut float_gpu, &spec, &programs)?
        } else {
            let builder = builder.as_ref().ok_or("not a program")?;
            let plan = builder
                .plan(a.size, a.size, a.r, rules.as_ref())
                .map_err(e)?;
            throughput(m.as_mut(), &plan.slice)?
        })
    } else {
        None
    };
    let samples = u64::from(a.size) * u64::from(a.size);
    let msamples = seconds.map(|s| samples as f64 / s / 1e6);
    // The error against the f64 model: measured for pass programs, 0 for the model
    // itself, not defined for the other references.
    let (rms, max) = match method {
        _ if method.is_program() => (json!(error.rms), json!(error.max)),
        Method::Model => (json!(0.0), json!(0.0)),
        _ => (json!(null), json!(null)),
    };
    let line = json!({
        "method": method.name(),
        "backend": backend,
        "adapter": adapter,
        "rules": rules.map(|r| r.to_string()),
        "width": a.size,
        "height": a.size,
        "r": a.r,
        "frac_bits": format.frac_bits(),
        "interp": sgi.interp.name(),
        "stages": a.stages,
        "fused": a.fused,
        "render_to_texture": a.copies == OnOff::Off,
        "format": a.format.name(),
        "hash": sgi.hash.name(),
        "msamples_per_s": msamples,
        "timed_runs": seconds.map(|_| TIMED_RUNS),
        "samples_per_run": seconds.map(|_| samples),
        "seconds_per_run": seconds,
        // Fused32 runs no pass program.
        "passes": if float { json!(null) } else { json!(passes) },
        "copies": if float { json!(null) } else { json!(copies) },
        "texels": if float { json!(null) } else { json!(after.texels) },
        "passes_before": if float { json!(null) } else { json!(before.passes) },
        "copies_before": if float { json!(null) } else { json!(before.copies) },
        "texels_before": if float { json!(null) } else { json!(before.texels) },
        "prune": a.prune == OnOff::On,
        "band_limit": band_limit,
        "octaves": a.octaves,
        "beta": a.beta,
        "sum": programs(&sgi, &a).octaves.sum.name(),
        "rms_lsb": rms,
        "max_lsb": max,
        "files": files,
        "ms": start.elapsed().as_secs_f64() * 1e3,
    });
    Ok(line.to_string())
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            print!("{e}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // One line: clap's first paragraph (the error and the values it takes),
            // without the usage and hints after it.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let first = first.join(" ");
            let first = first.strip_prefix("error: ").unwrap_or(&first);
            eprintln!("error: {first}; see --help");
            return ExitCode::from(2);
        }
    };
    let format = match check(&args) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(args, format) {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
