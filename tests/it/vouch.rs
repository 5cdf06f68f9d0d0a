//! What the crate vouches for on any adapter: the fused GPU machine under every named
//! rule set gives the fused CPU machine's bytes (on the ties of the paper's shift bias
//! too, where the sets differ); a multipass run with no twin is refused unless asked
//! for; the device gets the adapter's own limits; the conformance tool runs.

use crate::common;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine, GpuOptions, Probe};
use mpnoise::machine::{FusedMachine, Machine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, Program, Transfer};
use mpnoise::programs::sgi::{self, SgiOptions, ShiftRounding};
use mpnoise::rules::Rules;
use mpnoise::{Error, FixedPoint, GpuError, Noise, ProgramError};

fn output(m: &mut dyn Machine, p: &Program, inputs: &[Image]) -> Vec<u8> {
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(p, &refs).unwrap();
    let t = p.outputs()[0];
    m.read(Target::Texture(t)).unwrap().into_rgba()
}

/// The SGI program with the paper's `-0.5/255` shift bias at `b_f = 0`, at `r`.
fn paper_bias(r: u8) -> common::Case {
    let o = SgiOptions {
        format: FixedPoint::new(0).unwrap(),
        rounding: ShiftRounding::Paper,
        ..SgiOptions::default()
    };
    common::Case {
        name: format!("sgi, paper's shift bias, b_f=0 r={r}"),
        program: sgi::program(16, 16, &o).unwrap().program,
        inputs: sgi::slice_inputs(16, 16, r).unwrap().to_vec(),
    }
}

#[test]
fn the_fused_gpu_machine_under_every_named_set_gives_the_cpus_bytes_on_every_adapter() {
    let keep = ["b_f=0 ", "b_f=3 ", "b_f=5 "];
    let mut cases: Vec<common::Case> = [0u8, 77]
        .into_iter()
        .flat_map(|r| common::cases(16, 16, r))
        .filter(|c| keep.iter().any(|k| c.name.contains(k)) && c.name.contains("Linear"))
        .collect();
    cases.extend([paper_bias(0), paper_bias(77)]);
    // Where the sets differ: on the paper's ties, at least two sets give other bytes,
    // so only there does the comparison show that each set was honoured.
    let tie = paper_bias(77);
    let per_set: Vec<Vec<u8>> = Rules::known()
        .iter()
        .map(|&(_, r)| output(&mut FusedMachine::with_rules(r), &tie.program, &tie.inputs))
        .collect();
    let distinct = (0..per_set.len())
        .filter(|&i| (0..i).all(|j| per_set[j] != per_set[i]))
        .count();
    assert!(
        distinct >= 2,
        "the named sets give the same bytes on {}",
        tie.name
    );
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        for (set, rules) in Rules::known() {
            let mut gpu = FusedGpu::checked(&ctx, rules).unwrap();
            let mut cpu = FusedMachine::with_rules(rules);
            for case in &cases {
                let want = output(&mut cpu, &case.program, &case.inputs);
                let got = output(&mut gpu, &case.program, &case.inputs);
                let i = want.iter().zip(&got).position(|(a, b)| a != b);
                assert!(
                    i.is_none(),
                    "{name}: rules {set}: {}: byte {i:?}",
                    case.name
                );
            }
        }
    }
}

/// The same on generated programs of every op kind: the fused GPU machine under each
/// named set gives the fused CPU machine's bytes under it in every output.
#[test]
fn the_fused_gpu_machine_under_every_named_set_on_generated_programs() {
    use proptest::strategy::{Strategy, ValueTree};
    let strategy = crate::trust::gen::spec(12, 10);
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let specs: Vec<_> = (0..40)
        .map(|_| strategy.new_tree(&mut runner).unwrap().current())
        .collect();
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        for (set, rules) in Rules::known() {
            let mut gpu = FusedGpu::checked(&ctx, rules).unwrap();
            let mut cpu = FusedMachine::with_rules(rules);
            for (k, spec) in specs.iter().enumerate() {
                let (p, inputs) = crate::trust::gen::build(spec);
                let refs: Vec<&Image> = inputs.iter().collect();
                let outs: Vec<Target> = match p.outputs() {
                    [] => vec![Target::Framebuffer],
                    o => o.iter().map(|&t| Target::Texture(t)).collect(),
                };
                gpu.run(&p, &refs).unwrap();
                cpu.run(&p, &refs).unwrap();
                for &t in &outs {
                    assert_eq!(
                        gpu.read(t).unwrap(),
                        cpu.read(t).unwrap(),
                        "{name}: rules {set}: generated {k}, {t:?}\n{}",
                        p.listing()
                    );
                }
            }
        }
    }
}

