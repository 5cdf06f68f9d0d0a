//! The register-combiner op: its arithmetic, its validation, and the GPU against the
//! soft machine on random setups.

use crate::common;
use mpnoise::{GpuError, ProgramError};

use mpnoise::lattice::Drand48;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::pass::combiner::{
    map_input, Combiner, FinalCombiner, Input, Mapping, Part, Portion, Reg, Scale, Stage, Third,
};
use mpnoise::pass::{Blend, ColorMask, Image, Op, Program};
use mpnoise::programs::combiner::shift_left;
use mpnoise::Error;

use common::LEGAL;

struct Rng(Drand48);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_f64() * n as f64) as usize % n
    }
    fn byte(&mut self) -> u8 {
        self.below(256) as u8
    }
}

fn random_input(rng: &mut Rng, alpha: bool, unsigned: bool) -> Input {
    let reg = Reg::ALL[rng.below(7)];
    let part = match (alpha, rng.below(2)) {
        (false, 0) => Part::Rgb,
        (true, 0) => Part::Blue,
        _ => Part::Alpha,
    };
    let mapping = if unsigned {
        Mapping::ALL[rng.below(2)]
    } else {
        Mapping::ALL[rng.below(8)]
    };
    Input { reg, part, mapping }
}

fn random_portion(rng: &mut Rng, alpha: bool) -> Portion {
    let writable = [Reg::Texture0, Reg::Texture1, Reg::Spare0, Reg::Spare1];
    let mut outs: Vec<Reg> = writable.to_vec();
    let mut pick = |rng: &mut Rng| {
        if rng.below(3) == 0 || outs.is_empty() {
            None
        } else {
            Some(outs.remove(rng.below(outs.len())))
        }
    };
    let (bias_half, scale) = LEGAL[rng.below(6)];
    Portion {
        a: random_input(rng, alpha, false),
        b: random_input(rng, alpha, false),
        c: random_input(rng, alpha, false),
        d: random_input(rng, alpha, false),
        ab: pick(rng),
        cd: pick(rng),
        third: pick(rng),
        kind: if rng.below(2) == 0 {
            Third::Sum
        } else {
            Third::Mux
        },
        dot_ab: !alpha && rng.below(3) == 0,
        dot_cd: !alpha && rng.below(3) == 0,
        bias_half,
        scale,
    }
}

fn random_combiner(rng: &mut Rng, stages: usize) -> Combiner {
    let constants = |rng: &mut Rng| [[0; 4]; 2].map(|c: [u8; 4]| c.map(|_| rng.byte()));
    Combiner {
        packed: false,
        constants: constants(rng),
        stages: (0..stages)
            .map(|_| Stage {
                rgb: random_portion(rng, false),
                alpha: random_portion(rng, true),
                constants: (rng.below(2) == 0).then(|| constants(rng)),
            })
            .collect(),
        final_combiner: FinalCombiner {
            a: random_input(rng, false, true),
            b: random_input(rng, false, true),
            c: random_input(rng, false, true),
            d: random_input(rng, false, true),
            g: random_input(rng, true, true),
        },
    }
}

#[test]
fn mappings_follow_the_extension() {
    // Against the extension's formulas in f64 on the n/255 grid, rounded down where
    // half-way (the half-bias mappings), for every register value.
    for e in -256..=255i32 {
        let x = f64::from(e) / 255.0;
        let u = x.max(0.0);
        let cases = [
            (Mapping::UnsignedIdentity, u),
            (Mapping::UnsignedInvert, 1.0 - u.min(1.0)),
            (Mapping::ExpandNormal, 2.0 * u - 1.0),
            (Mapping::ExpandNegate, -2.0 * u + 1.0),
            (Mapping::HalfBiasNormal, u - 0.5),
            (Mapping::HalfBiasNegate, -u + 0.5),
            (Mapping::SignedIdentity, x),
            (Mapping::SignedNegate, (-x).min(1.0)),
        ];
        for (m, want) in cases {
            let n = f64::from(map_input(e, m));
            assert!(
                n <= want * 255.0 + 1e-9 && want * 255.0 - n < 1.0,
                "{m:?}({e}) = {n}, expected floor of {}",
                want * 255.0
            );
        }
    }
}

#[test]
fn the_shift_left_routine_is_exact() {
    let c = shift_left();
    c.validate(2).unwrap();
    for u in 0..=255u8 {
        let out = c.eval([u, u, u, 255], [0; 4]);
        assert_eq!(out[..3], [u << 1; 3], "u = {u}");
    }
}

