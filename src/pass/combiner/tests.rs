//! The combiners against a second implementation written from the module's
//! documentation, not from the walk: random setups of every kind of stage (products,
//! dot products, sums, the mux, every mapping, bias and scale, stage constants, up to
//! eight stages) and the final combiner, plain in f64 on the `n / 255` grid and packed
//! in 16.8 integers; `dependencies` held to what changing a byte changes; `validate`
//! held to the extension's rules on setups that break one of them.

use super::*;

/// xorshift64*, bytes biased to the values where the arithmetic turns.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 16
    }
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    pub(crate) fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[self.below(v.len())]
    }
    pub(crate) fn byte(&mut self) -> u8 {
        let any = self.next() as u8;
        self.pick(&[0, 1, 127, 128, 129, 254, 255, any, any ^ 0x5a])
    }
    pub(crate) fn texel(&mut self) -> [u8; 4] {
        std::array::from_fn(|_| self.byte())
    }
}

/// The six bias and scale pairs the extension allows.
const LEGAL: [(bool, Scale); 6] = [
    (false, Scale::One),
    (false, Scale::Two),
    (false, Scale::Four),
    (false, Scale::Half),
    (true, Scale::One),
    (true, Scale::Two),
];
const WRITABLE: [Reg; 4] = [Reg::Texture0, Reg::Texture1, Reg::Spare0, Reg::Spare1];
const PLAIN: [Mapping; 2] = [Mapping::UnsignedIdentity, Mapping::UnsignedInvert];

/// A legal portion of the RGB (or `alpha`) side.
fn portion(rng: &mut Rng, alpha: bool, packed: bool) -> Portion {
    let parts: &[Part] = match (alpha, packed) {
        (true, _) => &[Part::Alpha, Part::Blue],
        (false, true) => &[Part::Rgb, Part::Alpha, Part::Blue],
        (false, false) => &[Part::Rgb, Part::Alpha],
    };
    let maps: &[Mapping] = if packed { &PLAIN } else { &Mapping::ALL };
    let input = |rng: &mut Rng| Input {
        reg: rng.pick(&Reg::ALL),
        part: rng.pick(parts),
        mapping: rng.pick(maps),
    };
    let [a, b, c, d] = [(); 4].map(|_| input(rng));
    let mut outs = WRITABLE;
    for i in (1..4).rev() {
        outs.swap(i, rng.below(i + 1));
    }
    let mut out = |i: usize| (rng.below(3) > 0).then_some(outs[i]);
    let (ab, cd, third) = (out(0), out(1), out(2));
    let (bias_half, scale) = match packed {
        true => (
            false,
            rng.pick(&[Scale::One, Scale::Two, Scale::Four, Scale::Half]),
        ),
        false => rng.pick(&LEGAL),
    };
    let dots = !alpha && !packed;
    Portion {
        a,
        b,
        c,
        d,
        ab,
        cd,
        third,
        kind: if packed {
            Third::Sum
        } else {
            rng.pick(&[Third::Sum, Third::Mux])
        },
        dot_ab: dots && rng.below(4) == 0,
        dot_cd: dots && rng.below(4) == 0,
        bias_half,
        scale,
    }
}

/// A legal setup of 1 to 8 stages (mostly few).
pub(crate) fn setup(rng: &mut Rng, packed: bool) -> Combiner {
    let most = rng.pick(&[2, 3, 8]);
    let n = 1 + rng.below(most);
    let stages = (0..n)
        .map(|_| Stage {
            rgb: portion(rng, false, packed),
            alpha: if packed {
                Portion::default()
            } else {
                portion(rng, true, false)
            },
            constants: (rng.below(3) == 0).then(|| [rng.texel(), rng.texel()]),
        })
        .collect();
    let last = |rng: &mut Rng| Input {
        reg: rng.pick(&Reg::ALL),
        part: rng.pick(&[Part::Rgb, Part::Alpha, Part::Blue]),
        mapping: rng.pick(&PLAIN),
    };
    let final_combiner = FinalCombiner {
        a: last(rng),
        b: last(rng),
        c: last(rng),
        d: last(rng),
        g: last(rng),
    };
    Combiner {
        constants: [rng.texel(), rng.texel()],
        stages,
        final_combiner,
        packed,
    }
}

