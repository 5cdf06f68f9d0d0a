//! Section 5's register-combiner program: its passes, its bytes on both machines, its
//! error against `CombinerModel` and its distribution.

use crate::common;

use mpnoise::lattice::{CombinerTables, Interp};
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::Image;
use mpnoise::programs::combiner::{self, CombinerOptions};
use mpnoise::programs::sgi;
use mpnoise::reference::CombinerModel;
use mpnoise::FixedPoint;

fn run_soft(p: &mpnoise::pass::Program, inputs: &[Image; 3]) -> SoftMachine {
    let mut m = SoftMachine::new();
    m.run(p, &[&inputs[0], &inputs[1], &inputs[2]]).unwrap();
    m
}

/// Codes of texel `i` of a slice.
fn codes(inputs: &[Image; 3], i: usize) -> [u8; 3] {
    [0, 1, 2].map(|a| inputs[a].rgba()[4 * i])
}

#[test]
fn passes_and_saves_are_near_the_papers() {
    let c = combiner::program(256, 256, &CombinerOptions::default()).unwrap();
    let (passes, saves) = (c.program.passes(), c.program.copies());
    for ph in &c.phases {
        eprintln!("{:40} {:4} passes {:4} saves", ph.name, ph.passes, ph.saves);
    }
    eprintln!("total {passes} passes, {saves} saves");
    // The program's own counts, exactly: the phases below add up to them.
    assert_eq!((passes, saves), (368, 330));
    let (phase_passes, phase_saves) = c
        .phases
        .iter()
        .fold((0, 0), |(p, s), ph| (p + ph.passes, s + ph.saves));
    assert_eq!((phase_passes, phase_saves), (passes, saves));
    // Section 5: 375 passes, 354 of them saved; 21 per corner to randomize and 15 for
    // the second randomization. The program is within 5% and 10% of the paper's.
    assert!((passes as f64 - 375.0).abs() <= 0.05 * 375.0, "{passes}");
    assert!((saves as f64 - 354.0).abs() <= 0.10 * 354.0, "{saves}");
    let randomize = c
        .phases
        .iter()
        .find(|p| p.name == "corner 3: randomize")
        .unwrap();
    assert_eq!(randomize.passes, 21);
    let second = c
        .phases
        .iter()
        .find(|p| p.name == "corner 3: second randomization")
        .unwrap();
    assert_eq!(second.passes, 15);
    let total: usize = c.phases.iter().map(|p| p.passes).sum();
    assert_eq!(total, passes);
}

/// A combiner program's noise against its model.
struct Judged {
    /// Error against the model (integer first randomization), in LSB.
    rms: f64,
    max: f64,
    /// RMS of the best constant image (the model's mean) against the model.
    constant_rms: f64,
    /// Error against the model with the first randomization in exact arithmetic.
    exact_rms: f64,
    exact_max: f64,
}

fn judge(noise: &Image, inputs: &[Image; 3], model: &CombinerModel) -> Judged {
    use mpnoise::reference::Randomization;
    let exact = model.clone().with_randomization(Randomization::Exact);
    let n = noise.rgba().len() / 4;
    let want: Vec<f64> = (0..n).map(|i| model.eval_codes(codes(inputs, i))).collect();
    let want_exact: Vec<f64> = (0..n).map(|i| exact.eval_codes(codes(inputs, i))).collect();
    let grey = noise.channel(0).unwrap();
    let e = mpnoise::accuracy::LsbError::measure(&grey, &want).unwrap();
    let x = mpnoise::accuracy::LsbError::measure(&grey, &want_exact).unwrap();
    let mean = want.iter().sum::<f64>() / n as f64;
    let var = want.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    Judged {
        rms: e.rms,
        max: e.max,
        constant_rms: 255.0 * var.sqrt(),
        exact_rms: x.rms,
        exact_max: x.max,
    }
}

