//! Fused evaluation: every program of the crate, at every split, linear and cubic,
//! gives the multipass run's bytes on the CPU and on every adapter.

use crate::common;

use mpnoise::gpu::FusedGpu;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::{Image, Program};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::rules::Rules;

use common::{cases, Case};

fn refs(inputs: &[Image]) -> Vec<&Image> {
    inputs.iter().collect()
}

fn output(m: &mut dyn Machine, p: &Program) -> Vec<u8> {
    let t = p.outputs()[0];
    m.read(Target::Texture(t)).unwrap().into_rgba()
}

/// Runs `case` on both machines and asserts the same output bytes.
fn assert_same(a: &mut dyn Machine, b: &mut dyn Machine, case: &Case, on: &str) {
    assert_same_on(a, b, case, &refs(&case.inputs), on);
}

/// Runs `case`'s program over `inputs` on both machines and asserts the same output
/// bytes.
fn assert_same_on(
    a: &mut dyn Machine,
    b: &mut dyn Machine,
    case: &Case,
    inputs: &[&Image],
    on: &str,
) {
    a.run(&case.program, inputs).unwrap();
    b.run(&case.program, inputs).unwrap();
    let (x, y) = (output(a, &case.program), output(b, &case.program));
    let first = x.iter().zip(&y).position(|(p, q)| p != q);
    assert!(
        first.is_none(),
        "{} on {on}: byte {first:?} differs",
        case.name
    );
}

/// [`assert_same_on`] each of `cases` over `noisy` inputs (as many as it takes).
fn assert_same_on_noisy(
    a: &mut dyn Machine,
    b: &mut dyn Machine,
    cases: impl IntoIterator<Item = Case>,
    noisy: &[Image],
    on: &str,
) {
    for case in cases {
        let inputs: Vec<&Image> = noisy.iter().take(case.inputs.len()).collect();
        assert_same_on(a, b, &case, &inputs, on);
    }
}

#[test]
fn cpu_fused_equals_the_multipass_run_for_every_program_and_split() {
    for rules in [Rules::LAVAPIPE, Rules::SOFTPIPE] {
        let mut soft = SoftMachine::with_rules(rules);
        let mut fused = FusedMachine::with_rules(rules);
        for r in [0u8, 200] {
            for case in cases(256, 8, r) {
                assert_same(&mut soft, &mut fused, &case, &format!("the CPU ({rules})"));
            }
        }
    }
}

/// A run of 65 536 texels or more tables each combiner channel that reads two
/// registers (one evaluation of the combiners per pair of bytes their ranges reach):
/// the general and combiner programs at every split, on slices and (general) on inputs
/// that vary everywhere, give the multipass bytes there too.
#[test]
fn cpu_fused_tables_of_combiners_give_the_multipass_bytes() {
    let (w, h) = (256u32, 256u32);
    let noisy = common::noisy_inputs(w, h);
    for rules in [Rules::LAVAPIPE, Rules::SOFTPIPE] {
        let mut soft = SoftMachine::with_rules(rules);
        let mut fused = FusedMachine::with_rules(rules);
        for r in [0u8, 200] {
            for case in cases(w, h, r)
                .into_iter()
                .filter(|c| !c.name.starts_with("sgi"))
            {
                assert_same(&mut soft, &mut fused, &case, &format!("the CPU ({rules})"));
            }
        }
        let general = cases(w, h, 0)
            .into_iter()
            .filter(|c| c.name.starts_with("general b_f=4"));
        let on = format!("noisy inputs ({rules})");
        assert_same_on_noisy(&mut soft, &mut fused, general, &noisy, &on);
    }
}

/// Every lane width the CPU has, the lower ones forced, gives the multipass run's
/// bytes: slices (whose inputs vary along one axis each, so the machine computes those
/// once a row or a column), images that vary along both axes everywhere, and a slice
/// one texel high and one wide.
#[test]
fn every_lane_width_gives_the_multipass_bytes() {
    use mpnoise::machine::Lanes;
    let lanes = Lanes::available();
    assert_eq!(lanes[0], Lanes::Scalar);
    let rules = Rules::LAVAPIPE;
    let mut soft = SoftMachine::with_rules(rules);
    let (w, h) = (67u32, 9u32);
    let noisy = common::noisy_inputs(w, h);
    for &l in &lanes {
        let mut fused = FusedMachine::with_rules(rules).threads(2).lanes(l);
        assert_eq!(fused.lanes_used(), l);
        for (cw, ch) in [(w, h), (1, 5), (40, 1)] {
            for case in cases(cw, ch, 77) {
                assert_same(
                    &mut soft,
                    &mut fused,
                    &case,
                    &format!("lanes {l:?}, {cw}x{ch}"),
                );
            }
        }
        let b_f4 = cases(w, h, 0)
            .into_iter()
            .filter(|c| c.name.contains("b_f=4 "));
        let on = format!("noisy inputs, lanes {l:?}");
        assert_same_on_noisy(&mut soft, &mut fused, b_f4, &noisy, &on);
    }
}

