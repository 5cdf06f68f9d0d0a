//! Probes the 8-bit rules of every adapter there is, then runs the SGI program under
//! every known rule set on the soft machine and says what the rule sets change.
//!
//! ```text
//! GALLIUM_DRIVER=softpipe cargo run --release --example rules -- [--slices K] [--out docs]
//! ```
//!
//! `MPNOISE_ADAPTER=<part of a name>` limits the probes to the adapters that match;
//! `--slices K` runs K of the 256 slices `r` (default all 256). Prints one JSON line per
//! adapter and per rule set, with each rule set's error against `PaperModel` slice by
//! slice (the worst slice's RMS, the slices and texels beyond 4 LSB, the histogram);
//! then the integer parts the paper's shift bias gets wrong at each split, and the
//! bytes whose two `read` rules differ. Writes the same as `rules.md` into `--out`.

use clap::Parser;
use mpnoise::accuracy::LsbError;
use mpnoise::fb::{Read, Rules};
use mpnoise::gpu::Context;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::programs::sgi::{self, SgiOptions, ShiftRounding};
use mpnoise::reference::PaperModel;
use mpnoise::FixedPoint;
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;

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
    out: PathBuf,
}

fn main() -> Result<(), mpnoise::Error> {
    let a = Args::parse();
    let slices = usize::from(a.slices);
    let mut md = String::new();
    let _ = writeln!(md, "# The 8-bit rules, and what they change\n");
    let _ = writeln!(
        md,
        "Written by `cargo run --release --example rules{}`, with `GALLIUM_DRIVER=softpipe` for the OpenGL adapter. The probes are this machine's; everything below them is the soft machine's, the same on any machine. What each rule part means: [accuracy.md](accuracy.md).\n",
        if slices == 256 {
            String::new()
        } else {
            format!(" -- --slices {slices}")
        }
    );
    let _ = writeln!(md, "## The adapters, probed\n");
    let _ = writeln!(md, "| adapter | backend | probed rules | probe |");
    let _ = writeln!(md, "| --- | --- | --- | --- |");
    match Context::all_headless() {
        Ok(contexts) if !contexts.is_empty() => {
            for ctx in &contexts {
                let probe = ctx.probe()?;
                eprintln!("{}", probe.summary());
                for part in &probe.parts {
                    eprintln!(
                        "  {:<29} {:>7} values, matched {:?}",
                        part.name, part.cases, part.matched
                    );
                }
                let line = json!({
                    "adapter": probe.adapter,
                    "backend": probe.backend,
                    "rules": probe.rules.map(|r| r.to_string()),
                    "differences": probe.differences,
                    "probe_ms": probe.millis,
                });
                println!("{line}");
                let rules = match (probe.known(), &probe.rules) {
                    (Some(name), Some(r)) => format!("`{name}`: {}", r.describe()),
                    (None, Some(r)) => format!("no known set: {}", r.describe()),
                    (_, None) => format!("incomplete: {}", probe.differences.join("; ")),
                };
                let _ = writeln!(
                    md,
                    "| `{}` | {} | {rules} | {:.2} s |",
                    probe.adapter,
                    probe.backend,
                    probe.millis / 1e3
                );
            }
        }
        Ok(_) => eprintln!("no adapter to probe"),
        Err(e) => eprintln!("no adapter to probe: {e}"),
    }

    // The SGI program as written at b_f = 4 under every rule set, with the crate's
    // shift bias and the paper's; and the paper's at b_f = 0, where ties reach the noise.
    let _ = writeln!(
        md,
        "\n## The SGI program under each rule set\n\n{slices} slices `r` of {SIDE}x{SIDE}, against `PaperModel` (same tables, fracshift weights); bytes differing from the `lavapipe` set's.\n"
    );
    let _ = writeln!(md, "| `b_f` | shift bias | rules | bytes differing | RMS LSB | worst slice RMS | max LSB | mean LSB | slices beyond 4 LSB | texels beyond 4 LSB |");
    let _ = writeln!(
        md,
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    let mut histograms = String::new();
    let step = 256 / slices;
    let cases = [
        (4, ShiftRounding::Margin),
        (4, ShiftRounding::Paper),
        (0, ShiftRounding::Paper),
    ];
    for (frac_bits, rounding) in cases {
        let o = SgiOptions {
            format: FixedPoint::new(frac_bits)?,
            rounding,
            ..SgiOptions::default()
        };
        let p = sgi::program(SIDE, SIDE, &o)?;
        let model = PaperModel::new(o.format, o.tables.clone(), o.weights);
        let mut noise: Vec<(&str, Vec<u8>)> = Vec::new();
        for (name, rules) in Rules::known() {
            let mut m = SoftMachine::with_rules(rules);
            let mut all = Vec::new();
            for r in (0..256).step_by(step) {
                let inputs = sgi::slice_inputs(SIDE, SIDE, r as u8)?;
                m.run(&p.program, &[&inputs[0], &inputs[1], &inputs[2]])?;
                all.extend(m.read(Target::Texture(p.textures.noise))?.channel(0)?);
            }
            noise.push((name, all));
        }
        let expected: Vec<f64> = (0..256)
            .step_by(step)
            .flat_map(|r| {
                let model = &model;
                (0..SIDE * SIDE)
                    .map(move |i| model.eval_codes([(i % SIDE) as u8, (i / SIDE) as u8, r as u8]))
            })
            .collect();
        let base = &noise[0].1;
        let per_slice = (SIDE * SIDE) as usize;
        for (name, bytes) in &noise {
            let e = LsbError::measure(bytes, &expected)?;
            let differ = bytes.iter().zip(base).filter(|(a, b)| a != b).count();
            let slices: Vec<LsbError> = bytes
                .chunks(per_slice)
                .zip(expected.chunks(per_slice))
                .map(|(b, x)| LsbError::measure(b, x))
                .collect::<Result<_, _>>()?;
            let worst_slice = slices.iter().map(|e| e.rms).fold(0.0, f64::max);
            let slices_beyond_4 = slices.iter().filter(|e| e.max > 4.0).count();
            let texels_beyond_4 = bytes
                .iter()
                .zip(&expected)
                .filter(|&(&b, &x)| (f64::from(b) - 255.0 * x).abs() > 4.0)
                .count();
            let line = json!({
                "program": "sgi",
                "frac_bits": frac_bits,
                "shift_bias": format!("{rounding:?}"),
                "rules": name,
                "texels": bytes.len(),
                "differ_from_lavapipe": differ,
                "rms_lsb": e.rms,
                "max_lsb": e.max,
                "mean_lsb": e.mean,
                "slices": slices.len(),
                "worst_slice_rms_lsb": worst_slice,
                "slices_beyond_4_lsb": slices_beyond_4,
                "texels_beyond_4_lsb": texels_beyond_4,
                "histogram": e.histogram_line(),
            });
            println!("{line}");
            let _ = writeln!(
                md,
                "| {frac_bits} | {rounding:?} | `{name}` | {differ} of {} | {:.4} | {worst_slice:.4} | {:.2} | {:+.4} | {slices_beyond_4} | {texels_beyond_4} |",
                bytes.len(),
                e.rms,
                e.max,
                e.mean
            );
            if frac_bits != 0 && *name == "lavapipe" {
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
    let _ = writeln!(
        md,
        "## Integer parts under the paper's shift bias\n\nThe paper's `-0.5/255` on all 256 codes: the integer parts it gets wrong at each split.\n"
    );
    let _ = writeln!(
        md,
        "| rules | {} |",
        (0..=8)
            .map(|b| format!("`b_f = {b}`"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(md, "| --- |{}", " ---: |".repeat(9));
    let codes: Vec<u8> = (0..=255).collect();
    let img = mpnoise::pass::Image::luminance(256, 1, &codes)?;
    for (name, rules) in Rules::known() {
        let mut soft = SoftMachine::with_rules(rules);
        let mut cells = Vec::new();
        for f in FixedPoint::all() {
            let o = SgiOptions {
                format: f,
                rounding: ShiftRounding::Paper,
                ..SgiOptions::default()
            };
            let p = sgi::program(256, 1, &o)?;
            soft.run(&p.program, &[&img, &img, &img])?;
            let int = soft.read(Target::Texture(p.textures.int[0]))?.channel(0)?;
            let wrong: Vec<u8> = (0..=255u8)
                .filter(|&c| int[usize::from(c)] != f.int_part(c))
                .collect();
            let line = json!({
                "shift_bias": "Paper",
                "rules": name,
                "frac_bits": f.frac_bits(),
                "integer_parts_wrong": wrong.len(),
                "codes": if wrong.len() <= 8 { json!(wrong) } else { json!(null) },
            });
            println!("{line}");
            cells.push(if (1..=4).contains(&wrong.len()) {
                format!("{} ({wrong:?})", wrong.len())
            } else {
                wrong.len().to_string()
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
    let _ = writeln!(
        md,
        "\n## The two read rules\n\n`reciprocal` and `exact` give different `f32` for {} of the 256 bytes{}.",
        differ.len(),
        if ulp { ", each by one ulp" } else { "" }
    );
    std::fs::create_dir_all(&a.out).map_err(|e| {
        mpnoise::Error::Io(mpnoise::IoError::Write {
            path: a.out.display().to_string(),
            message: e.to_string(),
        })
    })?;
    let path = a.out.join("rules.md");
    mpnoise::io::write_atomic(&path, |w| w.write_all(md.as_bytes()))
}
