//! The first wgpu pass end to end on a real adapter (lavapipe in CI): PixelTransfer,
//! an explicit texture copy and the readback, against the 8-bit framebuffer rule.

use crate::common;
use mpnoise::{GpuError, ProgramError};

use mpnoise::gpu::{Context, GpuMachine, GpuOptions, PassGrouping};
use mpnoise::machine::{Machine, Target};
use mpnoise::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, Transfer};
use mpnoise::Error;

/// The rule written out independently of `mpnoise::rules`: the texel read `c / 255` in
/// f32 (lavapipe multiplies by the rounded reciprocal, `c * f32(1/255)`, which is one
/// ulp off the correctly rounded quotient for 126 bytes and moves exact ties), a
/// multiply and an add in f32, clamp, `* 255`, round half to even.
fn expected(c: u8, a: f32, b: f32) -> u8 {
    let v = (c as f32 * (1.0f32 / 255.0)) * a + b;
    let v = v.clamp(0.0, 1.0) * 255.0;
    v.round_ties_even() as u8
}

/// (scale, bias) pairs: identity, the paper's shifts with and without the -0.5/255
/// bias, halving (ties at every odd byte), fracshift, saturation and negative values.
fn params() -> Vec<Transfer> {
    let mut p: Vec<Transfer> = [
        (1.0, 0.0),
        (1.0 / 16.0, 0.0),
        (1.0 / 16.0, -0.5 / 255.0),
        (16.0, 0.0),
        (0.5, 0.0),
        (255.0 / 15.0, 0.0),
        (1.0, 1.0 / 255.0),
        (-1.0, 1.0),
        (2.0, -0.25),
        (0.25, 0.5 / 255.0),
    ]
    .into_iter()
    .map(|(a, b)| Transfer::uniform(a, b))
    .collect();
    p.push(Transfer {
        scale: [1.0 / 2.0, 1.0 / 4.0, 1.0 / 8.0, 3.0],
        bias: [0.0, -0.5 / 255.0, 0.5 / 255.0, -1.0],
    });
    p
}