/// The program's `tex_corran` (of the last corner, 7) equals the model's byte at every
/// texel: the first randomization is the combiners' integer arithmetic.
fn assert_corran_is_the_models(
    m: &mut SoftMachine,
    c: &combiner::CombinerProgram,
    inputs: &[Image; 3],
    model: &CombinerModel,
    format: FixedPoint,
    what: &str,
) {
    let corran = m.read(Target::Texture(c.textures.corran)).unwrap();
    let cells = 1u16 << format.int_bits();
    for i in 0..corran.rgba().len() / 4 {
        let ints = codes(inputs, i).map(|c| ((u16::from(format.int_part(c)) + 1) % cells) as u8);
        assert_eq!(
            corran.rgba()[4 * i],
            model.corran_code(ints),
            "{what}, texel {i}"
        );
    }
}

/// The bounds every combiner program meets: within about 1 LSB RMS of its model (the
/// 8-bit second randomization and weighted sum against exact ones), and well under
/// half the error of the best constant image.
fn assert_near_model(j: &Judged, what: &str) {
    eprintln!(
        "{what}: rms {:.3} LSB, max {:.2} LSB; best constant {:.2} LSB RMS; \
         exact-arithmetic model rms {:.2} LSB, max {:.1} LSB",
        j.rms, j.max, j.constant_rms, j.exact_rms, j.exact_max
    );
    assert!(j.rms < 1.5 && j.max < 6.0, "{what}: {} {}", j.rms, j.max);
    assert!(
        j.rms < 0.5 * j.constant_rms,
        "{what}: {} {}",
        j.rms,
        j.constant_rms
    );
}

#[test]
fn soft_noise_is_near_the_model() {
    for interp in [Interp::Linear, Interp::Cubic] {
        for bf in [2u32, 3, 4, 5] {
            let format = FixedPoint::new(bf).unwrap();
            let o = CombinerOptions {
                format,
                interp,
                ..CombinerOptions::default()
            };
            let (w, h) = (256u32, 64u32);
            let c = combiner::program(w, h, &o).unwrap();
            let inputs = sgi::slice_inputs(w, h, 3 << bf).unwrap();
            let mut m = run_soft(&c.program, &inputs);
            let noise = m.read(Target::Texture(c.textures.noise)).unwrap();
            let model = CombinerModel::new(format, CombinerTables::default(), interp);
            let what = format!("two stages, b_f {bf} {interp:?}");
            assert_corran_is_the_models(&mut m, &c, &inputs, &model, format, &what);
            assert_near_model(&judge(&noise, &inputs, &model), &what);
        }
    }
}

/// Mean, standard deviation and excess kurtosis.
fn moments(v: &[u8]) -> (f64, f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let m = |k: i32| {
        v.iter()
            .map(|&x| (f64::from(x) - mean).powi(k))
            .sum::<f64>()
            / n
    };
    let var = m(2);
    (mean, var.sqrt(), m(4) / (var * var) - 3.0)
}

/// Chi-square of a 16-bin histogram against the uniform.
fn chi_square(v: &[u8]) -> f64 {
    let mut bins = [0f64; 16];
    for &x in v {
        bins[usize::from(x >> 4)] += 1.0;
    }
    let e = v.len() as f64 / 16.0;
    bins.iter().map(|b| (b - e) * (b - e) / e).sum()
}

