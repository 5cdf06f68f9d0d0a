//! The precision sweep: the multipass programs on Rgba16Float and Rgba32Float
//! targets, judged by their error against the f64 model.

use crate::common;

use mpnoise::gpu::{GpuMachine, GpuOptions};
use mpnoise::rules::Precision;
use mpnoise::slice::{self, Method, ProgramOptions, SliceSpec};
use mpnoise::FixedPoint;

fn spec(method: Method, bf: u32) -> SliceSpec {
    SliceSpec {
        method,
        width: 64,
        height: 64,
        r: 0.5,
        format: FixedPoint::new(bf).unwrap(),
    }
}

/// What the sweep shows: the SGI and general programs take their integer parts from
/// the 8-bit store's rounding (a shift right stored as a byte is a floor), so on float
/// targets the "integer part" keeps its fraction, the lookups round it to the nearest
/// lattice point and the weights vanish: the error grows tenfold and more. The
/// combiner program's shaders read bytes (`round(255 x)`) at every stage, so a float
/// target changes it by about an LSB.
#[test]
fn float_targets_against_the_model() {
    let options = ProgramOptions::default();
    for ctx in common::gpus() {
        let blendable = ctx
            .device()
            .features()
            .contains(wgpu::Features::FLOAT32_BLENDABLE);
        let mut bytes = GpuMachine::new(&ctx).unwrap();
        for precision in [Precision::Float16, Precision::Float32] {
            let name = format!("{} {}", common::name(&ctx), precision.name());
            let float = GpuOptions {
                precision,
                ..GpuOptions::default()
            };
            let mut gpu = match GpuMachine::with_options(&ctx, float) {
                Ok(g) => g,
                Err(e) => {
                    // Only Rgba32Float needs a feature, and the error names it.
                    assert!(precision == Precision::Float32 && !blendable, "{name}: {e}");
                    assert!(
                        matches!(
                            e,
                            mpnoise::Error::Gpu(mpnoise::GpuError::MissingFeature { .. })
                        ),
                        "{e}"
                    );
                    assert!(e.to_string().contains("FLOAT32_BLENDABLE"), "{e}");
                    continue;
                }
            };
            assert!(precision == Precision::Float16 || blendable, "{name}");
            for method in [Method::Sgi, Method::General, Method::Combiner] {
                for bf in [1u32, 4, 7] {
                    let s = spec(method, bf);
                    let (_, eight) = slice::render_values(&s, &mut bytes, &options).unwrap();
                    let (_, f) = slice::render_values(&s, &mut gpu, &options).unwrap();
                    let (e8, ef) = (eight.error.rms, f.error.rms);
                    eprintln!(
                        "{name} {} b_f={bf}: rms {ef:.3} LSB (8 bits: {e8:.3})",
                        method.name()
                    );
                    if method == Method::Combiner {
                        assert!(
                            (ef - e8).abs() <= 1.0,
                            "{name} combiner b_f={bf}: {ef} vs {e8}"
                        );
                    } else {
                        assert!(
                            ef > 5.0 && ef > 8.0 * e8,
                            "{name} {} b_f={bf}: {ef} vs {e8}",
                            method.name()
                        );
                    }
                }
            }
        }
    }
}

/// On the 8-bit target the values are the bytes over 255: the same error as the byte
/// readback of the ordinary slice.
#[test]
fn the_8_bit_values_are_the_bytes() {
    for ctx in common::gpus() {
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        for method in [Method::Sgi, Method::Combiner] {
            let s = spec(method, 4);
            let (a, sa) = slice::render_values(&s, &mut gpu, &ProgramOptions::default()).unwrap();
            let (b, sb) = slice::render_on(&s, &mut gpu).unwrap();
            assert_eq!(a.grey, b.grey, "{}", common::name(&ctx));
            let sb = sb.unwrap();
            assert!(
                (sa.error.rms - sb.error.rms).abs() < 1e-4, // the values are f32(b / 255)
                "{}",
                common::name(&ctx)
            );
        }
    }
}
