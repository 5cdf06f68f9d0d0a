//! Each form of a byte rule held to its statement on every byte pair: the WGSL that
//! the fused GPU machine generates for every blend under every multiply formula
//! (`Modulate::mul255_wgsl` and the blend expressions beside `rules::blend_bytes`),
//! run on each adapter, against `rules::blend_bytes`; and the WGSL of every combiner
//! primitive (`rules::combiner`'s writers, along the one walk of a setup), in the fused
//! and the multipass GPU machines, against `Combiner::eval`. (The lanes' forms are held to
//! the same statement by the unit tests of `machine::lanes`, the formulas to exact
//! arithmetic by those of `rules`.)

use crate::common;
use mpnoise::gpu::FusedGpu;
use mpnoise::machine::{Machine, Target};
use mpnoise::pass::combiner::{
    Combiner, FinalCombiner, Input, Mapping, Portion, Reg, Scale, Stage,
};
use mpnoise::pass::{Blend, ColorMask, Op, Program, TexId, Transfer};
use mpnoise::rules::{blend_bytes, Modulate, Rules};

/// Every blend, the exclusive-or too.
fn blends() -> Vec<Blend> {
    Blend::ALL.into_iter().chain([Blend::Xor]).collect()
}

/// One 256x256 program over [`common::byte_pairs`]' source and destination: each of
/// `blends` of the source onto the destination, saved into output `k`.
fn every_blend(blends: &[Blend]) -> (Program, Vec<TexId>) {
    let mut p = Program::new(256, 256);
    let (src, dst) = (p.input("src"), p.input("dst"));
    let outs: Vec<TexId> = blends
        .iter()
        .map(|b| p.texture(&format!("out {b:?}")))
        .collect();
    for (&blend, &out) in blends.iter().zip(&outs) {
        p.push(Op::plain(dst));
        p.push(Op::Draw {
            src,
            transfer: Transfer::IDENTITY,
            map: None,
            blend,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: out });
        p.output(out);
    }
    (p, outs)
}

#[test]
fn the_wgsl_of_every_blend_and_multiply_gives_the_statements_bytes_on_each_adapter() {
    let (s, d) = common::byte_pairs();
    let blends = blends();
    let (program, outs) = every_blend(&blends);
    for ctx in common::gpus() {
        let adapter = common::name(&ctx);
        for modulate in [Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor] {
            let rules = Rules {
                modulate,
                ..Rules::EXACT
            };
            let mut gpu = FusedGpu::checked(&ctx, rules).unwrap();
            gpu.run(&program, &[&s, &d]).unwrap();
            for (&blend, &out) in blends.iter().zip(&outs) {
                let got = gpu.read(Target::Texture(out)).unwrap();
                let pairs = s.rgba().iter().zip(d.rgba());
                for (i, ((&s, &d), &g)) in pairs.zip(got.rgba()).enumerate() {
                    let want = blend_bytes(blend, modulate, s, d);
                    assert_eq!(
                        g, want,
                        "{adapter}: {blend:?} under {modulate:?}: {s} onto {d} (byte {i})"
                    );
                }
            }
        }
    }
}

/// One stage writing spare0 (RGB and alpha) from two inputs, each `(a, b)` pair's
/// product through `bias_half` and `scale`.
fn product_stage(
    rgb: (Input, Input),
    alpha: (Input, Input),
    (bias_half, scale): (bool, Scale),
) -> Stage {
    Stage {
        rgb: Portion::product(rgb.0, rgb.1, Reg::Spare0).with(bias_half, scale),
        alpha: Portion::product(alpha.0, alpha.1, Reg::Spare0).with(bias_half, scale),
        constants: None,
    }
}

