//! Differential fuzzing: every generated valid program gives the same bytes on every
//! machine (the soft machine's tables and its per-texel path, the fused CPU machine,
//! and on every adapter the GPU machine and the fused GPU machine against the probed
//! twin), and again after `prune`; every generated invalid program is an `Err`
//! everywhere, never a panic.
//!
//! `MPNOISE_FUZZ_CASES=N` sets the number of cases of each property (the CI run uses
//! the defaults below; a long run is `MPNOISE_FUZZ_CASES=20000 cargo test --release
//! -- trust:: fuzz`). The cases come from a fixed seed, so every run of the suite
//! tries the same programs and a defect they reach fails every time;
//! `MPNOISE_FUZZ_SEED=S` (a number, or `random`) tries others, and the seed is
//! printed.

use super::gen::{self, Spec};
use crate::common;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::fuse::{FusedProgram, Shape};
use mpnoise::pass::planner::prune;
use mpnoise::pass::{ColorMask, Image, Program, TexId};
use mpnoise::rules::Rules;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError};

fn cases(default: u32) -> u32 {
    std::env::var("MPNOISE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn config(default: u32) -> Config {
    Config {
        cases: cases(default),
        // Shrinking reruns the machines; keep it bounded.
        max_shrink_iters: 2000,
        failure_persistence: None,
        ..Config::default()
    }
}

/// The seed of the generated cases: [`SEED`], or `MPNOISE_FUZZ_SEED` (a number, or
/// `random` for a new one), printed where it is not the fixed one.
fn seed() -> u64 {
    const SEED: u64 = 0x6d70_6e6f_6973_6531;
    let seed = match std::env::var("MPNOISE_FUZZ_SEED").ok().as_deref() {
        None | Some("") => return SEED,
        Some("random") => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64),
        Some(s) => s
            .parse()
            .expect("MPNOISE_FUZZ_SEED is a number or `random`"),
    };
    eprintln!("fuzz seed {seed} (MPNOISE_FUZZ_SEED={seed} repeats this run)");
    seed
}