/// `setPixelTransfer(a, b); draw(src); savetex(saved)`: one render pass and one
/// explicit texture copy.
fn transfer_program(w: u32, h: u32, t: Transfer) -> Program {
    let mut p = Program::new(w, h);
    let src = p.input("src");
    let saved = p.texture("saved");
    p.push(Op::Draw {
        src,
        transfer: t,
        map: None,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    p.push(Op::Save { dst: saved });
    p
}

#[test]
fn transfer_copy_and_readback_match_the_8bit_rule() {
    for ctx in common::gpus() {
        transfer_copy_and_readback(&ctx);
    }
}

fn transfer_copy_and_readback(ctx: &Context) {
    println!("adapter: {}", common::name(ctx));
    // The rule below is llvmpipe's reads and stores, which both software adapters
    // follow; an adapter with other rules is compared with its probed rules.
    let probed = ctx.probe().unwrap().rules.unwrap();
    let independent = probed.read == mpnoise::rules::Read::Reciprocal
        && probed.store == mpnoise::rules::Store::HalfEven
        && !probed.fused;
    // The parameters must put some inputs exactly on a rounding tie.
    let ties = params()
        .iter()
        .flat_map(|p| {
            (0..=255u8).map(move |c| (c as f32 * (1.0f32 / 255.0)) * p.scale[0] + p.bias[0])
        })
        .filter(|v| (0.0..=1.0).contains(v) && (v * 255.0).fract() == 0.5)
        .count();
    assert!(ties > 10, "only {ties} ties");
    let mut gpu = GpuMachine::new(ctx).unwrap();
    for (w, h) in [(1, 1), (37, 5), (256, 256), (1000, 3)] {
        let data = common::all_bytes(w, h);
        let image = Image::new(w, h, data.clone()).unwrap();
        for t in params() {
            let p = transfer_program(w, h, t);
            assert_eq!((p.passes(), p.copies()), (1, 1));
            gpu.run(&p, &[&image]).unwrap();
            // The input itself reads back unchanged (row alignment of the readback).
            assert_eq!(
                gpu.read(Target::Texture(p.inputs()[0])).unwrap().rgba(),
                data
            );
            let out = gpu.read(Target::Texture(p.find("saved").unwrap())).unwrap();
            assert_eq!((out.width(), out.height()), (w, h));
            let mut bad = Vec::new();
            for (i, (&c, &o)) in data.iter().zip(out.rgba()).enumerate() {
                let ch = i % 4;
                let e = if independent {
                    expected(c, t.scale[ch], t.bias[ch])
                } else {
                    probed.transfer(c, t.scale[ch], t.bias[ch])
                };
                if e != o {
                    bad.push((c, ch, o, e));
                }
            }
            assert!(
                bad.is_empty(),
                "{w}x{h} {t:?}: {} bytes differ, first (input, channel, gpu, expected): {:?}",
                bad.len(),
                &bad[..bad.len().min(8)]
            );
        }
    }
}

#[test]
fn soft_rule_is_the_same_rule() {
    for p in params() {
        for c in 0..=255u8 {
            for ch in 0..4 {
                assert_eq!(
                    mpnoise::rules::Rules::LAVAPIPE.transfer(c, p.scale[ch], p.bias[ch]),
                    expected(c, p.scale[ch], p.bias[ch])
                );
            }
        }
    }
}

#[test]
fn bad_input_is_a_typed_error_before_any_gpu_work() {
    for ctx in common::gpus() {
        let max = ctx.max_side();
        assert!(matches!(
            ctx.create_texture("t", 0, 4),
            Err(Error::Program(ProgramError::InvalidSize { .. }))
        ));
        assert!(matches!(
            ctx.create_texture("t", max + 1, 1),
            Err(Error::Program(ProgramError::InvalidSize { .. }))
        ));
        let a = ctx.create_texture("a", 4, 4).unwrap();
        assert!(matches!(
            ctx.upload(&a, &[0; 10]),
            Err(Error::Program(ProgramError::DataLength { .. }))
        ));

        let mut gpu = GpuMachine::new(&ctx).unwrap();
        let small = Image::zeroed(4, 4).unwrap();
        // Mismatched sizes.
        let p = transfer_program(5, 4, Transfer::IDENTITY);
        assert!(matches!(
            gpu.run(&p, &[&small]),
            Err(Error::Program(ProgramError::SizeMismatch { .. }))
        ));
        // The wrong number of inputs.
        let p = transfer_program(4, 4, Transfer::IDENTITY);
        assert!(matches!(
            gpu.run(&p, &[]),
            Err(Error::Program(ProgramError::InputCount { .. }))
        ));
        // A texture read before it is saved.
        let mut p = Program::new(4, 4);
        let never = p.texture("never_saved");
        p.push(Op::Draw {
            src: never,
            transfer: Transfer::IDENTITY,
            map: None,
            blend: Blend::Add,
            mask: ColorMask::ALL,
        });
        match gpu.run(&p, &[]) {
            Err(e @ Error::Program(ProgramError::UnsavedTexture { .. })) => {
                assert!(e.to_string().contains("never_saved"))
            }
            other => panic!("{other:?}"),
        }
        // A size above the device's limit.
        let p = transfer_program(max + 1, 1, Transfer::IDENTITY);
        let huge = Image::zeroed(max + 1, 1).unwrap();
        assert!(matches!(
            gpu.run(&p, &[&huge]),
            Err(Error::Program(ProgramError::InvalidSize { .. }))
        ));
        // A lookup table of the wrong length.
        assert!(matches!(
            PixelMap::luminance(&[0; 255]),
            Err(Error::Program(ProgramError::MapLength { got: 255 }))
        ));
        assert!(matches!(
            PixelMap::new(&[0; 256], &[0; 256], &[0; 257], &[0; 256]),
            Err(Error::Program(ProgramError::MapLength { got: 257 }))
        ));
        // Reading before any run.
        assert!(matches!(
            GpuMachine::new(&ctx).unwrap().read(Target::Framebuffer),
            Err(Error::Program(ProgramError::NotRun))
        ));
        // A read of a texture the program does not declare, and a NaN transfer.
        gpu.run(&transfer_program(4, 4, Transfer::IDENTITY), &[&small])
            .unwrap();
        assert!(matches!(
            gpu.read(Target::Texture(mpnoise::pass::TexId(7))),
            Err(Error::Program(ProgramError::UnknownTarget {
                index: 7,
                textures: 2
            }))
        ));
        let p = transfer_program(4, 4, Transfer::uniform(1.0, f32::INFINITY));
        assert!(matches!(
            gpu.run(&p, &[&small]),
            Err(Error::Program(ProgramError::NonFiniteTransfer {
                op: 0,
                what: "bias",
                ..
            }))
        ));
        // An adapter that does not exist is named as such, with the ones that do.
        match Context::named("no-such-adapter") {
            Err(e @ Error::Gpu(GpuError::UnknownAdapter { .. })) => {
                assert!(e.to_string().contains(ctx.adapter_name()), "{e}")
            }
            other => panic!("{other:?}"),
        }
        // None of it broke the machine.
        gpu.run(&transfer_program(4, 4, Transfer::IDENTITY), &[&small])
            .unwrap();
    }
}

/// Creates a texture with zero mip levels: a validation error.
fn invalid_texture(device: &wgpu::Device, label: &str) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: 8,
            height: 8,
            depth_or_array_layers: 1,
        },
        mip_level_count: 0,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

/// `e`'s source is wgpu's own validation error, not a string of it.
fn wgpu_is_the_source(e: &Error) {
    let source = std::error::Error::source(e).expect("wgpu's error as the source");
    let wgpu = source.downcast_ref::<wgpu::Error>();
    assert!(
        matches!(wgpu, Some(wgpu::Error::Validation { .. })),
        "{source:?}"
    );
    assert!(e.to_string().contains(&source.to_string()), "{e}");
}

#[test]
fn validation_errors_are_returned_not_printed() {
    for ctx in common::gpus() {
        let e = ctx.scoped("a deliberately invalid texture", || {
            invalid_texture(ctx.device(), "mpnoise test invalid texture")
        });
        match e {
            Err(
                ref e @ Error::Gpu(GpuError::Wgpu {
                    kind: "validation",
                    during,
                    ..
                }),
            ) => {
                assert_eq!(during, "a deliberately invalid texture");
                wgpu_is_the_source(e);
            }
            other => panic!("expected a captured validation error, got {other:?}"),
        }
        // The device still works afterwards.
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        gpu.run(
            &transfer_program(8, 8, Transfer::IDENTITY),
            &[&Image::zeroed(8, 8).unwrap()],
        )
        .unwrap();
    }
}

#[test]
fn borrowed_device_works_too() {
    for own in common::gpus() {
        // An application's device and queue, shared with the crate.
        let ctx = Context::from_device(own.device(), own.queue(), own.adapter_name());
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        let data = common::all_bytes(3, 2);
        let p = transfer_program(3, 2, Transfer::uniform(0.5, 0.0));
        gpu.run(&p, &[&Image::new(3, 2, data.clone()).unwrap()])
            .unwrap();
        let out = gpu.read(Target::Texture(p.find("saved").unwrap())).unwrap();
        let want: Vec<u8> = data.iter().map(|&c| expected(c, 0.5, 0.0)).collect();
        assert_eq!(out.rgba(), want);
        // The application's own device is still usable.
        let _ = own.device().create_buffer(&wgpu::BufferDescriptor {
            label: Some("mpnoise test app buffer"),
            size: 16,
            usage: wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
    }
}

#[test]
fn the_result_stays_on_the_gpu_for_the_application() {
    for ctx in common::gpus() {
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        let p = transfer_program(9, 7, Transfer::uniform(0.5, 0.0));
        let saved = Target::Texture(p.find("saved").unwrap());
        assert!(gpu.texture(saved).is_none(), "nothing before a run");
        gpu.run(&p, &[&Image::new(9, 7, common::all_bytes(9, 7)).unwrap()])
            .unwrap();
        let texture = gpu.texture(saved).unwrap();
        assert_eq!((texture.width(), texture.height()), (9, 7));
        assert_eq!(texture.format(), wgpu::TextureFormat::Rgba8Unorm);
        assert!(texture
            .usage()
            .contains(wgpu::TextureUsages::TEXTURE_BINDING));
        // The same bytes a readback gives.
        assert_eq!(
            ctx.read_texture(texture).unwrap(),
            gpu.read(saved).unwrap().rgba()
        );
        assert!(gpu
            .texture(Target::Texture(mpnoise::pass::TexId(99)))
            .is_none());
    }
}

#[test]
fn errors_outside_any_scope_are_returned_later_not_printed() {
    // Fresh contexts: the escaped error must not reach the other tests' shared ones.
    for shared in common::gpus() {
        let ctx = mpnoise::gpu::Context::named(&common::name(&shared)).unwrap();
        // Error scopes are per thread: an invalid call outside the crate's scopes
        // escapes them, and reaches the next scoped call of the thread that made it,
        // not another thread's.
        let other = ctx.clone();
        std::thread::spawn(move || {
            let device = other.device().clone();
            let _ = invalid_texture(&device, "mpnoise test invalid texture on another thread");
            match other.scoped("the next call", || ()) {
                Err(
                    e @ Error::Gpu(GpuError::Wgpu {
                        kind: "uncaptured", ..
                    }),
                ) => wgpu_is_the_source(&e),
                other => panic!("expected the escaped error, got {other:?}"),
            }
            // Reported once.
            other.scoped("the call after", || ()).unwrap();
        })
        .join()
        .unwrap();
        ctx.scoped("this thread's call", || ()).unwrap();
    }
}

#[test]
fn the_probe_names_each_software_adapter() {
    for ctx in common::gpus() {
        let probe = ctx.probe().unwrap();
        println!("{}", probe.summary());
        for part in &probe.parts {
            println!(
                "  {} ({} values): {:?}",
                part.name, part.cases, part.matched
            );
            assert!(part.cases > 0);
        }
        let rules = probe
            .rules
            .unwrap_or_else(|| panic!("{}: {:?}", common::name(&ctx), probe.differences));
        // The fusion cases tell the two candidates apart: exactly one matched.
        let fused = probe.parts.iter().find(|p| p.name == "fused").unwrap();
        assert_eq!(fused.matched.len(), 1, "{fused:?}");
        let name = ctx.adapter_name();
        if name.contains("llvmpipe") {
            assert_eq!(probe.known(), Some("lavapipe"), "{}", rules.describe());
        } else if name.contains("softpipe") {
            assert_eq!(probe.known(), Some("softpipe"), "{}", rules.describe());
        }
        // The soft twin has the probed rules, and the probe is made once per context.
        assert_eq!(*ctx.twin().unwrap().rules(), rules);
        assert_eq!(ctx.probe().unwrap(), probe);
    }
}

#[test]
fn a_render_pass_per_draw_where_the_framebuffer_is_wider_within_one() {
    // Byte 86 modulated twice onto 215: two 8-bit steps give 73 then 25; softpipe's
    // f32 tile cache keeps 72.5 between draws in one render pass and gives 24.
    for ctx in common::gpus() {
        let rules = ctx.probe().unwrap().rules.unwrap();
        let p = mpnoise::gpu::modulate_chain(4, 1, 215);
        let img = Image::new(4, 1, vec![86; 16]).unwrap();
        let mut by_grouping = Vec::new();
        for grouping in [
            PassGrouping::Merged,
            PassGrouping::Auto,
            PassGrouping::OnePerOp,
        ] {
            let mut gpu = GpuMachine::with_options(
                &ctx,
                GpuOptions {
                    grouping,
                    ..GpuOptions::default()
                },
            )
            .unwrap();
            gpu.run(&p, &[&img]).unwrap();
            by_grouping.push(gpu.read(Target::Framebuffer).unwrap().rgba()[0]);
        }
        let merged = if rules.merge_draws { 25 } else { 24 };
        assert_eq!(by_grouping, [merged, 25, 25], "{}", common::name(&ctx));
        if ctx.adapter_name().contains("softpipe") {
            assert_eq!(by_grouping[0], 24);
        }
    }
}