/// The setups that put each combiner primitive's WGSL form through every byte: per
/// input mapping, the product of the two textures' bytes (RGB, all 65 536 pairs per
/// channel) and texture 0's byte times one (alpha); per output bias and scale, the
/// product of the expanded bytes; each once as it is and once negated by a second
/// stage (`-x * 1`), so that the final combiner's clamp hides no negative value; and
/// the packed product of the RGB codes through both packed mappings and every scale.
fn primitive_setups() -> Vec<Combiner> {
    let one = Input::ONE;
    let negated = Stage {
        rgb: Portion::product(
            Input::rgb(Reg::Spare0).map(Mapping::SignedNegate),
            one,
            Reg::Spare0,
        ),
        alpha: Portion::product(
            Input::alpha(Reg::Spare0).map(Mapping::SignedNegate),
            Input::one_alpha(),
            Reg::Spare0,
        ),
        constants: None,
    };
    let plain = |first: Stage, negate: bool| Combiner {
        stages: if negate {
            vec![first, negated]
        } else {
            vec![first]
        },
        ..Combiner::default()
    };
    let mut setups = Vec::new();
    for negate in [false, true] {
        for m in Mapping::ALL {
            let (t0, t1) = (
                Input::rgb(Reg::Texture0).map(m),
                Input::rgb(Reg::Texture1).map(m),
            );
            let a0 = Input::alpha(Reg::Texture0).map(m);
            let stage = product_stage((t0, t1), (a0, Input::one_alpha()), (false, Scale::One));
            setups.push(plain(stage, negate));
        }
        for (bias_half, scale) in common::LEGAL {
            let expand = Mapping::ExpandNormal;
            let (t0, t1) = (
                Input::rgb(Reg::Texture0).map(expand),
                Input::rgb(Reg::Texture1),
            );
            let a0 = Input::alpha(Reg::Texture0).map(expand);
            let stage = product_stage((t0, t1), (a0, Input::one_alpha()), (bias_half, scale));
            setups.push(plain(stage, negate));
        }
    }
    for m in [Mapping::UnsignedIdentity, Mapping::UnsignedInvert] {
        for scale in [Scale::One, Scale::Two, Scale::Four, Scale::Half] {
            let (t0, t1) = (Input::rgb(Reg::Texture0).map(m), Input::rgb(Reg::Texture1));
            setups.push(Combiner {
                packed: true,
                stages: vec![Stage {
                    rgb: Portion::product(t0, t1, Reg::Spare0).with(false, scale),
                    ..Stage::default()
                }],
                final_combiner: FinalCombiner::passing(Reg::Spare0)
                    .with_alpha(Input::blue(Reg::Texture1)),
                ..Combiner::default()
            });
        }
    }
    setups
}

/// A 256x256 program over [`common::byte_pairs`]: each of `setups` combining the
/// source (texture 0) and the destination (texture 1), saved into output `k`.
fn combining(setups: &[Combiner]) -> (Program, Vec<TexId>) {
    let mut p = Program::new(256, 256);
    let (tex0, tex1) = (p.input("src"), p.input("dst"));
    let mut outs = Vec::new();
    for (k, setup) in setups.iter().enumerate() {
        let combiner = p.combiner(setup.clone());
        let out = p.texture(&format!("setup {k}"));
        p.push(Op::Combine {
            tex0,
            tex1: Some(tex1),
            combiner,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: out });
        p.output(out);
        outs.push(out);
    }
    (p, outs)
}

#[test]
fn the_wgsl_of_every_combiner_primitive_gives_the_statements_bytes_on_each_adapter() {
    let (s, d) = common::byte_pairs();
    let setups = primitive_setups();
    for ctx in common::gpus() {
        let adapter = common::name(&ctx);
        let mut fused = FusedGpu::checked(&ctx, Rules::EXACT).unwrap();
        let mut multipass = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        // Programs of at most 8 outputs, which every adapter's fused shader takes.
        for (c, chunk) in setups.chunks(8).enumerate() {
            let (p, outs) = combining(chunk);
            fused.run(&p, &[&s, &d]).unwrap();
            multipass.run(&p, &[&s, &d]).unwrap();
            let machines: [(&str, &mut dyn Machine); 2] =
                [("fused", &mut fused), ("multipass", &mut multipass)];
            for (machine, gpu) in machines {
                for (k, (setup, &out)) in chunk.iter().zip(&outs).enumerate() {
                    let got = gpu.read(Target::Texture(out)).unwrap();
                    let texels = s.rgba().chunks_exact(4).zip(d.rgba().chunks_exact(4));
                    let got = got.rgba().chunks_exact(4);
                    for (i, ((t0, t1), g)) in texels.zip(got).enumerate() {
                        let want = setup.eval(t0.try_into().unwrap(), t1.try_into().unwrap());
                        assert_eq!(
                            g,
                            want,
                            "{adapter}, {machine}: setup {} {setup:?} at texel {i} ({t0:?}, {t1:?})",
                            8 * c + k
                        );
                    }
                }
            }
        }
    }
}
