//! Probes the 8-bit rules of every adapter there is, then runs the SGI program under
//! every known rule set on the soft machine and says what the rule sets change.
//!
//! ```text
//! GALLIUM_DRIVER=softpipe cargo run --release --example rules
//! ```
//!
//! `MPNOISE_ADAPTER=<part of a name>` limits the probes to the adapters that match;
//! `--slices K` runs K of the 256 slices `r` (default all 256; the numbers in the
//! README are of all 256). Prints one JSON line per adapter and per rule set, with
//! each rule set's error against `PaperModel` slice by slice (the worst slice's RMS,
//! the slices and texels beyond 4 LSB, the histogram); then the integer parts the
//! paper's shift bias gets wrong at each split, and the bytes whose two `read` rules
//! differ.

use mpnoise::accuracy::LsbError;
use mpnoise::fb::{Read, Rules};
use mpnoise::gpu::Context;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::programs::sgi::{self, SgiOptions, ShiftRounding};
use mpnoise::reference::PaperModel;
use mpnoise::FixedPoint;
use serde_json::json;

const SIDE: u32 = 256;

fn main() -> Result<(), mpnoise::Error> {
    let slices: usize = match std::env::args().skip(1).collect::<Vec<_>>().as_slice() {
        [] => 256,
        [flag, k] if flag == "--slices" => k.parse().unwrap_or(0).clamp(1, 256),
        _ => {
            eprintln!("usage: rules [--slices K]");
            std::process::exit(2);
        }
    };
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
            }
        }
        Ok(_) => eprintln!("no adapter to probe"),
        Err(e) => eprintln!("no adapter to probe: {e}"),
    }

    // The SGI program as written at b_f = 4 under every rule set, with the crate's
    // shift bias and the paper's; and the paper's at b_f = 0, where ties reach the noise.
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
        }
    }

    // The paper's shift bias -0.5/255 on every input code at every split, under each
    // rule set: the integer parts it gets wrong (each on a tie).
    let codes: Vec<u8> = (0..=255).collect();
    let img = mpnoise::pass::Image::luminance(256, 1, &codes)?;
    for (name, rules) in Rules::known() {
        let mut soft = SoftMachine::with_rules(rules);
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
        }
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
    Ok(())
}
