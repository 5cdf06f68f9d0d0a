//! The SGI program (section 4): GPU = soft byte for byte, integer parts exact, the
//! error against the f64 model, and the rounding hard case.

use crate::common;

use mpnoise::accuracy::LsbError;
use mpnoise::gpu::{GpuMachine, GpuOptions, PassGrouping};
use mpnoise::lattice::{LatticeTables, WeightScale};
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::Image;
use mpnoise::programs::sgi::{self, SgiOptions, SgiProgram, ShiftRounding};
use mpnoise::reference::PaperModel;
use mpnoise::FixedPoint;

fn options(frac_bits: u32, weights: WeightScale, rounding: ShiftRounding) -> SgiOptions {
    SgiOptions {
        format: FixedPoint::new(frac_bits).unwrap(),
        tables: LatticeTables::default(),
        weights,
        rounding,
        fold_transfers: false,
        share_lookups: false,
        interp: Default::default(),
        hash: Default::default(),
        accumulate: Default::default(),
    }
}

fn run(m: &mut dyn Machine, p: &SgiProgram, inputs: &[Image; 3]) {
    let refs: Vec<&Image> = inputs.iter().collect();
    m.run(&p.program, &refs).unwrap();
}

/// The expected noise of a slice from the f64 model.
fn model_slice(o: &SgiOptions, w: u32, h: u32, r_code: u8) -> Vec<f64> {
    let m = PaperModel::new(o.format, o.tables.clone(), o.weights);
    (0..w * h)
        .map(|i| m.eval_codes([(i % w) as u8, (i / w) as u8, r_code]))
        .collect()
}

#[test]
fn counts_of_the_program_as_written() {
    let p = sgi::program(256, 256, &SgiOptions::default()).unwrap();
    assert_eq!(p.program.passes(), 131);
    assert_eq!(p.program.copies(), 39);
    p.program.validate().unwrap();
}

#[test]
fn marks_show_what_they_name() {
    let (w, h) = (64, 64);
    let o = SgiOptions::default();
    let p = sgi::program(w, h, &o).unwrap();
    let model = PaperModel::new(o.format, o.tables.clone(), o.weights);
    let inputs = sgi::slice_inputs(w, h, 8).unwrap();
    let refs = [&inputs[0], &inputs[1], &inputs[2]];
    let mut soft = SoftMachine::new();
    let mut last = 0;
    for k in 0..8u32 {
        for stage in ["sum", "random", "weighted_st", "weighted"] {
            let at = p
                .mark(&format!("corner{k}/{stage}"))
                .unwrap_or_else(|e| panic!("corner{k}/{stage}: {e}"));
            assert!(at > last, "marks in program order");
            last = at;
        }
        // After nran the framebuffer holds corner k's lattice value: exact, per cell.
        soft.run(
            &p.program
                .prefix(p.mark(&format!("corner{k}/random")).unwrap()),
            &refs,
        )
        .unwrap();
        let fb = soft.read(Target::Framebuffer).unwrap().channel(0).unwrap();
        for (i, &v) in fb.iter().enumerate() {
            let (lattice, _) = model.corner(k, [(i % w as usize) as u8, (i / w as usize) as u8, 8]);
            assert_eq!(
                f64::from(v),
                (lattice * 255.0).round(),
                "corner {k} texel {i}"
            );
        }
        // After the s and t weights, at a lattice point (both fractions 0) corner 0
        // keeps its whole value and corners with a successor in s or t have none.
        let random = fb;
        let at = p.mark(&format!("corner{k}/weighted_st")).unwrap();
        soft.run(&p.program.prefix(at), &refs).unwrap();
        let fb = soft.read(Target::Framebuffer).unwrap().channel(0).unwrap();
        for (i, (&v, &r)) in fb.iter().zip(&random).enumerate() {
            if i.is_multiple_of(16) && (i / w as usize).is_multiple_of(16) {
                assert_eq!(v, if k & 3 == 0 { r } else { 0 }, "corner {k} texel {i}");
            }
        }
    }
}