/// The plain arithmetic in f64: a register holds `n / 255`.
mod plain {
    use super::*;

    /// The grid value at or below `x`, in [-256, 255] / 255.
    fn floor_grid(x: f64) -> f64 {
        ((x * 255.0 + 1e-9).floor()).clamp(-256.0, 255.0) / 255.0
    }
    fn nearest_grid(x: f64) -> f64 {
        (x * 255.0).round() / 255.0
    }
    pub(super) fn map(x: f64, m: Mapping) -> f64 {
        let u = x.max(0.0);
        floor_grid(match m {
            Mapping::UnsignedIdentity => u,
            Mapping::UnsignedInvert => 1.0 - x.clamp(0.0, 1.0),
            Mapping::ExpandNormal => 2.0 * u - 1.0,
            Mapping::ExpandNegate => -2.0 * u + 1.0,
            Mapping::HalfBiasNormal => u - 0.5,
            Mapping::HalfBiasNegate => -u + 0.5,
            Mapping::SignedIdentity => x,
            Mapping::SignedNegate => -x,
        })
    }
    fn output(x: f64, bias_half: bool, scale: Scale) -> f64 {
        let s = [1.0, 2.0, 4.0, 0.5][scale as usize];
        floor_grid((x - if bias_half { 0.5 } else { 0.0 }) * s).clamp(-1.0, 1.0)
    }
    fn read(r: &[f64; 4], i: Input, c: usize, last: bool) -> f64 {
        let v = match i.part {
            Part::Rgb => r[c],
            Part::Alpha => r[3],
            Part::Blue => r[2],
        };
        map(if last { v.clamp(0.0, 1.0) } else { v }, i.mapping)
    }

    /// The bytes the setup outputs for texels `t`.
    pub(super) fn eval(k: &Combiner, t: [[u8; 4]; 2]) -> [u8; 4] {
        let v = |b: [u8; 4]| b.map(|x| f64::from(x) / 255.0);
        // Zero, constant 0 and 1, texture 0 and 1, spare 0 and 1.
        let mut regs = [[0.0; 4]; 7];
        regs[3] = v(t[0]);
        regs[4] = v(t[1]);
        regs[5][3] = regs[3][3];
        for stage in &k.stages {
            let [c0, c1] = stage.constants.unwrap_or(k.constants);
            (regs[1], regs[2]) = (v(c0), v(c1));
            let before = regs;
            let mux_cd = before[5][3] >= 0.5;
            for (p, side) in [(&stage.rgb, 0..3), (&stage.alpha, 3..4)] {
                for c in side {
                    let r = |i: Input| read(&before[i.reg as usize], i, c, false);
                    let pair = |x: Input, y: Input, dot: bool| match dot {
                        true => (0..3)
                            .map(|q| {
                                let rq = |i: Input| read(&before[i.reg as usize], i, q, false);
                                nearest_grid(rq(x) * rq(y))
                            })
                            .sum(),
                        false => nearest_grid(r(x) * r(y)),
                    };
                    let (ab, cd) = (pair(p.a, p.b, p.dot_ab), pair(p.c, p.d, p.dot_cd));
                    let third = match p.kind {
                        Third::Sum => ab + cd,
                        Third::Mux if mux_cd => cd,
                        Third::Mux => ab,
                    };
                    for (reg, x) in [(p.ab, ab), (p.cd, cd), (p.third, third)] {
                        if let Some(reg) = reg {
                            regs[reg as usize][c] = output(x, p.bias_half, p.scale);
                        }
                    }
                }
            }
        }
        (regs[1], regs[2]) = (v(k.constants[0]), v(k.constants[1]));
        let f = &k.final_combiner;
        let byte = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
        let rgb = |c: usize| {
            let r = |i: Input| read(&regs[i.reg as usize], i, c, true);
            let a = r(f.a);
            byte(nearest_grid(a * r(f.b)) + nearest_grid((1.0 - a) * r(f.c)) + r(f.d))
        };
        [
            rgb(0),
            rgb(1),
            rgb(2),
            byte(read(&regs[f.g.reg as usize], f.g, 3, true)),
        ]
    }
}

/// The packed arithmetic in integers: `L` in [0, 2^24 - 1], 1 is 65280, every product
/// and sum saturated.
mod packed {
    use super::*;

