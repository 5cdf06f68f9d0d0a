//! Section 6.1's packed 16.8 luminance: the arithmetic, the setups it refuses, and
//! the SGI program weighting and summing in packed combiners (GPU = soft byte for
//! byte in every texture, error against its own f64 model and the paper's).

use crate::common;
use mpnoise::ProgramError;

use mpnoise::accuracy::LsbError;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::combiner::Combiner;
use mpnoise::pass::combiner::{
    packed_product, FinalCombiner, Input, Mapping, Portion, Reg, Scale, Stage, Third,
};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::programs::turbulence::{self, TurbulenceOptions};
use mpnoise::programs::Accumulate;
use mpnoise::reference::PaperModel;
use mpnoise::{Error, FixedPoint};

fn options(frac_bits: u32, accumulate: Accumulate) -> SgiOptions {
    SgiOptions {
        format: FixedPoint::new(frac_bits).unwrap(),
        accumulate,
        ..SgiOptions::default()
    }
}

/// The f64 model of a slice: the paper's, or with byte weights (the packed
/// program's own).
fn model_slice(o: &SgiOptions, byte_weights: bool, w: u32, h: u32, r_code: u8) -> Vec<f64> {
    let m = PaperModel::new(o.format, o.tables.clone(), o.weights).with_byte_weights(byte_weights);
    (0..w * h)
        .map(|i| m.eval_codes([(i % w) as u8, (i / w) as u8, r_code]))
        .collect()
}

/// The product is the nearest 16.8 value of the exact one (ties up), saturated:
/// against f64, exact for these sizes, on the edges and a spread of operands.
#[test]
fn the_packed_product_is_the_nearest_value() {
    let mut edges: Vec<u32> = vec![
        0,
        1,
        255,
        256,
        32640,
        65279,
        65280,
        65281,
        1 << 20,
        0xFF_FFFF,
    ];
    let mut x = 12345u32;
    for _ in 0..400 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        edges.push(x >> 8);
    }
    for &a in &edges {
        for &b in &edges {
            let exact = (f64::from(a) * f64::from(b) / 65280.0 + 0.5).floor();
            assert_eq!(
                f64::from(packed_product(a, b)),
                exact.min(16_777_215.0),
                "{a} {b}"
            );
        }
    }
    // A byte times 1 is the byte, and 1/2 of 1 a tie that goes up.
    assert_eq!(packed_product(200 << 8, 65280), 200 << 8);
    assert_eq!(packed_product(32640, 1), 1);
}