/// A runner of `default` cases (see [`config`]) from [`seed`].
pub(super) fn runner(default: u32) -> proptest::test_runner::TestRunner {
    use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
    let seed = seed().to_le_bytes();
    let bytes: Vec<u8> = (0..4u8)
        .flat_map(|k| seed.map(|b| b ^ k.wrapping_mul(0x5b)))
        .collect();
    TestRunner::new_with_rng(
        config(default),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

/// Every target a multipass machine holds: each texture and the framebuffer.
fn all_targets(p: &Program) -> Vec<Target> {
    (0..p.textures().len())
        .map(|i| Target::Texture(TexId(i as u16)))
        .chain([Target::Framebuffer])
        .collect()
}

/// What a fused machine computes: the declared outputs, else the framebuffer.
pub(super) fn outputs(p: &Program) -> Vec<Target> {
    if p.outputs().is_empty() {
        vec![Target::Framebuffer]
    } else {
        p.outputs().iter().map(|&t| Target::Texture(t)).collect()
    }
}

fn label(t: Target, p: &Program) -> String {
    match t {
        Target::Framebuffer => "the framebuffer".into(),
        Target::Texture(id) => format!("texture {}", p.name(id)),
    }
}

/// Runs `p` on `m` and reads `targets`.
pub(super) fn run(
    m: &mut dyn Machine,
    p: &Program,
    inputs: &[Image],
    targets: &[Target],
) -> Result<Vec<Image>, String> {
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(p, &refs)
        .map_err(|e| format!("{}: run: {e}", m.describe()))?;
    targets
        .iter()
        .map(|&t| {
            m.read(t)
                .map_err(|e| format!("{}: read {}: {e}", m.describe(), label(t, p)))
        })
        .collect()
}

/// `Ok` if `got` equals `want` image by image, else the first byte that differs.
pub(super) fn same(
    what: &str,
    p: &Program,
    targets: &[Target],
    want: &[Image],
    got: &[Image],
) -> Result<(), TestCaseError> {
    for ((t, a), b) in targets.iter().zip(want).zip(got) {
        if let Some(i) = a.rgba().iter().zip(b.rgba()).position(|(x, y)| x != y) {
            return Err(TestCaseError::fail(format!(
                "{what}: {} differs at texel {} channel {}: {} against {}\n{}",
                label(*t, p),
                i / 4,
                i % 4,
                b.rgba()[i],
                a.rgba()[i],
                p.listing()
            )));
        }
    }
    Ok(())
}

/// The CPU machines under `rules` and after pruning: the same bytes.
fn check_cpu(spec: &Spec, rules: Rules) -> Result<(), TestCaseError> {
    let (p, inputs) = gen::build(spec);
    let fail = |e: String| TestCaseError::fail(format!("{e}\n{}", p.listing()));
    let targets = all_targets(&p);
    // Every combiner setup tabulated, however few texels its draws cover.
    let mut soft = SoftMachine::with_rules(rules)
        .threads(1)
        .tabulate_combiners_from(0);
    let want = run(&mut soft, &p, &inputs, &targets).map_err(fail)?;
    let mut texel = SoftMachine::with_rules(rules).per_texel(true).threads(2);
    same(
        &format!("per-texel soft ({rules})"),
        &p,
        &targets,
        &want,
        &run(&mut texel, &p, &inputs, &targets).map_err(fail)?,
    )?;
    let outs = outputs(&p);
    let want_outs: Vec<Image> = outs
        .iter()
        .map(|t| want[targets.iter().position(|x| x == t).unwrap()].clone())
        .collect();
    let mut fused = FusedMachine::with_rules(rules).threads(3);
    same(
        &format!("fused8 cpu ({rules})"),
        &p,
        &outs,
        &want_outs,
        &run(&mut fused, &p, &inputs, &outs).map_err(fail)?,
    )?;
    // Pruned for these inputs and every channel of the outputs: the same bytes there.
    if !p.outputs().is_empty() {
        let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
        let reads: Vec<(TexId, ColorMask)> =
            p.outputs().iter().map(|&t| (t, ColorMask::ALL)).collect();
        let pruned = prune(&p, &rules, &Shape::of(&rgba), &reads)
            .map_err(|e| fail(format!("prune: {e}")))?;
        same(
            &format!("pruned soft ({rules})"),
            &p,
            &outs,
            &want_outs,
            &run(&mut soft, &pruned.program, &inputs, &outs).map_err(fail)?,
        )?;
    }
    Ok(())
}

#[test]
fn random_programs_give_the_same_bytes_on_every_cpu_machine() {
    let mut runner = runner(300);
    runner
        .run(&gen::spec(40, 14), |spec| {
            // A named rule set and a random combination of the rules' parts.
            let (name, named) = Rules::known()[spec.rules as usize % 4];
            check_cpu(&spec, named).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
            check_cpu(&spec, gen::rules(spec.rules))
        })
        .unwrap();
}

#[test]
fn random_larger_programs_on_the_cpu_machines() {
    // Sizes that leave partial tiles of the soft (1024) and fused (2048) machines, and
    // runs of 65 536 texels or more, where the fused machine tables combiner channels.
    let mut runner = runner(12);
    let sizes = prop_oneof![
        (
            prop_oneof![Just(33u32), Just(64u32), 500u32..=700],
            1u32..=3
        ),
        (Just(256u32), 256u32..=258),
    ];
    runner
        .run(&(gen::spec(4, 24), sizes), |(mut spec, (w, h))| {
            spec.width = w;
            spec.height = h;
            check_cpu(&spec, Rules::EXACT)
        })
        .unwrap();
}

#[test]
fn random_programs_give_the_same_bytes_on_every_adapter() {
    let gpus = common::gpus();
    for ctx in &gpus {
        let twin = common::twin(ctx);
        let rules = *twin.rules();
        // One machine of each kind for every case, as an application keeps them.
        let gpu = std::cell::RefCell::new(mpnoise::gpu::GpuMachine::new(ctx).unwrap());
        let fused = std::cell::RefCell::new(mpnoise::gpu::FusedGpu::new(ctx).unwrap());
        let name = common::name(ctx);
        let mut runner = runner(24);
        runner
            .run(&gen::spec(12, 10), |spec| {
                let (p, inputs) = gen::build(&spec);
                let fail = |e: String| TestCaseError::fail(format!("{name}: {e}\n{}", p.listing()));
                let targets = all_targets(&p);
                let mut soft = SoftMachine::with_rules(rules);
                let want = run(&mut soft, &p, &inputs, &targets).map_err(fail)?;
                let got = run(&mut *gpu.borrow_mut(), &p, &inputs, &targets).map_err(fail)?;
                same(&format!("{name} multipass"), &p, &targets, &want, &got)?;
                let outs = outputs(&p);
                let want_outs: Vec<Image> = outs
                    .iter()
                    .map(|t| want[targets.iter().position(|x| x == t).unwrap()].clone())
                    .collect();
                let got = run(&mut *fused.borrow_mut(), &p, &inputs, &outs).map_err(fail)?;
                same(&format!("{name} fused8"), &p, &outs, &want_outs, &got)
            })
            .unwrap();
    }
}

/// One way to make a valid program invalid.
#[derive(Debug, Clone, Copy)]
enum Breakage {
    TextureId,
    MapId,
    CombinerId,
    IllegalCombiner,
    Unsaved,
    XorThroughTransfer,
    NonFiniteTransfer,
    OutputId,
    ZeroSize,
    HugeSize,
    InputCount,
    InputSize,
}

const BREAKAGES: [Breakage; 12] = [
    Breakage::TextureId,
    Breakage::MapId,
    Breakage::CombinerId,
    Breakage::IllegalCombiner,
    Breakage::Unsaved,
    Breakage::XorThroughTransfer,
    Breakage::NonFiniteTransfer,
    Breakage::OutputId,
    Breakage::ZeroSize,
    Breakage::HugeSize,
    Breakage::InputCount,
    Breakage::InputSize,
];

/// Rebuilds `p` with ops and outputs changed, at another size if asked.
fn rebuilt(p: &Program, size: (u32, u32), ops: &[mpnoise::pass::Op], outputs: &[TexId]) -> Program {
    let mut q = Program::new(size.0, size.1);
    for t in p.textures() {
        if t.input {
            q.input(&t.name);
        } else {
            q.texture(&t.name);
        }
    }
    for m in p.maps() {
        q.map(m.clone());
    }
    for c in p.combiners() {
        q.combiner(c.clone());
    }
    for op in ops {
        q.push(op.clone());
    }
    for &o in outputs {
        q.output(o);
    }
    q
}

/// The program broken as `b` says, and the inputs to run it on.
fn broken(spec: &Spec, b: Breakage) -> (Program, Vec<Image>) {
    use mpnoise::pass::{Blend, CombinerId, MapId, Op, Transfer};
    let (p, mut inputs) = gen::build(spec);
    let size = (p.width(), p.height());
    let mut ops = p.ops().to_vec();
    let mut outputs = p.outputs().to_vec();
    let ntex = p.textures().len() as u16;
    let first = TexId(0);
    let mut q = None;
    match b {
        Breakage::TextureId => ops.push(Op::plain(TexId(ntex + 3))),
        Breakage::MapId => ops.push(Op::CopyPixels {
            transfer: Transfer::IDENTITY,
            map: Some(MapId(p.maps().len() as u16 + 1)),
        }),
        Breakage::CombinerId => ops.push(Op::Combine {
            tex0: first,
            tex1: None,
            combiner: CombinerId(p.combiners().len() as u16),
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        }),
        Breakage::IllegalCombiner => {
            let mut c = gen::setup(spec.rules);
            c.stages[0].rgb.bias_half = true;
            c.stages[0].rgb.scale = mpnoise::pass::combiner::Scale::Half;
            let mut r = rebuilt(&p, size, &ops, &outputs);
            let id = r.combiner(c);
            r.push(Op::Combine {
                tex0: first,
                tex1: None,
                combiner: id,
                blend: Blend::Replace,
                mask: ColorMask::ALL,
            });
            q = Some(r);
        }
        Breakage::Unsaved => {
            let mut r = rebuilt(&p, size, &[], &outputs);
            let never = r.texture("never saved");
            r.push(Op::plain(never));
            q = Some(r);
        }
        Breakage::XorThroughTransfer => ops.push(Op::Draw {
            src: first,
            transfer: Transfer::uniform(0.5, 0.0),
            map: None,
            blend: Blend::Xor,
            mask: ColorMask::ALL,
        }),
        Breakage::NonFiniteTransfer => ops.push(Op::Draw {
            src: first,
            transfer: Transfer::uniform(f32::NAN, 0.0),
            map: None,
            blend: Blend::Add,
            mask: ColorMask::ALL,
        }),
        Breakage::OutputId => outputs.push(TexId(ntex + 1)),
        Breakage::ZeroSize => q = Some(rebuilt(&p, (0, size.1), &ops, &outputs)),
        Breakage::HugeSize => q = Some(rebuilt(&p, (100_000, 1), &ops, &outputs)),
        Breakage::InputCount => {
            inputs.push(inputs[0].clone());
        }
        Breakage::InputSize => {
            inputs[0] = gen::Pattern::Zero.image(size.0 + 1, size.1);
        }
    }
    let q = q.unwrap_or_else(|| rebuilt(&p, size, &ops, &outputs));
    (q, inputs)
}

/// `Err` from `f`, and no panic.
fn refused<T>(
    what: &str,
    p: &Program,
    f: impl FnOnce() -> mpnoise::Result<T>,
) -> Result<(), TestCaseError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Err(_)) => Ok(()),
        Ok(Ok(_)) => Err(TestCaseError::fail(format!(
            "{what} accepted an invalid program\n{}",
            p.listing()
        ))),
        Err(_) => Err(TestCaseError::fail(format!(
            "{what} panicked\n{}",
            p.listing()
        ))),
    }
}

