//! Dumps slices of a noise method as 8-bit grey PNG and f32 EXR.
//!
//! ```text
//! cargo run --release --example slices -- --method M --size N --r R --frac-bits F --out DIR [--volume K]
//! ```
//!
//! Ends by printing one JSON line on stdout. Bad arguments exit with status 2 and one
//! line on stderr; nothing is written then.

use mpnoise::slice::{self, Method, SliceSpec};
use mpnoise::FixedPoint;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const USAGE: &str = "usage: slices [--method rayshade|value-linear|value-cubic|model] [--size N] \
[--r R] [--frac-bits F] [--out DIR] [--volume K]";

struct Args {
    method: Method,
    size: u32,
    r: f64,
    format: FixedPoint,
    out: PathBuf,
    volume: u32,
}

fn parse_args(mut args: impl Iterator<Item = String>) -> Result<Option<Args>, String> {
    let mut a = Args {
        method: Method::Model,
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
            "--method" => a.method = value()?.parse().map_err(|e| format!("{e}"))?,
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
    if !a.r.is_finite() {
        return Err(format!("--r must be finite, got {}", a.r));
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

fn run(a: Args) -> Result<String, String> {
    prepare_dir(&a.out)?;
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
        let s = slice::render(&spec).map_err(|e| e.to_string())?;
        let stem = if a.volume == 1 {
            a.method.name().to_string()
        } else {
            format!("{}_r{k:04}", a.method.name())
        };
        let png = a.out.join(format!("{stem}.png"));
        let exr = a.out.join(format!("{stem}.exr"));
        slice::write_png(&png, s.width, s.height, &s.grey).map_err(|e| e.to_string())?;
        slice::write_exr(&exr, s.width, s.height, &s.values).map_err(|e| e.to_string())?;
        files.push(png.display().to_string());
        files.push(exr.display().to_string());
        progress(k + 1, a.volume);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let files: Vec<String> = files.iter().map(|f| json_str(f)).collect();
    Ok(format!(
        "{{\"method\":{},\"backend\":\"cpu\",\"adapter\":\"reference\",\"width\":{},\"height\":{},\"r\":{},\"frac_bits\":{},\"files\":[{}],\"ms\":{:.3}}}",
        json_str(a.method.name()),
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
