//! Generated texture descriptors given to `render_into` and `render_volume_into` on
//! every adapter: a texture the call can fill gets the bytes of the soft twin's
//! slices, and every other is a typed error, never a panic or an error left for the
//! device's handler.

use super::fuzz::runner;
use crate::common;
use mpnoise::gpu::Context;
use mpnoise::{Error, GpuError, Noise, ProgramError};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use wgpu::{TextureDimension as Dim, TextureFormat as Format, TextureUsages as Usage};

const FORMATS: [Format; 6] = [
    Format::Rgba8Unorm,
    Format::Rgba8UnormSrgb,
    Format::Bgra8Unorm,
    Format::R8Unorm,
    Format::Rgba16Float,
    Format::Rgba8Uint,
];

const USAGES: [Usage; 5] = [
    Usage::COPY_SRC,
    Usage::COPY_DST,
    Usage::TEXTURE_BINDING,
    Usage::STORAGE_BINDING,
    Usage::RENDER_ATTACHMENT,
];

/// A texture descriptor as data: dimension, format, usage bits, size, mip levels and
/// samples, drawn so that most are valid and the rest are not.
#[derive(Debug, Clone)]
struct Desc {
    dimension: Dim,
    format: Format,
    usage: Usage,
    size: (u32, u32, u32),
    mips: u32,
    samples: u32,
}

fn desc() -> impl Strategy<Value = Desc> {
    let dimension = prop_oneof![1 => Just(Dim::D1), 4 => Just(Dim::D2), 4 => Just(Dim::D3)];
    let format = prop_oneof![6 => Just(0usize), 2 => 1usize..FORMATS.len()];
    let usage = (any::<u8>(), any::<bool>()).prop_map(|(bits, dst)| {
        let picked = USAGES
            .iter()
            .enumerate()
            .filter(|(k, _)| bits >> k & 1 == 1)
            .fold(Usage::empty(), |u, (_, &b)| u | b);
        // The copy destination more often than not, so most draws reach the render.
        if dst {
            picked | Usage::COPY_DST
        } else {
            picked
        }
    });
    let depth = prop_oneof![
        5 => Just(1u32),
        3 => 2u32..=3,
        1 => Just(mpnoise::limits::MAX_DEPTH + 1)
    ];
    (
        dimension,
        format,
        usage,
        (1u32..=24, 1u32..=12, depth),
        prop_oneof![4 => Just(1u32), 1 => 2u32..=3],
        prop_oneof![6 => Just(1u32), 1 => Just(4u32)],
    )
        .prop_map(|(dimension, f, usage, size, mips, samples)| Desc {
            dimension,
            format: FORMATS[f],
            usage,
            size,
            mips,
            samples,
        })
}

/// The texture `d` describes, and whether the device made it valid: an invalid one is
/// kept too, as an application might pass it on.
fn create(ctx: &Context, d: &Desc) -> (wgpu::Texture, bool) {
    let mut made = None;
    let valid = ctx
        .scoped("a generated texture", || {
            made = Some(ctx.device().create_texture(&wgpu::TextureDescriptor {
                label: Some("mpnoise generated texture"),
                size: wgpu::Extent3d {
                    width: d.size.0,
                    height: d.size.1,
                    depth_or_array_layers: d.size.2,
                },
                mip_level_count: d.mips,
                sample_count: d.samples,
                dimension: d.dimension,
                format: d.format,
                usage: d.usage,
                view_formats: &[],
            }))
        })
        .is_ok();
    (made.expect("create_texture returns a texture"), valid)
}

/// Whether a render into `d` of `dimension` can be done: a valid `Rgba8Unorm` copy
/// destination of one sample, and of one layer (2D) or at most `MAX_DEPTH` (3D).
fn fillable(d: &Desc, valid: bool, dimension: Dim) -> bool {
    let layers_ok = match dimension {
        Dim::D3 => d.size.2 <= mpnoise::limits::MAX_DEPTH,
        _ => d.size.2 == 1,
    };
    valid
        && d.format == Format::Rgba8Unorm
        && d.usage.contains(Usage::COPY_DST)
        && d.samples == 1
        && d.dimension == dimension
        && layers_ok
}

/// The red bytes of each layer `texture` holds.
fn layers(ctx: &Context, texture: &wgpu::Texture) -> mpnoise::Result<Vec<Vec<u8>>> {
    let (w, h) = (texture.width() as usize, texture.height() as usize);
    let bytes = ctx.read_texture(texture)?;
    Ok(bytes
        .chunks_exact(4 * w * h)
        .map(|layer| layer.chunks_exact(4).map(|t| t[0]).collect())
        .collect())
}

fn check(ctx: &Context, d: &Desc, noise: &Noise) -> Result<(), TestCaseError> {
    let name = common::name(ctx);
    let (texture, valid) = create(ctx, d);
    let fail =
        |what: String| TestCaseError::fail(format!("{name}: {d:?} (valid: {valid}): {what}"));
    let r0 = 0.375;
    for dimension in [Dim::D2, Dim::D3] {
        let call = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match dimension {
            Dim::D3 => noise.render_volume_into(ctx, &texture, r0).map(|_| ()),
            _ => noise.render_into(ctx, &texture, r0).map(|_| ()),
        }))
        .map_err(|_| fail(format!("render into a {dimension:?} target panicked")))?;
        if let Some(e) = ctx.take_uncaptured() {
            return Err(fail(format!("an error reached the device's handler: {e}")));
        }
        match (call, fillable(d, valid, dimension)) {
            (Ok(()), true) => {}
            (Err(e), false) => {
                let typed = matches!(
                    e,
                    Error::Gpu(GpuError::TargetTexture { .. } | GpuError::Wgpu { .. })
                        | Error::Program(ProgramError::InvalidVolume { .. })
                );
                if !typed {
                    return Err(fail(format!("refused with an untyped error: {e:?}")));
                }
                continue;
            }
            (Ok(()), false) => return Err(fail(format!("a {dimension:?} render accepted it"))),
            (Err(e), true) => return Err(fail(format!("a {dimension:?} render failed: {e}"))),
        }
        // A readback needs the copy source, and a 3D one draws from the texture.
        let readable = d.usage.contains(Usage::COPY_SRC)
            && (dimension == Dim::D2 || d.usage.contains(Usage::TEXTURE_BINDING));
        if !readable {
            continue;
        }
        let got = layers(ctx, &texture).map_err(|e| fail(format!("readback: {e}")))?;
        let mut twin = common::twin(ctx);
        let rules = *twin.rules();
        for (k, layer) in got.iter().enumerate() {
            let r = r0 + k as f64 / f64::from(mpnoise::FixedPoint::default().shift());
            let want = noise
                .render_on(&mut twin, Some(&rules), d.size.0, d.size.1, r)
                .map_err(|e| fail(format!("the twin: {e}")))?;
            if *layer != want.slice.grey {
                return Err(fail(format!("layer {k} differs from the twin's slice")));
            }
        }
    }
    Ok(())
}

/// Generated texture descriptors on every adapter, on the crate's own context and on
/// an application's device lent to it: filled where they can be, else refused.
#[test]
fn generated_texture_descriptors_are_filled_or_refused() {
    for own in common::gpus() {
        let lent = Context::from_device(own.device(), own.queue(), own.adapter_name());
        for ctx in [&own, &lent] {
            let mut runner = runner(32);
            runner
                .run(&(desc(), any::<bool>()), |(d, plane)| {
                    let noise = if plane { Noise::plane() } else { Noise::sgi() };
                    check(ctx, &d, &noise.fused(true))
                })
                .unwrap();
        }
    }
}