#[test]
fn noise_takes_a_rule_set_on_every_backend_and_prunes_for_the_machine_that_runs() {
    let tie = Noise::sgi().split(FixedPoint::new(0).unwrap()).programs({
        let mut p = mpnoise::slice::ProgramOptions::default();
        p.sgi.rounding = ShiftRounding::Paper;
        p
    });
    for (set, rules) in Rules::known() {
        let noise = tie.clone().rules(rules);
        let cpu = noise.render(32, 32, 0.3).unwrap().slice.grey;
        let fused = noise
            .clone()
            .fused(true)
            .render(32, 32, 0.3)
            .unwrap()
            .slice
            .grey;
        assert_eq!(fused, cpu, "rules {set}");
        let soft = mpnoise::Runner::cpu(mpnoise::Backend::Soft, rules)
            .unwrap()
            .render(&tie.clone().prune(false), 32, 32, 0.3)
            .unwrap()
            .slice
            .grey;
        assert_eq!(soft, cpu, "rules {set}: pruned against unpruned");
        for ctx in common::gpus() {
            let gpu = noise
                .clone()
                .fused(true)
                .render_gpu(&ctx, 32, 32, 0.3)
                .unwrap();
            assert_eq!(gpu.slice.grey, cpu, "{}: rules {set}", common::name(&ctx));
            let runner =
                mpnoise::Runner::gpu_with(mpnoise::Backend::FusedGpu, &ctx, Some(rules), false)
                    .unwrap();
            assert_eq!(runner.rules(), Some(rules));
            // The multipass machine computes the adapter's own rules only.
            let probed = ctx.probe().unwrap().rules.unwrap();
            match noise.render_gpu(&ctx, 32, 32, 0.3) {
                Ok(r) => {
                    assert_eq!(rules, probed);
                    assert_eq!(r.slice.grey, cpu);
                }
                Err(Error::Gpu(GpuError::MultipassRules { named, .. })) => {
                    assert_ne!(rules, probed);
                    assert_eq!(named, set);
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
}

/// A fresh context on each adapter, whose probe is `probe` (with the adapter's own
/// name and facts) instead of the measured one.
fn injected(edit: impl Fn(&mut Probe)) -> Vec<Context> {
    let mut out = Vec::new();
    for ctx in common::gpus() {
        let fresh = Context::named(&format!("{}: {}", ctx.backend(), ctx.adapter_name())).unwrap();
        let mut probe = ctx.probe().unwrap();
        edit(&mut probe);
        fresh.use_probe(probe);
        out.push(fresh);
    }
    out
}

#[test]
fn a_multipass_run_with_no_twin_is_refused_unless_asked_for() {
    let contexts = injected(|p| {
        p.rules = None;
        p.differences = vec!["modulate: no candidate matches all 131072 cases".into()];
    });
    for ctx in &contexts {
        let name = common::name(ctx);
        let e = GpuMachine::new(ctx).unwrap_err().to_string();
        for choice in ["fused machine", "named rule set", "unverified"] {
            assert!(e.contains(choice), "{name}: {e}");
        }
        let noise = Noise::sgi();
        assert!(matches!(
            noise.render_gpu(ctx, 16, 16, 0.5),
            Err(Error::Gpu(GpuError::Unverified { .. }))
        ));
        // Opted in: it runs, unpruned (no rules), and its bytes are the adapter's.
        let options = GpuOptions {
            unverified: true,
            ..GpuOptions::default()
        };
        GpuMachine::with_options(ctx, options).unwrap();
        let got = noise
            .clone()
            .unverified(true)
            .render_gpu(ctx, 16, 16, 0.5)
            .unwrap();
        assert_eq!(got.after, got.before, "{name}: pruned without rules");
        // The fused machine has no rules to run under until it is given a set, and
        // then gives the CPU's bytes.
        assert!(matches!(
            noise.clone().fused(true).render_gpu(ctx, 16, 16, 0.5),
            Err(Error::Gpu(GpuError::UnmatchedRules { .. }))
        ));
        let named = noise.clone().fused(true).rules(Rules::HALF_UP);
        assert_eq!(
            named.render_gpu(ctx, 16, 16, 0.5).unwrap().slice.grey,
            named.render(16, 16, 0.5).unwrap().slice.grey,
            "{name}"
        );
    }
    // An adapter that does not read or store every byte exactly refuses the fused
    // machine, whatever the rules.
    for ctx in injected(|p| p.inexact_bytes = vec!["byte 3 reads as 0.5".into()]) {
        assert!(matches!(
            FusedGpu::checked(&ctx, Rules::EXACT),
            Err(Error::Gpu(GpuError::InexactBytes { .. }))
        ));
    }
}

/// A program of `n` outputs, output `k` the input through a transfer of scale
/// `(k + 1) / n`.
fn outputs_program(n: u32) -> Program {
    let mut p = Program::new(8, 8);
    let a = p.input("a");
    for k in 0..n {
        let t = p.texture(&format!("out{k}"));
        p.push(Op::Draw {
            src: a,
            transfer: Transfer::uniform((k + 1) as f32 / n as f32, 0.0),
            map: None,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: t });
        p.output(t);
    }
    p
}

#[test]
fn the_device_has_the_adapters_limits_and_the_fused_machine_fills_them() {
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        let adapter = ctx.adapter_limits().expect("the crate's own device");
        let device = ctx.device().limits();
        assert_eq!(
            device.max_color_attachments, adapter.max_color_attachments,
            "{name}"
        );
        assert_eq!(device.max_buffer_size, adapter.max_buffer_size, "{name}");
        assert_eq!(
            device.max_texture_dimension_2d, adapter.max_texture_dimension_2d,
            "{name}"
        );
        assert_eq!(
            device.max_sampled_textures_per_shader_stage,
            adapter.max_sampled_textures_per_shader_stage,
            "{name}"
        );
        assert_eq!(
            device.max_uniform_buffer_binding_size, adapter.max_uniform_buffer_binding_size,
            "{name}"
        );
        // As many outputs as the adapter has colour targets (and bytes per sample).
        let n = device
            .max_color_attachments
            .min(device.max_color_attachment_bytes_per_sample / 4);
        assert!(n > 4, "{name}: {n} colour targets, no more than WebGL 2's");
        let input = Image::new(8, 8, (0..256).map(|i| i as u8).collect()).unwrap();
        let rules = ctx.probe().unwrap().rules().unwrap();
        let p = outputs_program(n);
        let mut gpu = FusedGpu::new(&ctx).unwrap();
        let mut cpu = FusedMachine::with_rules(rules);
        gpu.run(&p, &[&input]).unwrap();
        cpu.run(&p, &[&input]).unwrap();
        for &t in p.outputs() {
            assert_eq!(
                gpu.read(Target::Texture(t)).unwrap(),
                cpu.read(Target::Texture(t)).unwrap(),
                "{name}: output {t:?} of {n}"
            );
        }
        // One more is beyond the adapter's own limit.
        let e = gpu.run(&outputs_program(n + 1), &[&input]).unwrap_err();
        assert!(
            matches!(e, Error::Program(ProgramError::FusedTooLarge { .. })),
            "{name}: {e}"
        );
    }
}

#[test]
fn the_conformance_tool_passes_on_every_adapter_and_writes_its_report() {
    if !common::have_gpu() {
        return;
    }
    let dir = common::fresh_dir("conformance");
    let out = std::process::Command::new(common::example("conformance"))
        .args(["--cases", "12", "--size", "16", "--out"])
        .arg(&dir)
        .output()
        .expect("conformance runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("conformance.json")).unwrap())
            .unwrap();
    let adapters = json["adapters"].as_array().unwrap();
    assert_eq!(adapters.len(), common::gpus().len());
    for a in adapters {
        for key in [
            "adapter",
            "backend",
            "rules",
            "parts",
            "programs",
            "programs_exact",
            "fuzz_cases",
            "fuzz_differing",
            "fused_any_rules_exact",
        ] {
            assert!(!a[key].is_null(), "{key} missing: {a}");
        }
        assert_eq!(a["programs"], a["programs_exact"], "{a}");
        assert!(a["programs"].as_u64().unwrap() >= 16);
        assert_eq!(a["fuzz_cases"], 12);
        assert_eq!(a["fuzz_differing"], 0);
        assert_eq!(a["fused_any_rules_exact"], true);
        assert!(
            ["lavapipe", "softpipe"].contains(&a["rules"].as_str().unwrap()),
            "{a}"
        );
        assert!(a["parts"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["measured"] == false));
    }
    let md = std::fs::read_to_string(dir.join("conformance.md")).unwrap();
    assert!(md.contains("## Summary"), "{md}");
    assert_eq!(stdout.lines().count(), adapters.len(), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}