/// Every texture and the framebuffer of `p`, on the GPU and on the soft twin.
fn assert_same_bytes(
    gpu: &mut dyn Machine,
    soft: &mut SoftMachine,
    p: &SgiProgram,
    inputs: &[Image; 3],
    what: &str,
) {
    run(gpu, p, inputs);
    run(soft, p, inputs);
    for (i, t) in p.program.textures().iter().enumerate() {
        let id = mpnoise::pass::TexId(i as u16);
        let (g, s) = (
            gpu.read(Target::Texture(id)).unwrap(),
            soft.read(Target::Texture(id)).unwrap(),
        );
        let diff = g
            .rgba()
            .iter()
            .zip(s.rgba())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(diff, 0, "{what}: {} differs in {diff} bytes", t.name);
    }
    assert_eq!(
        gpu.read(Target::Framebuffer).unwrap(),
        soft.read(Target::Framebuffer).unwrap(),
        "{what}: framebuffer"
    );
}

#[test]
fn gpu_equals_soft_byte_for_byte() {
    for ctx in common::gpus() {
        gpu_equals_soft(&ctx);
    }
}

fn gpu_equals_soft(ctx: &mpnoise::gpu::Context) {
    let mut merged = GpuMachine::new(ctx).unwrap();
    let literal = GpuOptions {
        grouping: PassGrouping::OnePerOp,
        ..GpuOptions::default()
    };
    let mut one_per_op = GpuMachine::with_options(ctx, literal).unwrap();
    let mut soft = common::twin(ctx);
    let cases = [
        (
            4,
            WeightScale::Fracshift,
            ShiftRounding::Margin,
            256,
            256,
            8u8,
        ),
        (4, WeightScale::Exact, ShiftRounding::Paper, 256, 256, 77),
        (0, WeightScale::Fracshift, ShiftRounding::Margin, 64, 40, 3),
        (3, WeightScale::Fracshift, ShiftRounding::Zero, 37, 5, 200),
        (8, WeightScale::Exact, ShiftRounding::Margin, 256, 3, 255),
        (5, WeightScale::Fracshift, ShiftRounding::Paper, 300, 7, 31),
    ];
    for (n, (bf, weights, rounding, w, h, r)) in cases.into_iter().enumerate() {
        let o = options(bf, weights, rounding);
        let p = sgi::program(w, h, &o).unwrap();
        let inputs = sgi::slice_inputs(w, h, r).unwrap();
        // Both pass groupings, alternating, against the soft machine.
        let gpu = if n % 3 == 0 {
            &mut one_per_op
        } else {
            &mut merged
        };
        let what = format!(
            "{} b_f {bf} {weights:?} {rounding:?} {w}x{h} r {r}",
            common::name(ctx)
        );
        assert_same_bytes(gpu, &mut soft, &p, &inputs, &what);
    }
    // The folded and shared variants at every split, with the paper's bias too.
    for f in FixedPoint::all() {
        for (fold, share) in [(true, false), (false, true), (true, true)] {
            let rounding = if f.frac_bits() % 2 == 0 {
                ShiftRounding::Margin
            } else {
                ShiftRounding::Paper
            };
            let mut o = options(f.frac_bits(), WeightScale::Fracshift, rounding);
            o.fold_transfers = fold;
            o.share_lookups = share;
            let (w, h) = (64, 16);
            let p = sgi::program(w, h, &o).unwrap();
            let r = (37 * f.frac_bits() + 5) as u8;
            let inputs = sgi::slice_inputs(w, h, r).unwrap();
            let what = format!(
                "{} b_f {} fold {fold} share {share} r {r}",
                common::name(ctx),
                f.frac_bits()
            );
            assert_same_bytes(&mut merged, &mut soft, &p, &inputs, &what);
        }
    }
    // Merging draws into render passes leaves 80 wgpu render passes of the 131, where
    // the adapter's rules allow it (softpipe's do not: a pass per draw there).
    let p = sgi::program(16, 16, &SgiOptions::default()).unwrap();
    let inputs = sgi::slice_inputs(16, 16, 3).unwrap();
    run(&mut merged, &p, &inputs);
    run(&mut one_per_op, &p, &inputs);
    assert_eq!(one_per_op.render_passes(), 131);
    let rules = ctx.probe().unwrap().rules.unwrap();
    let want = if rules.merge_draws { 80 } else { 131 };
    assert_eq!(merged.render_passes(), want);
    let noise = Target::Texture(p.textures.noise);
    assert_eq!(merged.read(noise).unwrap(), one_per_op.read(noise).unwrap());
}