    const TOP: u64 = (1 << 24) - 1;

    /// A byte register as its RGB, alpha and blue read it.
    fn parts(b: [u8; 4]) -> [u64; 3] {
        let b = b.map(u64::from);
        [b[0] * 65536 + b[1] * 256 + b[2], b[3] * 256, b[2] * 256]
    }
    fn read(r: &[u64; 3], i: Input) -> u64 {
        let l = r[i.part as usize];
        match i.mapping {
            Mapping::UnsignedInvert => 65280u64.saturating_sub(l),
            _ => l,
        }
    }
    fn times(a: u64, b: u64) -> u64 {
        ((a * b + 32640) / 65280).min(TOP)
    }
    fn plus(a: u64, b: u64) -> u64 {
        (a + b).min(TOP)
    }

    /// The bytes the packed setup outputs for texels `t`.
    pub(super) fn eval(k: &Combiner, t: [[u8; 4]; 2]) -> [u8; 4] {
        let mut regs = [[0; 3]; 7];
        (regs[3], regs[4]) = (parts(t[0]), parts(t[1]));
        for stage in &k.stages {
            let [c0, c1] = stage.constants.unwrap_or(k.constants);
            (regs[1], regs[2]) = (parts(c0), parts(c1));
            let before = regs;
            let p = &stage.rgb;
            let r = |i: Input| read(&before[i.reg as usize], i);
            let (ab, cd) = (times(r(p.a), r(p.b)), times(r(p.c), r(p.d)));
            for (reg, x) in [(p.ab, ab), (p.cd, cd), (p.third, plus(ab, cd))] {
                if let Some(reg @ (Reg::Spare0 | Reg::Spare1)) = reg {
                    let x = match p.scale {
                        Scale::One => x,
                        Scale::Two => (2 * x).min(TOP),
                        Scale::Four => (4 * x).min(TOP),
                        Scale::Half => x / 2,
                    };
                    regs[reg as usize] = [x; 3];
                }
            }
        }
        (regs[1], regs[2]) = (parts(k.constants[0]), parts(k.constants[1]));
        let f = &k.final_combiner;
        let r = |i: Input| read(&regs[i.reg as usize], i);
        let a = r(f.a);
        let l = plus(
            plus(times(a, r(f.b)), times(65280u64.saturating_sub(a), r(f.c))),
            r(f.d),
        );
        [
            (l >> 16) as u8,
            (l >> 8) as u8,
            l as u8,
            (r(f.g) >> 8).min(255) as u8,
        ]
    }
}

/// Checks `eval` against the model on 48 texel pairs, and that no byte outside an
/// output's dependencies changes it.
fn check(rng: &mut Rng, k: &Combiner, model: fn(&Combiner, [[u8; 4]; 2]) -> [u8; 4]) {
    k.validate(Combiner::MAX_STAGES).expect("a legal setup");
    let deps = k.dependencies();
    for _ in 0..48 {
        let t = [rng.texel(), rng.texel()];
        let got = k.eval(t[0], t[1]);
        assert_eq!(got, model(k, t), "{k:?} on {t:?}");
        let byte = rng.below(8);
        let mut u = t;
        u[byte / 4][byte % 4] ^= 1 + rng.below(255) as u8;
        let moved = k.eval(u[0], u[1]);
        for c in 0..4 {
            if deps[c] & 1 << byte == 0 {
                assert_eq!(
                    moved[c], got[c],
                    "channel {c} moved with byte {byte}: {deps:?} {k:?}"
                );
            }
        }
    }
}

#[test]
fn plain_setups_evaluate_as_the_f64_model_and_depend_on_what_they_read() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..3000 {
        let k = setup(&mut rng, false);
        check(&mut rng, &k, plain::eval);
    }
}

#[test]
fn packed_setups_evaluate_as_the_integer_model_and_depend_on_what_they_read() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for _ in 0..2000 {
        let k = setup(&mut rng, true);
        check(&mut rng, &k, packed::eval);
    }
}

