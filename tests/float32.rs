//! Fused32: the SGI and general programs' algorithm in f32, on the CPU and on every
//! adapter, within 1e-5 of full scale of the f64 model at every split.

mod common;

use mpnoise::float::{codes_of, Float32, Float32Gpu};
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
        let f = Float32::new(format, tables.clone(), scale, interp);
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
        let mut gpu = Float32Gpu::new(&ctx).unwrap();
        let mut overall = 0.0f64;
        for (format, interp, scale) in settings() {
            let f = Float32::new(format, tables.clone(), scale, interp);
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
    assert!(matches!(err, mpnoise::Error::InputCount { .. }), "{err}");
    let f = Float32::of_sgi(&Default::default());
    assert!(f.run(&[&inputs[0], &inputs[1]], 1).is_err());
    for ctx in common::gpus() {
        let mut gpu = Float32Gpu::new(&ctx).unwrap();
        assert!(gpu.run(&f, &[&inputs[0], &inputs[1]]).is_err());
    }
}