#[test]
fn the_per_texel_path_gives_the_tables_bytes() {
    // Every rule set, every split: the soft machine evaluating each draw texel by
    // texel (the path draws over two textures will take) on one thread equals its
    // table path on three.
    for (name, rules) in mpnoise::rules::Rules::known() {
        for f in FixedPoint::all() {
            let o = options(f.frac_bits(), WeightScale::Fracshift, ShiftRounding::Paper);
            // Ten tiles of 1024 texels, split between the three threads.
            let p = sgi::program(256, 40, &o).unwrap();
            let inputs = sgi::slice_inputs(256, 40, 200).unwrap();
            let mut tables = SoftMachine::with_rules(rules).threads(3);
            let mut texels = SoftMachine::with_rules(rules).per_texel(true).threads(1);
            assert_same_bytes(
                &mut texels,
                &mut tables,
                &p,
                &inputs,
                &format!("{name} b_f {}", f.frac_bits()),
            );
        }
    }
}

#[test]
fn folding_transfers_keeps_every_byte() {
    let mut soft = SoftMachine::new();
    for f in FixedPoint::all() {
        for weights in [WeightScale::Fracshift, WeightScale::Exact] {
            let plain = options(f.frac_bits(), weights, ShiftRounding::Margin);
            let folded = SgiOptions {
                fold_transfers: true,
                ..plain.clone()
            };
            let (a, b) = (
                sgi::program(96, 17, &plain).unwrap(),
                sgi::program(96, 17, &folded).unwrap(),
            );
            // Where a transfer is the identity (the shift at b_f = 0, fracshift at
            // b_f = 8) its savetex needs no CopyPixels, so the counts vary with b_f.
            assert!(b.program.passes() + 27 <= a.program.passes());
            if f.frac_bits() == 4 {
                assert_eq!((a.program.passes(), b.program.passes()), (131, 101));
            }
            assert_eq!(a.program.copies(), b.program.copies());
            for r in [0u8, 9, 130] {
                let inputs = sgi::slice_inputs(96, 17, r).unwrap();
                let mut outs = Vec::new();
                for p in [&a, &b] {
                    run(&mut soft, p, &inputs);
                    outs.push(
                        (0..p.program.textures().len())
                            .map(|i| {
                                soft.read(Target::Texture(mpnoise::pass::TexId(i as u16)))
                                    .unwrap()
                            })
                            .collect::<Vec<_>>(),
                    );
                }
                assert_eq!(outs[0], outs[1], "b_f {} {weights:?} r {r}", f.frac_bits());
            }
            // The marks still point at the same framebuffers.
            for (name, _) in &a.marks {
                let inputs = sgi::slice_inputs(96, 17, 9).unwrap();
                let refs = [&inputs[0], &inputs[1], &inputs[2]];
                soft.run(&a.program.prefix(a.mark(name).unwrap()), &refs)
                    .unwrap();
                let fa = soft.read(Target::Framebuffer).unwrap();
                soft.run(&b.program.prefix(b.mark(name).unwrap()), &refs)
                    .unwrap();
                assert_eq!(fa, soft.read(Target::Framebuffer).unwrap(), "{name}");
            }
        }
    }
}

#[test]
fn shared_lookups_give_the_same_noise() {
    let mut soft = SoftMachine::new();
    for f in FixedPoint::all() {
        let plain = options(f.frac_bits(), WeightScale::Fracshift, ShiftRounding::Margin);
        let variants = [
            SgiOptions {
                share_lookups: true,
                ..plain.clone()
            },
            SgiOptions {
                share_lookups: true,
                fold_transfers: true,
                ..plain.clone()
            },
        ];
        let base = sgi::program(80, 9, &plain).unwrap();
        for o in &variants {
            let p = sgi::program(80, 9, o).unwrap();
            assert!(p.program.passes() + 18 <= base.program.passes());
            assert_eq!(p.program.copies() + 18, base.program.copies());
            if f.frac_bits() == 4 {
                let want = if o.fold_transfers { (83, 21) } else { (95, 21) };
                assert_eq!((p.program.passes(), p.program.copies()), want);
            }
            for r in [0u8, 7, 255] {
                let inputs = sgi::slice_inputs(80, 9, r).unwrap();
                run(&mut soft, &base, &inputs);
                let want = soft.read(Target::Texture(base.textures.noise)).unwrap();
                run(&mut soft, &p, &inputs);
                assert_eq!(
                    soft.read(Target::Texture(p.textures.noise)).unwrap(),
                    want,
                    "b_f {} r {r}",
                    f.frac_bits()
                );
            }
        }
    }
}

