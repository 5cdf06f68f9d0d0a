//! Speed against error: every pass program on every backend at several sizes, beside
//! the CPU crates `noise` (Perlin 3D) and `fastnoise-lite` (Value 3D) on the same
//! slices, in one run on one adapter.
//!
//! ```text
//! cargo run --release --example report -- [--quick] [--out docs]
//! ```
//!
//! Writes `speed-vs-error.md` (a table: M samples/s, frames/s, passes/s, copies and
//! memory per frame (`Machine::memory_bytes`), RMS and max
//! error in LSB against the f64 model, the adapter and its rule set) and
//! `speed-vs-error.png` (M samples/s against RMS error, both log scales: our rows as
//! dots, the Pareto front joined, the peers as horizontal lines) into `--out`, and
//! prints one JSON line per row. Each speed is the best of a few runs of the render
//! and readback after a warm-up run (which makes the pipelines and tables). `--quick`
//! measures 64 and 256 only and fewer programs.

use clap::Parser;
use mpnoise::accuracy::LsbError;
use mpnoise::fb::Precision;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine, GpuOptions};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::fuse::Shape;
use mpnoise::pass::optimize::prune;
use mpnoise::programs::combiner::CombinerOptions;
use mpnoise::programs::sgi::SgiOptions;
use mpnoise::programs::Accumulate;
use mpnoise::slice::{self, Method, ProgramOptions, SliceSpec};
use mpnoise::FixedPoint;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Speed against error of every program and backend, with CPU peers.
#[derive(Debug, Parser)]
#[command(name = "report")]
struct Args {
    /// Sizes 64 and 256, and fewer programs: done within a minute on lavapipe.
    #[arg(long)]
    quick: bool,
    /// The folder for speed-vs-error.md and .png.
    #[arg(long, default_value = "docs")]
    out: PathBuf,
}

struct Row {
    program: String,
    backend: String,
    size: u32,
    msamples: f64,
    passes: Option<usize>,
    /// Texture copies per frame (multipass runs).
    copies: Option<usize>,
    /// The bytes the backend holds for the program (`Machine::memory_bytes`).
    memory: Option<u64>,
    rms: Option<f64>,
    max: Option<f64>,
}

/// The best time of a run and readback of `sp` on `m` ([`repeats`] after a warm-up
/// run), and the result's error against the model.
fn measure(
    m: &mut dyn Machine,
    sp: &slice::SliceProgram,
    size: u32,
) -> Result<(f64, LsbError), String> {
    let e = |e: mpnoise::Error| e.to_string();
    let secs = best(repeats(size), || {
        m.run(&sp.program, &sp.input_refs()).map_err(e)?;
        m.read(Target::Texture(sp.noise)).map(|_| ()).map_err(e)
    })?;
    // The error of the last run, read as the slice reads it (grey or packed).
    let (_, err) = sp.read_from(m).map_err(e)?;
    Ok((secs, err))
}

/// How many timed runs a row takes: the first few after a machine is made run slower
/// on lavapipe (its threads and caches warming), so 8 up to 256 square, where a run
/// takes milliseconds, and 5 above.
fn repeats(size: u32) -> usize {
    if size <= 256 {
        8
    } else {
        5
    }
}