#[test]
fn illegal_setups_are_typed_errors() {
    let mut c = shift_left();
    c.stages[0].rgb = c.stages[0].rgb.with(true, Scale::Half);
    let e = c.validate(8).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Program(ProgramError::InvalidCombiner { stage: 0, .. })
        ) && e.to_string().contains("INVALID_OPERATION"),
        "{e}"
    );
    let mut c = shift_left();
    c.stages[0].rgb = c.stages[0].rgb.with(true, Scale::Four);
    assert!(c.validate(8).is_err());
    let c3 = Combiner {
        packed: false,
        stages: vec![Stage::default(); 3],
        ..Combiner::default()
    };
    assert!(matches!(
        c3.validate(2),
        Err(Error::Program(ProgramError::CombinerStages {
            stages: 3,
            max: 2
        }))
    ));
    c3.validate(8).unwrap();
    assert!(matches!(
        Combiner::default().validate(2),
        Err(Error::Program(ProgramError::CombinerStages {
            stages: 0,
            ..
        }))
    ));
    let mut c = shift_left();
    c.stages[0].alpha.a = Input::rgb(Reg::Texture0);
    assert!(matches!(
        c.validate(2),
        Err(Error::Program(ProgramError::InvalidCombiner {
            portion: "alpha",
            ..
        }))
    ));
    let mut c = shift_left();
    c.stages[0].rgb.cd = Some(Reg::Spare0);
    assert!(c
        .validate(2)
        .unwrap_err()
        .to_string()
        .contains("two outputs"));
    let mut c = shift_left();
    c.stages[0].alpha.dot_ab = true;
    assert!(c
        .validate(2)
        .unwrap_err()
        .to_string()
        .contains("dot product"));
    let mut c = shift_left();
    c.stages[0].rgb.ab = Some(Reg::Constant0);
    assert!(c.validate(2).is_err());
    let mut c = shift_left();
    c.final_combiner.a = Input::rgb(Reg::Spare0).map(Mapping::SignedIdentity);
    assert!(matches!(
        c.validate(2),
        Err(Error::Program(ProgramError::InvalidCombiner {
            portion: "final",
            ..
        }))
    ));
    // A program refuses an illegal setup before any work.
    let mut p = Program::new(2, 2);
    let t = p.input("t");
    let mut bad = shift_left();
    bad.stages[1].rgb = bad.stages[1].rgb.with(true, Scale::Four);
    let id = p.combiner(bad);
    p.push(Op::Combine {
        tex0: t,
        tex1: None,
        combiner: id,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    assert!(matches!(
        p.validate(),
        Err(Error::Program(ProgramError::InvalidCombiner { .. }))
    ));
}

/// A program of `count` random combiner draws over two inputs, each saved.
fn random_program(seed: u32, count: usize, stages: usize) -> (Program, [Image; 2]) {
    let mut rng = Rng(Drand48::new(seed));
    let (w, h) = (64u32, 32u32);
    let mut p = Program::new(w, h);
    let a = p.input("a");
    let b = p.input("b");
    let outs: Vec<_> = (0..count).map(|i| p.texture(&format!("out{i}"))).collect();
    let blends = Blend::ALL;
    for (i, &out) in outs.iter().enumerate() {
        let n = 1 + rng.below(stages);
        let c = p.combiner(random_combiner(&mut rng, n));
        let tex0 = if i > 0 && rng.below(2) == 0 {
            outs[i - 1]
        } else {
            a
        };
        let tex1 = match rng.below(3) {
            0 => None,
            1 => Some(b),
            _ => Some(a),
        };
        p.push(Op::Combine {
            tex0,
            tex1,
            combiner: c,
            blend: blends[rng.below(6)],
            mask: ColorMask((1 + rng.below(15)) as u8),
        });
        p.push(Op::Save { dst: out });
    }
    let n = (w * h) as usize * 4;
    let bytes = |rng: &mut Rng| (0..n).map(|_| rng.byte()).collect::<Vec<u8>>();
    let ia = Image::new(w, h, bytes(&mut rng)).unwrap();
    let ib = Image::new(w, h, bytes(&mut rng)).unwrap();
    (p, [ia, ib])
}

#[test]
fn soft_machine_runs_the_model_texel_by_texel() {
    let (p, [a, b]) = random_program(7, 1, 2);
    let Op::Combine {
        combiner,
        tex1,
        blend,
        mask,
        ..
    } = p.ops()[0]
    else {
        panic!()
    };
    let mut soft = SoftMachine::new();
    soft.run(&p, &[&a, &b]).unwrap();
    let out = soft.read(Target::Framebuffer).unwrap();
    let c = &p.combiners()[usize::from(combiner.0)];
    let rules = mpnoise::rules::Rules::EXACT;
    for i in 0..(64 * 32) {
        let t = |img: &Image| -> [u8; 4] { img.rgba()[4 * i..4 * i + 4].try_into().unwrap() };
        let t1 = match tex1 {
            None => [0; 4],
            Some(id) if id == p.find("b").unwrap() => t(&b),
            Some(_) => t(&a),
        };
        let want = rules.draw_combined(c, blend, t(&a), t1, [0; 4]);
        for ch in 0..4 {
            let want = if mask.writes(ch) { want[ch] } else { 0 };
            assert_eq!(out.rgba()[4 * i + ch], want, "texel {i} channel {ch}");
        }
    }
}

#[test]
fn every_stored_grid_value_is_its_byte() {
    for (_, rules) in mpnoise::rules::Rules::known() {
        for n in 0..=255u8 {
            assert_eq!(rules.store(f32::from(n) / 255.0), n, "{rules}");
        }
    }
}

#[test]
fn gpu_equals_soft_on_random_setups() {
    for ctx in common::gpus() {
        let probe = ctx.probe().unwrap();
        assert!(
            probe.second_texture,
            "{}: {}",
            common::name(&ctx),
            Error::Gpu(GpuError::SecondTexture {
                adapter: ctx.adapter_name().into()
            })
        );
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx).unwrap();
        let mut soft = common::twin(&ctx);
        for (seed, stages) in [(1, 2), (2, 8), (3, 8)] {
            let (p, [a, b]) = random_program(seed, 12, stages);
            gpu.run(&p, &[&a, &b]).unwrap();
            soft.run(&p, &[&a, &b]).unwrap();
            common::assert_same_textures(
                &p,
                &mut gpu,
                &mut soft,
                &format!("{}: seed {seed}", common::name(&ctx)),
            );
        }
    }
}
