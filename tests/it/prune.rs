//! The planner ([`mpnoise::pass::planner::prune`]): every pruned program gives the
//! unpruned one's output bytes, at every split, on the soft machine, the fused one
//! and every adapter; and it removes what the issue names.

use crate::common;

use mpnoise::gpu::GpuMachine;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::fuse::Shape;
use mpnoise::pass::planner::{prune, Pruned};
use mpnoise::pass::{ColorMask, Image, Op, Program};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::rules::Rules;
use mpnoise::FixedPoint;

use common::{cases, Case};

fn refs(inputs: &[Image]) -> Vec<&Image> {
    inputs.iter().collect()
}

fn shape(inputs: &[Image]) -> Shape {
    Shape::of(&inputs.iter().map(|i| i.rgba()).collect::<Vec<_>>())
}

fn outputs(m: &mut dyn Machine, p: &Program, inputs: &[Image]) -> Vec<Vec<u8>> {
    m.run(p, &refs(inputs)).unwrap();
    p.outputs()
        .iter()
        .map(|&t| m.read(Target::Texture(t)).unwrap().into_rgba())
        .collect()
}

fn planned(case: &Case, rules: &Rules) -> Pruned {
    prune(&case.program, rules, &shape(&case.inputs), &[]).unwrap()
}

/// r codes: integer at every split (0), integer up to b_f = 7 (128), fractional at
/// every split but 0 (201).
const RS: [u8; 2] = [0, 201];

/// Every program of the crate at every split, for r integer and not: the pruned
/// program's output bytes are the unpruned one's on the soft machine and on the fused
/// one (which `tests/it/fused.rs` shows equal to the soft machine), under both rule
/// sets, the register-combiner programs too.
#[test]
fn pruned_programs_give_the_same_bytes_on_the_soft_and_fused_machines() {
    for rules in [Rules::LAVAPIPE, Rules::SOFTPIPE] {
        let mut soft = SoftMachine::with_rules(rules);
        let mut fused = FusedMachine::with_rules(rules);
        for r in RS {
            for case in cases(256, 4, r) {
                let pruned = planned(&case, &rules);
                pruned
                    .program
                    .validate()
                    .unwrap_or_else(|e| panic!("{}: {e}\n{}", case.name, pruned.program.listing()));
                assert!(pruned.after.passes <= pruned.before.passes, "{}", case.name);
                let want = outputs(&mut soft, &case.program, &case.inputs);
                let got = outputs(&mut soft, &pruned.program, &case.inputs);
                assert!(want == got, "{} ({rules}): pruned bytes differ", case.name);
                let fused_got = outputs(&mut fused, &pruned.program, &case.inputs);
                assert!(want == fused_got, "{} fused ({rules})", case.name);
            }
        }
    }
}

#[test]
fn pruned_programs_give_the_same_bytes_on_every_adapter() {
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let rules = *twin.rules();
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        for r in [0u8, 201] {
            // The combiner programs at one split of each stage count: their shaders
            // are slow to compile on softpipe (the machine keeps them between cases).
            for case in cases(64, 2, r)
                .into_iter()
                .filter(|c| !c.name.starts_with("combiner") || c.name.contains("b_f=4 Linear"))
            {
                let pruned = planned(&case, &rules);
                let want = outputs(&mut twin, &case.program, &case.inputs);
                let got = outputs(&mut gpu, &pruned.program, &case.inputs);
                assert!(
                    want == got,
                    "{} on {}: pruned GPU bytes differ",
                    case.name,
                    common::name(&ctx)
                );
            }
        }
    }
}

/// The number of corners an SGI program adds into its noise: its saves of
/// `tex_noise`, less the first (the clear) where it is kept.
fn corners(p: &Program) -> usize {
    let noise = p.find("tex_noise").unwrap();
    let saves: Vec<usize> = (0..p.ops().len())
        .filter(|&n| p.ops()[n] == Op::Save { dst: noise })
        .collect();
    let cleared = saves
        .first()
        .is_some_and(|&n| n > 0 && matches!(p.ops()[n - 1], Op::Clear { .. }));
    saves.len() - usize::from(cleared)
}

