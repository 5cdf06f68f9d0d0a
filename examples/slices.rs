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

use mpnoise::accuracy::LsbError;
use mpnoise::fb::Rules;
use mpnoise::gpu::Context;
use mpnoise::machine::{Machine, SoftMachine};
use mpnoise::programs::sgi::SgiOptions;
use mpnoise::slice::{self, Method, SliceSpec};
use mpnoise::FixedPoint;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const USAGE: &str = "usage: slices [--method sgi|rayshade|value-linear|value-cubic|model] \
[--backend gpu|soft] [--adapter NAME] [--rules lavapipe|softpipe|exact|half-up|probed] \
[--variant as-written|folded|shared] [--size N] [--r R] [--frac-bits F] [--out DIR] [--volume K]";

/// Where a pass program runs.
#[derive(Clone, Copy, PartialEq)]
enum Backend {
    /// The GPU if there is one, else the soft machine.
    Auto,
    Gpu,
    Soft,
}

struct Args {
    method: Method,
    backend: Backend,
    /// The adapter, by a part of its name.
    adapter: Option<String>,
    /// The soft machine's rule set; `None` for the adapter's probed rules.
    rules: Option<Rules>,
    /// How the SGI program is built (all variants give the same bytes).
    sgi: SgiOptions,
    size: u32,
    r: f64,
    format: FixedPoint,
    out: PathBuf,
    volume: u32,
}

fn parse_args(mut args: impl Iterator<Item = String>) -> Result<Option<Args>, String> {
    let mut a = Args {
        method: Method::Sgi,
        backend: Backend::Auto,
        adapter: None,
        rules: Some(Rules::default()),
        sgi: SgiOptions::default(),
        size: 256,
        r: 0.0,
        format: FixedPoint::default(),
        out: PathBuf::from("out"),
        volume: 1,
    };
    while let Some(flag) = args.next() {
        if flag == "--help" || flag == "-h" {
            return Ok(None);
        }
        let mut value = || {
            args.next()
                .ok_or_else(|| format!("{flag} needs a value; {USAGE}"))
        };
        match flag.as_str() {
            "--method" => {
                let v = value()?;
                a.method = Method::ALL
                    .into_iter()
                    .find(|m| m.name() == v)
                    .ok_or_else(|| {
                        let known = Method::ALL.map(Method::name).join(", ");
                        format!("unknown method {v:?}; choose one of: {known}")
                    })?;
            }
            "--adapter" => a.adapter = Some(value()?),
            "--rules" => {
                let v = value()?;
                a.rules = match v.as_str() {
                    "probed" => None,
                    name => Some(Rules::named(name).map_err(|e| e.to_string())?),
                };
            }
            "--backend" => {
                a.backend = match value()?.as_str() {
                    "gpu" => Backend::Gpu,
                    "soft" => Backend::Soft,
                    other => return Err(format!("unknown backend {other:?}; choose gpu or soft")),
                }
            }
            "--variant" => {
                let (fold, share) = match value()?.as_str() {
                    "as-written" => (false, false),
                    "folded" => (true, false),
                    "shared" => (true, true),
                    other => {
                        return Err(format!(
                            "unknown variant {other:?}; choose as-written, folded or shared"
                        ))
                    }
                };
                a.sgi.fold_transfers = fold;
                a.sgi.share_lookups = share;
            }
            "--size" => a.size = number(&flag, &value()?)?,
            "--r" => {
                let v = value()?;
                a.r = v
                    .parse()
                    .map_err(|_| format!("--r takes a number, got {v:?}"))?;
            }
            "--frac-bits" => {
                let f = number(&flag, &value()?)?;
                a.format = FixedPoint::new(f).map_err(|e| e.to_string())?;
            }
            "--out" => a.out = PathBuf::from(value()?),
            "--volume" => a.volume = number(&flag, &value()?)?,
            other => return Err(format!("unknown argument {other:?}; {USAGE}")),
        }
    }
    if a.size == 0 || a.size > slice::MAX_REFERENCE_SIDE {
        return Err(format!(
            "--size must be in 1..={}, got {}",
            slice::MAX_REFERENCE_SIDE,
            a.size
        ));
    }
    if a.volume == 0 || a.volume > 4096 {
        return Err(format!("--volume must be in 1..=4096, got {}", a.volume));
    }
    // Every slice's r must wrap into the 8-bit format exactly.
    let last = a.r + f64::from(a.volume - 1) / f64::from(a.format.shift());
    for r in [a.r, last] {
        a.format
            .encode_wrapping(r)
            .map_err(|e| format!("--r: {e}"))?;
    }
    Ok(Some(a))
}

fn number(flag: &str, v: &str) -> Result<u32, String> {
    v.parse()
        .map_err(|_| format!("{flag} takes a whole number, got {v:?}"))
}

