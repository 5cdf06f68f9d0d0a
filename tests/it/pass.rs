//! Programs as data: the Recorder's lowering, counts, validation, prefixes, listing and
//! the exact folding rewrite (checked by running both forms on the soft machine).

use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::planner::fold_transfers;
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Recorder, TexId, Transfer};
use mpnoise::Error;
use mpnoise::ProgramError;

#[test]
fn recorder_lowers_the_papers_calls() {
    let mut p = Program::new(8, 8);
    let src = p.input("tex_s");
    let out = p.texture("tex_out");
    let map = p.map(PixelMap::luminance(&[7; 256]).unwrap());
    let mut rec = Recorder::new(&mut p);
    // blendtex ignores the pixel transfer, as a textured quad does.
    rec.set_pixel_transfer(0.5, 0.0).blendtex(src);
    // draw_pixels goes through it (and the map), with the blend and mask.
    rec.set_pixel_map(map)
        .blend(Blend::Add)
        .color_mask(ColorMask::new(true, false, false, true))
        .draw_pixels(src);
    // savetex through a transfer: a CopyPixels, then a plain save.
    rec.blend(Blend::Replace)
        .color_mask(ColorMask::ALL)
        .savetex(out);
    // After a reset, a plain save.
    rec.reset_pixel_transfer().savetex(out);
    assert_eq!(rec.len(), 5);
    let half = Transfer::uniform(0.5, 0.0);
    assert_eq!(
        p.ops(),
        &[
            Op::Draw {
                src,
                transfer: Transfer::IDENTITY,
                map: None,
                blend: Blend::Replace,
                mask: ColorMask::ALL
            },
            Op::Draw {
                src,
                transfer: half,
                map: Some(map),
                blend: Blend::Add,
                mask: ColorMask(0b1001)
            },
            Op::CopyPixels {
                transfer: half,
                map: Some(map)
            },
            Op::Save { dst: out },
            Op::Save { dst: out },
        ]
    );
    assert_eq!((p.passes(), p.copies()), (3, 2));
    p.validate().unwrap();
    let listing = p.listing();
    assert_eq!(listing.lines().count(), 5);
    assert!(
        listing.contains("draw tex_s") && listing.contains("savetex tex_out"),
        "{listing}"
    );
    assert_eq!(p.prefix(2).ops(), &p.ops()[..2]);
    assert_eq!(p.prefix(99).ops(), p.ops());
    assert_eq!(p.find("tex_out"), Some(out));
    assert_eq!(p.inputs(), vec![src]);
}

#[test]
fn validation_names_the_problem() {
    let mut p = Program::new(4, 4);
    let t = p.texture("never");
    p.push(Op::Save { dst: TexId(0) });
    p.push(Op::Draw {
        src: t,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Add,
        mask: ColorMask::ALL,
    });
    // Saved before it is drawn: valid.
    p.validate().unwrap();
    let mut q = Program::new(4, 4);
    let u = q.texture("unsaved");
    q.push(Op::Draw {
        src: u,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::Add,
        mask: ColorMask::ALL,
    });
    q.push(Op::Save { dst: u });
    let e = q.validate().unwrap_err();
    assert!(
        matches!(
            e,
            Error::Program(ProgramError::UnsavedTexture { op: 0, .. })
        ),
        "{e}"
    );
    assert!(e.to_string().contains("unsaved"));
    let e = Program::new(0, 3).validate().unwrap_err();
    assert!(
        matches!(
            e,
            Error::Program(ProgramError::EmptySize {
                width: 0,
                height: 3
            })
        ),
        "{e}"
    );
    assert!(!e.to_string().contains(&u32::MAX.to_string()), "{e}");
}

#[test]
fn lowering_gives_every_op_one_per_texel_meaning() {
    use mpnoise::pass::{lower, Shade, Source, Step};
    let mut p = Program::new(4, 4);
    let src = p.input("src");
    let saved = p.texture("saved");
    let never = p.texture("never saved");
    let m = p.map(mpnoise::pass::PixelMap::luminance(&[7; 256]).unwrap());
    let half = Transfer::uniform(0.5, 0.0);
    p.push(Op::plain(src));
    p.push(Op::CopyPixels {
        transfer: half,
        map: Some(m),
    });
    p.push(Op::Draw {
        src,
        transfer: half,
        map: None,
        blend: Blend::Modulate,
        mask: ColorMask::R,
    });
    p.push(Op::Save { dst: saved });
    let l = lower(&p);
    // A clear to black first (the program does not begin with one), then one draw or
    // save per op.
    assert_eq!(l.steps.len(), 5);
    assert_eq!(l.steps[0], Step::Clear([0; 4]));
    let Step::Draw(d) = l.steps[1] else {
        panic!("{:?}", l.steps[1])
    };
    assert_eq!((d.src, d.shade), (Source::Texture(src), Shade::Copy));
    let Step::Draw(d) = l.steps[2] else {
        panic!("{:?}", l.steps[2])
    };
    assert_eq!(d.src, Source::Framebuffer);
    assert_eq!(
        d.shade,
        Shade::Lookup {
            transfer: half,
            map: m
        }
    );
    assert_eq!((d.blend, d.mask), (Blend::Replace, ColorMask::ALL));
    let Step::Draw(d) = l.steps[3] else {
        panic!("{:?}", l.steps[3])
    };
    assert_eq!(
        (d.shade, d.blend, d.mask),
        (Shade::Transfer(half), Blend::Modulate, ColorMask::R)
    );
    assert_eq!(l.steps[4], Step::Save(saved));
    assert_eq!(l.unsaved, [never]);
    // A program that begins with a clear gets no second one.
    let mut q = Program::new(1, 1);
    q.push(Op::Clear {
        color: [1, 2, 3, 4],
    });
    assert_eq!(lower(&q).steps, [Step::Clear([1, 2, 3, 4])]);
}