#[test]
fn a_slice_at_integer_r_needs_four_corners_and_no_r_axis() {
    let rules = Rules::LAVAPIPE;
    for bf in 0..=8u32 {
        let o = SgiOptions {
            format: FixedPoint::new(bf).unwrap(),
            ..SgiOptions::default()
        };
        let p = sgi::program(256, 4, &o).unwrap().program;
        let model = mpnoise::reference::PaperModel::new(o.format, o.tables.clone(), o.weights);
        for r in [0u8, 201] {
            // Weight 0 or 1 (fracshift at b_f = 1 gives any fraction weight 1) keeps
            // one corner of each pair.
            let w = model.decompose(r).weight;
            let integer = w == 0.0 || w == 1.0;
            // At b_f = 0 every weight is 0: one corner.
            let want = match (bf, integer) {
                (0, _) => 1,
                (_, true) => 4,
                (_, false) => 8,
            };
            let inputs = sgi::slice_inputs(256, 4, r).unwrap();
            let noise = p.find("tex_noise").unwrap();
            let pruned = prune(&p, &rules, &shape(&inputs), &[(noise, ColorMask::R)]).unwrap();
            assert_eq!(corners(&p), 8);
            assert_eq!(
                corners(&pruned.program),
                want,
                "b_f={bf} r={r}: corners kept"
            );
            // Nothing reads tex_r any more.
            let tex_r = p.find("tex_r").unwrap();
            let reads_r = pruned
                .program
                .ops()
                .iter()
                .any(|op| matches!(op, Op::Draw { src, .. } if *src == tex_r));
            assert!(
                !reads_r,
                "b_f={bf} r={r}: the uniform r axis is still drawn"
            );
            assert!(pruned.after.copies < pruned.before.copies);
            assert_eq!(
                pruned.before.texels,
                (pruned.before.passes + pruned.before.copies) as u64 * 1024
            );
        }
    }
}

/// The slice inputs are luminance images with an opaque alpha, so the programs'
/// alpha channels compute something else: at b_f = 1 and r = 0 a corner whose grey
/// weight is 0 at every texel still adds a constant alpha. Read with every channel,
/// that pass stays; read in red only, it goes, and a read of nothing needs no pass.
#[test]
fn reading_one_channel_prunes_what_only_the_others_need() {
    let rules = Rules::LAVAPIPE;
    let o = SgiOptions {
        format: FixedPoint::new(1).unwrap(),
        ..SgiOptions::default()
    };
    let p = sgi::program(256, 4, &o).unwrap().program;
    let inputs = sgi::slice_inputs(256, 4, 0).unwrap();
    let noise = p.find("tex_noise").unwrap();
    let plan = |reads: &[(mpnoise::pass::TexId, ColorMask)]| {
        prune(&p, &rules, &shape(&inputs), reads).unwrap()
    };
    let (all, red, nothing) = (
        plan(&[]),
        plan(&[(noise, ColorMask::R)]),
        plan(&[(noise, ColorMask(0))]),
    );
    assert_eq!(corners(&all.program), 5);
    assert_eq!(corners(&red.program), 4);
    assert!(red.after.passes < all.after.passes);
    assert_eq!((nothing.after.passes, nothing.after.copies), (0, 0));
    // The red channel is the same either way.
    let mut soft = SoftMachine::with_rules(rules);
    let red_of = |m: &mut SoftMachine, q: &Program| {
        m.run(q, &refs(&inputs)).unwrap();
        m.read(Target::Texture(noise)).unwrap().channel(0).unwrap()
    };
    let want = red_of(&mut soft, &p);
    assert_eq!(red_of(&mut soft, &red.program), want);
}