type GpuPair = (mpnoise::gpu::GpuMachine, mpnoise::gpu::FusedGpu);

fn check_invalid(
    spec: &Spec,
    b: Breakage,
    gpus: &std::cell::RefCell<Vec<GpuPair>>,
) -> Result<(), TestCaseError> {
    let (p, inputs) = broken(spec, b);
    let refs: Vec<&Image> = inputs.iter().collect();
    let rules = Rules::EXACT;
    let what = format!("{b:?}");
    refused(&format!("{what}: soft"), &p, || {
        SoftMachine::new().run(&p, &refs)
    })?;
    refused(&format!("{what}: per-texel soft"), &p, || {
        SoftMachine::new().per_texel(true).run(&p, &refs)
    })?;
    refused(&format!("{what}: fused8 cpu"), &p, || {
        FusedMachine::new().run(&p, &refs)
    })?;
    let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
    let shape = Shape::of(&rgba);
    // A bad size or input image is the machines' to refuse; the planners refuse the rest.
    if !matches!(b, Breakage::InputSize | Breakage::HugeSize) {
        refused(&format!("{what}: prune"), &p, || {
            prune(&p, &rules, &shape, &[])
        })?;
        refused(&format!("{what}: fuse::FusedProgram"), &p, || {
            FusedProgram::new(&p, &rules, &shape)
        })?;
    }
    // Long-lived machines: each refusal leaves them able to run the next case.
    for (gpu, fused) in gpus.borrow_mut().iter_mut() {
        refused(&format!("{what}: gpu"), &p, || gpu.run(&p, &refs))?;
        refused(&format!("{what}: fused8 gpu"), &p, || fused.run(&p, &refs))?;
        let (valid, inputs) = gen::build(spec);
        let refs: Vec<&Image> = inputs.iter().collect();
        gpu.run(&valid, &refs)
            .and_then(|()| fused.run(&valid, &refs))
            .map_err(|e| TestCaseError::fail(format!("after a refusal: {e}")))?;
    }
    Ok(())
}