#[test]
fn integer_parts_are_exact_for_every_input_and_split() {
    let mut soft = SoftMachine::new();
    for f in FixedPoint::all() {
        let o = options(f.frac_bits(), WeightScale::Fracshift, ShiftRounding::Margin);
        // All 256 codes along s, t and r alike.
        let p = sgi::program(256, 1, &o).unwrap();
        let codes: Vec<u8> = (0..=255).collect();
        let img = Image::luminance(256, 1, &codes).unwrap();
        soft.run(&p.program, &[&img, &img, &img]).unwrap();
        for a in 0..3 {
            let int = soft
                .read(Target::Texture(p.textures.int[a]))
                .unwrap()
                .channel(0)
                .unwrap();
            let weight = soft
                .read(Target::Texture(p.textures.weight[a]))
                .unwrap()
                .channel(0)
                .unwrap();
            for c in 0..=255u8 {
                assert_eq!(
                    int[c as usize],
                    f.int_part(c),
                    "b_f {} axis {a} code {c}",
                    f.frac_bits()
                );
                // The weight: the fraction times fracshift, to the nearest byte.
                let want = if f.frac_bits() == 0 {
                    0
                } else {
                    (f64::from(f.frac_part(c)) * 255.0 / f64::from(f.frac_mask())).round() as u8
                };
                assert_eq!(
                    weight[c as usize],
                    want,
                    "b_f {} axis {a} code {c}",
                    f.frac_bits()
                );
            }
        }
    }
}

#[test]
fn the_papers_rounding_recipe_and_what_it_breaks() {
    let mut soft = SoftMachine::new();
    let codes: Vec<u8> = (0..=255).collect();
    let img = Image::luminance(256, 1, &codes).unwrap();
    let mut total_wrong = 0;
    for f in FixedPoint::all() {
        let o = options(f.frac_bits(), WeightScale::Fracshift, ShiftRounding::Paper);
        let p = sgi::program(256, 1, &o).unwrap();
        soft.run(&p.program, &[&img, &img, &img]).unwrap();
        let int = soft
            .read(Target::Texture(p.textures.int[0]))
            .unwrap()
            .channel(0)
            .unwrap();
        let wrong: Vec<u8> = (0..=255u8)
            .filter(|&c| int[c as usize] != f.int_part(c))
            .collect();
        println!(
            "b_f = {}: the paper's -0.5/255 bias gets {} of 256 integer parts wrong: {wrong:?}",
            f.frac_bits(),
            wrong.len()
        );
        // Every wrong one sits on a tie: a zero fraction, rounded down to the even integer below.
        for &c in &wrong {
            assert_eq!(f.frac_part(c), 0, "b_f {} code {c}", f.frac_bits());
            assert_eq!(int[c as usize] + 1, f.int_part(c));
        }
        total_wrong += wrong.len();
    }
    assert!(total_wrong > 0, "the recipe was expected to break on ties");

    // Does the final noise differ because of them? A wrong floor leaves the fraction
    // 2^b_f, whose weight saturates to 1 on the successor corner, which is the right
    // lattice point: the bytes are identical. Only at b_f = 0 (no fraction to absorb
    // it, the weight scale is 0) does the noise change.
    let (w, h) = (256, 64);
    for f in FixedPoint::all() {
        let mut out = Vec::new();
        for rounding in [ShiftRounding::Margin, ShiftRounding::Paper] {
            let o = options(f.frac_bits(), WeightScale::Fracshift, rounding);
            let p = sgi::program(w, h, &o).unwrap();
            let mut noise = Vec::new();
            // r codes on ties (multiples of 16 at b_f = 4) and off them.
            for r in [16u8, 80, 1, 128, 255] {
                run(&mut soft, &p, &sgi::slice_inputs(w, h, r).unwrap());
                noise.extend(
                    soft.read(Target::Texture(p.textures.noise))
                        .unwrap()
                        .channel(0)
                        .unwrap(),
                );
            }
            out.push(noise);
        }
        let differing = out[0].iter().zip(&out[1]).filter(|(a, b)| a != b).count();
        println!("b_f = {}: {differing} of {} noise bytes differ between the margin and the paper's bias", f.frac_bits(), out[0].len());
        if f.frac_bits() == 0 {
            assert!(differing > 0);
        } else {
            assert_eq!(differing, 0, "b_f = {}", f.frac_bits());
        }
    }
}