#[test]
fn the_combiner_randoms_are_gaussian_and_equalize_to_uniform() {
    // One corner random per lattice point: the 16 x 16 cells of 16 slices r.
    let (w, h) = (256u32, 256u32);
    let c = combiner::program(w, h, &CombinerOptions::default()).unwrap();
    let s = sgi::program(w, h, &sgi::SgiOptions::default()).unwrap();
    let mut comb_randoms = Vec::new();
    let mut sgi_randoms = Vec::new();
    let mut comb_noise = Vec::new();
    let mut sgi_noise = Vec::new();
    let mut soft = SoftMachine::new();
    for r in 0..4u8 {
        let inputs = sgi::slice_inputs(w, h, r << 6).unwrap();
        let ins = [&inputs[0], &inputs[1], &inputs[2]];
        soft.run(&c.program, &ins).unwrap();
        let cr = soft.read(Target::Texture(c.textures.corranran)).unwrap();
        let cn = soft.read(Target::Texture(c.textures.noise)).unwrap();
        // The random of a cell's corner at the texel of the cell's low corner.
        for y in (0..h).step_by(16) {
            for x in (0..w).step_by(16) {
                comb_randoms.push(cr.rgba()[4 * (y * w + x) as usize]);
            }
        }
        comb_noise.extend(cn.channel(0).unwrap());
        let sp = s.program.prefix(s.mark("corner7/random").unwrap());
        soft.run(&sp, &ins).unwrap();
        let sr = soft.read(Target::Framebuffer).unwrap();
        for y in (0..h).step_by(16) {
            for x in (0..w).step_by(16) {
                sgi_randoms.push(sr.rgba()[4 * (y * w + x) as usize]);
            }
        }
        soft.run(&s.program, &ins).unwrap();
        sgi_noise.extend(
            soft.read(Target::Texture(s.textures.noise))
                .unwrap()
                .channel(0)
                .unwrap(),
        );
    }
    let (cm, cs, ck) = moments(&comb_randoms);
    let (sm, ss, sk) = moments(&sgi_randoms);
    eprintln!("corner randoms: combiner mean {cm:.1} sd {cs:.1} kurtosis {ck:.2}; SGI mean {sm:.1} sd {ss:.1} kurtosis {sk:.2}");
    // The SGI's nran output is uniform (excess kurtosis -1.2, sd 255/sqrt(12) = 73.6);
    // the successive blends concentrate the combiner's: a fifth of the spread and
    // tails nearer a Gaussian's (excess kurtosis 0), though eight blends with
    // geometric weights stay short of one.
    assert!(
        (sk + 1.2).abs() < 0.25 && (ss - 73.6).abs() < 8.0,
        "SGI {ss} {sk}"
    );
    assert!(
        cs < 0.3 * ss && ck > sk + 0.25 && ck < 0.0,
        "combiner {cs} {ck}"
    );
    let (_, ncs, nck) = moments(&comb_noise);
    let (_, nss, nsk) = moments(&sgi_noise);
    eprintln!("noise: combiner sd {ncs:.1} kurtosis {nck:.2}; SGI sd {nss:.1} kurtosis {nsk:.2}");
    assert!(ncs < nss, "{ncs} {nss}");

    // Histogram equalization: a PixelMap from the measured distribution of the corner
    // randoms (mid-rank of each byte), applied by a CopyPixels, flattens the
    // histogram to about the SGI's uniform randoms at the same lattice points (the
    // chi-square on 16 bins of neither reaches the 1% critical value for 15 degrees of
    // freedom, 30.58: the 1024 points hold repeats, and ties between bytes cannot be
    // split).
    let before = chi_square(&comb_randoms);
    let n = comb_randoms.len() as u32;
    let mut p = mpnoise::pass::Program::new(n, 1);
    let src = p.input("tex_corranran");
    let map = p.map(mpnoise::pass::PixelMap::equalizing(&comb_randoms));
    mpnoise::pass::Recorder::new(&mut p)
        .blendtex(src)
        .set_pixel_map(map)
        .copy_pixels();
    let img = Image::luminance(n, 1, &comb_randoms).unwrap();
    soft.run(&p, &[&img]).unwrap();
    let flat = soft.read(Target::Framebuffer).unwrap().channel(0).unwrap();
    let after = chi_square(&flat);
    let sgi = chi_square(&sgi_randoms);
    eprintln!("chi-square on 16 bins: combiner {before:.0}, equalized {after:.1}, SGI {sgi:.1}");
    assert!(
        before > 10.0 * after && after < 1.5 * sgi,
        "{before} {after} {sgi}"
    );
}

/// The combiner program of `options` at 64x8 (slice `r`) on every adapter: the GPU
/// and the soft twin hold the same bytes in every texture.
fn assert_gpu_equals_soft(options: &[CombinerOptions], r: u8) {
    for ctx in common::gpus() {
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        let mut soft = common::twin(&ctx);
        for o in options {
            let (w, h) = (64u32, 8u32);
            let c = combiner::program(w, h, o).unwrap();
            let inputs = sgi::slice_inputs(w, h, r).unwrap();
            let ins = [&inputs[0], &inputs[1], &inputs[2]];
            gpu.run(&c.program, &ins).unwrap();
            soft.run(&c.program, &ins).unwrap();
            let what = format!(
                "{}: b_f {} {} stages",
                common::name(&ctx),
                o.format.frac_bits(),
                o.stages
            );
            common::assert_same_textures(&c.program, &mut gpu, &mut soft, &what);
        }
    }
}