/// Whether the extension allows the setup: the rules of `validate`'s documentation,
/// written out one by one.
fn legal(k: &Combiner, max_stages: usize) -> bool {
    let n = k.stages.len();
    let stages = n >= 1 && n <= max_stages.min(8);
    let portions = k.stages.iter().all(|s| {
        [(&s.rgb, false), (&s.alpha, true)]
            .iter()
            .all(|&(p, alpha)| {
                let outs: Vec<Reg> = [p.ab, p.cd, p.third].into_iter().flatten().collect();
                let distinct = (0..outs.len()).all(|i| !outs[..i].contains(&outs[i]));
                let reads = [p.a, p.b, p.c, p.d].iter().all(|i| {
                    i.reg == Reg::Zero
                        || i.part == Part::Alpha
                        || (i.part == Part::Rgb && !alpha)
                        || (i.part == Part::Blue && (alpha || k.packed))
                });
                let scale = !(p.bias_half && matches!(p.scale, Scale::Half | Scale::Four));
                !(alpha && (p.dot_ab || p.dot_cd))
                    && scale
                    && reads
                    && distinct
                    && outs.iter().all(|r| WRITABLE.contains(r))
            })
    });
    let f = &k.final_combiner;
    let last = [f.a, f.b, f.c, f.d, f.g]
        .iter()
        .all(|i| PLAIN.contains(&i.mapping));
    let packed = !k.packed
        || k.stages.iter().all(|s| {
            let p = &s.rgb;
            [s.alpha.ab, s.alpha.cd, s.alpha.third]
                .iter()
                .all(Option::is_none)
                && p.kind == Third::Sum
                && !(p.dot_ab || p.dot_cd || p.bias_half)
                && [p.a, p.b, p.c, p.d]
                    .iter()
                    .all(|i| PLAIN.contains(&i.mapping))
        });
    stages && portions && last && packed
}

/// A legal setup with one field changed at random, to any value.
fn near_legal(rng: &mut Rng) -> Combiner {
    let packed = rng.below(3) == 0;
    let mut k = setup(rng, packed);
    let regs = Reg::ALL;
    let parts = [Part::Rgb, Part::Alpha, Part::Blue];
    let s = rng.below(k.stages.len());
    match rng.below(10) {
        0 => k.stages.clear(),
        1 => k.stages = vec![k.stages[0]; 1 + rng.below(10)],
        2 => k.final_combiner.g.mapping = rng.pick(&Mapping::ALL),
        3 => k.packed = !k.packed,
        _ => {
            let p = if rng.below(2) == 0 {
                &mut k.stages[s].rgb
            } else {
                &mut k.stages[s].alpha
            };
            match rng.below(9) {
                0 => {
                    p.a = Input {
                        reg: rng.pick(&regs),
                        part: rng.pick(&parts),
                        ..p.a
                    }
                }
                1 => p.d.mapping = rng.pick(&Mapping::ALL),
                2 => p.third = Some(rng.pick(&regs)),
                3 => p.cd = p.ab.or(Some(Reg::Spare0)),
                4 => p.dot_ab = true,
                5 => p.dot_cd = true,
                6 => p.kind = Third::Mux,
                7 => (p.bias_half, p.scale) = (rng.below(2) == 0, rng.pick(&LEGAL).1),
                _ => (p.bias_half, p.scale) = (true, rng.pick(&[Scale::Half, Scale::Four])),
            }
        }
    }
    k
}

#[test]
fn validate_accepts_exactly_the_setups_the_extension_allows() {
    let mut rng = Rng(0xd1b5_4a32_d192_ed03);
    let (mut ok, mut refused) = (0, 0);
    for _ in 0..20_000 {
        let k = near_legal(&mut rng);
        let max = rng.pick(&[2, 8, 9]);
        let want = legal(&k, max);
        assert_eq!(k.validate(max).is_ok(), want, "max {max}: {k:?}");
        (ok, refused) = if want {
            (ok + 1, refused)
        } else {
            (ok, refused + 1)
        };
    }
    assert!(ok > 1000 && refused > 1000, "{ok} legal, {refused} not");
}