#[test]
fn error_against_the_model_at_bf4_for_every_r() {
    let mut soft = SoftMachine::new();
    let o = options(4, WeightScale::Fracshift, ShiftRounding::Margin);
    let (w, h) = (256, 256);
    let p = sgi::program(w, h, &o).unwrap();
    let mut all = LsbError::default();
    let mut over = Vec::new();
    for r in 0..=255u8 {
        let inputs = sgi::slice_inputs(w, h, r).unwrap();
        run(&mut soft, &p, &inputs);
        let noise = soft
            .read(Target::Texture(p.textures.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        let e = LsbError::measure(&noise, &model_slice(&o, w, h, r)).unwrap();
        // RMS within 1 LSB at every r.
        assert!(e.rms <= 1.0, "r code {r}: rms {}", e.rms);
        if e.max > 4.0 {
            over.push((r, e.max));
        }
        // Where r has no fraction, its weights are exact and only two of the three
        // modulates round: within 4 LSB.
        if r % 16 == 0 {
            assert!(e.max <= 4.0, "r code {r}: max {}", e.max);
        }
        all.merge(&e);
    }
    println!(
        "SGI vs PaperModel, b_f = 4, fracshift, 256 slices of 256x256: rms {:.4} LSB, max {:.3} LSB, mean {:+.4} LSB; histogram {}",
        all.rms, all.max, all.mean, all.histogram_line()
    );
    println!(
        "{} of 256 r codes have a texel beyond 4 LSB: {over:?}",
        over.len()
    );
    // 24 roundings to nearest per texel: beyond 4 LSB is a tail event, and nothing is
    // beyond 5.
    let beyond4: usize = all
        .histogram
        .iter()
        .filter(|(k, _)| k.abs() > 4)
        .map(|(_, v)| v)
        .sum();
    assert!(all.max < 5.0, "max {}", all.max);
    assert!(
        (beyond4 as f64) < 1e-5 * all.count as f64,
        "{beyond4} samples beyond 4.5 LSB"
    );
    assert!(all.mean.abs() < 0.01, "bias {}", all.mean);
}

#[test]
fn coordinates_wrap_at_256_codes() {
    // A 520-wide slice: column x + 256 holds the code of column x, so the noise repeats,
    // and the model (which wraps coordinates the same way) still agrees.
    let o = SgiOptions::default();
    let (w, h) = (520, 3);
    let p = sgi::program(w, h, &o).unwrap();
    let inputs = sgi::slice_inputs(w, h, 40).unwrap();
    let mut soft = SoftMachine::new();
    run(&mut soft, &p, &inputs);
    let noise = soft
        .read(Target::Texture(p.textures.noise))
        .unwrap()
        .channel(0)
        .unwrap();
    for y in 0..h as usize {
        for x in 0..(w as usize - 256) {
            assert_eq!(
                noise[y * w as usize + x],
                noise[y * w as usize + x + 256],
                "({x}, {y})"
            );
        }
    }
    let model = PaperModel::new(o.format, o.tables.clone(), o.weights);
    let expected: Vec<f64> = (0..w * h)
        .map(|i| {
            let s = f64::from(i % w) / 16.0;
            let t = f64::from(i / w) / 16.0;
            model.eval(glam::DVec3::new(s, t, 2.5)).unwrap()
        })
        .collect();
    let e = LsbError::measure(&noise, &expected).unwrap();
    assert!(e.max <= 4.0 && e.rms <= 1.0, "{e:?}");
}

/// The SGI program's 8-bit arithmetic written out per texel, independently of the
/// machines, with every product rounded to the nearest byte.
fn sgi_per_texel_exact(model: &PaperModel, codes: [u8; 3]) -> u8 {
    let mul = |a: u32, b: u32| -> u32 { (a * b + 127) / 255 };
    let d = codes.map(|c| model.decompose(c));
    // fracshift at b_f = 4 is exactly 17: the weight byte is 17 * fraction.
    let w = d.map(|d| 17 * u32::from(d.frac));
    let mut noise = 0u32;
    for k in 0..8 {
        let hi = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        let idx: Vec<u8> = (0..3)
            .map(|a| if hi[a] { d[a].succ } else { d[a].int })
            .collect();
        let mut v = u32::from(model.tables().lattice_code(idx[0], idx[1], idx[2]));
        for a in 0..3 {
            v = mul(v, if hi[a] { w[a] } else { 255 - w[a] });
        }
        noise = (noise + v).min(255);
    }
    noise as u8
}

#[test]
fn the_error_is_the_algorithms_not_the_drivers() {
    // Every noise byte of the soft machine under the drivers' rules (lavapipe's and
    // softpipe's) equals the same arithmetic with exactly rounded products: llvmpipe's
    // approximate `/ 255` never bites here, so the error against the model is the
    // algorithm's own 8-bit limit.
    use mpnoise::rules::Rules;
    let o = options(4, WeightScale::Fracshift, ShiftRounding::Margin);
    let model = PaperModel::new(o.format, o.tables.clone(), o.weights);
    let (w, h) = (256, 256);
    let p = sgi::program(w, h, &o).unwrap();
    for (rules, r) in [Rules::LAVAPIPE, Rules::SOFTPIPE]
        .into_iter()
        .flat_map(|rules| (0..=255u8).step_by(5).map(move |r| (rules, r)))
    {
        let mut soft = SoftMachine::with_rules(rules);
        run(&mut soft, &p, &sgi::slice_inputs(w, h, r).unwrap());
        let noise = soft
            .read(Target::Texture(p.textures.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        for (i, &b) in noise.iter().enumerate() {
            let codes = [(i % w as usize) as u8, (i / w as usize) as u8, r];
            assert_eq!(
                b,
                sgi_per_texel_exact(&model, codes),
                "{rules} r {r} codes {codes:?}"
            );
        }
    }
}

#[test]
fn the_rule_sets_agree_on_the_noise_where_no_tie_reaches_it() {
    // At b_f = 4 the SGI program meets neither llvmpipe's 24 inexact products nor a
    // store tie, so every known rule set gives the same noise (the README's claim);
    // at b_f = 0 the paper's shift bias lands every code on a tie, and a store that
    // rounds half up gets every integer part right where half-to-even does not.
    use mpnoise::rules::Rules;
    let (w, h) = (256, 256);
    for (bf, rounding) in [(4, ShiftRounding::Margin), (4, ShiftRounding::Paper)] {
        let o = options(bf, WeightScale::Fracshift, rounding);
        let p = sgi::program(w, h, &o).unwrap();
        // Every r code: every slice of the 8-bit lattice.
        for r in 0..=255u8 {
            let inputs = sgi::slice_inputs(w, h, r).unwrap();
            let mut outs = Vec::new();
            for (_, rules) in Rules::known() {
                let mut m = SoftMachine::with_rules(rules);
                run(&mut m, &p, &inputs);
                outs.push(m.read(Target::Texture(p.textures.noise)).unwrap());
            }
            assert!(
                outs.windows(2).all(|w| w[0] == w[1]),
                "b_f {bf} {rounding:?} r {r}"
            );
        }
    }
    let codes: Vec<u8> = (0..=255).collect();
    let img = Image::luminance(256, 1, &codes).unwrap();
    let o = options(0, WeightScale::Fracshift, ShiftRounding::Paper);
    let p = sgi::program(256, 1, &o).unwrap();
    let mut wrong = Vec::new();
    for rules in [Rules::LAVAPIPE, Rules::EXACT, Rules::HALF_UP] {
        let mut m = SoftMachine::with_rules(rules);
        m.run(&p.program, &[&img, &img, &img]).unwrap();
        let int = m
            .read(Target::Texture(p.textures.int[0]))
            .unwrap()
            .channel(0)
            .unwrap();
        wrong.push(codes.iter().zip(&int).filter(|(c, i)| c != i).count());
    }
    assert_eq!(wrong[2], 0, "half-up gets every integer part right");
    assert!(wrong[0] > 0 && wrong[1] > 0, "{wrong:?}");
}