/// Every blend on every lane width the CPU has, under every named rule set, over all
/// 65 536 (source, destination) byte pairs in every channel: the soft machine's bytes,
/// which its 256-entry tables take from the scalar rule. A lane kernel that differs
/// from its rule on a single pair fails here, in the integration suite.
#[test]
fn every_lane_width_blends_every_byte_pair_as_the_rule() {
    use mpnoise::machine::Lanes;
    use mpnoise::pass::Blend;
    let (s, d) = common::byte_pairs();
    for (name, rules) in Rules::known() {
        let mut soft = SoftMachine::with_rules(rules);
        for blend in Blend::ALL.into_iter().chain([Blend::Xor]) {
            let p = common::blend_program(blend, mpnoise::pass::Transfer::IDENTITY);
            soft.run(&p, &[&s, &d]).unwrap();
            let want = output(&mut soft, &p);
            for &l in &Lanes::available() {
                let mut fused = FusedMachine::with_rules(rules).threads(1).lanes(l);
                fused.run(&p, &[&s, &d]).unwrap();
                let got = output(&mut fused, &p);
                if let Some(i) = got.iter().zip(&want).position(|(a, b)| a != b) {
                    panic!(
                        "{name} {blend:?} on lanes {l:?}: texel {} channel {}: {} against {}",
                        i / 4,
                        i % 4,
                        got[i],
                        want[i]
                    );
                }
            }
        }
    }
}

