//! Probes every adapter's 8-bit rules, runs the SGI program under every known rule set
//! on the soft machine and writes what they change into `--out`/rules.md, one JSON
//! line per finding on stdout:
//! `GALLIUM_DRIVER=softpipe cargo run --release --example rules -- [--slices K] [--out docs]`
//! (`MPNOISE_ADAPTER` limits the probes; `--slices K` runs K of the 256 slices).

use clap::Parser;
use mpnoise::accuracy::VolumeError;
use mpnoise::machine::SoftMachine;
use mpnoise::programs::sgi::{SgiOptions, ShiftRounding};
use mpnoise::rules::{Read, Rules};
use mpnoise::{FixedPoint, Noise};
use serde_json::json;
use std::fmt::Write as _;

const SIDE: u32 = 256;

/// Each adapter's 8-bit rules, and what the rule sets change in the SGI program.
#[derive(Debug, Parser)]
#[command(name = "rules")]
struct Args {
    /// How many of the 256 slices `r` to run (1 to 256).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u16).range(1..=256))]
    slices: u16,
    /// The folder for rules.md.
    #[arg(long, default_value = "docs")]
    out: std::path::PathBuf,
}

fn main() -> Result<(), mpnoise::Error> {
    let a = Args::parse();
    let step = 256 / usize::from(a.slices);
    let mut md = String::new();
    let quick = (step > 1).then(|| format!(" -- --slices {}", a.slices));
    let quick = quick.unwrap_or_default();
    let _ = writeln!(md, "# The 8-bit rules, and what they change\n\nWritten by `cargo run --release --example rules{quick}`, with `GALLIUM_DRIVER=softpipe` for the OpenGL adapter. The probes are this machine's; everything below them is the soft machine's, the same on any machine. What each rule part means: [accuracy.md](accuracy.md).\n\n## The adapters, probed\n\n| adapter | backend | probed rules | probe |\n| --- | --- | --- | --- |");
    for ctx in mpnoise::gpu::Context::all_headless().unwrap_or_default() {
        let probe = ctx.probe()?;
        eprintln!("{}", probe.summary());
        let line = json!({"adapter": probe.adapter, "backend": probe.backend, "rules": probe.rules.map(|r| r.to_string()), "differences": probe.differences, "probe_ms": probe.millis});
        println!("{line}");
        let rules = probe.rules_described();
        let _ = writeln!(
            md,
            "| `{}` | {} | {rules} | {:.2} s |",
            probe.adapter,
            probe.backend,
            probe.millis / 1e3
        );
    }

    // The SGI program as written at b_f = 4 under every rule set, with the crate's
    // shift bias and the paper's; and the paper's at b_f = 0, where ties reach the noise.
    let _ = writeln!(md, "\n## The SGI program under each rule set\n\n{} slices `r` of {SIDE}x{SIDE}, against `PaperModel` (same tables, fracshift weights); bytes differing from the `lavapipe` set's.\n\n| `b_f` | shift bias | rules | bytes differing | RMS LSB | worst slice RMS | max LSB | mean LSB | slices beyond 4 LSB | texels beyond 4 LSB |\n| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |", a.slices);
    let mut histograms = String::new();
    for (frac_bits, rounding) in [
        (4, ShiftRounding::Margin),
        (4, ShiftRounding::Paper),
        (0, ShiftRounding::Paper),
    ] {
        let format = FixedPoint::new(frac_bits)?;
        let mut programs = mpnoise::slice::ProgramOptions::default();
        programs.sgi.rounding = rounding;
        let noise = Noise::sgi().split(format).programs(programs).prune(false);
        let mut base = Vec::new();
        for (name, rules) in Rules::known() {
            let mut m = SoftMachine::with_rules(rules);
            let (mut v, mut bytes) = (VolumeError::new(4.0), Vec::new());
            for r in (0..256).step_by(step) {
                let plan = noise.plan(SIDE, SIDE, r as f64 / f64::from(format.shift()), None)?;
                let (slice, _) = plan.slice.run_on(&mut m)?;
                v.add(&slice.grey, &plan.slice.expected)?;
                bytes.extend(slice.grey);
            }
            base = if base.is_empty() { bytes.clone() } else { base };
            let differ = bytes.iter().zip(&base).filter(|(a, b)| a != b).count();
            let (e, worst) = (&v.all, v.worst_slice_rms());
            let line = json!({"program": "sgi", "frac_bits": frac_bits, "shift_bias": format!("{rounding:?}"), "rules": name, "texels": bytes.len(), "differ_from_lavapipe": differ, "rms_lsb": e.rms, "max_lsb": e.max, "mean_lsb": e.mean, "slices": v.slices.len(), "worst_slice_rms_lsb": worst, "slices_beyond_4_lsb": v.slices_beyond(), "texels_beyond_4_lsb": v.texels_beyond, "histogram": e.histogram_line()});
            println!("{line}");
            let _ = writeln!(md, "| {frac_bits} | {rounding:?} | `{name}` | {differ} of {} | {:.4} | {worst:.4} | {:.2} | {:+.4} | {} | {} |", bytes.len(), e.rms, e.max, e.mean, v.slices_beyond(), v.texels_beyond);
            if frac_bits != 0 && name == "lavapipe" {
                let _ = writeln!(
                    histograms,
                    "- `b_f = {frac_bits}`, {rounding:?} bias: {}",
                    e.histogram_line()
                );
            }
        }
    }
    let _ = writeln!(
        md,
        "\nHistograms of the rounded error (LSB:count), the same under every set:\n\n{histograms}"
    );

    // The paper's shift bias -0.5/255 on every input code at every split, under each
    // rule set: the integer parts it gets wrong (each on a tie).
    let splits: Vec<String> = (0..=8).map(|b| format!("`b_f = {b}`")).collect();
    let _ = writeln!(md, "## Integer parts under the paper's shift bias\n\nThe paper's `-0.5/255` on all 256 codes: the integer parts it gets wrong at each split.\n\n| rules | {} |\n| --- |{}", splits.join(" | "), " ---: |".repeat(9));
    for (name, rules) in Rules::known() {
        let mut cells = Vec::new();
        for f in FixedPoint::all() {
            let paper = SgiOptions {
                format: f,
                rounding: ShiftRounding::Paper,
                ..SgiOptions::default()
            };
            let int = mpnoise::machine::integer_parts(&paper, rules)?;
            let wrong: Vec<u8> = (0..=255u8)
                .filter(|&c| int[usize::from(c)] != f.int_part(c))
                .collect();
            let codes = if wrong.len() <= 8 {
                json!(wrong)
            } else {
                json!(null)
            };
            println!(
                "{}",
                json!({"shift_bias": "Paper", "rules": name, "frac_bits": f.frac_bits(), "integer_parts_wrong": wrong.len(), "codes": codes})
            );
            cells.push(match wrong.len() {
                1..=4 => format!("{} ({wrong:?})", wrong.len()),
                n => n.to_string(),
            });
        }
        let _ = writeln!(md, "| `{name}` | {} |", cells.join(" | "));
    }

    // The two read rules: bytes whose f32 differs (by an ulp).
    let [reciprocal, exact] = [Read::Reciprocal, Read::Exact].map(|read| Rules {
        read,
        ..Rules::default()
    });
    let differ: Vec<u8> = (0..=255u8)
        .filter(|&c| reciprocal.read(c) != exact.read(c))
        .collect();
    let ulp = differ.iter().all(|&c| {
        reciprocal
            .read(c)
            .to_bits()
            .abs_diff(exact.read(c).to_bits())
            == 1
    });
    println!(
        "{}",
        json!({"read_rules_differ_on_bytes": differ.len(), "by_one_ulp": ulp})
    );
    let each = if ulp { ", each by one ulp" } else { "" };
    let _ = writeln!(md, "\n## The two read rules\n\n`reciprocal` and `exact` give different `f32` for {} of the 256 bytes{each}.", differ.len());
    mpnoise::io::check_writable(&a.out)?;
    mpnoise::io::write_atomic(&a.out.join("rules.md"), |w| w.write_all(md.as_bytes()))
}
