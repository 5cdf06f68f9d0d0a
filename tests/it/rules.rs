//! Each form of a byte rule held to its statement on every byte pair: the WGSL that
//! the fused GPU machine generates for every blend under every multiply formula
//! (`Modulate::mul255_wgsl` and the blend expressions beside `rules::blend_bytes`),
//! run on each adapter, against `rules::blend_bytes`. (The lanes' forms are held to
//! the same statement by the unit tests of `machine::lanes`, the formulas to exact
//! arithmetic by those of `rules`.)

use crate::common;
use mpnoise::gpu::FusedGpu;
use mpnoise::machine::{Machine, Target};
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
