//! The exclusive-or blend (section 6.3) and the SGI program's exclusive-or hash: the
//! blend on every byte pair on every machine, the hash against its model, and its
//! uniformity where the summed hash is biased.

use crate::common;

use mpnoise::float::Fused32;
use mpnoise::gpu::Fused32Gpu;
use mpnoise::lattice::{Hash, LatticeTables};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, Program, Transfer};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::reference::PaperModel;
use mpnoise::rules::Rules;
use mpnoise::FixedPoint;

/// Texel `(x, y)` of a 256 x 256 program: the framebuffer holds `y`, the drawn texture
/// `x` (offset per channel), so the draw meets every byte pair; then saved.
fn every_pair(mask: ColorMask) -> (Program, Vec<Image>) {
    let mut p = Program::new(256, 256);
    let under = p.input("under");
    let over = p.input("over");
    let out = p.texture("out");
    p.push(Op::Draw {
        src: under,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    p.push(Op::Draw {
        src: over,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Xor,
        mask,
    });
    p.push(Op::Save { dst: out });
    p.output(out);
    let img = |f: &dyn Fn(u32, u32) -> u32| {
        let rgba = (0..256 * 256u32)
            .flat_map(|i| [0u32, 85, 170, 37].map(|o| ((f(i % 256, i / 256) + o) % 256) as u8))
            .collect();
        Image::new(256, 256, rgba).unwrap()
    };
    (p, vec![img(&|_, y| y), img(&|x, _| x)])
}

#[test]
fn xor_is_exact_on_every_byte_pair_on_every_machine() {
    for mask in [ColorMask::ALL, ColorMask::new(true, false, true, false)] {
        let (p, inputs) = every_pair(mask);
        let ins: Vec<&Image> = inputs.iter().collect();
        let mut soft = SoftMachine::new();
        soft.run(&p, &ins).unwrap();
        let out = soft.read(Target::Framebuffer).unwrap();
        for (i, px) in out.rgba().chunks_exact(4).enumerate() {
            let (a, b) = (&inputs[0].rgba()[4 * i..], &inputs[1].rgba()[4 * i..]);
            for c in 0..4 {
                let want = if mask.writes(c) { a[c] ^ b[c] } else { a[c] };
                assert_eq!(px[c], want, "texel {i} channel {c}");
            }
        }
        let mut fused = FusedMachine::new();
        fused.run(&p, &ins).unwrap();
        assert_eq!(fused.read(Target::Texture(p.outputs()[0])).unwrap(), out);
        for ctx in common::gpus() {
            for rtt in [false, true] {
                let options = mpnoise::gpu::GpuOptions {
                    render_to_texture: rtt,
                    ..Default::default()
                };
                let mut gpu = mpnoise::gpu::GpuMachine::with_options(&ctx, options).unwrap();
                gpu.run(&p, &ins).unwrap();
                let what = format!("{} (render to texture {rtt})", common::name(&ctx));
                assert_eq!(gpu.read(Target::Framebuffer).unwrap(), out, "{what}");
                assert_eq!(
                    gpu.read(Target::Texture(p.outputs()[0])).unwrap(),
                    out,
                    "{what}"
                );
            }
            let mut fused = mpnoise::gpu::FusedGpu::new(&ctx).unwrap();
            fused.run(&p, &ins).unwrap();
            let got = fused.read(Target::Texture(p.outputs()[0])).unwrap();
            assert_eq!(got, out, "fused on {}", common::name(&ctx));
        }
    }
}

#[test]
fn xor_blends_only_plain_draws() {
    let mut p = Program::new(4, 4);
    let src = p.input("src");
    p.push(Op::Draw {
        src,
        transfer: Transfer::uniform(0.5, 0.0),
        map: None,
        blend: Blend::Xor,
        mask: ColorMask::ALL,
    });
    let err = p.validate().unwrap_err();
    assert!(
        matches!(
            err,
            mpnoise::Error::Program(mpnoise::ProgramError::XorDraw { op: 0 })
        ),
        "{err}"
    );
    let img = Image::zeroed(4, 4).unwrap();
    assert!(SoftMachine::new().run(&p, &[&img]).is_err());
}

/// Over the whole lattice range the exclusive-or of permutations meets every index of
/// `nran` equally often; the paper's sum does not (footnote 4's bias).
#[test]
fn the_xor_hash_is_uniform_where_the_sum_is_not() {
    let t = LatticeTables::default();
    let xor = t.xor_components();
    for table in &xor {
        let mut seen = [false; 256];
        table.iter().for_each(|&v| seen[usize::from(v)] = true);
        assert!(seen.iter().all(|&s| s), "a permutation");
    }
    let (mut xor_counts, mut sum_counts) = ([0u32; 256], [0u32; 256]);
    for i in 0..=255u8 {
        for j in (0..=255u8).step_by(17) {
            for k in (0..=255u8).step_by(51) {
                let x = xor[0][usize::from(i)] ^ xor[1][usize::from(j)] ^ xor[2][usize::from(k)];
                xor_counts[usize::from(x)] += 1;
                let s = usize::from(t.sran[usize::from(i)])
                    + usize::from(t.tran[usize::from(j)])
                    + usize::from(t.rran[usize::from(k)]);
                sum_counts[s] += 1;
            }
        }
    }
    let first = xor_counts[0];
    assert!(xor_counts.iter().all(|&c| c == first), "exactly uniform");
    let (lo, hi) = (
        sum_counts.iter().min().unwrap(),
        sum_counts.iter().max().unwrap(),
    );
    eprintln!("summed index counts: {lo}..{hi}, xor: {first} each");
    // The sum never reaches some indices and piles up in the middle.
    assert_eq!(*lo, 0);
    assert!(*hi > 2 * first, "{hi} vs {first}");
}

fn xor_options(bf: u32) -> SgiOptions {
    SgiOptions {
        format: FixedPoint::new(bf).unwrap(),
        hash: Hash::Xor,
        ..SgiOptions::default()
    }
}

#[test]
fn the_xor_sgi_program_against_its_model_on_every_machine() {
    let (w, h) = (256u32, 8u32);
    for bf in [1u32, 4, 7] {
        let o = xor_options(bf);
        let p = sgi::program(w, h, &o).unwrap();
        let sum = sgi::program(
            w,
            h,
            &SgiOptions {
                hash: Hash::Sum,
                ..o.clone()
            },
        )
        .unwrap();
        assert_eq!(
            (p.program.passes(), p.program.copies()),
            (sum.program.passes(), sum.program.copies())
        );
        let inputs = sgi::slice_inputs(w, h, 99).unwrap();
        let ins = [&inputs[0], &inputs[1], &inputs[2]];
        let model = PaperModel::new(o.format, o.tables.clone(), o.weights).with_hash(Hash::Xor);
        let expected: Vec<f64> = (0..(w * h) as usize)
            .map(|i| model.eval_codes([(i % 256) as u8, (i / 256) as u8, 99]))
            .collect();
        let mut soft = SoftMachine::with_rules(Rules::LAVAPIPE);
        soft.run(&p.program, &ins).unwrap();
        let noise = soft.read(Target::Texture(p.textures.noise)).unwrap();
        let e =
            mpnoise::accuracy::LsbError::measure(&noise.channel(0).unwrap(), &expected).unwrap();
        eprintln!("xor hash b_f={bf}: {:.3} LSB RMS, {:.3} max", e.rms, e.max);
        assert!(e.rms < 1.5 && e.max < 4.0, "b_f={bf}: {e:?}");
        let mut fused = FusedMachine::with_rules(Rules::LAVAPIPE);
        fused.run(&p.program, &ins).unwrap();
        assert_eq!(
            fused.read(Target::Texture(p.textures.noise)).unwrap(),
            noise
        );
        for ctx in common::gpus() {
            let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
            let mut twin = common::twin(&ctx);
            gpu.run(&p.program, &ins).unwrap();
            twin.run(&p.program, &ins).unwrap();
            let what = format!("{} b_f={bf}", common::name(&ctx));
            common::assert_same_textures(&p.program, &mut gpu, &mut twin, &what);
        }
        // Fused32 of the same hash: within 1e-5 of the model.
        let f = Fused32::of_sgi(&o);
        let v = f.run(&ins, 2).unwrap();
        let worst = v
            .iter()
            .zip(&expected)
            .map(|(&a, &b)| (f64::from(a) - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-5, "b_f={bf}: {worst}");
        for ctx in common::gpus() {
            let g = Fused32Gpu::new(&ctx).unwrap().run(&f, &ins).unwrap();
            let worst = g
                .iter()
                .zip(&expected)
                .map(|(&a, &b)| (f64::from(a) - b).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-5, "{} b_f={bf}: {worst}", common::name(&ctx));
        }
    }
}

/// The exclusive-or hash where the program's arithmetic has none is refused by name,
/// not built with the sum hash in its place.
#[test]
fn the_programs_without_an_exclusive_or_refuse_the_hash() {
    use mpnoise::{Error, Noise, ProgramError};
    for (noise, method) in [
        (Noise::general(), "general"),
        (Noise::combiner(), "combiner"),
    ] {
        match noise.hash(Hash::Xor).render(8, 8, 0.0) {
            Err(Error::Program(ProgramError::XorHashUnsupported { method: m })) => {
                assert_eq!(m, method)
            }
            other => panic!("{method}: {other:?}"),
        }
    }
    for noise in [Noise::sgi(), Noise::plane()] {
        assert!(noise.hash(Hash::Xor).render(8, 8, 0.0).is_ok());
    }
}
