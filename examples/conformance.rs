//! Conformance on this machine's GPUs: probes every adapter, prints each part's rule
//! (matched or measured), runs every program on every GPU backend against its CPU
//! twin, runs the fused GPU machine under every named rule set against the fused CPU
//! machine, and runs `--cases` generated programs; writes `--out`/conformance.md and
//! conformance.json, and exits non-zero where any byte differs:
//! `cargo run --release --example conformance -- --out DIR [--cases N]`.
//! `MPNOISE_ADAPTER` limits the adapters.

#[path = "../tests/it/trust/gen.rs"]
mod gen;

use clap::Parser;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine, Probe};
use mpnoise::lattice::Sum;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::{Image, Program, TexId};
use mpnoise::programs::sgi::ShiftRounding;
use mpnoise::rules::Rules;
use mpnoise::slice::ProgramOptions;
use mpnoise::{Backend, FixedPoint, Noise, Runner};
use proptest::strategy::{Strategy, ValueTree};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Conformance of this machine's GPUs to the crate's soft twins.
#[derive(Debug, Parser)]
#[command(name = "conformance")]
struct Args {
    /// The folder for conformance.md and conformance.json.
    #[arg(long, default_value = "conformance")]
    out: PathBuf,
    /// Generated programs per adapter.
    #[arg(long, default_value_t = 200)]
    cases: u32,
    /// The slice size of the programs.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(8..=1024))]
    size: u32,
    /// The seed of the generated programs (the same seed, the same programs).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Every program the crate has, by name: the SGI, general, combiner (2 and 8 stages)
/// and plane programs, fBm and turbulence; at `b_f = 4`, and the SGI program with the
/// paper's shift bias at `b_f = 0`, where the rule sets differ on ties.
fn programs() -> Vec<(String, Noise)> {
    let f4 = FixedPoint::new(4).expect("a split");
    let mut paper = ProgramOptions::default();
    paper.sgi.rounding = ShiftRounding::Paper;
    let mut v = vec![
        ("sgi".to_owned(), Noise::sgi()),
        ("general".into(), Noise::general()),
        ("combiner, 2 stages".into(), Noise::combiner().stages(2)),
        ("combiner, 8 stages".into(), Noise::combiner().stages(8)),
        ("plane".into(), Noise::plane()),
        ("fbm, 3 octaves".into(), Noise::sgi().octaves(3)),
        (
            "turbulence, 3 octaves".into(),
            Noise::sgi().octaves(3).sum(Sum::Turbulence),
        ),
    ];
    for (_, n) in &mut v {
        *n = n.clone().split(f4);
    }
    v.push((
        "sgi, paper's shift bias, b_f = 0".into(),
        Noise::sgi()
            .split(FixedPoint::new(0).expect("a split"))
            .programs(paper),
    ));
    v
}

/// What one adapter gave.
#[derive(Default)]
struct Report {
    lines: Vec<String>,
    programs: usize,
    programs_exact: usize,
    fuzz_cases: usize,
    fuzz_differing: usize,
    fused_any_rules_exact: bool,
    failures: Vec<String>,
}

impl Report {
    /// Records one comparison; `Err` is a case that could not run, which counts as
    /// differing.
    fn check(&mut self, what: String, same: mpnoise::Result<Option<String>>) -> bool {
        let fail = match same {
            Ok(None) => return true,
            Ok(Some(diff)) => format!("{what}: {diff}"),
            Err(e) => format!("{what}: {e}"),
        };
        eprintln!("  DIFFERS {fail}");
        self.failures.push(fail);
        false
    }
}

/// Where two byte vectors first differ.
fn first_difference(want: &[u8], got: &[u8]) -> Option<String> {
    if want.len() != got.len() {
        return Some(format!("{} bytes against {}", got.len(), want.len()));
    }
    let i = want.iter().zip(got).position(|(a, b)| a != b)?;
    let n = want.iter().zip(got).filter(|(a, b)| a != b).count();
    Some(format!(
        "{n} bytes differ, first at {i}: {} against {}",
        got[i], want[i]
    ))
}

/// A slice on a runner against the same slice on its twin's (each runner made once
/// per adapter, so its pipelines and tables serve every program; where it could not
/// be made, that error).
fn slice_pair(
    runners: &mut mpnoise::Result<(Runner, Runner)>,
    noise: &Noise,
    size: u32,
) -> mpnoise::Result<Option<String>> {
    let (gpu, twin) = match runners {
        Ok(r) => r,
        Err(e) => return Ok(Some(format!("no machine: {e}"))),
    };
    let got = gpu.render(noise, size, size, 0.5)?;
    let want = twin.render(noise, size, size, 0.5)?;
    Ok(first_difference(&want.slice.grey, &got.slice.grey))
}

/// Runs `p` on `m` and reads `targets`, concatenated.
fn run(
    m: &mut dyn Machine,
    p: &Program,
    inputs: &[Image],
    targets: &[Target],
) -> mpnoise::Result<Vec<u8>> {
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(p, &refs)?;
    let mut out = Vec::new();
    for &t in targets {
        out.extend(m.read(t)?.rgba());
    }
    Ok(out)
}

/// A generated program on both GPU machines against the soft twin.
fn fuzz_case(
    machines: (&mut GpuMachine, &mut FusedGpu),
    rules: Rules,
    spec: &gen::Spec,
) -> mpnoise::Result<Option<String>> {
    let (p, inputs) = gen::build(spec);
    let all: Vec<Target> = (0..p.textures().len())
        .map(|i| Target::Texture(TexId(i as u16)))
        .chain([Target::Framebuffer])
        .collect();
    let outs: Vec<Target> = match p.outputs() {
        [] => vec![Target::Framebuffer],
        o => o.iter().map(|&t| Target::Texture(t)).collect(),
    };
    let mut soft = SoftMachine::with_rules(rules);
    let want = run(&mut soft, &p, &inputs, &all)?;
    if let Some(d) = first_difference(&want, &run(machines.0, &p, &inputs, &all)?) {
        return Ok(Some(format!("multipass: {d}\n{}", p.listing())));
    }
    let mut fused_cpu = FusedMachine::with_rules(rules);
    let want = run(&mut fused_cpu, &p, &inputs, &outs)?;
    let got = run(machines.1, &p, &inputs, &outs)?;
    Ok(first_difference(&want, &got).map(|d| format!("fused: {d}\n{}", p.listing())))
}

/// Every check on one adapter.
fn conform(ctx: &Context, probe: &Probe, args: &Args) -> Report {
    let mut r = Report::default();
    for part in &probe.parts {
        let how = if part.measured { "measured" } else { "matched" };
        let line = format!("{}: {} ({how}, {} cases)", part.name, part.rule, part.cases);
        eprintln!("  {line}");
        r.lines.push(line);
    }
    let pair = |gpu, twin| Ok((Runner::gpu(gpu, ctx)?, Runner::gpu(twin, ctx)?));
    let mut backends = [
        (Backend::GPU, pair(Backend::GPU, Backend::Soft)),
        (
            Backend::FusedGpu,
            pair(Backend::FusedGpu, Backend::FusedCpu { threads: 0 }),
        ),
    ];
    for (name, noise) in programs() {
        for (backend, runners) in &mut backends {
            r.programs += 1;
            let what = format!("{name} on {}", backend.name());
            let same = match probe.rules {
                Some(_) => slice_pair(runners, &noise, args.size),
                None => Ok(Some("no rule set: no twin".to_owned())),
            };
            r.programs_exact += usize::from(r.check(what, same));
        }
    }
    // The fused GPU machine under each named set against the fused CPU machine under
    // it, each made once per set.
    r.fused_any_rules_exact = true;
    for (rules_name, rules) in Rules::known() {
        let mut runners = Runner::gpu_with(Backend::FusedGpu, ctx, Some(rules), false)
            .and_then(|g| Ok((g, Runner::cpu(Backend::FusedCpu { threads: 0 }, rules)?)));
        for (name, noise) in programs() {
            let what = format!("{name} on fused8 gpu under rules {rules_name}");
            let noise = noise.rules(rules).fused(true);
            let same = slice_pair(&mut runners, &noise, args.size);
            r.fused_any_rules_exact &= r.check(what, same);
        }
    }
    let Some(rules) = probe.rules else {
        return r;
    };
    let machines = GpuMachine::new(ctx).and_then(|g| Ok((g, FusedGpu::new(ctx)?)));
    let (mut gpu, mut fused) = match machines {
        Ok(m) => m,
        Err(e) => {
            r.check("generated programs".into(), Err(e));
            return r;
        }
    };
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(
        proptest::test_runner::Config::default(),
        proptest::test_runner::TestRng::from_seed(
            proptest::test_runner::RngAlgorithm::ChaCha,
            &[args.seed.to_le_bytes(), [0x6d; 8], [0x70; 8], [0x6e; 8]].concat(),
        ),
    );
    let strategy = gen::spec(12, 10);
    let bar = indicatif::ProgressBar::new(u64::from(args.cases));
    for case in 0..args.cases {
        let Ok(tree) = strategy.new_tree(&mut runner) else {
            continue;
        };
        let spec = tree.current();
        r.fuzz_cases += 1;
        let same = fuzz_case((&mut gpu, &mut fused), rules, &spec);
        if !r.check(format!("generated program {case}"), same) {
            r.fuzz_differing += 1;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    r
}

fn main() -> ExitCode {
    let args = Args::parse();
    match conformance(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("conformance: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs every check; whether every byte agreed.
fn conformance(args: &Args) -> mpnoise::Result<bool> {
    mpnoise::io::check_writable(&args.out)?;
    let adapters = Context::all_headless()?;
    let mut json_adapters = Vec::new();
    let mut md = String::from("# Conformance\n\nWritten by `cargo run --release --example conformance`: every program on every GPU backend against its CPU twin, the fused GPU machine under every named rule set against the fused CPU machine, and generated programs on both GPU machines against the soft twin.\n");
    let mut summary = Vec::new();
    let mut all_exact = !adapters.is_empty();
    for ctx in &adapters {
        let probe = ctx.probe()?;
        eprintln!("{}", probe.summary());
        let r = conform(ctx, &probe, args);
        let rules = match (probe.rules, probe.known()) {
            (Some(_), Some(name)) => name.to_owned(),
            (Some(_), None) => "measured".to_owned(),
            (None, _) => "none".to_owned(),
        };
        let exact = r.failures.is_empty();
        all_exact &= exact;
        let parts: Vec<Value> = probe
            .parts
            .iter()
            .map(|p| json!({"name": p.name, "rule": p.rule, "measured": p.measured, "cases": p.cases, "matched": p.matched}))
            .collect();
        json_adapters.push(json!({
            "adapter": probe.adapter,
            "backend": probe.backend,
            "rules": rules,
            "rules_described": probe.rules_described(),
            "parts": parts,
            "differences": probe.differences,
            "inexact_bytes": probe.inexact_bytes,
            "programs": r.programs,
            "programs_exact": r.programs_exact,
            "fuzz_cases": r.fuzz_cases,
            "fuzz_differing": r.fuzz_differing,
            "fused_any_rules_exact": r.fused_any_rules_exact,
            "failures": r.failures,
        }));
        let line = format!(
            "{} ({}): rules {rules}; programs {}/{} exact; generated {} of {} differing; fused8 gpu under every named set {}",
            probe.adapter,
            probe.backend,
            r.programs_exact,
            r.programs,
            r.fuzz_differing,
            r.fuzz_cases,
            if r.fused_any_rules_exact { "exact" } else { "NOT exact" }
        );
        let _ = writeln!(
            md,
            "\n## {} ({})\n\n{}\n\n| part | rule | how | cases |\n| --- | --- | --- | ---: |",
            probe.adapter,
            probe.backend,
            probe.rules_described()
        );
        for p in &probe.parts {
            let how = if p.measured { "measured" } else { "matched" };
            let _ = writeln!(md, "| {} | {} | {how} | {} |", p.name, p.rule, p.cases);
        }
        let _ = writeln!(md, "\n{line}.");
        for f in r.failures.iter().take(20) {
            let _ = writeln!(md, "\n- {}", f.lines().next().unwrap_or(""));
        }
        summary.push(line);
    }
    if adapters.is_empty() {
        summary.push("no GPU adapter found".to_owned());
    }
    let _ = writeln!(md, "\n## Summary\n\n```\n{}\n```", summary.join("\n"));
    let json = json!({ "cases": args.cases, "size": args.size, "seed": args.seed, "adapters": json_adapters });
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    mpnoise::io::write_atomic(&args.out.join("conformance.json"), |w| {
        w.write_all(text.as_bytes())
    })?;
    mpnoise::io::write_atomic(&args.out.join("conformance.md"), |w| {
        w.write_all(md.as_bytes())
    })?;
    println!("{}", summary.join("\n"));
    Ok(all_exact)
}
