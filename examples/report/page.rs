//! The report's page: the rows, this run's ratios and the scaling tables, as markdown.

use super::{Row, R};
use serde_json::json;
use std::fmt::Write;

/// What the page says of its run.
pub struct Head<'a> {
    pub quick: bool,
    pub adapter: &'a str,
    pub rules: &'a str,
    pub threads: usize,
    pub sizes: &'a [u32],
    /// The CPU's name and the SIMD lanes the fused CPU machine chose on it.
    pub cpu: (&'a str, &'a str),
}

/// The page, its ratios printed as JSON lines.
pub fn markdown(
    h: &Head<'_>,
    rows: &[Row],
    scaling: &[Row],
    duel: &[Row],
    (points, over_threads): (&[Row], &[Row]),
) -> String {
    let (adapter, rules, threads, sizes) = (h.adapter, h.rules, h.threads, h.sizes);
    let (cpu, lanes) = h.cpu;
    let find = |p: &str, b: &str, size: u32| {
        rows.iter()
            .find(|r| r.program == p && r.backend == b && r.size == size)
            .map(|r| r.msamples)
    };
    let (sgi, one, all) = (
        "sgi as written",
        "fused8 cpu (1 thread)".to_string(),
        format!("fused8 cpu ({threads} threads)"),
    );
    let pairs = [
        (
            "fused8 cpu, 1 thread / simdnoise gradient_3d, 1 thread",
            (sgi, one.as_str()),
            ("simdnoise gradient_3d", "cpu (1 thread)"),
        ),
        (
            "fused8 cpu, 1 thread / fastnoise-lite, 1 thread",
            (sgi, one.as_str()),
            ("fastnoise-lite Value 3D", "cpu (1 thread)"),
        ),
        (
            "fused8 cpu, all threads / 1 thread",
            (sgi, all.as_str()),
            (sgi, one.as_str()),
        ),
        (
            "fused8 gpu / multipass gpu",
            (sgi, "fused8 gpu"),
            (sgi, "gpu multipass"),
        ),
        (
            "fused8 gpu / fastnoise-lite, 1 thread",
            (sgi, "fused8 gpu"),
            ("fastnoise-lite Value 3D", "cpu (1 thread)"),
        ),
    ];
    let mut md = String::new();
    let _ = writeln!(md, "# Speed against error\n\nWritten by `cargo run --release --example report{}` on {adapter}, rule set `{rules}`, {threads} CPU threads of {cpu} (the fused CPU machine on its {lanes} lanes), in one run. Every row is timed at `r = {R}` (the general case: all eight corners weigh something) and at `r = 0` (an integer: the planner drops four corners); its error is at `r = {R}`, in LSB of the 8-bit noise against the f64 model of the same program (the paper's; the combiner program's own; for packed24 the weights as the bytes it stores). Speeds are the best of 3 to 15 runs of the render and the readback (as many as fit in about a second, the peers' likewise) after a warm-up run. The peers compute other noises on the same slice grid: their speed is a reference, their error not defined.\n\n![speed against error](speed-vs-error.svg)\n", if h.quick { " -- --quick" } else { "" });
    let _ = writeln!(md, "| program | backend | size | M samples/s, r = {R} | M samples/s, r = 0 | passes/s | copies/frame | memory MiB | RMS LSB | max LSB |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let opt = |v: Option<f64>, p: usize| v.map_or(String::new(), |v| format!("{v:.p$}"));
    let table = |md: &mut String, rows: &[Row]| {
        for r in rows {
            let fps = r.msamples * 1e6 / f64::from(r.size * r.size);
            let passes = opt(r.passes.map(|p| p as f64 * fps), 0);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} | {} | {passes} | {} | {} | {} | {} |",
                r.program,
                r.backend,
                r.size,
                r.msamples,
                opt(r.msamples_int, 2),
                r.copies.map_or(String::new(), |c| c.to_string()),
                opt(r.memory.map(|b| b as f64 / f64::from(1 << 20)), 2),
                opt(r.rms, 2),
                opt(r.max, 1)
            );
        }
    };
    table(&mut md, rows);
    let _ = writeln!(
        md,
        "\n## Ratios of this run\n\n| ratio | size | value |\n|---|---:|---:|"
    );
    for size in sizes {
        for (what, of, to) in &pairs {
            if let (Some(x), Some(y)) = (find(of.0, of.1, *size), find(to.0, to.1, *size)) {
                println!("{}", json!({"ratio": what, "size": size, "value": x / y}));
                let _ = writeln!(md, "| {what} | {size} | {:.2}x |", x / y);
            }
        }
    }
    if !duel.is_empty() {
        let _ = writeln!(md, "\n## Head to head: the fused CPU machine and simdnoise in alternating runs\n\nThe SGI slice at `r = {R}` on the fused CPU machine and simdnoise `gradient_3d` on the same grid, each on one thread and on all: 15 rounds after a warm-up round, each round running all four once, so that they share the minutes of a machine whose speed drifts; each speed is the best of the rounds, a run including the readback.\n\n| size | threads | fused8 cpu M samples/s | simdnoise M samples/s | fused8 / simdnoise |\n|---:|---|---:|---:|---:|");
        for pair in duel.chunks(2) {
            if let [f, s] = pair {
                let ratio = f.msamples / s.msamples;
                println!(
                    "{}",
                    json!({"ratio": format!("head to head, {}: fused8 / simdnoise", f.backend), "size": f.size, "value": ratio})
                );
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.1} | {:.1} | {ratio:.2}x |",
                    f.size, f.backend, f.msamples, s.msamples
                );
            }
        }
        for pair in duel.chunks(4) {
            if let [f1, s1, fa, sa] = pair {
                let _ = writeln!(
                    md,
                    "\nAt {}², all threads over one: fused8 cpu {:.2}x, simdnoise {:.2}x.",
                    f1.size,
                    fa.msamples / f1.msamples,
                    sa.msamples / s1.msamples
                );
            }
        }
    }
    if let [module, fused, sampled, perlin, value] = points {
        let _ = writeln!(md, "\n## Points: noise in your own shader and on the CPU\n\nThe point module (`Noise::wgsl`) in an application's own fragment shader (`examples/common/point_quad.rs`) against the fused GPU machine, one SGI slice at `r = {R}`, each a draw and its readback: the same bytes. And `Sampler::points` on one thread (from 256 points a batch runs through the fused CPU machine's SIMD lanes) against noise-rs `Perlin::get` and fastnoise-lite's `get_noise_3d` (Value 3D) on the same 2^20 random points in [-32, 32)^3, the three in 15 alternating rounds after a warm-up round (each speed the best of its rounds).\n\n| program | backend | points | M samples/s |\n|---|---|---:|---:|");
        for r in points {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} |",
                r.program,
                r.backend,
                r.size * r.size,
                r.msamples
            );
        }
        for (what, x, y) in [
            ("point module / fused8 gpu", module, fused),
            ("sample_points / noise Perlin::get", sampled, perlin),
            (
                "sample_points / fastnoise-lite get_noise_3d",
                sampled,
                value,
            ),
        ] {
            let ratio = x.msamples / y.msamples;
            println!("{}", json!({"ratio": what, "size": x.size, "value": ratio}));
            let _ = writeln!(md, "\n{what}: {ratio:.2}x.");
        }
    }
    if let Some(first) = over_threads.first() {
        let _ = writeln!(md, "\n## Threads: the fused CPU machine from one thread to all\n\nThe SGI program as written at `r = {R}`, {threads} CPU threads on this machine; each speed as the rows' (best of 3 to 15 runs, render and readback).\n\n| size | threads | M samples/s | over one thread |\n|---:|---:|---:|---:|");
        let mut one = first.msamples;
        for r in over_threads {
            if r.backend.contains("(1 thread)") {
                one = r.msamples;
            }
            let _ = writeln!(
                md,
                "| {} | {} | {:.2} | {:.2}x |",
                r.size,
                r.backend
                    .trim_start_matches("fused8 cpu ")
                    .trim_matches(['(', ')']),
                r.msamples,
                r.msamples / one
            );
        }
    }
    if !scaling.is_empty() {
        let _ = writeln!(md, "\n## Scaling: the SGI program over size (64² to 4096²) and over octaves (1 to 8, at 256²), `r = {R}`\n\n| program | backend | size | M samples/s | | passes/s | copies/frame | memory MiB | RMS LSB | max LSB |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        table(&mut md, scaling);
    }
    md
}