/// The best of `repeats` timings of `f` after one warm-up call, in seconds.
fn best(repeats: usize, mut f: impl FnMut() -> Result<(), String>) -> Result<f64, String> {
    f()?;
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        f()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

fn programs() -> Vec<(&'static str, Method, ProgramOptions)> {
    let shared = SgiOptions {
        fold_transfers: true,
        share_lookups: true,
        ..SgiOptions::default()
    };
    let eight = CombinerOptions {
        stages: 8,
        ..CombinerOptions::default()
    };
    vec![
        ("sgi as written", Method::Sgi, ProgramOptions::default()),
        (
            "sgi folded+shared",
            Method::Sgi,
            ProgramOptions {
                sgi: shared,
                ..ProgramOptions::default()
            },
        ),
        ("general", Method::General, ProgramOptions::default()),
        (
            "sgi fbm 4 octaves",
            Method::Sgi,
            ProgramOptions {
                octaves: mpnoise::lattice::Octaves {
                    count: 4,
                    ..Default::default()
                },
                ..ProgramOptions::default()
            },
        ),
        (
            "combiner 2 stages",
            Method::Combiner,
            ProgramOptions::default(),
        ),
        (
            "combiner 8 stages",
            Method::Combiner,
            ProgramOptions {
                combiner: eight,
                ..ProgramOptions::default()
            },
        ),
        (
            "sgi packed24",
            Method::Sgi,
            ProgramOptions {
                sgi: SgiOptions {
                    accumulate: Accumulate::Packed24,
                    ..SgiOptions::default()
                },
                ..ProgramOptions::default()
            },
        ),
        (
            "combiner 2 stages packed24",
            Method::Combiner,
            ProgramOptions {
                combiner: CombinerOptions {
                    accumulate: Accumulate::Packed24,
                    ..CombinerOptions::default()
                },
                ..ProgramOptions::default()
            },
        ),
    ]
}

/// A peer crate's samples per second on the slice grid of `size` (b_f = 4: a step of
/// 1/16), on `threads` threads.
fn peer(size: u32, threads: usize, f: &(impl Fn(f32, f32, f32) -> f32 + Sync)) -> f64 {
    let rows: Vec<u32> = (0..size).collect();
    let chunk = rows.len().div_ceil(threads);
    let run = || {
        let sink = std::sync::atomic::AtomicU32::new(0);
        std::thread::scope(|s| {
            for part in rows.chunks(chunk) {
                let sink = &sink;
                s.spawn(move || {
                    let mut acc = 0f32;
                    for &y in part {
                        for x in 0..size {
                            acc += f(x as f32 / 16.0, y as f32 / 16.0, 0.0);
                        }
                    }
                    sink.fetch_add(acc.to_bits() & 1, std::sync::atomic::Ordering::Relaxed);
                });
            }
        });
        std::hint::black_box(sink.into_inner());
        Ok(())
    };
    let secs = best(repeats(size), run).unwrap_or(f64::INFINITY);
    f64::from(size) * f64::from(size) / secs / 1e6
}

/// The slice's `r`: a fractional one, the general case, where every corner of the
/// eight weighs something (at an integer `r` the planner drops four).
const R: f64 = 0.5;

/// The pass program of the `size` x `size` slice at [`R`], b_f = 4.
fn slice_of(
    method: Method,
    size: u32,
    options: &ProgramOptions,
) -> Result<slice::SliceProgram, String> {
    let spec = SliceSpec {
        method,
        width: size,
        height: size,
        r: R,
        format: FixedPoint::default(),
    };
    slice::slice_program(&spec, options)
        .map_err(|e| e.to_string())?
        .ok_or_else(|| "not a program".to_owned())
}

fn run(a: &Args) -> Result<(), String> {
    let e = |e: mpnoise::Error| e.to_string();
    let ctx = Context::new_headless().map_err(e)?;
    let probe = ctx.probe().map_err(e)?;
    let rules = probe
        .rules
        .ok_or_else(|| format!("the rules of {} are not known", probe.adapter))?;
    let adapter = format!("{} ({})", ctx.adapter_name(), ctx.backend());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let sizes: &[u32] = if a.quick {
        &[64, 256]
    } else {
        &[64, 256, 1024]
    };
    let all = programs();
    let progs: Vec<_> = if a.quick {
        all.into_iter().take(3).collect()
    } else {
        all
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut emit = |row: Row| {
        println!(
            "{}",
            json!({
                "program": row.program, "backend": row.backend, "size": row.size,
                "msamples_per_s": row.msamples, "passes": row.passes, "copies": row.copies,
                "memory_bytes": row.memory,
                "rms_lsb": row.rms, "max_lsb": row.max,
                "adapter": adapter, "rules": rules.to_string(),
            })
        );
        rows.push(row);
    };
    for &size in sizes {
        for (name, method, options) in &progs {
            let sp = slice_of(*method, size, options)?;
            let machines: Vec<(String, Box<dyn Machine>)> = vec![
                (
                    format!("soft multipass ({threads} threads)"),
                    Box::new(SoftMachine::with_rules(rules)),
                ),
                (
                    "fused8 cpu (1 thread)".into(),
                    Box::new(FusedMachine::with_rules(rules).threads(1)),
                ),
                (
                    format!("fused8 cpu ({threads} threads)"),
                    Box::new(FusedMachine::with_rules(rules)),
                ),
                (
                    "fused8 gpu".into(),
                    Box::new(FusedGpu::new(&ctx).map_err(e)?),
                ),
            ];
            // A row of a run of `program` (its passes and copies counted only for the
            // multipass runs, which have `copies`).
            let row = |backend: String,
                       m: &dyn Machine,
                       secs: f64,
                       err: LsbError,
                       program: &mpnoise::pass::Program,
                       copies: Option<usize>| Row {
                program: name.to_string(),
                passes: copies.map(|_| program.passes()),
                copies,
                memory: Some(m.memory_bytes()),
                backend,
                size,
                msamples: f64::from(size * size) / secs / 1e6,
                rms: Some(err.rms),
                max: Some(err.max),
            };
            for (backend, mut m) in machines {
                let (secs, err) = measure(m.as_mut(), &sp, size)?;
                let copies = backend.contains("multipass").then(|| sp.program.copies());
                emit(row(backend, m.as_ref(), secs, err, &sp.program, copies));
            }
            // The multipass GPU run of the long programs at 1024 takes seconds a frame
            // on a software adapter: measured at the smaller sizes only. With every
            // save a copy, and rendering to texture (the copies it still makes).
            if size <= 256 || !name.starts_with("combiner") {
                for render_to_texture in [false, true] {
                    let options = GpuOptions {
                        render_to_texture,
                        ..GpuOptions::default()
                    };
                    let mut m = GpuMachine::with_options(&ctx, options).map_err(e)?;
                    let (secs, err) = measure(&mut m, &sp, size)?;
                    let backend = if render_to_texture {
                        "gpu multipass, render to texture"
                    } else {
                        "gpu multipass"
                    };
                    let copies = Some(m.texture_copies());
                    emit(row(backend.into(), &m, secs, err, &sp.program, copies));
                }
            }
            // The planner: the program pruned for this slice (what the output does not
            // depend on), the same bytes, on the multipass machines.
            {
                let rgba: Vec<&[u8]> = sp.inputs.iter().map(|i| i.rgba()).collect();
                let pruned = prune(
                    &sp.program,
                    &rules,
                    &Shape::of(&rgba),
                    &[(sp.noise, sp.noise_channels())],
                )
                .map_err(|e| e.to_string())?;
                let psp = slice::SliceProgram {
                    program: pruned.program,
                    ..sp.clone()
                };
                let mut machines: Vec<(String, Box<dyn Machine>)> = vec![(
                    format!("soft multipass ({threads} threads), pruned"),
                    Box::new(SoftMachine::with_rules(rules)),
                )];
                if size <= 256 || !name.starts_with("combiner") {
                    machines.push((
                        "gpu multipass, pruned".into(),
                        Box::new(GpuMachine::new(&ctx).map_err(e)?),
                    ));
                }
                for (backend, mut m) in machines {
                    let (secs, err) = measure(m.as_mut(), &psp, size)?;
                    let copies = Some(psp.program.copies());
                    emit(row(backend, m.as_ref(), secs, err, &psp.program, copies));
                }
            }
            // The precision sweep: the multipass GPU machine on float targets, judged by
            // the error of the values it stores (at 256 and below).
            if size <= 256 && !sp.packed {
                for precision in [Precision::Float16, Precision::Float32] {
                    let options = GpuOptions {
                        precision,
                        ..GpuOptions::default()
                    };
                    let mut m = match GpuMachine::with_options(&ctx, options) {
                        Ok(m) => m,
                        Err(err) => {
                            eprintln!("{}: {err}", precision.name());
                            continue;
                        }
                    };
                    let mut values = Vec::new();
                    let secs = best(repeats(size), || {
                        m.run(&sp.program, &sp.input_refs()).map_err(e)?;
                        values = m.read_values(Target::Texture(sp.noise)).map_err(e)?;
                        Ok(())
                    })?;
                    let red: Vec<f32> = values.iter().map(|t| t[0]).collect();
                    let err = LsbError::measure_values(&red, &sp.expected).map_err(e)?;
                    let backend = format!("gpu multipass {}", precision.name());
                    let copies = Some(m.texture_copies());
                    emit(row(backend, &m, secs, err, &sp.program, copies));
                }
            }
        }
        // Fused32: each program's algorithm in f32, no quantization
        // (once per method: the SGI program's variants share one algorithm).
        let mut seen = Vec::new();
        for (name, method, options) in progs.iter() {
            // One algorithm per method (the SGI program's variants share one), and
            // per bit order of the combiner program; accumulation is not the
            // algorithm's, nor are octave sums.
            let key = (*method, options.combiner.stages);
            if seen.contains(&key) || name.contains("packed") || name.contains("octaves") {
                continue;
            }
            seen.push(key);
            let sp = slice_of(*method, size, options)?;
            let algorithm = match method {
                Method::Combiner => mpnoise::float::Float32::of_combiner(&options.combiner),
                _ => mpnoise::float::Float32::of_sgi(&options.sgi),
            };
            let mut gpu = mpnoise::gpu::Float32Gpu::new(&ctx).map_err(e)?;
            for (backend, t) in [
                ("fused32 cpu (1 thread)".to_owned(), Some(1)),
                (format!("fused32 cpu ({threads} threads)"), Some(threads)),
                ("fused32 gpu".to_owned(), None),
            ] {
                let mut values = Vec::new();
                let secs = best(repeats(size), || {
                    values = match t {
                        Some(t) => algorithm.run(&sp.input_refs(), t),
                        None => gpu.run(&algorithm, &sp.input_refs()),
                    }
                    .map_err(e)?;
                    Ok(())
                })?;
                let err = LsbError::measure_values(&values, &sp.expected).map_err(e)?;
                emit(Row {
                    program: name.to_string(),
                    backend,
                    size,
                    msamples: f64::from(size * size) / secs / 1e6,
                    passes: None,
                    copies: None,
                    memory: Some(match t {
                        Some(_) => mpnoise::float::Float32::memory_bytes((size * size) as usize),
                        None => gpu.memory_bytes(),
                    }),
                    rms: Some(err.rms),
                    max: Some(err.max),
                });
            }
        }
        let perlin = noise::Perlin::new(0);
        let f_perlin = |x: f32, y: f32, z: f32| {
            use noise::NoiseFn;
            perlin.get([f64::from(x), f64::from(y), f64::from(z)]) as f32
        };
        let mut value = fastnoise_lite::FastNoiseLite::new();
        value.set_noise_type(Some(fastnoise_lite::NoiseType::Value));
        value.set_frequency(Some(1.0));
        let f_value = |x: f32, y: f32, z: f32| value.get_noise_3d(x, y, z);
        for t in [1, threads] {
            let backend = format!("cpu ({t} thread{})", if t == 1 { "" } else { "s" });
            for (name, msamples) in [
                ("noise Perlin 3D", peer(size, t, &f_perlin)),
                ("fastnoise-lite Value 3D", peer(size, t, &f_value)),
            ] {
                emit(Row {
                    program: name.to_string(),
                    backend: backend.clone(),
                    size,
                    msamples,
                    passes: None,
                    copies: None,
                    memory: None,
                    rms: None,
                    max: None,
                });
            }
        }
    }
    let ratios = ratios(&rows);
    for r in &ratios {
        println!(
            "{}",
            json!({"ratio": r.what, "size": r.size, "of": r.of, "to": r.to, "value": r.value})
        );
    }
    std::fs::create_dir_all(&a.out).map_err(|e| e.to_string())?;
    write_markdown(a, &rows, &ratios, &adapter, &rules.to_string())?;
    plot(&a.out.join("speed-vs-error.png"), &rows)?;
    Ok(())
}

/// One speed ratio of two rows of the run.
struct Ratio {
    what: &'static str,
    size: u32,
    of: String,
    to: String,
    value: f64,
}

/// The ratios the README quotes, worked out from this run's rows: the SGI program as
/// written, fused8 on one CPU thread against fastnoise-lite on one thread, and fused8
/// on the GPU against the multipass GPU run and against fastnoise-lite.
fn ratios(rows: &[Row]) -> Vec<Ratio> {
    let find = |program: &str, backend: &str, size: u32| {
        rows.iter()
            .find(|r| r.program == program && r.backend == backend && r.size == size)
            .map(|r| r.msamples)
    };
    let sgi = "sgi as written";
    let peer = "fastnoise-lite Value 3D";
    // (what, (program, backend) over (program, backend)).
    type Pair<'a> = (&'a str, (&'a str, &'a str), (&'a str, &'a str));
    let pairs: [Pair<'_>; 3] = [
        (
            "fused8 cpu, 1 thread / fastnoise-lite, 1 thread",
            (sgi, "fused8 cpu (1 thread)"),
            (peer, "cpu (1 thread)"),
        ),
        (
            "fused8 gpu / multipass gpu",
            (sgi, "fused8 gpu"),
            (sgi, "gpu multipass"),
        ),
        (
            "fused8 gpu / fastnoise-lite, 1 thread",
            (sgi, "fused8 gpu"),
            (peer, "cpu (1 thread)"),
        ),
    ];
    let mut sizes: Vec<u32> = rows.iter().map(|r| r.size).collect();
    sizes.dedup();
    let mut out = Vec::new();
    for size in sizes {
        for (what, of, to) in pairs {
            if let (Some(x), Some(y)) = (find(of.0, of.1, size), find(to.0, to.1, size)) {
                out.push(Ratio {
                    what,
                    size,
                    of: format!("{} on {}", of.0, of.1),
                    to: format!("{} on {}", to.0, to.1),
                    value: x / y,
                });
            }
        }
    }
    out
}

fn write_markdown(
    a: &Args,
    rows: &[Row],
    ratios: &[Ratio],
    adapter: &str,
    rules: &str,
) -> Result<(), String> {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(md, "# Speed against error\n");
    let _ = writeln!(
        md,
        "Written by `cargo run --release --example report{}` on {adapter}, rule set `{rules}`, {} CPU threads, in one run. Every slice is at `r = {R}`, a fractional one (the general case: all eight corners weigh something). Speeds are the best of a few runs of the render and the readback after a warm-up run; errors are in LSB of the 8-bit noise against the f64 model of the same program (the paper's model; the combiner program's own model, whose first randomization is the combiners' integer arithmetic; for the packed24 rows, section 6.1's packed 16.8 weights and sum, the paper's model with the weights as the bytes the program stores, and the combiner model). The peers compute other noises on the same slice grid: their speed is a reference, their error not defined.\n",
        if a.quick { " -- --quick" } else { "" },
        std::thread::available_parallelism().map_or(1, |n| n.get()),
    );
    let _ = writeln!(md, "![speed against error](speed-vs-error.png)\n");
    let _ = writeln!(
        md,
        "| program | backend | size | M samples/s | frames/s | passes/s | copies/frame | memory MiB | RMS LSB | max LSB |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let fps = r.msamples * 1e6 / f64::from(r.size * r.size);
        let opt = |v: Option<f64>, p: usize| v.map_or("".to_owned(), |v| format!("{v:.p$}"));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.1} | {} | {} | {} | {} | {} |",
            r.program,
            r.backend,
            r.size,
            r.msamples,
            fps,
            r.passes
                .map_or(String::new(), |p| format!("{:.0}", p as f64 * fps)),
            r.copies.map_or(String::new(), |c| c.to_string()),
            r.memory.map_or(String::new(), |b| format!(
                "{:.2}",
                b as f64 / f64::from(1 << 20)
            )),
            opt(r.rms, 2),
            opt(r.max, 1),
        );
    }
    let _ = writeln!(md, "\n## Ratios of this run\n");
    let _ = writeln!(md, "| ratio | size | value |");
    let _ = writeln!(md, "|---|---:|---:|");
    for r in ratios {
        let _ = writeln!(md, "| {} | {} | {:.2}x |", r.what, r.size, r.value);
    }
    let path = a.out.join("speed-vs-error.md");
    let tmp = a.out.join(".speed-vs-error.md.tmp");
    std::fs::write(&tmp, md).map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, &path).map_err(|e| e.to_string())
}