#[test]
fn random_invalid_programs_are_errors_everywhere() {
    let mut runner = runner(200);
    let breakage = (0..BREAKAGES.len()).prop_map(|i| BREAKAGES[i]);
    runner
        .run(&(gen::spec(8, 8), breakage), |(spec, b)| {
            check_invalid(&spec, b, &std::cell::RefCell::new(Vec::new()))
        })
        .unwrap();
}

#[test]
fn random_invalid_programs_are_errors_on_every_adapter() {
    let machines: Vec<GpuPair> = common::gpus()
        .iter()
        .map(|ctx| {
            (
                mpnoise::gpu::GpuMachine::new(ctx).unwrap(),
                mpnoise::gpu::FusedGpu::new(ctx).unwrap(),
            )
        })
        .collect();
    let machines = std::cell::RefCell::new(machines);
    let mut runner = runner(24);
    let breakage = (0..BREAKAGES.len()).prop_map(|i| BREAKAGES[i]);
    runner
        .run(&(gen::spec(6, 6), breakage), |(spec, b)| {
            check_invalid(&spec, b, &machines)
        })
        .unwrap();
}

/// Bad settings through `Noise`, on the CPU and every adapter: errors, never panics.
#[test]
fn random_bad_noise_settings_are_errors() {
    use mpnoise::Noise;
    let gpus = common::gpus();
    let mut runner = runner(64);
    let bad = prop_oneof![
        Just((0u32, 1.0f64, 8u32, 8u32, 0.5f64)),
        Just((20, 1.0, 8, 8, 0.5)),
        Just((1, f64::NAN, 8, 8, 0.5)),
        Just((2, -1.0, 8, 8, 0.5)),
        Just((1, 1.0, 0, 8, 0.5)),
        Just((1, 1.0, 8, 100_000, 0.5)),
        Just((1, 1.0, 8, 8, f64::NAN)),
        Just((1, 1.0, 8, 8, f64::INFINITY)),
        Just((1, 1.0, 8, 8, 1e300)),
    ];
    runner
        .run(&(bad, 0usize..3), |((octaves, beta, w, h, r), method)| {
            let noise = [Noise::sgi(), Noise::general(), Noise::combiner()][method]
                .clone()
                .octaves(octaves)
                .beta(beta);
            let p = Program::new(1, 1);
            refused("Noise::render", &p, || noise.render(w, h, r))?;
            refused("Noise::render (fused)", &p, || {
                noise.clone().fused(true).render(w, h, r)
            })?;
            for ctx in &gpus {
                refused("Noise::render_gpu", &p, || noise.render_gpu(ctx, w, h, r))?;
            }
            Ok(())
        })
        .unwrap();
}
