//! The soft and GPU machines give the same bytes, op by op, on lavapipe.

use crate::common;
use mpnoise::ProgramError;

use mpnoise::gpu::GpuMachine;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};
use mpnoise::Error;

fn compare(
    gpu: &mut GpuMachine,
    soft: &mut SoftMachine,
    p: &Program,
    inputs: &[&Image],
    what: &str,
) {
    gpu.run(p, inputs).unwrap();
    soft.run(p, inputs).unwrap();
    for target in [Target::Framebuffer].into_iter().chain(
        p.textures()
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.input)
            .map(|(i, _)| Target::Texture(mpnoise::pass::TexId(i as u16))),
    ) {
        let (g, s) = (gpu.read(target).unwrap(), soft.read(target).unwrap());
        let bad: Vec<_> = g
            .rgba()
            .iter()
            .zip(s.rgba())
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| {
                (
                    i / 4 % p.width() as usize,
                    i / 4 / p.width() as usize,
                    i % 4,
                    *a,
                    *b,
                )
            })
            .collect();
        assert!(
            bad.is_empty(),
            "{what} {target:?}: {} bytes differ; first (x, y, channel, gpu, soft): {:?}",
            bad.len(),
            &bad[..bad.len().min(10)]
        );
    }
}

#[test]
fn every_blend_on_every_byte_pair() {
    for ctx in common::gpus() {
        every_blend(&ctx);
    }
}

fn every_blend(ctx: &mpnoise::gpu::Context) {
    let mut gpu = GpuMachine::new(ctx).unwrap();
    let mut soft = common::twin(ctx);
    let (s, d) = common::byte_pairs();
    for blend in Blend::ALL {
        let p = common::blend_program(blend, Transfer::IDENTITY);
        let what = format!("{} {blend:?}", common::name(ctx));
        compare(&mut gpu, &mut soft, &p, &[&s, &d], &what);
    }
}

/// All 256 bytes in every channel of a `w` x `h` image.
fn all_bytes(w: u32, h: u32) -> Image {
    Image::new(w, h, common::all_bytes(w, h)).unwrap()
}

fn transfers() -> Vec<Transfer> {
    let mut v: Vec<Transfer> = [
        (1.0, 0.0),
        (1.0 / 16.0, 0.0),
        (1.0 / 16.0, -0.5 / 255.0),
        (16.0, 0.0),
        (0.5, 0.0),
        (255.0 / 15.0, 0.0),
        (1.0, 1.0 / 255.0),
        (-1.0, 1.0),
    ]
    .into_iter()
    .map(|(a, b)| Transfer::uniform(a, b))
    .collect();
    v.push(Transfer {
        scale: [0.5, 0.25, 0.125, 3.0],
        bias: [0.0, -0.5 / 255.0, 0.5 / 255.0, -1.0],
    });
    v
}

fn shuffled_table(seed: u32) -> Vec<u8> {
    let mut r = mpnoise::lattice::Drand48::new(seed);
    (0..256).map(|_| (r.next_f64() * 256.0) as u8).collect()
}

#[test]
fn transfers_maps_copypixels_masks_and_clears_at_odd_sizes() {
    for ctx in common::gpus() {
        odd_sizes(&ctx);
    }
}

fn odd_sizes(ctx: &mpnoise::gpu::Context) {
    let mut gpu = GpuMachine::new(ctx).unwrap();
    let mut soft = common::twin(ctx).threads(2);
    let map = PixelMap::new(
        &shuffled_table(1),
        &shuffled_table(2),
        &shuffled_table(3),
        &shuffled_table(4),
    )
    .unwrap();
    for (w, h) in [(1, 1), (37, 5), (256, 256), (1000, 3)] {
        let img = all_bytes(w, h);
        for t in transfers() {
            for with_map in [false, true] {
                let mut p = Program::new(w, h);
                let src = p.input("src");
                let m = p.map(map.clone());
                let (a, b, c) = (p.texture("drawn"), p.texture("copied"), p.texture("masked"));
                let map = with_map.then_some(m);
                // A draw through the transfer (and map), saved.
                p.push(Op::Clear {
                    color: [9, 99, 199, 255],
                });
                p.push(Op::Draw {
                    src,
                    transfer: t,
                    map,
                    blend: Blend::Replace,
                    mask: ColorMask::ALL,
                });
                p.push(Op::Save { dst: a });
                // CopyPixels of the plain texture through the same, saved.
                p.push(Op::plain(src));
                p.push(Op::CopyPixels { transfer: t, map });
                p.push(Op::Save { dst: b });
                // Masked draws with blends over a cleared framebuffer.
                p.push(Op::Clear {
                    color: [200, 10, 128, 77],
                });
                p.push(Op::Draw {
                    src,
                    transfer: t,
                    map,
                    blend: Blend::Add,
                    mask: ColorMask::new(true, false, true, false),
                });
                p.push(Op::Draw {
                    src: a,
                    transfer: Transfer::IDENTITY,
                    map: None,
                    blend: Blend::Modulate,
                    mask: ColorMask::new(false, true, true, true),
                });
                p.push(Op::Save { dst: c });
                p.push(Op::Draw {
                    src: b,
                    transfer: t,
                    map: None,
                    blend: Blend::ModulateInverse,
                    mask: ColorMask::R,
                });
                compare(
                    &mut gpu,
                    &mut soft,
                    &p,
                    &[&img],
                    &format!("{} {w}x{h} {t:?} map {with_map}", common::name(ctx)),
                );
            }
        }
    }
    // Pipelines are cached by (kind, blend, mask), not made per program.
    assert!(gpu.pipeline_count() <= 12, "{}", gpu.pipeline_count());
}

