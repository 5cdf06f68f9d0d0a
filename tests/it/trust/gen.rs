//! Generated programs and inputs: random *valid* programs of every op kind (every
//! blend and colour mask, PixelTransfers and PixelMaps, legal register-combiner setups
//! of one to eight stages, packed ones, saves and framebuffer reads), and inputs among
//! all-0x00, all-0xFF, uniform, ramps and random bytes. A [`Spec`] is plain data, so
//! proptest shrinks a failure to a short program, printed with `Program::listing`.
//!
//! The conformance tool (`examples/conformance.rs`) includes this file as it is, so it
//! uses only the crate and proptest.
#![allow(dead_code)]

use mpnoise::pass::combiner::{FinalCombiner, Input, Mapping, Part, Portion, Reg, Stage, Third};
use mpnoise::pass::{
    combiner::Combiner, Blend, ColorMask, CombinerId, Image, MapId, Op, PixelMap, Program, TexId,
    Transfer,
};
use mpnoise::rules::{BlendSource, Modulate, Read, Round, Rules, Store};
use proptest::prelude::*;

/// A tiny deterministic generator, so that one `u64` seed stands for a whole table or
/// combiner setup (proptest shrinks the seed, not the table).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    pub fn byte(&mut self) -> u8 {
        self.next() as u8
    }
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
    pub fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
}

/// An input image's content.
#[derive(Debug, Clone, Copy)]
pub enum Pattern {
    /// Every byte 0x00.
    Zero,
    /// Every byte 0xFF.
    Full,
    /// One texel everywhere.
    Uniform([u8; 4]),
    /// Every channel counts through the bytes, offset per channel.
    Ramp(u8),
    /// A luminance ramp (R = G = B), the paper's input form.
    GreyRamp(u8),
    /// Random bytes.
    Random(u64),
}

impl Pattern {
    pub fn image(self, w: u32, h: u32) -> Image {
        let n = (w * h) as usize;
        let rgba: Vec<u8> = match self {
            Pattern::Zero => vec![0; 4 * n],
            Pattern::Full => vec![255; 4 * n],
            Pattern::Uniform(t) => t.repeat(n),
            Pattern::Ramp(o) => (0..n)
                .flat_map(|i| {
                    [0usize, 85, 170, 37].map(|c| (i * (o as usize | 1) + c + o as usize) as u8)
                })
                .collect(),
            Pattern::GreyRamp(o) => (0..n)
                .flat_map(|i| {
                    let v = (i + o as usize) as u8;
                    [v, v, v, 255]
                })
                .collect(),
            Pattern::Random(seed) => {
                let mut r = Rng::new(seed);
                (0..4 * n).map(|_| r.byte()).collect()
            }
        };
        Image::new(w, h, rgba).unwrap()
    }
}

fn pattern() -> impl Strategy<Value = Pattern> {
    prop_oneof![
        Just(Pattern::Zero),
        Just(Pattern::Full),
        any::<[u8; 4]>().prop_map(Pattern::Uniform),
        any::<u8>().prop_map(Pattern::Ramp),
        any::<u8>().prop_map(Pattern::GreyRamp),
        any::<u64>().prop_map(Pattern::Random),
    ]
}

/// One op, its ids taken modulo what the program has when it is built.
#[derive(Debug, Clone)]
pub enum OpSpec {
    Clear([u8; 4]),
    Draw {
        src: u8,
        transfer: u8,
        map: Option<u8>,
        blend: u8,
        mask: u8,
    },
    CopyPixels {
        transfer: u8,
        map: Option<u8>,
    },
    Combine {
        tex0: u8,
        tex1: Option<u8>,
        setup: u8,
        blend: u8,
        mask: u8,
    },
    Save {
        dst: u8,
    },
}

