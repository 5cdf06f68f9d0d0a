//! The 2D program over (s, t), the fourth `NoiseProgram`: its bytes at lattice points
//! worked out from the tables, its own model, GPU == soft in every texture on every
//! adapter, and the same noise through `Noise`, every machine and the slices tool.

use crate::common;
use mpnoise::lattice::{Hash, Interp, LatticeTables};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::programs::plane::PlaneOptions;
use mpnoise::programs::{Inputs, NoiseProgram};
use mpnoise::rules::Rules;
use mpnoise::slice::Method;
use mpnoise::{Error, FixedPoint, Noise, ProgramError};

fn options(bf: u32, interp: Interp, hash: Hash) -> PlaneOptions {
    PlaneOptions {
        format: FixedPoint::new(bf).unwrap(),
        interp,
        hash,
        ..PlaneOptions::default()
    }
}

/// The inputs of a `w` x `h` slice: s = x, t = y codes (wrapping).
fn slice_inputs(p: &PlaneOptions, w: u32, h: u32) -> Vec<mpnoise::pass::Image> {
    let codes = |i: usize| [(i % w as usize) as u8, (i / w as usize) as u8, 0];
    p.inputs().images(w, h, &codes).unwrap()
}

fn noise_of(machine: &mut dyn Machine, p: &PlaneOptions, w: u32, h: u32) -> Vec<u8> {
    let built = p.build(w, h).unwrap();
    let inputs = slice_inputs(p, w, h);
    let refs: Vec<_> = inputs.iter().collect();
    machine.run(&built.program, &refs).unwrap();
    machine
        .read(Target::Texture(built.noise))
        .unwrap()
        .channel(0)
        .unwrap()
}

#[test]
fn four_corners_and_two_inputs() {
    let p = PlaneOptions::default();
    assert_eq!(p.inputs(), Inputs::Axes(2));
    let built = p.build(16, 16).unwrap();
    let corners = built
        .program
        .sections()
        .iter()
        .filter(|s| s.name.contains("weighted by the fractional parts"))
        .count();
    assert_eq!(corners, 4);
    assert_eq!(built.program.inputs().len(), 2);
    let sgi = Noise::sgi().plan(16, 16, 0.0, None).unwrap();
    eprintln!(
        "plane: {} passes, {} copies; SGI {} and {}",
        built.program.passes(),
        built.program.copies(),
        sgi.before.passes,
        sgi.before.copies
    );
    // Per axis 6 passes and 2 saves (section 4.2), per corner 10 and 3 (two lookups,
    // the combine, nran, two weights, the sum), the clear and its save.
    assert_eq!(
        (built.program.passes(), built.program.copies()),
        (1 + 2 * 6 + 4 * 10, 1 + 2 * 2 + 4 * 3)
    );
    assert_eq!(
        (sgi.before.passes, sgi.before.copies),
        (1 + 3 * 6 + 8 * 14, 1 + 3 * 2 + 8 * 4)
    );
}

/// At a lattice point the fraction is 0: the low corner's weight is 1, the others'
/// 0, and the noise is `nran[sran[i] + tran[j]]` (saturating), or `nran[s ^ t]` of the
/// exclusive-or components, worked out here from the tables.
#[test]
fn lattice_points_are_the_tables_hash() {
    let t = LatticeTables::default();
    let xor = t.xor_components();
    for bf in [1u32, 3, 4, 6] {
        for hash in [Hash::Sum, Hash::Xor] {
            let p = options(bf, Interp::Linear, hash);
            let (w, h) = (256, 256);
            let noise = noise_of(&mut SoftMachine::new(), &p, w, h);
            let mut checked = 0;
            for y in (0..h).step_by(1 << bf) {
                for x in (0..w).step_by(1 << bf) {
                    let (i, j) = ((x >> bf) as usize, (y >> bf) as usize);
                    let index = match hash {
                        Hash::Sum => {
                            (u16::from(t.sran[i]) + u16::from(t.tran[j])).min(255) as usize
                        }
                        Hash::Xor => usize::from(xor[0][i] ^ xor[1][j]),
                    };
                    assert_eq!(
                        noise[(y * w + x) as usize],
                        t.nran[index],
                        "b_f {bf} {hash:?} lattice point ({i}, {j})"
                    );
                    checked += 1;
                }
            }
            assert!(checked >= 16);
        }
    }
}