fn setup(rgb: Portion) -> Combiner {
    Combiner {
        stages: vec![Stage {
            rgb,
            ..Stage::default()
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0),
        packed: true,
        ..Combiner::default()
    }
}

/// A packed setup evaluates in 16.8: a byte times a byte keeps the product's
/// fraction, a sum goes past 1, and what has no packed meaning is refused.
#[test]
fn packed_setups_compute_in_16_8_and_refuse_the_rest() {
    let mul = setup(Portion::product(
        Input::blue(Reg::Texture0),
        Input::blue(Reg::Texture1),
        Reg::Spare0,
    ));
    mul.validate(2).unwrap();
    // 100/255 * 3/255 = 1.1765 LSB: 16.8 keeps 1 + 45/256 (the 8-bit blend stores 1).
    let out = mul.eval([0, 0, 100, 255], [0, 0, 3, 255]);
    assert_eq!(out[..3], [0, 1, 45]);
    let exact = 100.0 * 3.0 / 255.0 * 256.0;
    assert_eq!(
        f64::from(out[1]) * 256.0 + f64::from(out[2]),
        (exact + 0.5_f64).floor()
    );
    // Packed plus packed: 200 + 100 LSB = 300, over 1, kept in the headroom.
    let add = setup(Portion::sum(
        Input::rgb(Reg::Texture0),
        Input::ONE,
        Input::rgb(Reg::Texture1),
        Input::ONE,
        Reg::Spare0,
    ));
    add.validate(2).unwrap();
    let out = add.eval([0, 200, 7, 0], [0, 100, 0, 0]);
    assert_eq!(out[..3], [1, 44, 7], "300 = 256 + 44, fraction 7");
    let refuse = |c: Combiner, what: &str| {
        let e = c.validate(2).unwrap_err();
        assert!(
            matches!(e, Error::Program(ProgramError::InvalidCombiner { .. })),
            "{what}: {e}"
        );
        assert!(e.to_string().contains("packed"), "{what}: {e}");
    };
    let p = Portion::product(Input::blue(Reg::Texture0), Input::ONE, Reg::Spare0);
    refuse(setup(p.with(true, Scale::One)), "bias");
    refuse(
        setup(Portion {
            kind: Third::Mux,
            ..p
        }),
        "mux",
    );
    refuse(setup(Portion { dot_ab: true, ..p }), "dot");
    refuse(
        setup(Portion::product(
            Input::blue(Reg::Texture0).map(Mapping::ExpandNormal),
            Input::ONE,
            Reg::Spare0,
        )),
        "expand",
    );
    let mut alpha = setup(p);
    alpha.stages[0].alpha = Portion::product(Input::one_alpha(), Input::one_alpha(), Reg::Spare1);
    refuse(alpha, "alpha portion");
    // The same setup unpacked may not read blue in its RGB portion.
    assert!(Combiner {
        packed: false,
        ..setup(p)
    }
    .validate(2)
    .is_err());
}

/// The SGI program weighting and summing in packed combiners: the same passes,
/// four more saves a corner; at every split the noise is within 0.02 LSB RMS of its
/// own model (the weights as the bytes the program stores), more than 30 times
/// nearer than the 8-bit program to the paper's model at the splits whose weights
/// are whole bytes, and no farther at the others. On the fused CPU machine too.
#[test]
fn packed_sgi_is_near_its_model_at_every_split() {
    let (w, h, r) = (256, 64, 77);
    let inputs = sgi::slice_inputs(w, h, r).unwrap();
    let refs: Vec<_> = inputs.iter().collect();
    for bf in 1..=7 {
        let o8 = options(bf, Accumulate::Blend8);
        let o24 = options(bf, Accumulate::Packed24);
        let (p8, p24) = (
            sgi::program(w, h, &o8).unwrap(),
            sgi::program(w, h, &o24).unwrap(),
        );
        assert_eq!(p24.program.passes(), p8.program.passes());
        assert_eq!(p24.program.copies(), p8.program.copies() + 8 * 4);
        p24.program.validate().unwrap();
        let mut soft = SoftMachine::new();
        soft.run(&p8.program, &refs).unwrap();
        let n8 = soft.read(Target::Texture(p8.textures.noise)).unwrap();
        soft.run(&p24.program, &refs).unwrap();
        let n24 = soft.read(Target::Texture(p24.textures.noise)).unwrap();
        let paper = model_slice(&o8, false, w, h, r);
        let own = model_slice(&o24, true, w, h, r);
        let e8 = LsbError::measure(&n8.channel(0).unwrap(), &paper).unwrap();
        let e24 = LsbError::measure_packed(&n24, &own).unwrap();
        let e24_paper = LsbError::measure_packed(&n24, &paper).unwrap();
        eprintln!(
            "b_f {bf}: 8-bit {:.4} RMS / {:.3} max LSB against the paper's model; packed {:.4} / {:.4} against its own, {:.4} / {:.3} against the paper's",
            e8.rms, e8.max, e24.rms, e24.max, e24_paper.rms, e24_paper.max
        );
        // The README's figure: at most 0.0032 LSB RMS and 0.014 max at every split.
        assert!(e24.rms < 0.0033 && e24.max < 0.015, "b_f {bf}: {e24:?}");
        // Weights of whole bytes: 255 / (2^b_f - 1) an integer.
        if 255 % ((1u32 << bf) - 1) == 0 && bf > 1 {
            assert!(e24_paper.rms * 30.0 < e8.rms, "b_f {bf}");
        } else {
            assert!(e24_paper.rms <= e8.rms, "b_f {bf}");
        }
        let mut fused = FusedMachine::new();
        fused.run(&p24.program, &refs).unwrap();
        assert_eq!(
            fused.read(Target::Texture(p24.textures.noise)).unwrap(),
            n24,
            "b_f {bf}"
        );
    }
}

/// Every texture of the packed program on every adapter is the soft machine's with
/// the adapter's rules, at three splits.
#[test]
fn packed_sgi_on_the_gpu_is_the_soft_machines() {
    let inputs = sgi::slice_inputs(64, 32, 201).unwrap();
    let refs: Vec<_> = inputs.iter().collect();
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        for bf in [2, 4, 7] {
            let p = sgi::program(64, 32, &options(bf, Accumulate::Packed24)).unwrap();
            twin.run(&p.program, &refs).unwrap();
            gpu.run(&p.program, &refs).unwrap();
            common::assert_same_textures(
                &p.program,
                &mut twin,
                &mut gpu,
                &format!("{} b_f {bf}", common::name(&ctx)),
            );
        }
    }
}

/// Octave sums blend their octaves in 8 bits, which would split packed bytes.
#[test]
fn octave_sums_refuse_packed_noise() {
    let o = TurbulenceOptions {
        noise: options(4, Accumulate::Packed24),
        ..TurbulenceOptions::default()
    };
    let e = turbulence::program(64, 64, &o).unwrap_err();
    assert!(
        matches!(e, Error::Program(ProgramError::PackedUnsupported { .. })),
        "{e}"
    );
}