fn op() -> impl Strategy<Value = OpSpec> {
    prop_oneof![
        1 => any::<[u8; 4]>().prop_map(OpSpec::Clear),
        4 => (any::<u8>(), any::<u8>(), proptest::option::of(any::<u8>()), any::<u8>(), any::<u8>())
            .prop_map(|(src, transfer, map, blend, mask)| OpSpec::Draw { src, transfer, map, blend, mask }),
        1 => (any::<u8>(), proptest::option::of(any::<u8>()))
            .prop_map(|(transfer, map)| OpSpec::CopyPixels { transfer, map }),
        3 => (any::<u8>(), proptest::option::of(any::<u8>()), any::<u8>(), any::<u8>(), any::<u8>())
            .prop_map(|(tex0, tex1, setup, blend, mask)| OpSpec::Combine { tex0, tex1, setup, blend, mask }),
        3 => any::<u8>().prop_map(|dst| OpSpec::Save { dst }),
    ]
}

/// A whole program and its inputs, as data.
#[derive(Debug, Clone)]
pub struct Spec {
    pub width: u32,
    pub height: u32,
    pub inputs: Vec<Pattern>,
    /// Textures the program saves into (besides the inputs).
    pub saved: u8,
    /// Seeds of the PixelMaps.
    pub maps: Vec<u64>,
    /// Seeds of the register-combiner setups.
    pub setups: Vec<u64>,
    pub ops: Vec<OpSpec>,
    /// Declared outputs, by texture index modulo the count (none: the framebuffer).
    pub outputs: Vec<u8>,
    /// A seed for a rule set (the CPU machines run every rule set there is).
    pub rules: u64,
}

/// Specs of programs of `1..=max_side` square-ish sizes and up to `max_ops` ops.
pub fn spec(max_side: u32, max_ops: usize) -> impl Strategy<Value = Spec> {
    (
        1..=max_side,
        1..=max_side,
        proptest::collection::vec(pattern(), 1..=3),
        1u8..=4,
        proptest::collection::vec(any::<u64>(), 1..=3),
        proptest::collection::vec(any::<u64>(), 1..=3),
        proptest::collection::vec(op(), 1..=max_ops),
        proptest::collection::vec(any::<u8>(), 0..=2),
        any::<u64>(),
    )
        .prop_map(
            |(width, height, inputs, saved, maps, setups, ops, outputs, rules)| Spec {
                width,
                height,
                inputs,
                saved,
                maps,
                setups,
                ops,
                outputs,
                rules,
            },
        )
}

/// Scales and biases worth trying: the paper's shifts and rounding bias, the
/// successor's 1/255, fracshift, and values that put results on and off ties.
const SCALES: [f32; 10] = [
    1.0,
    0.5,
    2.0,
    1.0 / 16.0,
    16.0,
    255.0 / 15.0,
    0.0,
    -1.0,
    3.7,
    1.0 / 3.0,
];
const BIASES: [f32; 7] = [0.0, -0.5 / 255.0, 1.0 / 255.0, 0.5, -1.0, 0.25, 0.001];

fn transfer(code: u8) -> Transfer {
    if code < 64 {
        return Transfer::IDENTITY;
    }
    let mut r = Rng::new(u64::from(code));
    if code < 160 {
        Transfer::uniform(r.pick(&SCALES), r.pick(&BIASES))
    } else {
        Transfer {
            scale: std::array::from_fn(|_| r.pick(&SCALES)),
            bias: std::array::from_fn(|_| r.pick(&BIASES)),
        }
    }
}

/// A PixelMap: random, identity, constant, or the lattice tables.
fn map(seed: u64) -> PixelMap {
    let mut r = Rng::new(seed);
    let tables = mpnoise::lattice::LatticeTables::new(seed as u32);
    let table = |r: &mut Rng| -> Vec<u8> {
        match r.below(5) {
            0 => (0..=255).collect(),
            1 => vec![r.byte(); 256],
            2 => tables.nran.to_vec(),
            3 => (0..256).map(|i| (i as u8).wrapping_mul(3)).collect(),
            _ => (0..256).map(|_| r.byte()).collect(),
        }
    };
    if r.chance(2) {
        PixelMap::luminance(&table(&mut r)).unwrap()
    } else {
        let t: Vec<Vec<u8>> = (0..4).map(|_| table(&mut r)).collect();
        PixelMap::new(&t[0], &t[1], &t[2], &t[3]).unwrap()
    }
}