#[test]
fn the_noise_follows_its_model_at_every_split() {
    for bf in 0..=8u32 {
        for (interp, hash) in [
            (Interp::Linear, Hash::Sum),
            (Interp::Cubic, Hash::Sum),
            (Interp::Linear, Hash::Xor),
        ] {
            if bf == 0 && interp == Interp::Cubic {
                continue;
            }
            let p = options(bf, interp, hash);
            let (w, h) = (128u32, 64u32);
            let noise = noise_of(&mut SoftMachine::new(), &p, w, h);
            let model = p.model();
            let expected: Vec<f64> = (0..(w * h) as usize)
                .map(|i| model([(i % w as usize) as u8, (i / w as usize) as u8, 0]))
                .collect();
            let e = mpnoise::accuracy::LsbError::measure(&noise, &expected).unwrap();
            let mean = expected.iter().sum::<f64>() / expected.len() as f64;
            let constant = (expected
                .iter()
                .map(|v| (255.0 * (v - mean)).powi(2))
                .sum::<f64>()
                / expected.len() as f64)
                .sqrt();
            eprintln!(
                "b_f {bf} {interp:?} {hash:?}: {:.3} LSB RMS, {:.2} max (best constant {constant:.2})",
                e.rms, e.max
            );
            assert!(e.rms < 1.5 && e.max < 6.0, "b_f {bf}: {e:?}");
            if bf > 0 {
                assert!(
                    e.rms < constant / 2.0,
                    "b_f {bf}: {} against {constant}",
                    e.rms
                );
            }
        }
    }
}

#[test]
fn gpu_gives_the_soft_twins_bytes_in_every_texture() {
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        for (bf, interp, hash) in [
            (4, Interp::Linear, Hash::Sum),
            (3, Interp::Cubic, Hash::Sum),
            (5, Interp::Linear, Hash::Xor),
            (0, Interp::Linear, Hash::Sum),
        ] {
            let p = options(bf, interp, hash);
            let built = p.build(96, 40).unwrap();
            let inputs = slice_inputs(&p, 96, 40);
            let refs: Vec<_> = inputs.iter().collect();
            gpu.run(&built.program, &refs).unwrap();
            twin.run(&built.program, &refs).unwrap();
            common::assert_same_textures(
                &built.program,
                &mut gpu,
                &mut twin,
                &format!("{}, plane b_f {bf} {interp:?} {hash:?}", common::name(&ctx)),
            );
        }
    }
}

#[test]
fn every_machine_and_noise_give_the_same_bytes() {
    let rules = Rules::default();
    let soft = Noise::plane().render(200, 72, 0.5).unwrap();
    let fused = Noise::plane().fused(true).render(200, 72, 0.5).unwrap();
    assert_eq!(soft.slice.grey, fused.slice.grey);
    // The plan is pruned; the bytes are the unpruned program's.
    let p = options(4, Interp::Linear, Hash::Sum);
    assert_eq!(
        soft.slice.grey,
        noise_of(&mut SoftMachine::with_rules(rules), &p, 200, 72)
    );
    assert!(soft.after.passes <= soft.before.passes);
    assert!(soft.error.rms < 1.5);
    // 2D: r does not move it.
    let other_r = Noise::plane().render(200, 72, 5.75).unwrap();
    assert_eq!(soft.slice.grey, other_r.slice.grey);
    let mut fm = FusedMachine::with_rules(rules);
    assert_eq!(noise_of(&mut fm, &p, 200, 72), soft.slice.grey);
    for ctx in common::gpus() {
        let rules = ctx.probe().unwrap().rules.unwrap();
        let cpu = Noise::plane()
            .render_on(
                &mut SoftMachine::with_rules(rules),
                Some(&rules),
                96,
                96,
                1.0,
            )
            .unwrap();
        for fused in [false, true] {
            let g = Noise::plane()
                .fused(fused)
                .render_gpu(&ctx, 96, 96, 1.0)
                .unwrap();
            assert_eq!(
                g.slice.grey,
                cpu.slice.grey,
                "{} fused {fused}",
                common::name(&ctx)
            );
        }
    }
}

#[test]
fn what_the_plane_cannot_take_is_refused_by_name() {
    let mut packed = mpnoise::slice::ProgramOptions::default();
    packed.sgi.accumulate = mpnoise::programs::Accumulate::Packed24;
    match Noise::plane().programs(packed).render(8, 8, 0.0) {
        Err(Error::Program(ProgramError::ThreeAxesOnly { .. })) => {}
        other => panic!("{other:?}"),
    }
    assert!(Method::Plane
        .program(FixedPoint::default(), &Default::default())
        .unwrap()
        .float32()
        .is_none());
}

#[test]
fn the_slices_tool_runs_the_plane_method() {
    let dir = common::fresh_dir("plane");
    let args = [
        "--method",
        "plane",
        "--backend",
        "soft",
        "--size",
        "64",
        "--r",
        "0.5",
    ];
    let (w, h, grey, line) = common::slices_png(&dir, &args);
    assert_eq!(line["method"], "plane");
    assert_eq!((w, h), (64, 64));
    let soft = Noise::plane().render(64, 64, 0.5).unwrap();
    assert_eq!(grey, soft.slice.grey);
    let _ = std::fs::remove_dir_all(dir);
}