#[test]
fn gpu_equals_soft_in_every_texture() {
    let options: Vec<CombinerOptions> = [(4u32, Interp::Linear), (3, Interp::Cubic)]
        .into_iter()
        .map(|(bf, interp)| CombinerOptions {
            format: FixedPoint::new(bf).unwrap(),
            interp,
            ..CombinerOptions::default()
        })
        .collect();
    assert_gpu_equals_soft(&options, 77);
}

#[test]
fn the_shift_right_texel_is_a_ceiling_on_odd_bytes() {
    // A modulate by the (0.5, 0.5, 0.5) texel stored as 128 gives round(128 u / 255):
    // floor(u / 2) on even bytes, (u + 1) / 2 on the 128 odd ones.
    let c = combiner::shift_right();
    let differ = (0..=255u8)
        .filter(|&u| c.eval([u, u, u, 255], [0; 4])[0] != u / 2)
        .collect::<Vec<_>>();
    assert_eq!(differ.len(), 128);
    assert!(differ.iter().all(|u| u % 2 == 1));
    for u in (1..=255u8).step_by(2) {
        assert_eq!(c.eval([u, u, u, 255], [0; 4])[0], u / 2 + 1);
    }
}

#[test]
fn the_wrap_increment_wraps_the_last_cell() {
    for bf in 1..=7u32 {
        let c = combiner::wrap_increment(bf);
        for i in 0..(1u16 << (8 - bf)) {
            let x = (i << bf) as u8;
            let want = ((u16::from(x) + (1 << bf)) % 256) as u8;
            assert_eq!(c.eval([x, x, x, 255], [0; 4])[0], want, "b_f {bf} x {x}");
        }
    }
}

#[test]
fn splits_without_integer_or_fraction_bits_are_refused() {
    for bf in [0u32, 8] {
        let o = CombinerOptions {
            format: FixedPoint::new(bf).unwrap(),
            ..CombinerOptions::default()
        };
        assert!(matches!(
            combiner::program(8, 8, &o),
            Err(mpnoise::Error::Program(
                mpnoise::ProgramError::CombinerSplit { .. }
            ))
        ));
    }
}

#[test]
fn cubic_costs_four_passes_per_axis_and_matches_the_cubic_model() {
    use mpnoise::lattice::{LatticeTables, WeightScale};
    use mpnoise::reference::PaperModel;
    let (w, h) = (256u32, 256u32);
    let inputs = sgi::slice_inputs(w, h, 40).unwrap();
    let mut errors = Vec::new();
    for interp in [Interp::Linear, Interp::Cubic] {
        let o = sgi::SgiOptions {
            interp,
            ..sgi::SgiOptions::default()
        };
        let p = sgi::program(w, h, &o).unwrap();
        let mut m = run_soft(&p.program, &inputs);
        let noise = m.read(Target::Texture(p.textures.noise)).unwrap();
        let model = PaperModel::new(o.format, LatticeTables::default(), WeightScale::Fracshift)
            .with_interp(interp);
        let expected: Vec<f64> = (0..(w * h) as usize)
            .map(|i| model.eval_codes(codes(&inputs, i)))
            .collect();
        let e =
            mpnoise::accuracy::LsbError::measure(&noise.channel(0).unwrap(), &expected).unwrap();
        eprintln!(
            "SGI {interp:?}: {} passes, rms {:.3} LSB, max {:.2} LSB",
            p.program.passes(),
            e.rms,
            e.max
        );
        errors.push((p.program.passes(), e));
    }
    // The conclusion's "four extra passes", per axis.
    assert_eq!(errors[1].0, errors[0].0 + 12);
    // The x4 scale amplifies the rounding of SCURVE/4, but the error stays within a
    // few LSB of the cubic model.
    assert!(
        errors[1].1.max < 6.0 && errors[1].1.rms < 1.5,
        "{:?}",
        errors[1].1
    );
}

