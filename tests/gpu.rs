//! The first wgpu pass end to end on a real adapter (lavapipe in CI): PixelTransfer,
//! an explicit texture copy and the readback, against the 8-bit framebuffer rule.

mod common;

use mpnoise::gpu::{Context, TransferParams, TransferPass};
use mpnoise::Error;

/// The rule written out independently of `mpnoise::fb`: the texel read `c / 255` in
/// f32 (lavapipe multiplies by the rounded reciprocal, `c * f32(1/255)`, which is one
/// ulp off the correctly rounded quotient for 126 bytes and moves exact ties), a
/// multiply and an add in f32, clamp, `* 255`, round half to even.
fn expected(c: u8, a: f32, b: f32) -> u8 {
    let v = (c as f32 * (1.0f32 / 255.0)) * a + b;
    let v = v.clamp(0.0, 1.0) * 255.0;
    v.round_ties_even() as u8
}

/// Input texels covering all 256 bytes in each channel, with the channels offset
/// from each other so a channel mix-up shows.
fn input(width: u32, height: u32) -> Vec<u8> {
    (0..width * height)
        .flat_map(|i| [0u32, 85, 170, 37].map(|o| ((i + o) % 256) as u8))
        .collect()
}

/// (scale, bias) pairs: identity, the paper's shifts with and without the -0.5/255
/// bias, halving (ties at every odd byte), fracshift, saturation and negative values.
fn params() -> Vec<TransferParams> {
    let mut p: Vec<TransferParams> = [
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
    .map(|(a, b)| TransferParams::uniform(a, b))
    .collect();
    p.push(TransferParams {
        scale: [1.0 / 2.0, 1.0 / 4.0, 1.0 / 8.0, 3.0],
        bias: [0.0, -0.5 / 255.0, 0.5 / 255.0, -1.0],
    });
    p
}

#[test]
fn transfer_copy_and_readback_match_the_8bit_rule() {
    let Some(ctx) = common::gpu() else { return };
    println!("adapter: {} ({})", ctx.adapter_name(), ctx.backend());
    let pass = TransferPass::new(&ctx).unwrap();
    // The parameters must put some inputs exactly on a rounding tie.
    let ties = params()
        .iter()
        .flat_map(|p| {
            (0..=255u8).map(move |c| (c as f32 * (1.0f32 / 255.0)) * p.scale[0] + p.bias[0])
        })
        .filter(|v| (0.0..=1.0).contains(v) && (v * 255.0).fract() == 0.5)
        .count();
    assert!(ties > 10, "only {ties} ties");
    for (w, h) in [(1, 1), (37, 5), (256, 256), (1000, 3)] {
        let data = input(w, h);
        let src = ctx.create_texture("test src", w, h).unwrap();
        let fb = ctx.create_texture("test framebuffer", w, h).unwrap();
        let saved = ctx.create_texture("test saved", w, h).unwrap();
        ctx.upload(&src, &data).unwrap();
        // The identity readback of the upload itself.
        assert_eq!(ctx.read_texture(&src).unwrap(), data, "{w}x{h} upload");
        for p in params() {
            pass.transfer_and_save(&ctx, &src, &fb, &saved, p).unwrap();
            let out = ctx.read_texture(&saved).unwrap();
            assert_eq!(out.len(), data.len());
            let mut bad = Vec::new();
            for (i, (&c, &o)) in data.iter().zip(&out).enumerate() {
                let ch = i % 4;
                let e = expected(c, p.scale[ch], p.bias[ch]);
                if e != o {
                    bad.push((c, ch, o, e));
                }
            }
            assert!(
                bad.is_empty(),
                "{w}x{h} {p:?}: {} bytes differ, first (input, channel, gpu, expected): {:?}",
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
                    mpnoise::fb::transfer(c, p.scale[ch], p.bias[ch]),
                    expected(c, p.scale[ch], p.bias[ch])
                );
            }
        }
    }
}

#[test]
fn bad_sizes_and_lengths_are_typed_errors() {
    let Some(ctx) = common::gpu() else { return };
    let max = ctx.max_side();
    assert!(matches!(
        ctx.create_texture("t", 0, 4),
        Err(Error::InvalidSize { .. })
    ));
    assert!(matches!(
        ctx.create_texture("t", max + 1, 1),
        Err(Error::InvalidSize { .. })
    ));
    let a = ctx.create_texture("a", 4, 4).unwrap();
    let b = ctx.create_texture("b", 5, 4).unwrap();
    assert!(matches!(
        ctx.upload(&a, &[0; 10]),
        Err(Error::DataLength { .. })
    ));
    let pass = TransferPass::new(&ctx).unwrap();
    let e = pass.transfer_and_save(&ctx, &a, &b, &b, TransferParams::default());
    assert!(matches!(e, Err(Error::SizeMismatch { .. })), "{e:?}");
}

#[test]
fn validation_errors_are_returned_not_printed() {
    let Some(ctx) = common::gpu() else { return };
    // A texture that cannot be a render target: drawing into it is a validation error.
    let src = ctx.create_texture("src", 8, 8).unwrap();
    let not_a_target = ctx.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("test sample-only texture"),
        size: wgpu::Extent3d {
            width: 8,
            height: 8,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let pass = TransferPass::new(&ctx).unwrap();
    let e = pass.transfer_and_save(&ctx, &src, &not_a_target, &src, TransferParams::default());
    match e {
        Err(Error::Gpu {
            kind: "validation", ..
        }) => {}
        other => panic!("expected a captured validation error, got {other:?}"),
    }
    // The device still works afterwards.
    let fb = ctx.create_texture("fb", 8, 8).unwrap();
    let saved = ctx.create_texture("saved", 8, 8).unwrap();
    pass.transfer_and_save(&ctx, &src, &fb, &saved, TransferParams::default())
        .unwrap();
}

#[test]
fn borrowed_device_works_too() {
    let Some(own) = common::gpu() else { return };
    // An application's device and queue, shared with the crate.
    let ctx = Context::from_device(own.device(), own.queue(), own.adapter_name());
    let pass = TransferPass::new(&ctx).unwrap();
    let src = ctx.create_texture("src", 3, 2).unwrap();
    let fb = ctx.create_texture("fb", 3, 2).unwrap();
    let saved = ctx.create_texture("saved", 3, 2).unwrap();
    let data = input(3, 2);
    ctx.upload(&src, &data).unwrap();
    pass.transfer_and_save(&ctx, &src, &fb, &saved, TransferParams::uniform(0.5, 0.0))
        .unwrap();
    let out = ctx.read_texture(&saved).unwrap();
    let want: Vec<u8> = data.iter().map(|&c| expected(c, 0.5, 0.0)).collect();
    assert_eq!(out, want);
}