#[test]
fn folding_is_exact_on_every_transfer_and_map() {
    let mut soft = SoftMachine::new();
    let img = Image::new(
        256,
        1,
        (0..256u32)
            .flat_map(|i| [i as u8, 255 - i as u8, (i * 3) as u8, 9])
            .collect(),
    )
    .unwrap();
    let table: Vec<u8> = (0..=255u8).map(|v| v.wrapping_mul(37)).collect();
    for t in [
        Transfer::uniform(1.0 / 16.0, -0.5 / 255.0),
        Transfer::uniform(17.0, 0.0),
        Transfer::uniform(-1.0, 1.0),
    ] {
        for with_map in [false, true] {
            let mut p = Program::new(256, 1);
            let src = p.input("src");
            let out = p.texture("out");
            let m = p.map(PixelMap::luminance(&table).unwrap());
            let map = with_map.then_some(m);
            p.push(Op::plain(src));
            p.push(Op::CopyPixels { transfer: t, map });
            p.push(Op::Save { dst: out });
            // A pair that must not fold: the draw before the CopyPixels blends.
            p.push(Op::Draw {
                src,
                transfer: Transfer::IDENTITY,
                map: None,
                blend: Blend::Add,
                mask: ColorMask::ALL,
            });
            p.push(Op::CopyPixels { transfer: t, map });
            let (f, positions) = fold_transfers(&p);
            assert_eq!((p.passes(), f.passes()), (4, 3));
            assert_eq!(positions, vec![0, 0, 1, 2, 3, 4]);
            soft.run(&p, &[&img]).unwrap();
            let a = (
                soft.read(Target::Texture(out)).unwrap(),
                soft.read(Target::Framebuffer).unwrap(),
            );
            soft.run(&f, &[&img]).unwrap();
            let b = (
                soft.read(Target::Texture(out)).unwrap(),
                soft.read(Target::Framebuffer).unwrap(),
            );
            assert_eq!(a, b, "{t:?} map {with_map}");
        }
    }
}

/// Every op of every program lies in a section named for the paper's part that
/// describes it; a prefix keeps the sections that start inside it.
#[test]
fn every_op_of_every_program_lies_in_a_section_of_the_paper() {
    use mpnoise::lattice::{Hash, Interp, Sum};
    use mpnoise::programs::Accumulate;
    use mpnoise::slice::ProgramOptions;
    use mpnoise::Noise;
    let mut packed = ProgramOptions::default();
    packed.sgi.accumulate = Accumulate::Packed24;
    packed.combiner.accumulate = Accumulate::Packed24;
    let noises = [
        Noise::sgi(),
        Noise::sgi().interp(Interp::Cubic).hash(Hash::Xor),
        Noise::sgi().programs(packed.clone()),
        Noise::sgi().octaves(3).sum(Sum::Turbulence),
        Noise::general(),
        Noise::general().programs(packed.clone()),
        Noise::combiner(),
        Noise::combiner().stages(8).interp(Interp::Cubic),
        Noise::combiner().programs(packed),
    ];
    for (n, noise) in noises.into_iter().enumerate() {
        let plan = noise.plan(8, 8, 0.5, None).unwrap();
        let noise = format!("noise {n}");
        let p = &plan.slice.program;
        let sections = p.sections();
        assert_eq!(sections.first().map(|s| s.start), Some(0), "{noise:?}");
        assert!(
            sections.windows(2).all(|w| w[0].start < w[1].start),
            "{noise:?}"
        );
        assert!(sections.last().unwrap().start < p.ops().len());
        for s in sections {
            assert!(
                s.name.starts_with('§') || s.name.starts_with("Figure"),
                "{}",
                s.name
            );
        }
        for op in 0..p.ops().len() {
            let at = p.section_at(op).unwrap();
            let owner = sections.iter().rev().find(|s| s.start <= op).unwrap();
            assert_eq!(at, owner.name);
        }
        let half = p.ops().len() / 2;
        let cut = p.prefix(half);
        assert!(cut.sections().iter().all(|s| s.start < half));
        assert_eq!(
            cut.sections().len(),
            sections.iter().filter(|s| s.start < half).count()
        );
        assert_eq!(p.prefix(0).sections(), &[]);
    }
    let xor = Noise::sgi().hash(Hash::Xor).plan(8, 8, 0.0, None).unwrap();
    assert!(xor
        .slice
        .program
        .sections()
        .iter()
        .any(|s| s.name.starts_with("§6.3")));
}
