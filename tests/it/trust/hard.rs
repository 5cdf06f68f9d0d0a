//! Hard cases of the crate's own programs: every program at 1x1 and on uniform inputs
//! (all-0x00 and all-0xFF s, t, r, where the planner folds everything) at the edge
//! splits, fused runs that leave partial tiles, GPU rows that are not 256-byte
//! aligned, the successor at code 255 for every split, and coordinates that wrap, on
//! every machine.

use crate::common::{self, Case};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::fuse::Shape;
use mpnoise::pass::planner::prune;
use mpnoise::pass::{ColorMask, Image, TexId};
use mpnoise::rules::Rules;

/// The noise texture of a case (its last declared output, or the texture named as
/// the noise), read as RGBA.
fn noise_of(case: &Case) -> TexId {
    let p = &case.program;
    ["tex_sum", "tex_noise"]
        .iter()
        .find_map(|n| p.find(n))
        .unwrap_or(TexId(p.textures().len() as u16 - 1))
}

fn read(m: &mut dyn Machine, case: &Case, inputs: &[Image]) -> Image {
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(&case.program, &refs)
        .unwrap_or_else(|e| panic!("{}: {}: {e}", m.describe(), case.name));
    m.read(Target::Texture(noise_of(case)))
        .unwrap_or_else(|e| panic!("{}: {}: {e}", m.describe(), case.name))
}

/// Per adapter: its name, its twin's rules, and a multipass and a fused machine kept
/// for every case (as an application keeps them; new ones would compile every shader
/// again).
struct Gpu {
    name: String,
    twin: SoftMachine,
    multipass: mpnoise::gpu::GpuMachine,
    fused: mpnoise::gpu::FusedGpu,
}

/// The CPU machines of every case, kept too (the soft machine keeps its combiner
/// tables between programs), and the GPU ones.
struct Machines {
    soft: SoftMachine,
    fused: FusedMachine,
    gpus: Vec<Gpu>,
}

fn gpus() -> Machines {
    let gpus = common::gpus()
        .iter()
        .map(|ctx| Gpu {
            name: common::name(ctx),
            twin: common::twin(ctx),
            multipass: mpnoise::gpu::GpuMachine::new(ctx).unwrap(),
            fused: mpnoise::gpu::FusedGpu::new(ctx).unwrap(),
        })
        .collect();
    Machines {
        soft: SoftMachine::with_rules(Rules::LAVAPIPE),
        fused: FusedMachine::with_rules(Rules::LAVAPIPE),
        gpus,
    }
}

/// Every machine gives the soft machine's bytes on `inputs` (the case's, or others of
/// the same count and size), and so does the program pruned for them.
fn same_everywhere(mut case: Case, inputs: Option<Vec<Image>>, m: &mut Machines) {
    let inputs = inputs.unwrap_or_else(|| case.inputs.clone());
    let noise = noise_of(&case);
    case.program.output(noise);
    let want = read(&mut m.soft, &case, &inputs);
    let fused = read(&mut m.fused, &case, &inputs);
    assert_eq!(fused, want, "fused8 cpu: {}", case.name);
    let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
    let pruned = prune(
        &case.program,
        &Rules::LAVAPIPE,
        &Shape::of(&rgba),
        &[(noise, ColorMask::ALL)],
    )
    .unwrap();
    let pruned_case = Case {
        program: pruned.program,
        name: format!("{} pruned", case.name),
        inputs: Vec::new(),
    };
    let got = read(&mut m.soft, &pruned_case, &inputs);
    assert_eq!(got, want, "pruned: {}", case.name);
    for g in &mut m.gpus {
        let want = read(&mut g.twin, &case, &inputs);
        let gpu = read(&mut g.multipass, &case, &inputs);
        assert_eq!(gpu, want, "{} multipass: {}", g.name, case.name);
        let fused = read(&mut g.fused, &case, &inputs);
        assert_eq!(fused, want, "{} fused8: {}", g.name, case.name);
    }
}

#[test]
fn every_program_at_one_texel() {
    let mut gpus = gpus();
    // Code 255 at every split is `the_successor_at_code_255_at_every_split`'s.
    for case in common::cases_at(1, 1, 0, &common::EDGE_SPLITS) {
        same_everywhere(case, None, &mut gpus);
    }
}