#[test]
fn tabulated_combiners_equal_the_per_texel_model() {
    for (bf, interp) in [
        (4u32, Interp::Linear),
        (2, Interp::Cubic),
        (6, Interp::Linear),
    ] {
        let o = CombinerOptions {
            format: FixedPoint::new(bf).unwrap(),
            interp,
            ..CombinerOptions::default()
        };
        let (w, h) = (256u32, 4u32);
        let c = combiner::program(w, h, &o).unwrap();
        let mut inputs = sgi::slice_inputs(w, h, 200).unwrap().to_vec();
        if bf == 6 {
            // Colour inputs, R, G and B different: not the grey shortcut.
            let mut rng = mpnoise::lattice::Drand48::new(5);
            inputs = (0..3)
                .map(|_| {
                    let bytes = (0..w * h * 4).map(|_| (rng.next_f64() * 256.0) as u8);
                    Image::new(w, h, bytes.collect()).unwrap()
                })
                .collect();
        }
        let ins = [&inputs[0], &inputs[1], &inputs[2]];
        // Tables for every setup; the default machine makes them only for the setups
        // drawn over enough texels (the test below), and evaluates the rest per texel.
        let mut fast = SoftMachine::new().tabulate_combiners_from(0);
        let mut plain = SoftMachine::new();
        let mut slow = SoftMachine::new().per_texel(true);
        for m in [&mut fast, &mut plain, &mut slow] {
            m.run(&c.program, &ins).unwrap();
        }
        assert!(
            fast.memory_bytes() > slow.memory_bytes(),
            "b_f {bf}: no tables made"
        );
        common::assert_same_textures(&c.program, &mut fast, &mut slow, &format!("b_f {bf}"));
        common::assert_same_textures(&c.program, &mut plain, &mut slow, &format!("b_f {bf}"));
    }
}

