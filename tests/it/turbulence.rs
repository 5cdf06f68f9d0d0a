//! 1/f^beta sums (`programs::turbulence`): the model's octaves, the program's
//! coordinates and bytes, its error per octave count, and where more octaves stop
//! helping.

use mpnoise::accuracy::LsbError;
use mpnoise::lattice::{LatticeTables, Octaves, Sum, WeightScale};
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::Op;
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::programs::turbulence::{self, TurbulenceOptions};
use mpnoise::programs::{Accumulate, NoiseProgram};
use mpnoise::reference::PaperModel;
use mpnoise::rules::Rules;
use mpnoise::slice::{Method, ProgramOptions};
use mpnoise::ProgramError;
use mpnoise::{Error, FixedPoint, Noise};

#[test]
fn octave_weights_and_codes() {
    for beta in [0.0, 0.5, 1.0, 2.0] {
        for count in 1..=8 {
            let o = Octaves {
                count,
                beta,
                sum: Sum::Fbm,
            };
            let w = o.weights().unwrap();
            assert_eq!(w.len(), count as usize);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for pair in w.windows(2) {
                assert!((pair[1] / pair[0] - (-beta).exp2()).abs() < 1e-12);
            }
        }
    }
    // Wrap-around, not a clamp.
    assert_eq!(Octaves::code(200, 1), 144);
    assert_eq!(Octaves::code(0x81, 7), 0x80);
    assert!(matches!(
        Octaves {
            count: 0,
            ..Octaves::default()
        }
        .validate(),
        Err(Error::Program(ProgramError::InvalidOctaves { .. }))
    ));
    assert!(matches!(
        Octaves {
            count: 9,
            ..Octaves::default()
        }
        .validate(),
        Err(Error::Program(ProgramError::InvalidOctaves { .. }))
    ));
    assert!(matches!(
        Octaves {
            beta: -1.0,
            ..Octaves::default()
        }
        .validate(),
        Err(Error::Program(ProgramError::InvalidBeta { .. }))
    ));
}

#[test]
fn the_model_sums_octaves_of_the_single_noise() {
    let model = PaperModel::new(
        FixedPoint::default(),
        LatticeTables::default(),
        WeightScale::Fracshift,
    );
    let one = Octaves::default();
    for codes in [[0u8, 0, 0], [17, 200, 3], [255, 128, 77]] {
        assert_eq!(model.eval_octaves(codes, &one), model.eval_codes(codes));
        let two = Octaves {
            count: 2,
            beta: 1.0,
            sum: Sum::Turbulence,
        };
        let n0 = model.eval_codes(codes);
        let n1 = model.eval_codes(codes.map(|c| c.wrapping_mul(2)));
        let want = (2.0 * (2.0 * n0 - 1.0).abs() + (2.0 * n1 - 1.0).abs()) / 3.0;
        assert!((model.eval_octaves(codes, &two) - want).abs() < 1e-12);
    }
}

#[test]
fn one_octave_of_fbm_is_the_sgi_program_and_octaves_scale_with_wrap() {
    let (w, h) = (256, 4);
    let noise = SgiOptions::default();
    let inputs = sgi::slice_inputs(w, h, 77).unwrap();
    let refs: Vec<_> = inputs.iter().collect();
    let mut soft = SoftMachine::with_rules(Rules::LAVAPIPE);
    let p = sgi::program(w, h, &noise).unwrap();
    soft.run(&p.program, &refs).unwrap();
    let want = soft.read(Target::Texture(p.textures.noise)).unwrap();
    let o = TurbulenceOptions {
        noise: noise.clone(),
        octaves: Octaves::default(),
        band_limit: None,
    };
    let t = turbulence::program(w, h, &o).unwrap();
    soft.run(&t.program, &refs).unwrap();
    assert_eq!(soft.read(Target::Texture(t.textures.sum)).unwrap(), want);
    // Three octaves: the last octave's coordinates are the codes times 4, wrapped.
    let o = TurbulenceOptions {
        noise,
        octaves: Octaves {
            count: 3,
            beta: 1.0,
            sum: Sum::Fbm,
        },
        band_limit: None,
    };
    let t = turbulence::program(w, h, &o).unwrap();
    soft.run(&t.program, &refs).unwrap();
    let s = soft
        .read(Target::Texture(t.textures.octave_coords[0]))
        .unwrap()
        .channel(0)
        .unwrap();
    let want: Vec<u8> = (0..w * h)
        .map(|i| Octaves::code((i % w) as u8, 2))
        .collect();
    assert_eq!(s, want);
    assert_eq!(t.octave_ends.len(), 3);
}