#[test]
fn every_program_on_uniform_inputs() {
    let mut gpus = gpus();
    for fill in [0x00u8, 0xFF] {
        for case in common::cases_at(5, 3, 0, &common::EDGE_SPLITS) {
            let inputs: Vec<Image> = case
                .inputs
                .iter()
                .map(|i| Image::new(i.width(), i.height(), vec![fill; i.rgba().len()]).unwrap())
                .collect();
            same_everywhere(case, Some(inputs), &mut gpus);
        }
    }
}

/// 37 x 29 = 1073 texels: a partial 512-texel tile of the fused CPU machine and a
/// partial 1024-texel tile of the soft one; rows of 148 bytes, not a multiple of the
/// 256 a GPU copy aligns rows to.
#[test]
fn partial_tiles_and_unaligned_rows() {
    let mut gpus = gpus();
    for case in common::cases(37, 29, 9)
        .into_iter()
        .filter(|c| c.name.contains("b_f=4 ") || c.name.contains("b_f=7 "))
    {
        same_everywhere(case, None, &mut gpus);
    }
    // Fused32 on the GPU at the same unaligned size: its values are the CPU's.
    for ctx in &common::gpus() {
        let format = mpnoise::FixedPoint::new(4).unwrap();
        let f = mpnoise::float::Fused32::new(
            format,
            Default::default(),
            Default::default(),
            Default::default(),
        );
        let inputs = mpnoise::programs::sgi::slice_inputs(37, 29, 9).unwrap();
        let refs: Vec<&Image> = inputs.iter().collect();
        let cpu = f.run(&refs, 1).unwrap();
        let gpu = mpnoise::gpu::Fused32Gpu::new(ctx)
            .unwrap()
            .run(&f, &refs)
            .unwrap();
        assert_eq!(cpu.len(), gpu.len());
        let worst = cpu
            .iter()
            .zip(&gpu)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "{}: {worst}", common::name(ctx));
    }
}

/// The successor of code 255 and lattice-table index 255 at every split: s, t and r
/// all 255 (so every corner's integer part and its successor are at the top), on
/// every machine, at b_f 0 and 8 too.
#[test]
fn the_successor_at_code_255_at_every_split() {
    let mut gpus = gpus();
    for case in common::cases(2, 2, 255) {
        let inputs: Vec<Image> = case
            .inputs
            .iter()
            .map(|i| {
                // 255 in s, t and r (R, G, B), alpha as the case has it.
                let mut rgba = i.rgba().to_vec();
                for t in rgba.chunks_exact_mut(4) {
                    t[..3].copy_from_slice(&[255; 3]);
                }
                Image::new(i.width(), i.height(), rgba).unwrap()
            })
            .collect();
        same_everywhere(case, Some(inputs), &mut gpus);
    }
}

/// Coordinates that wrap: `s` and `s + 2^b_i` encode to one code, so their slices are
/// the same noise on every adapter.
#[test]
fn coordinates_wrap_on_the_gpu() {
    let gpus = common::gpus();
    for ctx in &gpus {
        for bf in [1u32, 4, 7] {
            let format = mpnoise::FixedPoint::new(bf).unwrap();
            let noise = mpnoise::Noise::sgi().split(format).prune(false);
            let period = f64::from(256u32 >> bf);
            let a = noise.render_gpu(ctx, 20, 12, 0.75).unwrap();
            let b = noise.render_gpu(ctx, 20, 12, 0.75 + 3.0 * period).unwrap();
            let c = noise.render_gpu(ctx, 20, 12, 0.75 - period).unwrap();
            assert_eq!(a.slice.grey, b.slice.grey, "{} b_f {bf}", common::name(ctx));
            assert_eq!(a.slice.grey, c.slice.grey, "{} b_f {bf}", common::name(ctx));
            let soft = noise.render(20, 12, 0.75 + 3.0 * period).unwrap();
            let twin = noise
                .render_on(
                    &mut common::twin(ctx),
                    Some(common::twin(ctx).rules()),
                    20,
                    12,
                    0.75 + 3.0 * period,
                )
                .unwrap();
            assert_eq!(
                a.slice.grey,
                twin.slice.grey,
                "{} b_f {bf}",
                common::name(ctx)
            );
            assert_eq!(soft.slice.width, 20);
        }
    }
}

/// The SGI program as written on the GPU at every split `b_f` 0..=8, against the twin.
#[test]
fn the_sgi_program_as_written_at_every_split_on_the_gpu() {
    let mut gpus = gpus();
    for case in common::cases(16, 8, 77)
        .into_iter()
        .filter(|c| c.name.starts_with("sgi as written") && c.name.contains("Linear"))
    {
        same_everywhere(case, None, &mut gpus);
    }
}