/// Every combination of the read, store, blend source and modulate rules, every
/// blend, of a copy (the source as read) and of a transfer, over all 65 536 byte
/// pairs: the fused machine gives the soft machine's per-texel bytes. Where a rule
/// set blends in f32 what is no byte blend (the fp16 store's modulates), the planner
/// must keep the draw's per-texel meaning, and a plan that takes the byte formula
/// there fails here.
#[test]
fn every_rule_combination_blends_every_byte_pair_as_the_soft_machine() {
    use mpnoise::pass::{Blend, Transfer};
    use mpnoise::rules::{BlendSource, Modulate, Read, Store};
    let (s, d) = common::byte_pairs();
    let base = Rules::EXACT;
    for read in [Read::Reciprocal, Read::Exact] {
        for store in [Store::HalfEven, Store::HalfUp, Store::Fp16TowardZero] {
            for blend_source in [BlendSource::Byte, BlendSource::Float] {
                for modulate in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
                    let rules = Rules {
                        read,
                        store,
                        blend_source,
                        modulate,
                        ..base
                    };
                    let mut soft = SoftMachine::with_rules(rules).per_texel(true);
                    let mut fused = FusedMachine::with_rules(rules).threads(1);
                    for blend in Blend::ALL {
                        for transfer in [Transfer::IDENTITY, Transfer::uniform(0.5, 1.0 / 255.0)] {
                            let p = common::blend_program(blend, transfer);
                            soft.run(&p, &[&s, &d]).unwrap();
                            fused.run(&p, &[&s, &d]).unwrap();
                            let (want, got) = (output(&mut soft, &p), output(&mut fused, &p));
                            if let Some(i) = got.iter().zip(&want).position(|(a, b)| a != b) {
                                panic!(
                                    "{rules} {blend:?} {transfer:?}: texel {} channel {}: {} against {}",
                                    i / 4,
                                    i % 4,
                                    got[i],
                                    want[i]
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// On every adapter: the GPU's fused bytes are the CPU's fused bytes under the
/// adapter's probed rules, which the test above shows are the multipass run's. Every
/// split of the SGI and general programs; the combiner program (whose shaders take
/// seconds to compile on softpipe) at b_f 1, 4 and 7: a split changes the tables the
/// shader reads, not the kinds of instruction it is generated from.
#[test]
fn gpu_fused_equals_the_multipass_twin_for_every_program_and_split() {
    for ctx in common::gpus() {
        let rules = *common::twin(&ctx).rules();
        let mut twin = FusedMachine::with_rules(rules);
        let mut fused = FusedGpu::new(&ctx).unwrap();
        let splits = |c: &Case| {
            !c.name.starts_with("combiner")
                || ["b_f=1 ", "b_f=4 ", "b_f=7 "]
                    .iter()
                    .any(|b| c.name.contains(b))
        };
        for case in cases(256, 8, 200).into_iter().filter(splits) {
            assert_same(&mut twin, &mut fused, &case, &common::name(&ctx));
        }
    }
}

/// The fused GPU run against the multipass GPU run itself, on every adapter, with
/// the tables in each memory: a uniform buffer, a storage buffer (where the adapter
/// has one: lavapipe, not GL 3.3) and a texture.
#[test]
fn gpu_fused_equals_the_gpu_multipass_run() {
    use mpnoise::gpu::TableMemory;
    for ctx in common::gpus() {
        let mut multipass = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        let has_storage = ctx.device().limits().max_storage_buffers_per_shader_stage > 0;
        if ctx.backend().to_lowercase().contains("vulkan") {
            assert!(has_storage, "{}", common::name(&ctx));
        }
        let mut used = Vec::new();
        for memory in [
            TableMemory::Uniform,
            TableMemory::Storage,
            TableMemory::Texture,
        ] {
            let mut fused = FusedGpu::new(&ctx).unwrap().tables(memory);
            for case in cases(64, 64, 77)
                .into_iter()
                .filter(|c| c.name.contains("b_f=4 "))
            {
                let on = format!("{} (tables in {memory:?})", common::name(&ctx));
                assert_same(&mut multipass, &mut fused, &case, &on);
                let got = fused.table_memory().unwrap();
                used.push(got);
                match memory {
                    TableMemory::Uniform => {}
                    TableMemory::Storage if !has_storage => {
                        assert_eq!(got, TableMemory::Texture, "{on}")
                    }
                    m => assert_eq!(got, m, "{on}"),
                }
            }
        }
        // Every case's tables fit a uniform buffer on Vulkan's 64 KiB.
        if has_storage {
            assert!(
                used.contains(&TableMemory::Uniform),
                "{}",
                common::name(&ctx)
            );
        }
    }
}

/// Inputs that are neither grey nor uniform anywhere (every channel runs through all
/// bytes): nothing folds, and the bytes are still the multipass run's (SGI and general;
/// the combiner program's soft run on such inputs takes minutes to tabulate).
#[test]
fn fused_equals_multipass_on_inputs_that_fold_nothing() {
    let (w, h) = (64u32, 64u32);
    let images = common::noisy_inputs(w, h);
    let mut soft = SoftMachine::with_rules(Rules::LAVAPIPE);
    let mut fused = FusedMachine::with_rules(Rules::LAVAPIPE);
    let gpus = common::gpus();
    let mut gpu: Vec<(FusedGpu, SoftMachine, String)> = gpus
        .iter()
        .map(|c| (FusedGpu::new(c).unwrap(), common::twin(c), common::name(c)))
        .collect();
    for case in cases(w, h, 0)
        .into_iter()
        .filter(|c| !c.name.starts_with("combiner"))
        .filter(|c| c.name.contains("b_f=4 ") || c.name.contains("b_f=1 "))
    {
        let inputs: Vec<&Image> = images.iter().take(case.inputs.len()).collect();
        soft.run(&case.program, &inputs).unwrap();
        fused.run(&case.program, &inputs).unwrap();
        let a = output(&mut soft, &case.program);
        assert_eq!(
            a,
            output(&mut fused, &case.program),
            "{} on the CPU",
            case.name
        );
        for (g, twin, name) in &mut gpu {
            twin.run(&case.program, &inputs).unwrap();
            g.run(&case.program, &inputs).unwrap();
            assert_eq!(
                output(twin, &case.program),
                output(g, &case.program),
                "{} on {name}",
                case.name
            );
        }
    }
}

/// Only declared outputs are kept: reading another texture is a typed error.
#[test]
fn fused_machines_keep_only_the_outputs() {
    let p = sgi::program(16, 16, &SgiOptions::default()).unwrap();
    let inputs = sgi::slice_inputs(16, 16, 3).unwrap();
    let mut fused = FusedMachine::new();
    fused.run(&p.program, &refs(&inputs)).unwrap();
    // The output holds the multipass bytes.
    let mut soft = SoftMachine::new();
    soft.run(&p.program, &refs(&inputs)).unwrap();
    assert_eq!(
        fused.read(Target::Texture(p.textures.noise)).unwrap(),
        soft.read(Target::Texture(p.textures.noise)).unwrap()
    );
    let err = fused.read(Target::Texture(p.textures.int[0])).unwrap_err();
    assert!(
        matches!(
            err,
            mpnoise::Error::Program(mpnoise::ProgramError::NotAnOutput { .. })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("Program::output"), "{err}");
}

/// A generated shader naga rejects is a typed error quoting the line.
#[test]
fn invalid_generated_wgsl_quotes_the_line() {
    let bad = "fn f() -> u32 {\n    let x = 1u;\n    return y;\n}\n";
    let err = mpnoise::gpu::validate_wgsl(bad).unwrap_err();
    match &err {
        mpnoise::Error::Gpu(mpnoise::GpuError::FusedShader { line, text, .. }) => {
            assert_eq!(*line, 3, "{err}");
            assert_eq!(text, "return y;", "{err}");
        }
        other => panic!("{other}"),
    }
}

/// What is left per texel of the SGI program as written on a slice (b_f = 4, r
/// uniform): lookups and byte blends only, 49 of them against 131 passes (the README
/// quotes the count), and at most 6 per corner plus the 8 lookups of s and t
/// (random(i), random(i + 1), the weight and its complement, per axis) that all
/// corners share.
#[test]
fn the_sgi_slice_fuses_to_49_instructions() {
    use mpnoise::pass::fuse::{FusedProgram, Inst, Shape};
    let p = sgi::program(256, 16, &SgiOptions::default()).unwrap();
    let inputs = sgi::slice_inputs(256, 16, 40).unwrap();
    let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
    let plan = FusedProgram::new(&p.program, &Rules::LAVAPIPE, &Shape::of(&rgba)).unwrap();
    let lookups = plan
        .insts()
        .iter()
        .filter(|i| matches!(i, Inst::Lookup { .. }))
        .count();
    let blends = plan
        .insts()
        .iter()
        .filter(|i| matches!(i, Inst::Blend { .. }))
        .count();
    eprintln!(
        "{} instructions: {lookups} lookups, {blends} blends",
        plan.insts().len()
    );
    assert_eq!(lookups + blends, plan.insts().len());
    assert!(plan.insts().len() <= 8 + 8 * 6);
    assert_eq!(plan.insts().len(), 49);
    assert_eq!(p.program.passes(), 131);
}

/// What each machine holds for the SGI program at 256 x 256: the multipass machines
/// every texture (and the framebuffers), the fused ones the output and their tables
/// and registers only.
#[test]
fn fused_machines_hold_less_than_multipass_ones() {
    let p = sgi::program(256, 256, &SgiOptions::default()).unwrap();
    let inputs = sgi::slice_inputs(256, 256, 3).unwrap();
    let image = 256 * 256 * 4u64;
    let textures = p.program.textures().len() as u64;
    let mut soft = SoftMachine::new();
    assert_eq!(soft.memory_bytes(), 0);
    soft.run(&p.program, &refs(&inputs)).unwrap();
    assert!(soft.memory_bytes() >= (textures + 1) * image);
    let mut fused = FusedMachine::new();
    fused.run(&p.program, &refs(&inputs)).unwrap();
    let held = fused.memory_bytes();
    eprintln!(
        "soft {} bytes, fused {held} ({} textures)",
        soft.memory_bytes(),
        textures
    );
    assert!(held >= image && held < 2 * image, "{held}");
    for ctx in common::gpus() {
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        gpu.run(&p.program, &refs(&inputs)).unwrap();
        assert!(
            gpu.memory_bytes() >= (textures + 2) * image,
            "{}",
            common::name(&ctx)
        );
        let mut fgpu = FusedGpu::new(&ctx).unwrap();
        fgpu.run(&p.program, &refs(&inputs)).unwrap();
        // Three inputs, one output, the tables.
        let f = fgpu.memory_bytes();
        assert!(
            f >= 4 * image && f < 5 * image,
            "{}: {f}",
            common::name(&ctx)
        );
    }
}

/// A lookup table's form is read off its bytes: the identity, a constant, a multiply
/// by a constant byte under the rules' rounding (here the nearest, computed directly),
/// and anything else a table, one byte off included.
#[test]
fn lookup_forms_are_read_off_the_tables() {
    use mpnoise::pass::fuse::Form;
    let rules = Rules::EXACT;
    let table =
        |f: &dyn Fn(u32) -> u32| -> [u8; 256] { std::array::from_fn(|x| f(x as u32) as u8) };
    assert_eq!(Form::of(&table(&|x| x), &rules), Form::Identity);
    assert_eq!(Form::of(&table(&|_| 0), &rules), Form::Const(0));
    assert_eq!(Form::of(&table(&|_| 93), &rules), Form::Const(93));
    for c in [1u32, 77, 128, 254] {
        // round(x c / 255), ties up: no product of two bytes over 255 is a tie.
        let t = table(&|x| (2 * x * c + 255) / 510);
        assert_eq!(Form::of(&t, &rules), Form::Modulate(c as u8), "c {c}");
        assert_eq!(Form::Modulate(c as u8).key(), Form::Modulate(0).key());
        let mut off = t;
        off[100] ^= 1;
        assert_eq!(Form::of(&off, &rules), Form::Table, "c {c}, one byte off");
    }
    let mut off = table(&|x| x);
    off[255] = 254;
    assert_eq!(Form::of(&off, &rules), Form::Table);
    assert_eq!(
        Form::of(&table(&|x| (x * 37 + 11) % 256), &rules),
        Form::Table
    );
}

/// The GPU shader is specialized per run: on an integer slice of the SGI program the
/// r weights are 0 and 255, so half the corners' products are constants 0 and the
/// other half the identity (at a fractional r they are multiplies by the weight),
/// and the lookups that share an index share one word read: 6 reads per texel
/// against 22 lookups. Switching between integer and fractional
/// slices on one machine rebuilds the shader and keeps the bytes the CPU's.
#[test]
fn gpu_fused_shader_is_specialized_per_run() {
    // The shader text per run is a unit test of `gpu::fused`; here, the bytes.
    let p = sgi::program(64, 64, &SgiOptions::default()).unwrap();
    for ctx in common::gpus() {
        let rules = *common::twin(&ctx).rules();
        let mut cpu = FusedMachine::with_rules(rules);
        let mut gpu = FusedGpu::new(&ctx).unwrap();
        for r in [0u8, 77, 0, 16, 200] {
            let inputs = sgi::slice_inputs(64, 64, r).unwrap();
            let case = Case {
                name: format!("sgi r={r}"),
                program: p.program.clone(),
                inputs: inputs.to_vec(),
            };
            assert_same(&mut cpu, &mut gpu, &case, &common::name(&ctx));
        }
    }
}

/// Coordinates the shader computes from the fragment's position instead of reading
/// them: ramps with offsets, wrapping inside the image, give the soft twin's bytes on
/// every adapter, and so do the same images with one texel off the ramp (read).
#[test]
fn gpu_fused_computes_coordinate_ramps_exactly() {
    let (w, h) = (300u32, 270u32);
    let p = sgi::program(w, h, &SgiOptions::default()).unwrap();
    let image = |f: &dyn Fn(u32, u32) -> u8| {
        let l: Vec<u8> = (0..w * h).map(|i| f(i % w, i / w)).collect();
        Image::luminance(w, h, &l).unwrap()
    };
    let s = image(&|x, _| (x + 37) as u8);
    let t = image(&|_, y| (y + 200) as u8);
    let r = image(&|_, _| 77);
    let s_off = image(&|x, y| {
        if (x, y) == (5, 260) {
            0
        } else {
            (x + 37) as u8
        }
    });
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let mut fused = FusedGpu::new(&ctx).unwrap();
        for inputs in [[&s, &t, &r], [&s_off, &t, &r]] {
            twin.run(&p.program, &inputs).unwrap();
            fused.run(&p.program, &inputs).unwrap();
            let (a, b) = (
                output(&mut twin, &p.program),
                output(&mut fused, &p.program),
            );
            let first = a.iter().zip(&b).position(|(x, y)| x != y);
            assert!(first.is_none(), "{}: byte {first:?}", common::name(&ctx));
        }
    }
}