/// Per octave count, the error of the 8-bit sum against its own model and against
/// the 8-octave model it approaches (the numbers `examples/octaves.rs` prints).
fn errors(sum: Sum, beta: f64) -> Vec<(LsbError, LsbError)> {
    let (size, r) = (128u32, 0.3);
    let rules = Rules::LAVAPIPE;
    let mut m = FusedMachine::with_rules(rules);
    let format = FixedPoint::default();
    let model = PaperModel::new(format, LatticeTables::default(), WeightScale::Fracshift);
    let rc = format.encode_wrapping(r).unwrap();
    let limit = Octaves {
        count: 8,
        beta,
        sum,
    };
    let expected: Vec<f64> = (0..size * size)
        .map(|i| model.eval_octaves([(i % size) as u8, (i / size) as u8, rc], &limit))
        .collect();
    (1..=8)
        .map(|k| {
            let out = Noise::sgi()
                .octaves(k)
                .beta(beta)
                .sum(sum)
                .render_on(&mut m, Some(&rules), size, size, r)
                .unwrap();
            (
                out.error,
                LsbError::measure(&out.slice.grey, &expected).unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_rounding_of_k_octaves_accumulates_and_the_sum_stops_improving() {
    // Turbulence doubles the noise's error (|2n - 1|).
    for (sum, bound, max) in [(Sum::Fbm, 1.0, 6.5), (Sum::Turbulence, 2.1, 9.6)] {
        for beta in [1.0, 2.0] {
            let e = errors(sum, beta);
            // Each octave's store rounds once more: the error against the own model
            // stays bounded, and in fBm grows from the third octave on (turbulence's
            // doubled first octave dominates its own).
            for (k, (own, _)) in e.iter().enumerate() {
                assert!(
                    own.rms < bound,
                    "{sum:?} beta {beta} K={}: {}",
                    k + 1,
                    own.rms
                );
                assert!(
                    own.max < max,
                    "{sum:?} beta {beta} K={}: {}",
                    k + 1,
                    own.max
                );
            }
            if sum == Sum::Fbm {
                assert!(e[7].0.rms > e[2].0.rms, "beta {beta}: no accumulation");
            }
            let limit: Vec<f64> = e.iter().map(|(_, l)| l.rms).collect();
            let best = (0..8)
                .min_by(|&a, &b| limit[a].total_cmp(&limit[b]))
                .unwrap();
            if beta == 1.0 {
                // Octave 7's weight is still 1 LSB: every octave helps.
                assert!(limit.windows(2).all(|p| p[1] < p[0]), "{sum:?}: {limit:?}");
            } else {
                // 4^-i falls under an LSB by octave 5: the 8-bit sum stops improving
                // at 4 or 5 octaves, and more change it by under 0.05 LSB.
                assert!(
                    (3..5).contains(&best),
                    "{sum:?} beta 2 best K = {}",
                    best + 1
                );
                assert!(limit[7] - limit[best] < 0.05, "{sum:?}: {limit:?}");
            }
        }
    }
}

#[test]
fn pruning_drops_octaves_under_half_an_lsb() {
    let (w, h) = (256, 4);
    let o = Octaves {
        count: 8,
        beta: 2.0,
        sum: Sum::Fbm,
    };
    let plan = Noise::sgi()
        .octaves(8)
        .beta(2.0)
        .plan(w, h, 0.3, Some(&Rules::LAVAPIPE))
        .unwrap();
    let p = &plan.slice.program;
    let sum = p.find("tex_sum").unwrap();
    let kept = p
        .ops()
        .iter()
        .filter(|op| **op == Op::Save { dst: sum })
        .count();
    let want = o
        .weights()
        .unwrap()
        .iter()
        .filter(|&&w| 255.0 * w >= 0.5)
        .count();
    assert_eq!(kept, want);
    assert!(want < 8);
    assert!(plan.after.passes < plan.before.passes);
}

/// The noise bytes of `method`'s program alone at the codes `codes(i)`, on the soft
/// machine.
fn program_bytes(method: Method, w: u32, h: u32, codes: &dyn Fn(usize) -> [u8; 3]) -> Vec<u8> {
    let p = method
        .program(FixedPoint::default(), &ProgramOptions::default())
        .unwrap();
    let built = p.build(w, h).unwrap();
    let images = p.inputs().images(w, h, codes).unwrap();
    let refs: Vec<_> = images.iter().collect();
    let mut soft = SoftMachine::with_rules(Rules::LAVAPIPE);
    soft.run(&built.program, &refs).unwrap();
    soft.read(Target::Texture(built.noise))
        .unwrap()
        .channel(0)
        .unwrap()
}

#[test]
fn octave_sums_compose_over_every_program() {
    let (w, h, rc) = (64u32, 24u32, 37u8);
    let codes = |i: usize| [(i % w as usize) as u8, (i / w as usize) as u8, rc];
    let rules = Rules::LAVAPIPE;
    for method in [
        Method::Sgi,
        Method::General,
        Method::Combiner,
        Method::Plane,
    ] {
        // Two octaves of fBm, worked out from the program run alone at the codes and
        // at the codes doubled (wrapped): sum = store(w0 n0) + store(w1 n1), clamped.
        let octaves = Octaves {
            count: 2,
            beta: 1.0,
            sum: Sum::Fbm,
        };
        let options = ProgramOptions {
            octaves,
            ..ProgramOptions::default()
        };
        let sum = method.program(FixedPoint::default(), &options).unwrap();
        let built = sum.build(w, h).unwrap();
        let images = sum.inputs().images(w, h, &codes).unwrap();
        let refs: Vec<_> = images.iter().collect();
        let mut soft = SoftMachine::with_rules(rules);
        soft.run(&built.program, &refs).unwrap();
        let got = soft
            .read(Target::Texture(built.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        let n0 = program_bytes(method, w, h, &codes);
        let n1 = program_bytes(method, w, h, &|i| codes(i).map(|c| Octaves::code(c, 1)));
        let wt = octaves.weights().unwrap();
        let want: Vec<u8> = n0
            .iter()
            .zip(&n1)
            .map(|(&a, &b)| {
                let a = rules.transfer(a, wt[0] as f32, 0.0);
                let b = rules.transfer(b, wt[1] as f32, 0.0);
                a.saturating_add(b)
            })
            .collect();
        assert_eq!(got, want, "{}", method.name());
        // Each octave runs the whole program once.
        let one = method
            .program(FixedPoint::default(), &ProgramOptions::default())
            .unwrap()
            .build(w, h)
            .unwrap()
            .program
            .passes();
        assert!(built.program.passes() > 2 * one, "{}", method.name());
    }
}

#[test]
fn octave_sums_of_every_program_are_the_same_bytes_on_each_gpu_and_near_their_model() {
    for (noise, name) in [
        (Noise::general(), "general"),
        (Noise::combiner(), "combiner"),
        (Noise::plane(), "plane"),
    ] {
        for sum in [Sum::Fbm, Sum::Turbulence] {
            let noise = noise.clone().octaves(3).sum(sum);
            let soft = noise.render(96, 40, 0.5).unwrap();
            // The 8-bit sum against the octaves of the program's own model: within
            // the rounding of three octaves (turbulence doubles the noise's error).
            let bound = if sum == Sum::Fbm { 1.6 } else { 3.2 };
            let e = &soft.error;
            eprintln!(
                "{name} {sum:?}, 3 octaves: {:.3} LSB RMS, max {:.2}",
                e.rms, e.max
            );
            assert!(
                soft.error.rms < bound,
                "{name} {sum:?}: {} LSB RMS",
                soft.error.rms
            );
            let fused = noise.clone().fused(true).render(96, 40, 0.5).unwrap();
            assert_eq!(fused.slice.grey, soft.slice.grey, "{name} {sum:?} fused8");
            for ctx in crate::common::gpus() {
                let rules = ctx.probe().unwrap().rules.unwrap();
                let cpu = noise
                    .render_on(
                        &mut SoftMachine::with_rules(rules),
                        Some(&rules),
                        96,
                        40,
                        0.5,
                    )
                    .unwrap();
                let gpu = noise.render_gpu(&ctx, 96, 40, 0.5).unwrap();
                assert_eq!(
                    gpu.slice.grey,
                    cpu.slice.grey,
                    "{name} {sum:?} on {}",
                    crate::common::name(&ctx)
                );
            }
        }
        // Band-limited: the octaves past Nyquist add the program's lattice mean.
        let limited = noise.clone().octaves(6).band_limit(true);
        let plan = limited.plan(64, 64, 0.5, Some(&Rules::LAVAPIPE)).unwrap();
        assert!(plan.band_limit.is_some(), "{name}");
        let out = limited.render(64, 64, 0.5).unwrap();
        assert!(
            out.error.rms < 2.0,
            "{name} band-limited: {}",
            out.error.rms
        );
    }
}

#[test]
fn a_packed_noise_takes_no_octave_sum_and_a_count_of_0_is_refused() {
    for method in [Method::Sgi, Method::General, Method::Combiner] {
        let mut options = ProgramOptions {
            octaves: Octaves {
                count: 2,
                ..Octaves::default()
            },
            ..ProgramOptions::default()
        };
        options.sgi.accumulate = Accumulate::Packed24;
        options.combiner.accumulate = Accumulate::Packed24;
        let e = method
            .program(FixedPoint::default(), &options)
            .and_then(|p| p.build(16, 16))
            .unwrap_err();
        assert!(
            matches!(e, Error::Program(ProgramError::PackedUnsupported { .. })),
            "{}: {e}",
            method.name()
        );
    }
    let e = Noise::sgi().octaves(0).render(16, 16, 0.0).unwrap_err();
    assert!(matches!(
        e,
        Error::Program(ProgramError::InvalidOctaves { .. })
    ));
}

#[test]
fn the_nyquist_limit_and_the_lattice_mean() {
    let f = |b| FixedPoint::new(b).unwrap();
    assert_eq!(Octaves::nyquist_limit(f(4), 1.0), 4);
    assert_eq!(Octaves::nyquist_limit(f(4), 4.0), 2);
    assert_eq!(Octaves::nyquist_limit(f(4), 5.0), 1);
    assert_eq!(Octaves::nyquist_limit(f(0), 1.0), 1);
    assert_eq!(Octaves::nyquist_limit(f(8), 1.0), 8);
    let t = LatticeTables::default();
    for hash in [mpnoise::lattice::Hash::Sum, mpnoise::lattice::Hash::Xor] {
        let share = t.index_distribution(hash);
        assert!((share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    // The sum's distribution, counted over every lattice point of one plane of r and
    // all of s and t (the r component only shifts it): the same shares.
    let share = t.index_distribution(mpnoise::lattice::Hash::Sum);
    let mut counts = [0u64; 256];
    for i in 0..256 {
        for j in 0..256 {
            for k in 0..256 {
                let s = usize::from(t.sran[i]) + usize::from(t.tran[j]) + usize::from(t.rran[k]);
                counts[s] += 1;
            }
        }
    }
    for v in 0..256 {
        assert!(
            (counts[v] as f64 / 16_777_216.0 - share[v]).abs() < 1e-12,
            "{v}"
        );
    }
    let fbm = Octaves {
        count: 8,
        beta: 1.0,
        sum: Sum::Fbm,
    };
    let xor_mean = fbm.mean(&t, mpnoise::lattice::Hash::Xor);
    let nran_mean = t.nran.iter().map(|&v| f64::from(v)).sum::<f64>() / 256.0 / 255.0;
    assert!((xor_mean - nran_mean).abs() < 1e-12);
}

/// Band-limited, the octaves above the slice's Nyquist limit add their mean: fewer
/// passes, no aliased texel-to-texel noise, and within an LSB of its own model.
#[test]
fn band_limiting_replaces_the_aliased_octaves_by_their_mean() {
    let (size, r) = (128u32, 0.3);
    let rules = Rules::LAVAPIPE;
    let mut m = FusedMachine::with_rules(rules);
    for sum in [Sum::Fbm, Sum::Turbulence] {
        let noise = Noise::sgi().octaves(8).sum(sum);
        let full = noise
            .render_on(&mut m, Some(&rules), size, size, r)
            .unwrap();
        let limited = noise
            .clone()
            .band_limit(true)
            .render_on(&mut m, Some(&rules), size, size, r)
            .unwrap();
        assert_eq!(full.band_limit, None);
        assert_eq!(limited.band_limit, Some(4));
        assert!(limited.after.passes < full.after.passes);
        assert!(
            limited.error.rms < if sum == Sum::Fbm { 1.0 } else { 1.5 },
            "{sum:?}: {}",
            limited.error.rms
        );
        // The mean absolute step between horizontal neighbours: the aliased octaves
        // (lattice spacing under two texels) make most of it.
        let roughness = |g: &[u8]| {
            let mut total = 0u64;
            for y in 0..size as usize {
                for x in 1..size as usize {
                    let i = y * size as usize + x;
                    total += u64::from(g[i].abs_diff(g[i - 1]));
                }
            }
            total as f64 / f64::from(size * (size - 1))
        };
        let (a, b) = (roughness(&full.slice.grey), roughness(&limited.slice.grey));
        // Turbulence's creases (|2n - 1| at n = 1/2) keep steep steps in the sampled
        // octaves too, so less of its roughness goes.
        let most = if sum == Sum::Fbm { 0.8 } else { 0.95 };
        assert!(b < most * a, "{sum:?}: {b} against {a}");
    }
    // Without octaves above the limit there is nothing to band-limit.
    let few = Noise::sgi()
        .octaves(3)
        .band_limit(true)
        .render(32, 32, r)
        .unwrap();
    assert_eq!(few.band_limit, None);
}