/// M samples/s (up) against RMS error (right), log scales, at the largest size: our
/// rows as dots (blue: fused, red: multipass), the Pareto front as a line, the peers
/// as grey horizontal lines. No text (the table says what each point is).
fn plot(path: &std::path::Path, rows: &[Row]) -> Result<(), String> {
    use plotters::prelude::*;
    let size = rows.iter().map(|r| r.size).max().unwrap_or(0);
    let ours: Vec<&Row> = rows
        .iter()
        .filter(|r| r.size == size && r.rms.is_some())
        .collect();
    let peers: Vec<&Row> = rows
        .iter()
        .filter(|r| r.size == size && r.rms.is_none())
        .collect();
    let (w, h) = (800i32, 500i32);
    let lo_s = ours
        .iter()
        .chain(&peers)
        .map(|r| r.msamples)
        .fold(f64::INFINITY, f64::min);
    let hi_s = ours
        .iter()
        .chain(&peers)
        .map(|r| r.msamples)
        .fold(0.0, f64::max);
    let lo_e = ours
        .iter()
        .filter_map(|r| r.rms)
        .fold(f64::INFINITY, f64::min)
        .max(1e-7);
    let hi_e = ours
        .iter()
        .filter_map(|r| r.rms)
        .fold(0.0, f64::max)
        .max(lo_e * 10.0);
    let (ls0, ls1) = ((lo_s / 2.0).log10(), (hi_s * 2.0).log10());
    let (le0, le1) = ((lo_e / 2.0).log10(), (hi_e * 2.0).log10());
    let at = |e: f64, s: f64| {
        let x = 40.0 + (e.max(1e-7).log10() - le0) / (le1 - le0) * f64::from(w - 80);
        let y = f64::from(h - 40) - (s.log10() - ls0) / (ls1 - ls0) * f64::from(h - 80);
        (x as i32, y as i32)
    };
    let tmp = path.with_extension("png.tmp.png");
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root =
            BitMapBackend::with_buffer(&mut pixels, (w as u32, h as u32)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        // Axes, with a tick at every power of ten.
        root.draw(&PathElement::new(
            vec![(40, 20), (40, h - 40), (w - 20, h - 40)],
            BLACK,
        ))
        .map_err(err)?;
        for k in (ls0.ceil() as i32)..=(ls1.floor() as i32) {
            let (_, y) = at(lo_e, 10f64.powi(k));
            root.draw(&PathElement::new(vec![(34, y), (40, y)], BLACK))
                .map_err(err)?;
        }
        for k in (le0.ceil() as i32)..=(le1.floor() as i32) {
            let (x, _) = at(10f64.powi(k), lo_s);
            root.draw(&PathElement::new(vec![(x, h - 40), (x, h - 34)], BLACK))
                .map_err(err)?;
        }
        for p in &peers {
            let (_, y) = at(lo_e, p.msamples);
            root.draw(&PathElement::new(
                vec![(40, y), (w - 20, y)],
                RGBColor(160, 160, 160),
            ))
            .map_err(err)?;
        }
        // The Pareto front: no other row both faster and at most as far off.
        let mut front: Vec<(f64, f64)> = ours
            .iter()
            .filter(|r| {
                !ours.iter().any(|o| {
                    o.msamples > r.msamples && o.rms.unwrap_or(0.0) <= r.rms.unwrap_or(0.0)
                })
            })
            .map(|r| (r.rms.unwrap_or(0.0), r.msamples))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        root.draw(&PathElement::new(
            front.iter().map(|&(e, s)| at(e, s)).collect::<Vec<_>>(),
            RGBColor(0, 150, 0).stroke_width(2),
        ))
        .map_err(err)?;
        for r in &ours {
            let colour = if r.backend.contains("fused") {
                BLUE
            } else {
                RED
            };
            root.draw(&Circle::new(
                at(r.rms.unwrap_or(0.0), r.msamples),
                5,
                colour.filled(),
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    image::save_buffer(&tmp, &pixels, w as u32, h as u32, image::ColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, path).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