#[test]
fn every_colour_mask() {
    for ctx in common::gpus() {
        colour_masks(&ctx);
    }
}

fn colour_masks(ctx: &mpnoise::gpu::Context) {
    let mut gpu = GpuMachine::new(ctx).unwrap();
    let mut soft = common::twin(ctx);
    let img = all_bytes(64, 4);
    for bits in 0..16u8 {
        let mut p = Program::new(64, 4);
        let src = p.input("src");
        p.push(Op::Clear {
            color: [1, 2, 3, 4],
        });
        p.push(Op::Draw {
            src,
            transfer: Transfer::uniform(0.75, 0.1),
            map: None,
            blend: Blend::Subtract,
            mask: ColorMask(bits),
        });
        compare(
            &mut gpu,
            &mut soft,
            &p,
            &[&img],
            &format!("{} mask {bits:04b}", common::name(ctx)),
        );
        let out = soft.read(Target::Framebuffer).unwrap();
        for c in 0..4 {
            if !ColorMask(bits).writes(c) {
                assert!(
                    out.channel(c).unwrap().iter().all(|&v| v == c as u8 + 1),
                    "mask {bits:04b} channel {c}"
                );
            }
        }
    }
}

#[test]
fn soft_machine_bad_input_is_a_typed_error() {
    let mut soft = SoftMachine::new();
    // Reading before a run.
    assert!(matches!(
        soft.read(Target::Framebuffer),
        Err(Error::Program(ProgramError::NotRun))
    ));
    // A side above the limit, and a program whose textures would not fit in memory.
    let big = mpnoise::limits::MAX_SIDE + 1;
    let mut p = Program::new(big, 1);
    p.push(Op::Clear { color: [0; 4] });
    assert!(matches!(
        soft.run(&p, &[]),
        Err(Error::Program(ProgramError::InvalidSize { .. }))
    ));
    let mut p = Program::new(16384, 16384);
    for i in 0..8 {
        p.texture(&format!("t{i}"));
    }
    p.push(Op::Clear { color: [0; 4] });
    assert!(matches!(
        soft.run(&p, &[]),
        Err(Error::Program(ProgramError::OutOfMemory { .. }))
    ));
    // A NaN transfer.
    let mut p = Program::new(4, 4);
    let src = p.input("src");
    p.push(Op::Draw {
        src,
        transfer: Transfer::uniform(f32::NAN, 0.0),
        map: None,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    match soft.run(&p, &[&Image::zeroed(4, 4).unwrap()]) {
        Err(e @ Error::Program(ProgramError::NonFiniteTransfer { op: 0, .. })) => {
            assert!(e.to_string().contains("op 0"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // An unknown lookup table and texture.
    let mut p = Program::new(4, 4);
    p.push(Op::CopyPixels {
        transfer: Transfer::IDENTITY,
        map: Some(mpnoise::pass::MapId(3)),
    });
    assert!(matches!(
        soft.run(&p, &[]),
        Err(Error::Program(ProgramError::UnknownId {
            what: "lookup table",
            ..
        }))
    ));
    let mut p = Program::new(4, 4);
    p.push(Op::Save {
        dst: mpnoise::pass::TexId(9),
    });
    assert!(matches!(
        soft.run(&p, &[]),
        Err(Error::Program(ProgramError::UnknownId {
            what: "texture",
            ..
        }))
    ));
    // After all that the machine still runs a good program.
    let mut p = Program::new(4, 4);
    p.push(Op::Clear {
        color: [5, 6, 7, 8],
    });
    soft.run(&p, &[]).unwrap();
    assert_eq!(
        soft.read(Target::Framebuffer).unwrap().channel(2).unwrap(),
        vec![7; 16]
    );
}

/// A 4x1 program that adds its input onto the framebuffer, without a clear first.
fn accumulate() -> (Program, Image) {
    let mut p = Program::new(4, 1);
    let src = p.input("src");
    let out = p.texture("out");
    p.push(Op::Draw {
        src,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Add,
        mask: ColorMask::ALL,
    });
    p.push(Op::Save { dst: out });
    let l = [10u8, 20, 30, 40];
    (p, Image::luminance(4, 1, &l).unwrap())
}

/// Some other program of the same size, leaving bytes in the framebuffer and in a
/// texture that `accumulate` declares but never saves.
fn other() -> Program {
    let mut p = Program::new(4, 1);
    let src = p.input("src");
    let never = p.texture("never saved");
    p.push(Op::Clear { color: [99; 4] });
    p.push(Op::Save { dst: never });
    p.push(Op::Draw {
        src,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Add,
        mask: ColorMask::ALL,
    });
    p
}

#[test]
fn every_run_starts_from_a_black_framebuffer() {
    let (p, input) = accumulate();
    let out = Target::Texture(p.find("out").unwrap());
    let want = [10u8, 20, 30, 40];
    let mut machines: Vec<(String, Box<dyn Machine>)> =
        vec![("soft".into(), Box::new(SoftMachine::new()))];
    for ctx in common::gpus() {
        machines.push((common::name(&ctx), Box::new(GpuMachine::new(&ctx).unwrap())));
    }
    for (name, m) in &mut machines {
        // Fresh, again after itself, and after another program.
        for before in [None, Some(p.clone()), Some(other())] {
            if let Some(b) = before {
                m.run(&b, &[&input]).unwrap();
            }
            m.run(&p, &[&input]).unwrap();
            assert_eq!(m.read(out).unwrap().channel(0).unwrap(), want, "{name}");
            assert_eq!(
                m.read(Target::Framebuffer).unwrap().channel(3).unwrap(),
                [255; 4]
            );
        }
        // A texture the program declares but never saves reads as black, even where
        // the last program saved into it.
        m.run(&other(), &[&input]).unwrap();
        let mut r = Program::new(4, 1);
        r.input("src");
        let never = r.texture("never saved");
        r.push(Op::Clear { color: [7; 4] });
        m.run(&r, &[&input]).unwrap();
        assert_eq!(
            m.read(Target::Texture(never)).unwrap().rgba(),
            [0; 16],
            "{name}"
        );
    }
}

#[test]
fn images_and_rules_refuse_bad_input() {
    assert!(matches!(
        Image::new(2, 2, vec![0; 15]),
        Err(Error::Program(ProgramError::DataLength {
            got: 15,
            expected: 16,
            ..
        }))
    ));
    let img = Image::new(2, 1, vec![1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    assert_eq!(img.channel(3).unwrap(), [4, 8]);
    assert!(matches!(
        img.channel(4),
        Err(Error::Program(ProgramError::Channel { channel: 4 }))
    ));
    assert!(matches!(
        mpnoise::rules::Rules::named("nvidia"),
        Err(Error::Program(ProgramError::UnknownRules { .. }))
    ));
    for (name, rules) in mpnoise::rules::Rules::known() {
        assert_eq!(mpnoise::rules::Rules::named(name).unwrap(), rules);
        assert_eq!(rules.known_name(), Some(name));
        assert_eq!(rules.to_string(), name);
    }
    // An empty program and a read of a texture the program does not have.
    let p = Program::new(0, 3);
    assert!(matches!(
        SoftMachine::new().run(&p, &[]),
        Err(Error::Program(ProgramError::EmptySize {
            width: 0,
            height: 3
        }))
    ));
    let mut soft = SoftMachine::new();
    let mut p = Program::new(2, 1);
    p.push(Op::Clear { color: [0; 4] });
    soft.run(&p, &[]).unwrap();
    assert!(matches!(
        soft.read(Target::Texture(mpnoise::pass::TexId(5))),
        Err(Error::Program(ProgramError::UnknownTarget {
            index: 5,
            textures: 0
        }))
    ));
    // Measuring an error over sequences of different lengths.
    assert!(matches!(
        mpnoise::accuracy::LsbError::measure(&[1, 2, 3], &[0.0, 0.5]),
        Err(Error::Program(ProgramError::LengthMismatch {
            a: 3,
            b: 2,
            ..
        }))
    ));
}

#[test]
fn store_rules_at_ties_and_just_above() {
    use mpnoise::rules::{Rules, Store};
    let even = Rules::EXACT;
    let up = Rules::HALF_UP;
    let fp16 = Rules {
        store: Store::Fp16TowardZero,
        ..Rules::EXACT
    };
    // 0.5 * 255 = 127.5 exactly: even rounds to 128, half-up to 128; 1.5 to 2 and 2.
    assert_eq!((even.store(0.5), up.store(0.5)), (128, 128));
    let v = 2.5f32 / 255.0;
    assert_eq!(v * 255.0, 2.5);
    assert_eq!((even.store(v), up.store(v)), (2, 3));
    // 0.05 LSB above a tie: f32 always rounds up; fp16 toward zero falls below the
    // tie for most (not at 127.5, which fp16 holds exactly, a tie again).
    let mut fell = 0;
    for k in 0..255u16 {
        let above = ((f64::from(k) + 0.55) / 255.0) as f32;
        assert_eq!(u16::from(even.store(above)), k + 1);
        let f = u16::from(fp16.store(above));
        assert!(f == k || f == k + 1, "{k}");
        fell += usize::from(f == k);
    }
    println!("{fell} of 255 fell below the tie");
    assert!(fell > 50, "{fell}");
    // Exact byte values store as themselves under every rule.
    for c in 0..=255u8 {
        for r in [even, up, fp16, Rules::LAVAPIPE] {
            assert_eq!(r.store(r.read(c)), c);
        }
    }
}