/// The soft machine tabulates a setup in its first run only where its draws cover
/// 65 536 texels in all, and in every later run: a product of two textures drawn 255
/// times at 16x16 is evaluated per texel (no tables held) in the first run and
/// tabulated in the second, drawn 256 times it is tabulated in the first; every run
/// gives the per-texel bytes.
#[test]
fn a_setup_is_tabulated_only_over_enough_texels() {
    use mpnoise::pass::combiner::{Combiner, FinalCombiner, Input, Portion, Reg, Stage};
    use mpnoise::pass::{Blend, Program, Recorder};
    let product = Combiner {
        stages: vec![Stage {
            rgb: Portion::product(
                Input::rgb(Reg::Texture0),
                Input::rgb(Reg::Texture1),
                Reg::Spare0,
            ),
            ..Stage::default()
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0),
        ..Combiner::default()
    };
    let images: Vec<Image> = (0..2u32)
        .map(|k| {
            Image::new(
                16,
                16,
                (0..1024u32)
                    .map(|i| (i * (37 + 2 * k) % 256) as u8)
                    .collect(),
            )
            .unwrap()
        })
        .collect();
    for (draws, tabulated) in [(255, false), (256, true)] {
        let mut p = Program::new(16, 16);
        let (a, b) = (p.input("a"), p.input("b"));
        let s = p.texture("s");
        let k = p.combiner(product.clone());
        let mut r = Recorder::new(&mut p);
        r.blend(Blend::Add);
        for _ in 0..draws {
            r.blend2tex(k, a, Some(b));
        }
        r.savetex(s);
        p.output(s);
        let refs = [&images[0], &images[1]];
        let mut plain = SoftMachine::new();
        let mut slow = SoftMachine::new().per_texel(true);
        slow.run(&p, &refs).unwrap();
        for run in [1, 2, 3] {
            plain.run(&p, &refs).unwrap();
            let tables = plain.memory_bytes() > slow.memory_bytes();
            assert_eq!(tables, tabulated || run > 1, "{draws} draws, run {run}");
            let what = format!("{draws} draws, run {run}");
            common::assert_same_textures(&p, &mut plain, &mut slow, &what);
        }
    }
}

#[test]
fn eight_stages_pack_the_same_arithmetic_into_fewer_passes() {
    use mpnoise::reference::BitOrder;
    for bf in [4u32, 3, 2] {
        let format = FixedPoint::new(bf).unwrap();
        let o = CombinerOptions {
            format,
            stages: 8,
            ..CombinerOptions::default()
        };
        let (w, h) = (256u32, 64u32);
        let c8 = combiner::program(w, h, &o).unwrap();
        let c2 = combiner::program(
            w,
            h,
            &CombinerOptions {
                stages: 2,
                ..o.clone()
            },
        )
        .unwrap();
        let p8 = &c8.program;
        eprintln!(
            "b_f {bf}: eight stages {} passes {} saves; two stages {} passes {} saves",
            p8.passes(),
            p8.copies(),
            c2.program.passes(),
            c2.program.copies()
        );
        assert!(p8.combiners().iter().all(|c| c.validate(8).is_ok()));
        assert!(p8.combiners().iter().any(|c| c.validate(2).is_err()));
        assert!(p8.passes() * 3 < c2.program.passes());
        let inputs = sgi::slice_inputs(w, h, 5 << bf).unwrap();
        let mut m8 = run_soft(p8, &inputs);
        let mut m2 = run_soft(&c2.program, &inputs);
        // The decomposition is the same bytes; the second randomization too, given the
        // same tex_corran; the first randomization blends in another order, which the
        // model follows to within the 8-bit rounding.
        for (a, b) in [
            (c8.textures.int, c2.textures.int),
            (c8.textures.int_succ, c2.textures.int_succ),
            (c8.textures.weight, c2.textures.weight),
        ]
        .iter()
        .flat_map(|(x, y)| x.iter().zip(y.iter()))
        {
            let x = m8.read(Target::Texture(*a)).unwrap().channel(0).unwrap();
            let y = m2.read(Target::Texture(*b)).unwrap().channel(0).unwrap();
            assert_eq!(x, y, "b_f {bf}");
        }
        let model = CombinerModel::new(format, CombinerTables::default(), Interp::Linear)
            .with_order(BitOrder::AxisMajor);
        let what = format!("eight stages, b_f {bf}");
        assert_corran_is_the_models(&mut m8, &c8, &inputs, &model, format, &what);
        let noise = m8.read(Target::Texture(c8.textures.noise)).unwrap();
        assert_near_model(&judge(&noise, &inputs, &model), &what);
    }
}

#[test]
fn eight_stages_gpu_equals_soft() {
    let options: Vec<CombinerOptions> = [4u32, 2]
        .into_iter()
        .map(|bf| CombinerOptions {
            format: FixedPoint::new(bf).unwrap(),
            stages: 8,
            ..CombinerOptions::default()
        })
        .collect();
    assert_gpu_equals_soft(&options, 99);
}

#[test]
fn the_cubic_weights_amplified_by_four_stay_within_a_few_lsb() {
    // The hard case of the x4 scale: SCURVE(u)/4 is rounded to a byte, then scaled by 4,
    // so its rounding grows fourfold. Every fraction code at every split, against
    // 255 SCURVE(f / (2^b_f - 1)): within 4 LSB, four times the about 1 LSB that the
    // chain of roundings before the scale can reach.
    for bf in 1..=8u32 {
        let o = sgi::SgiOptions {
            format: FixedPoint::new(bf).unwrap(),
            interp: Interp::Cubic,
            ..sgi::SgiOptions::default()
        };
        let (w, h) = (256u32, 1u32);
        let p = sgi::program(w, h, &o).unwrap();
        let inputs = sgi::slice_inputs(w, h, 0).unwrap();
        let mut m = run_soft(&p.program, &inputs);
        let weights = m.read(Target::Texture(p.textures.weight[0])).unwrap();
        let f = o.format;
        let mut worst = 0f64;
        for code in 0..=255u8 {
            let u = f64::from(f.frac_part(code)) / f64::from(f.frac_mask());
            let want = 255.0 * Interp::Cubic.weight(u);
            let e = (f64::from(weights.rgba()[4 * usize::from(code)]) - want).abs();
            worst = worst.max(e);
        }
        eprintln!("b_f {bf}: cubic weight max error {worst:.2} LSB");
        assert!(worst <= 4.0, "b_f {bf}: {worst}");
    }
}
