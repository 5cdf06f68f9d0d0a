//! The soft and GPU machines give the same bytes, op by op, on lavapipe.

mod common;

use mpnoise::gpu::GpuMachine;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};

/// Every (source, destination) byte pair: texel (x, y) of a 256x256 image has source x
/// and destination y in R; the other channels are permuted so channels cannot mix.
fn pair_images() -> (Image, Image) {
    let (mut s, mut d) = (Vec::new(), Vec::new());
    for y in 0..256u32 {
        for x in 0..256u32 {
            s.extend([x, 255 - x, (x + 77) % 256, (x * 7) % 256].map(|v| v as u8));
            d.extend([y, (y + 128) % 256, 255 - y, (y * 3) % 256].map(|v| v as u8));
        }
    }
    (
        Image::new(256, 256, s).unwrap(),
        Image::new(256, 256, d).unwrap(),
    )
}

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
            .rgba
            .iter()
            .zip(&s.rgba)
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
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuMachine::new(&ctx).unwrap();
    let mut soft = SoftMachine::new();
    let (s, d) = pair_images();
    for blend in Blend::ALL {
        let mut p = Program::new(256, 256);
        let src = p.input("src");
        let dst = p.input("dst");
        let out = p.texture("out");
        p.push(Op::plain(dst));
        p.push(Op::Draw {
            src,
            transfer: Transfer::IDENTITY,
            map: None,
            blend,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: out });
        compare(&mut gpu, &mut soft, &p, &[&s, &d], &format!("{blend:?}"));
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
    let mut r = mpnoise::reference::rayshade::Drand48::new(seed);
    (0..256).map(|_| (r.next_f64() * 256.0) as u8).collect()
}

#[test]
fn transfers_maps_copypixels_masks_and_clears_at_odd_sizes() {
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuMachine::new(&ctx).unwrap();
    let mut soft = SoftMachine::with_threads(2);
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
                    &format!("{w}x{h} {t:?} map {with_map}"),
                );
            }
        }
    }
    // Pipelines are cached by (kind, blend, mask), not made per program.
    assert!(gpu.pipeline_count() <= 12, "{}", gpu.pipeline_count());
}

#[test]
fn every_colour_mask() {
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuMachine::new(&ctx).unwrap();
    let mut soft = SoftMachine::new();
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
            &format!("mask {bits:04b}"),
        );
        let out = soft.read(Target::Framebuffer).unwrap();
        for c in 0..4 {
            if !ColorMask(bits).writes(c) {
                assert!(
                    out.channel(c).iter().all(|&v| v == c as u8 + 1),
                    "mask {bits:04b} channel {c}"
                );
            }
        }
    }
}

#[test]
fn soft_machine_bad_input_is_a_typed_error() {
    use mpnoise::Error;
    let mut soft = SoftMachine::new();
    // Reading before a run.
    assert!(matches!(soft.read(Target::Framebuffer), Err(Error::NotRun)));
    // A side above the limit, and a program whose textures would not fit in memory.
    let big = mpnoise::machine::soft::MAX_SIDE + 1;
    let mut p = Program::new(big, 1);
    p.push(Op::Clear { color: [0; 4] });
    assert!(matches!(soft.run(&p, &[]), Err(Error::InvalidSize { .. })));
    let mut p = Program::new(16384, 16384);
    for i in 0..8 {
        p.texture(&format!("t{i}"));
    }
    p.push(Op::Clear { color: [0; 4] });
    assert!(matches!(soft.run(&p, &[]), Err(Error::OutOfMemory { .. })));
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
    match soft.run(&p, &[&Image::zeroed(4, 4)]) {
        Err(e @ Error::NonFinite { .. }) => assert!(e.to_string().contains("PixelTransfer")),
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
        Err(Error::UnknownId {
            what: "lookup table",
            ..
        })
    ));
    let mut p = Program::new(4, 4);
    p.push(Op::Save {
        dst: mpnoise::pass::TexId(9),
    });
    assert!(matches!(
        soft.run(&p, &[]),
        Err(Error::UnknownId {
            what: "texture",
            ..
        })
    ));
    // After all that the machine still runs a good program.
    let mut p = Program::new(4, 4);
    p.push(Op::Clear {
        color: [5, 6, 7, 8],
    });
    soft.run(&p, &[]).unwrap();
    assert_eq!(
        soft.read(Target::Framebuffer).unwrap().channel(2),
        vec![7; 16]
    );
}
