//! Fused32: the SGI, general and combiner programs' algorithm in f32, on the CPU and on every
//! adapter, within 1e-5 of full scale of the f64 model at every split.

use crate::common;

use mpnoise::float::{codes_of, Fused32};
use mpnoise::gpu::Fused32Gpu;
use mpnoise::lattice::{Interp, LatticeTables, WeightScale};
use mpnoise::programs::{general, sgi};
use mpnoise::reference::PaperModel;
use mpnoise::FixedPoint;

/// Every split, both interpolations and both weight scalings.
fn settings() -> Vec<(FixedPoint, Interp, WeightScale)> {
    let mut v = Vec::new();
    for bf in 0..=8 {
        for interp in [Interp::Linear, Interp::Cubic] {
            for scale in [WeightScale::Fracshift, WeightScale::Exact] {
                v.push((FixedPoint::new(bf).unwrap(), interp, scale));
            }
        }
    }
    v
}

/// The largest |value - model| over a 256 x 16 slice at `r` (every s code, 16 t codes).
fn worst(values: &[f32], model: &PaperModel, r: u8) -> f64 {
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let codes = [(i % 256) as u8, (i / 256) as u8, r];
            (f64::from(v) - model.eval_codes(codes)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn cpu_float32_is_within_1e_5_of_the_model_at_every_split() {
    let tables = LatticeTables::default();
    let mut overall = 0.0f64;
    for (format, interp, scale) in settings() {
        let f = Fused32::new(format, tables.clone(), scale, interp);
        let model = PaperModel::new(format, tables.clone(), scale).with_interp(interp);
        for r in [0u8, 77, 255] {
            let inputs = sgi::slice_inputs(256, 16, r).unwrap();
            let v = f.run(&[&inputs[0], &inputs[1], &inputs[2]], 2).unwrap();
            let e = worst(&v, &model, r);
            assert!(e <= 1e-5, "{format:?} {interp:?} {scale:?} r={r}: {e}");
            overall = overall.max(e);
            // One RGB input (the general program's) is the same point set.
            let solid = general::slice_input(256, 16, r).unwrap();
            assert_eq!(f.run(&[&solid], 1).unwrap(), v);
        }
    }
    eprintln!("largest CPU error: {overall:e}");
}

#[test]
fn gpu_float32_is_within_1e_5_of_the_model_at_every_split() {
    let tables = LatticeTables::default();
    for ctx in common::gpus() {
        let mut gpu = Fused32Gpu::new(&ctx).unwrap();
        let mut overall = 0.0f64;
        for (format, interp, scale) in settings() {
            let f = Fused32::new(format, tables.clone(), scale, interp);
            let model = PaperModel::new(format, tables.clone(), scale).with_interp(interp);
            let r = 200;
            let inputs = sgi::slice_inputs(256, 16, r).unwrap();
            let v = gpu.run(&f, &[&inputs[0], &inputs[1], &inputs[2]]).unwrap();
            let e = worst(&v, &model, r);
            assert!(
                e <= 1e-5,
                "{}: {format:?} {interp:?} {scale:?}: {e}",
                common::name(&ctx)
            );
            overall = overall.max(e);
            let solid = general::slice_input(256, 16, r).unwrap();
            let g = gpu.run(&f, &[&solid]).unwrap();
            assert!(
                worst(&g, &model, r) <= 1e-5,
                "{}: one RGB input",
                common::name(&ctx)
            );
        }
        eprintln!("largest error on {}: {overall:e}", common::name(&ctx));
    }
}

#[test]
fn float32_takes_three_inputs_or_one() {
    let inputs = sgi::slice_inputs(4, 4, 0).unwrap();
    let err = codes_of(&[&inputs[0], &inputs[1]]).unwrap_err();
    assert!(
        matches!(
            err,
            mpnoise::Error::Program(mpnoise::ProgramError::InputCount { .. })
        ),
        "{err}"
    );
    let f = Fused32::of_sgi(&Default::default());
    assert!(f.run(&[&inputs[0], &inputs[1]], 1).is_err());
    for ctx in common::gpus() {
        let mut gpu = Fused32Gpu::new(&ctx).unwrap();
        assert!(gpu.run(&f, &[&inputs[0], &inputs[1]]).is_err());
    }
}

/// The combiner program's algorithm (its own model, `CombinerModel`, which the 8-bit
/// program is judged against): every split the program takes, linear and cubic, the
/// two-stage bit order and the eight-stage one, on the CPU and on every adapter,
/// within 1e-5 of full scale, the successors wrapping as the program's.
#[test]
fn combiner_float32_is_within_1e_5_of_its_model_at_every_split() {
    use mpnoise::programs::combiner::CombinerOptions;
    use mpnoise::reference::{BitOrder, CombinerModel};
    let gpus = common::gpus();
    let mut on_gpu: Vec<Fused32Gpu> = gpus.iter().map(|c| Fused32Gpu::new(c).unwrap()).collect();
    let mut overall = 0.0f64;
    for bf in 1..=7 {
        for interp in [Interp::Linear, Interp::Cubic] {
            for (stages, order) in [(2, BitOrder::Interleaved), (8, BitOrder::AxisMajor)] {
                let o = CombinerOptions {
                    format: FixedPoint::new(bf).unwrap(),
                    interp,
                    stages,
                    ..CombinerOptions::default()
                };
                let f = Fused32::of_combiner(&o);
                assert_eq!(f.corners().map(<[f32]>::len), Some(1 << (3 * (8 - bf))));
                let model =
                    CombinerModel::new(o.format, o.tables.clone(), interp).with_order(order);
                // r = 255: the top cell, whose successor wraps to 0.
                for r in [77u8, 255] {
                    let inputs = sgi::slice_inputs(256, 16, r).unwrap();
                    let refs = [&inputs[0], &inputs[1], &inputs[2]];
                    let worst = |v: &[f32]| {
                        v.iter()
                            .enumerate()
                            .map(|(i, &x)| {
                                let codes = [(i % 256) as u8, (i / 256) as u8, r];
                                (f64::from(x) - model.eval_codes(codes)).abs()
                            })
                            .fold(0.0, f64::max)
                    };
                    let what = format!("b_f {bf} {interp:?} {stages} stages r={r}");
                    let e = worst(&f.run(&refs, 2).unwrap());
                    assert!(e <= 1e-5, "{what}: {e}");
                    overall = overall.max(e);
                    if r == 77 {
                        for (gpu, ctx) in on_gpu.iter_mut().zip(&gpus) {
                            let e = worst(&gpu.run(&f, &refs).unwrap());
                            assert!(e <= 1e-5, "{}: {what}: {e}", common::name(ctx));
                        }
                    }
                }
            }
        }
    }
    eprintln!("largest combiner error: {overall:e}");
}

/// The combiner algorithm's corners against the combiner program's own bytes, not its
/// model: at a lattice point the program's noise is its corner 0's `tex_corranran`
/// byte, and `Fused32::of_combiner` gives that corner's value. They differ only by the
/// rounding of the program's second randomization (8 steps of two rounded products):
/// under 2 LSB at every one of 4096 lattice points (every cell for `b_i <= 4`), at
/// every split, two stages and eight, on the soft machine (about 0.5 LSB RMS where
/// there are many cells; a one-LSB bias over the 8 corners of `b_f = 7`).
#[test]
fn combiner_float32_corners_are_the_programs_bytes_at_lattice_points() {
    use mpnoise::machine::{Machine, SoftMachine, Target};
    use mpnoise::pass::Image;
    use mpnoise::programs::combiner::{self, CombinerOptions};
    let (w, h) = (256u32, 16u32);
    for bf in 1..=7 {
        let format = FixedPoint::new(bf).unwrap();
        let cells = 1usize << format.int_bits();
        let axis = |a: u32| -> Vec<u8> {
            (0..(w * h) as usize)
                .map(|n| ((n / cells.pow(a) % cells) << bf) as u8)
                .collect()
        };
        let inputs = [0, 1, 2].map(|a| Image::luminance(w, h, &axis(a)).unwrap());
        let refs = [&inputs[0], &inputs[1], &inputs[2]];
        for stages in [2, 8] {
            let o = CombinerOptions {
                format,
                stages,
                ..CombinerOptions::default()
            };
            let c = combiner::program(w, h, &o).unwrap();
            let mut m = SoftMachine::new();
            m.run(&c.program, &refs).unwrap();
            let bytes = m
                .read(Target::Texture(c.textures.noise))
                .unwrap()
                .channel(0)
                .unwrap();
            let values = Fused32::of_combiner(&o).run(&refs, 1).unwrap();
            let expected: Vec<f64> = values.iter().map(|&v| f64::from(v)).collect();
            let e = mpnoise::accuracy::LsbError::measure(&bytes, &expected).unwrap();
            eprintln!(
                "b_f {bf}, {stages} stages: lattice points rms {:.3} LSB, max {:.2} LSB",
                e.rms, e.max
            );
            assert!(e.max < 2.0, "b_f {bf} {stages}: {e:?}");
        }
    }
}