/// A string as a JSON string literal.
fn json_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn progress(done: u32, total: u32) {
    if total < 2 {
        return;
    }
    let width = 30;
    let filled = (done as usize * width) / total as usize;
    eprint!(
        "\r[{}{}] {done}/{total} slices",
        "#".repeat(filled),
        ".".repeat(width - filled)
    );
    if done == total {
        eprintln!();
    }
    let _ = std::io::stderr().flush();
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
/// rule set it follows (`null` where no probe matched one).
type Chosen = (Box<dyn Machine>, &'static str, String, Option<String>);

fn machine(a: &Args) -> Result<Chosen, String> {
    let probed = |ctx: &Context| -> Result<Rules, String> {
        let probe = ctx.probe().map_err(|e| e.to_string())?;
        probe.rules.ok_or_else(|| {
            format!(
                "the rules of {} are not known: {}",
                probe.adapter,
                probe.differences.join("; ")
            )
        })
    };
    if a.backend == Backend::Soft {
        let rules = match a.rules {
            Some(r) => r,
            None => probed(&context(&a.adapter).map_err(|e| e.to_string())?)?,
        };
        let m = SoftMachine::with_rules(rules);
        let d = m.describe();
        return Ok((Box::new(m), "soft", d, Some(rules.to_string())));
    }
    let gpu =
        context(&a.adapter).and_then(|ctx| mpnoise::gpu::GpuMachine::new(&ctx).map(|m| (ctx, m)));
    match gpu {
        Ok((ctx, m)) => {
            let rules = ctx
                .probe()
                .ok()
                .and_then(|p| p.rules)
                .map(|r| r.to_string());
            Ok((Box::new(m), "gpu", ctx.adapter_name().to_owned(), rules))
        }
        Err(e) if a.backend == Backend::Gpu || a.adapter.is_some() => Err(e.to_string()),
        Err(e) => {
            eprintln!("notice: {e}; running on the soft machine instead");
            let rules = a.rules.unwrap_or_default();
            let m = SoftMachine::with_rules(rules);
            let d = m.describe();
            Ok((Box::new(m), "soft", d, Some(rules.to_string())))
        }
    }
}

fn run(a: Args) -> Result<String, String> {
    prepare_dir(&a.out)?;
    let (mut m, backend, adapter, rules) = if a.method.is_program() {
        machine(&a)?
    } else {
        (
            Box::new(SoftMachine::new()) as Box<dyn Machine>,
            "cpu",
            "reference".to_owned(),
            None,
        )
    };
    let mut error = LsbError::default();
    let (mut passes, mut copies) = (0, 0);
    let start = Instant::now();
    let mut files = Vec::new();
    let step = 1.0 / f64::from(a.format.shift());
    progress(0, a.volume);
    for k in 0..a.volume {
        let spec = SliceSpec {
            method: a.method,
            width: a.size,
            height: a.size,
            r: a.r + f64::from(k) * step,
            format: a.format,
        };
        let (s, stats) =
            slice::render_with(&spec, m.as_mut(), &a.sgi).map_err(|e| e.to_string())?;
        if let Some(stats) = stats {
            error.merge(&stats.error);
            (passes, copies) = (stats.passes, stats.copies);
        }
        let stem = if a.volume == 1 {
            a.method.name().to_string()
        } else {
            format!("{}_r{k:04}", a.method.name())
        };
        let png = a.out.join(format!("{stem}.png"));
        let exr = a.out.join(format!("{stem}.exr"));
        mpnoise::io::write_png(&png, s.width, s.height, &s.grey).map_err(|e| e.to_string())?;
        mpnoise::io::write_exr(&exr, s.width, s.height, &s.values).map_err(|e| e.to_string())?;
        files.push(png.display().to_string());
        files.push(exr.display().to_string());
        progress(k + 1, a.volume);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let files: Vec<String> = files.iter().map(|f| json_str(f)).collect();
    // The error against the f64 model: measured for pass programs, 0 for the model
    // itself, not defined for the other references.
    let (rms, max) = match a.method {
        _ if a.method.is_program() => (format!("{:.4}", error.rms), format!("{:.4}", error.max)),
        Method::Model => ("0".to_owned(), "0".to_owned()),
        _ => ("null".to_owned(), "null".to_owned()),
    };
    Ok(format!(
        "{{\"method\":{},\"backend\":{},\"adapter\":{},\"rules\":{},\"width\":{},\"height\":{},\"r\":{},\"frac_bits\":{},\"passes\":{passes},\"copies\":{copies},\"rms_lsb\":{rms},\"max_lsb\":{max},\"files\":[{}],\"ms\":{:.3}}}",
        json_str(a.method.name()),
        json_str(backend),
        json_str(&adapter),
        rules.as_deref().map_or("null".to_owned(), json_str),
        a.size,
        a.size,
        a.r,
        a.format.frac_bits(),
        files.join(","),
        ms
    ))
}

fn main() -> ExitCode {
    match parse_args(std::env::args().skip(1)) {
        Ok(None) => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        Ok(Some(a)) => match run(a) {
            Ok(json) => {
                println!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