/// `Combiner::eval` against the f64 model on one stage: every input mapping, every
/// part an input reads, every legal scale and bias, sum and mux, on all 65 536 byte
/// pairs of a channel, in the RGB and in the alpha portion; and the mappings alone on
/// every register value.
#[test]
fn one_stage_of_every_mapping_bias_and_scale_is_the_model_on_every_byte_pair() {
    let mut checked = 0u64;
    for mapping in Mapping::ALL {
        for (bias_half, scale) in LEGAL {
            for kind in [Third::Sum, Third::Mux] {
                for alpha in [false, true] {
                    // A reads texture 0 through the mapping under test (its RGB, or in
                    // the alpha portion its blue), B texture 1; C and D the other way
                    // round, with the mapping under test on D.
                    let part = if alpha { Part::Blue } else { Part::Rgb };
                    let other = if alpha { Part::Alpha } else { Part::Rgb };
                    let input = |reg, part, mapping| Input { reg, part, mapping };
                    let portion = Portion {
                        a: input(Reg::Texture0, part, mapping),
                        b: input(Reg::Texture1, other, Mapping::UnsignedIdentity),
                        c: input(Reg::Texture1, other, Mapping::UnsignedInvert),
                        d: input(Reg::Texture0, Part::Alpha, mapping),
                        third: Some(Reg::Spare0),
                        kind,
                        bias_half,
                        scale,
                        ..Portion::default()
                    };
                    let stage = match alpha {
                        true => Stage {
                            alpha: portion,
                            ..Stage::default()
                        },
                        false => Stage {
                            rgb: portion,
                            ..Stage::default()
                        },
                    };
                    let k = Combiner {
                        stages: vec![stage],
                        final_combiner: FinalCombiner::passing(Reg::Spare0),
                        ..Combiner::default()
                    };
                    k.validate(Combiner::MAX_STAGES).expect("a legal setup");
                    let ch = if alpha { 3 } else { 0 };
                    for x in 0..=255u8 {
                        for y in 0..=255u8 {
                            // The mux reads spare0's alpha, texture 0's: every byte.
                            let t = [[x, 7, x, y], [y, 9, 255 - x, x]];
                            let (got, want) = (k.eval(t[0], t[1]), plain::eval(&k, t));
                            assert_eq!(got[ch], want[ch], "{k:?} on {t:?}");
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert_eq!(checked, 8 * 6 * 2 * 2 * 65536);
    for m in Mapping::ALL {
        for n in -256..=255 {
            let want = (plain::map(f64::from(n) / 255.0, m) * 255.0).round() as i32;
            assert_eq!(map_input(n, m).clamp(-256, 255), want, "{m:?} {n}");
        }
    }
}

/// The constructors set the fields they name and leave the rest at their defaults;
/// `shape` is the setup with every constant zero.
#[test]
fn the_constructors_set_the_fields_they_name() {
    let r = Reg::Texture1;
    let input = |part, mapping| Input {
        reg: r,
        part,
        mapping,
    };
    assert_eq!(Input::rgb(r), input(Part::Rgb, Mapping::UnsignedIdentity));
    assert_eq!(
        Input::alpha(r),
        input(Part::Alpha, Mapping::UnsignedIdentity)
    );
    assert_eq!(Input::blue(r), input(Part::Blue, Mapping::UnsignedIdentity));
    assert_eq!(
        Input::blue(r).map(Mapping::ExpandNormal),
        input(Part::Blue, Mapping::ExpandNormal)
    );
    let one = Input {
        part: Part::Alpha,
        ..Input::ONE
    };
    assert_eq!(
        (Input::one_alpha(), Input::ONE.mapping),
        (one, Mapping::UnsignedInvert)
    );
    let [a, b, c, d] = [Reg::Texture0, Reg::Texture1, Reg::Spare0, Reg::Spare1].map(Input::alpha);
    let p = Portion::product(a, b, Reg::Spare1);
    let zero = Input::ZERO;
    assert_eq!(p.inputs(), [a, b, zero, zero]);
    assert_eq!(p.outputs(), [Some(Reg::Spare1), None, None]);
    let s = Portion::sum(a, b, c, d, Reg::Spare0);
    assert_eq!(
        (s.inputs(), s.outputs()),
        ([a, b, c, d], [None, None, Some(Reg::Spare0)])
    );
    assert_eq!(
        (s.kind, s.bias_half, s.scale),
        (Third::Sum, false, Scale::One)
    );
    assert_eq!(
        Portion::mux(a, b, c, d, Reg::Spare0),
        Portion {
            kind: Third::Mux,
            ..s
        }
    );
    let w = s.with(true, Scale::Two);
    assert_eq!(
        w,
        Portion {
            bias_half: true,
            scale: Scale::Two,
            ..s
        }
    );
    let f = FinalCombiner::passing(Reg::Spare1);
    assert_eq!(
        f.inputs(),
        [
            zero,
            zero,
            zero,
            Input::rgb(Reg::Spare1),
            Input::alpha(Reg::Spare1)
        ]
    );
    assert_eq!(f.with_alpha(b), FinalCombiner { g: b, ..f });
    let mut k = setup(&mut Rng(7), false);
    k.stages[0].constants = Some([[9; 4], [200; 4]]);
    let shape = k.shape();
    let zeroed = Combiner {
        constants: [[0; 4]; 2],
        stages: k
            .stages
            .iter()
            .map(|s| Stage {
                constants: None,
                ..*s
            })
            .collect(),
        ..k.clone()
    };
    assert_eq!(shape, zeroed);
    assert_ne!(shape, k);
}

/// Values known from the constants are followed: a dot product with `(1, 0, 0)` reads
/// one channel, a product of two constants is a known value, and a product by a known
/// zero reads nothing; a mux whose test is known reads one side only.
#[test]
fn dependencies_follow_the_values_the_constants_fix() {
    let t0 = Input::rgb(Reg::Texture0);
    let select = Combiner {
        constants: [[255, 0, 0, 0], [0; 4]],
        stages: vec![Stage {
            rgb: Portion {
                dot_ab: true,
                ..Portion::product(t0, Input::rgb(Reg::Constant0), Reg::Spare0)
            },
            ..Stage::default()
        }],
        ..Combiner::default()
    };
    // R, G and B read texture 0's red; alpha is spare0's, texture 0's alpha.
    assert_eq!(select.dependencies(), [1, 1, 1, 8]);
    let (c0, c1) = (Reg::Constant0, Reg::Constant1);
    let zero = Stage {
        rgb: Portion::product(Input::rgb(c0), Input::rgb(c1), Reg::Spare0),
        alpha: Portion::product(Input::alpha(c0), Input::alpha(c1), Reg::Spare0),
        ..Stage::default()
    };
    let times = Stage {
        rgb: Portion::product(Input::rgb(Reg::Spare0), t0, Reg::Spare1),
        ..Stage::default()
    };
    let known = Combiner {
        constants: [[0, 0, 0, 0], [200; 4]],
        stages: vec![zero, times],
        final_combiner: FinalCombiner::passing(Reg::Spare1),
        ..Combiner::default()
    };
    assert_eq!(known.dependencies(), [0; 4]);
    // spare0's alpha, 0 after the first stage, chooses A*B: texture 1's RGB.
    let mux = Stage {
        rgb: Portion::mux(
            Input::rgb(Reg::Texture1),
            Input::ONE,
            t0,
            Input::ONE,
            Reg::Spare1,
        ),
        ..Stage::default()
    };
    let chosen = Combiner {
        stages: vec![zero, mux],
        ..known.clone()
    };
    assert_eq!(chosen.dependencies(), [16, 32, 64, 0]);
    // A product of two known non-zero alphas is known (255): the mux takes C*D, and
    // texture 0's RGB times 1 is all the output reads.
    let test_known = Combiner {
        constants: [[0, 0, 0, 255], [200, 200, 200, 255]],
        ..chosen.clone()
    };
    assert_eq!(test_known.dependencies(), [1, 2, 4, 0]);
    // The zero register times texture 0 reads nothing.
    let by_zero = Combiner {
        stages: vec![Stage {
            rgb: Portion::product(Input::ZERO, t0, Reg::Spare1),
            ..Stage::default()
        }],
        ..known.clone()
    };
    assert_eq!(by_zero.dependencies(), [0; 4]);
    // The final combiner's A at 1 leaves (1 - A) C nothing to read.
    let full = Combiner {
        constants: [[255; 4], [0; 4]],
        final_combiner: FinalCombiner {
            a: Input::rgb(Reg::Constant0),
            b: Input::ZERO,
            c: t0,
            d: Input::ZERO,
            g: Input::ZERO,
        },
        ..by_zero.clone()
    };
    assert_eq!(full.dependencies(), [0; 4]);
}