/// The six legal (bias -1/2, scale) pairs of a combiner portion.
pub const LEGAL: [(bool, mpnoise::pass::combiner::Scale); 6] = {
    use mpnoise::pass::combiner::Scale::*;
    [
        (false, One),
        (false, Two),
        (false, Four),
        (false, Half),
        (true, One),
        (true, Two),
    ]
};
use LEGAL as SCALE_BIAS;
const WRITABLE: [Reg; 4] = [Reg::Texture0, Reg::Texture1, Reg::Spare0, Reg::Spare1];

fn input(r: &mut Rng, alpha: bool, packed: bool) -> Input {
    let reg = r.pick(&Reg::ALL);
    let part = match (alpha, r.below(2)) {
        (false, 0) => Part::Rgb,
        (true, 0) => Part::Blue,
        _ => Part::Alpha,
    };
    let mapping = if packed {
        r.pick(&Mapping::ALL[..2])
    } else {
        r.pick(&Mapping::ALL)
    };
    Input { reg, part, mapping }
}

fn portion(r: &mut Rng, alpha: bool, packed: bool) -> Portion {
    let mut outs = WRITABLE;
    for i in (1..outs.len()).rev() {
        outs.swap(i, r.below(i + 1));
    }
    let mut out = outs.into_iter();
    let mut dest = |r: &mut Rng| if r.chance(2) { out.next() } else { None };
    let (bias_half, scale) = if packed {
        r.pick(&SCALE_BIAS[..4])
    } else {
        r.pick(&SCALE_BIAS)
    };
    Portion {
        a: input(r, alpha, packed),
        b: input(r, alpha, packed),
        c: input(r, alpha, packed),
        d: input(r, alpha, packed),
        ab: dest(r),
        cd: dest(r),
        third: dest(r),
        kind: if !packed && r.chance(2) {
            Third::Mux
        } else {
            Third::Sum
        },
        dot_ab: !alpha && !packed && r.chance(4),
        dot_cd: !alpha && !packed && r.chance(4),
        bias_half,
        scale,
    }
}

/// A legal register-combiner setup: 1 to 8 general stages (2 most often, the
/// GeForce2's), sometimes packed, sometimes with per-stage constants; a random draw
/// the extension rejects falls back to the plain two-stage form of it.
pub fn setup(seed: u64) -> Combiner {
    let mut r = Rng::new(seed);
    let packed = r.chance(4);
    let stages = if r.chance(2) { 2 } else { 1 + r.below(8) };
    let final_input = |r: &mut Rng| Input {
        reg: r.pick(&Reg::ALL),
        part: if r.chance(2) { Part::Rgb } else { Part::Alpha },
        mapping: r.pick(&Mapping::ALL[..2]),
    };
    let mut c = Combiner {
        constants: [
            [r.byte(), r.byte(), r.byte(), r.byte()],
            [r.byte(), r.byte(), r.byte(), r.byte()],
        ],
        stages: (0..stages)
            .map(|_| Stage {
                rgb: portion(&mut r, false, packed),
                alpha: if packed {
                    Portion::default()
                } else {
                    portion(&mut r, true, packed)
                },
                constants: r.chance(4).then(|| {
                    [
                        [r.byte(), r.byte(), r.byte(), r.byte()],
                        [r.byte(), r.byte(), r.byte(), r.byte()],
                    ]
                }),
            })
            .collect(),
        final_combiner: if r.chance(3) {
            FinalCombiner::passing(r.pick(&Reg::ALL))
        } else {
            FinalCombiner {
                a: final_input(&mut r),
                b: final_input(&mut r),
                c: final_input(&mut r),
                d: final_input(&mut r),
                g: Input {
                    part: if r.chance(2) { Part::Alpha } else { Part::Blue },
                    ..final_input(&mut r)
                },
            }
        },
        packed,
    };
    if c.validate(Combiner::MAX_STAGES).is_err() {
        c.packed = false;
    }
    if c.validate(Combiner::MAX_STAGES).is_err() {
        // The product of the two textures: always legal.
        c.stages = vec![Stage {
            rgb: Portion::product(
                Input::rgb(Reg::Texture0),
                Input::rgb(Reg::Texture1),
                Reg::Spare0,
            ),
            alpha: Portion::product(
                Input::alpha(Reg::Texture0),
                Input::alpha(Reg::Texture1),
                Reg::Spare0,
            ),
            constants: None,
        }];
        c.final_combiner = FinalCombiner::default();
    }
    c
}

/// The program and its input images.
pub fn build(spec: &Spec) -> (Program, Vec<Image>) {
    let (w, h) = (spec.width, spec.height);
    let mut p = Program::new(w, h);
    let inputs: Vec<TexId> = (0..spec.inputs.len())
        .map(|i| p.input(&format!("in{i}")))
        .collect();
    let saved: Vec<TexId> = (0..spec.saved)
        .map(|i| p.texture(&format!("t{i}")))
        .collect();
    let maps: Vec<MapId> = spec.maps.iter().map(|&s| p.map(map(s))).collect();
    let setups: Vec<CombinerId> = spec.setups.iter().map(|&s| p.combiner(setup(s))).collect();
    let mut written: Vec<TexId> = inputs.clone();
    let pick = |v: &[TexId], i: u8| v[usize::from(i) % v.len()];
    for op in &spec.ops {
        let op = match *op {
            OpSpec::Clear(color) => Op::Clear { color },
            OpSpec::Draw {
                src,
                transfer: t,
                map: m,
                blend,
                mask,
            } => {
                let k = usize::from(blend) % (Blend::ALL.len() + 1);
                let blend = Blend::ALL.get(k).copied().unwrap_or(Blend::Xor);
                let (transfer, map) = if blend == Blend::Xor {
                    (Transfer::IDENTITY, None)
                } else {
                    (transfer(t), m.map(|m| maps[usize::from(m) % maps.len()]))
                };
                Op::Draw {
                    src: pick(&written, src),
                    transfer,
                    map,
                    blend,
                    mask: ColorMask(mask % 16),
                }
            }
            OpSpec::CopyPixels {
                transfer: t,
                map: m,
            } => Op::CopyPixels {
                transfer: transfer(t),
                map: m.map(|m| maps[usize::from(m) % maps.len()]),
            },
            OpSpec::Combine {
                tex0,
                tex1,
                setup,
                blend,
                mask,
            } => Op::Combine {
                tex0: pick(&written, tex0),
                tex1: tex1.map(|t| pick(&written, t)),
                combiner: setups[usize::from(setup) % setups.len()],
                blend: Blend::ALL[usize::from(blend) % Blend::ALL.len()],
                mask: ColorMask(mask % 16),
            },
            OpSpec::Save { dst } => {
                let dst = pick(&saved, dst);
                if !written.contains(&dst) {
                    written.push(dst);
                }
                Op::Save { dst }
            }
        };
        p.push(op);
    }
    let all = p.textures().len();
    for &o in &spec.outputs {
        p.output(TexId(u16::from(o) % all as u16));
    }
    let images = spec.inputs.iter().map(|pat| pat.image(w, h)).collect();
    (p, images)
}

/// A rule set from every combination of the rules' parts.
pub fn rules(seed: u64) -> Rules {
    let mut r = Rng::new(seed);
    Rules {
        read: r.pick(&[Read::Reciprocal, Read::Exact]),
        store: r.pick(&[Store::HalfEven, Store::HalfUp, Store::Fp16TowardZero]),
        map_index: r.pick(&[Round::HalfEven, Round::HalfUp]),
        blend_source: r.pick(&[BlendSource::Byte, BlendSource::Float]),
        modulate: r.pick(&[Modulate::Llvmpipe, Modulate::Nearest, Modulate::Floor]),
        fused: r.chance(2),
        merge_draws: r.chance(2),
    }
}
