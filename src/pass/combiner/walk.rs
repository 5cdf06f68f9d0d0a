//! The one walk over a combiner setup. [`walk`] follows the registers through the
//! general stages and the final combiner; a [`Domain`] says what a register holds
//! and how each step computes. The evaluators ([`Combiner::eval`], plain and packed),
//! the dependency analysis ([`Combiner::dependencies`]) and the WGSL generators
//! (`wgsl::combiner_body`) are domains of this one walk, so the order of the stages,
//! which register a step reads (the state before the stage), the mux's test and the
//! final combiner's `A B + (1 - A) C + D` are written here once.

use super::{
    map_input, output, packed_map, packed_product, packed_scale, product, Combiner, Input, Mapping,
    Reg, Scale, Third, PACKED_MAX,
};

/// The components a portion computes: RGB (0 to 2) or alpha (3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    /// The RGB portion, and the final combiner's RGB.
    Rgb,
    /// The alpha portion, and the final combiner's alpha.
    Alpha,
}

impl Side {
    /// The components of a 4-vector it computes.
    pub(crate) fn lanes(self) -> std::ops::Range<usize> {
        match self {
            Side::Rgb => 0..3,
            Side::Alpha => 3..4,
        }
    }
}

/// What a register holds in one use of [`walk`], and each step's arithmetic.
pub(crate) trait Domain {
    /// A register's value.
    type Value: Clone;
    /// The mux's test, from spare0's alpha before a stage.
    type Test;
    /// What the walk ends with: the final combiner's output.
    type Out;
    /// Texture unit `unit`'s texel (0 or 1).
    fn texture(&mut self, unit: usize) -> Self::Value;
    /// The zero register.
    fn zero(&mut self) -> Self::Value;
    /// Constant `k` of a stage (`None`: the final combiner's), of bytes `bytes`.
    fn constant(&mut self, stage: Option<usize>, k: usize, bytes: [u8; 4]) -> Self::Value;
    /// Spare0 and spare1 at the start, from texture 0's value.
    fn spares(&mut self, t0: &Self::Value) -> [Self::Value; 2];
    /// `input` read from its register's value `v`: its part, then its mapping; the
    /// final combiner's reads (`last`) clamp the register to [0, 255] first.
    fn read(&mut self, v: &Self::Value, input: Input, last: bool) -> Self::Value;
    /// `a * b`, or the dot product of their RGB on every component.
    fn product(&mut self, a: &Self::Value, b: &Self::Value, dot: bool, side: Side) -> Self::Value;
    /// `a + b`.
    fn sum(&mut self, a: &Self::Value, b: &Self::Value, side: Side) -> Self::Value;
    /// The mux's test of spare0.
    fn test(&mut self, spare0: &Self::Value) -> Self::Test;
    /// `test ? cd : ab`.
    fn mux(
        &mut self,
        test: &Self::Test,
        ab: &Self::Value,
        cd: &Self::Value,
        side: Side,
    ) -> Self::Value;
    /// A portion's output of its value `v`: bias, scale, clamp.
    fn output(&mut self, v: &Self::Value, bias_half: bool, scale: Scale, side: Side)
        -> Self::Value;
    /// Register `reg`, of value `old`, with `side`'s components written from `v`.
    fn write(&mut self, reg: Reg, old: &Self::Value, v: &Self::Value, side: Side) -> Self::Value;
    /// `1 - a` (the final combiner's factor of C).
    fn invert(&mut self, a: &Self::Value) -> Self::Value;
    /// The output from the final combiner's RGB sum and its alpha input G.
    fn finish(&mut self, rgb: Self::Value, alpha: Self::Value) -> Self::Out;
}

/// `combiner`'s general stages and final combiner walked in `domain`. Each stage reads
/// the registers as they were before it; a portion with no output is skipped.
pub(crate) fn walk<D: Domain>(combiner: &Combiner, d: &mut D) -> D::Out {
    let t0 = d.texture(0);
    let t1 = d.texture(1);
    let [s0, s1] = d.spares(&t0);
    let zero = d.zero();
    // In the order of `Reg::ALL`; each stage and the final combiner set the constants
    // before they read them.
    let mut regs = [zero.clone(), zero.clone(), zero, t0, t1, s0, s1];
    for (s, stage) in combiner.stages.iter().enumerate() {
        let [k0, k1] = stage.constants.unwrap_or(combiner.constants);
        regs[Reg::Constant0 as usize] = d.constant(Some(s), 0, k0);
        regs[Reg::Constant1 as usize] = d.constant(Some(s), 1, k1);
        let before = regs.clone();
        let test = d.test(&before[Reg::Spare0 as usize]);
        for (p, side) in [(&stage.rgb, Side::Rgb), (&stage.alpha, Side::Alpha)] {
            if p.outputs().iter().all(Option::is_none) {
                continue;
            }
            let pair = |d: &mut D, x: Input, y: Input, dot: bool| {
                let x = d.read(&before[x.reg as usize], x, false);
                let y = d.read(&before[y.reg as usize], y, false);
                d.product(&x, &y, dot, side)
            };
            let ab = pair(d, p.a, p.b, p.dot_ab);
            let cd = pair(d, p.c, p.d, p.dot_cd);
            let third = match p.kind {
                Third::Sum => d.sum(&ab, &cd, side),
                Third::Mux => d.mux(&test, &ab, &cd, side),
            };
            for (reg, v) in p.outputs().into_iter().zip([ab, cd, third]) {
                if let Some(reg) = reg {
                    let v = d.output(&v, p.bias_half, p.scale, side);
                    regs[reg as usize] = d.write(reg, &regs[reg as usize], &v, side);
                }
            }
        }
    }
    let [k0, k1] = combiner.constants;
    regs[Reg::Constant0 as usize] = d.constant(None, 0, k0);
    regs[Reg::Constant1 as usize] = d.constant(None, 1, k1);
    let f = &combiner.final_combiner;
    let read = |d: &mut D, i: Input| d.read(&regs[i.reg as usize], i, true);
    let a = read(d, f.a);
    let (b, c, dd, g) = (read(d, f.b), read(d, f.c), read(d, f.d), read(d, f.g));
    // The final combiner: A B + (1 - A) C + D.
    let inverse = d.invert(&a);
    let ab = d.product(&a, &b, false, Side::Rgb);
    let ic = d.product(&inverse, &c, false, Side::Rgb);
    let sum = d.sum(&ab, &ic, Side::Rgb);
    let sum = d.sum(&sum, &dd, Side::Rgb);
    d.finish(sum, g)
}

/// The component of a 4-vector `v` that `input` reads on component `c`.
fn part<T: Copy>(v: &[T; 4], input: Input, c: usize) -> T {
    match input.part {
        super::Part::Rgb => v[c],
        super::Part::Alpha => v[3],
        super::Part::Blue => v[2],
    }
}

/// `v` with `side`'s components from `new`.
fn written<T: Copy>(old: &[T; 4], new: &[T; 4], side: Side) -> [T; 4] {
    let mut v = *old;
    for c in side.lanes() {
        v[c] = new[c];
    }
    v
}

/// `f` on `side`'s components, `fill` on the others.
fn lanes<T: Copy>(side: Side, fill: T, mut f: impl FnMut(usize) -> T) -> [T; 4] {
    let mut v = [fill; 4];
    for c in side.lanes() {
        v[c] = f(c);
    }
    v
}

/// The model's arithmetic on the 9-bit signed components (`Combiner::eval`).
pub(crate) struct Eval {
    /// The two texels.
    pub(crate) texels: [[u8; 4]; 2],
}

impl Domain for Eval {
    type Value = [i32; 4];
    type Test = bool;
    type Out = [u8; 4];
    fn texture(&mut self, unit: usize) -> [i32; 4] {
        self.texels[unit].map(i32::from)
    }
    fn zero(&mut self) -> [i32; 4] {
        [0; 4]
    }
    fn constant(&mut self, _: Option<usize>, _: usize, bytes: [u8; 4]) -> [i32; 4] {
        bytes.map(i32::from)
    }
    fn spares(&mut self, t0: &[i32; 4]) -> [[i32; 4]; 2] {
        [[0, 0, 0, t0[3]], [0; 4]]
    }
    fn read(&mut self, v: &[i32; 4], input: Input, last: bool) -> [i32; 4] {
        std::array::from_fn(|c| {
            let e = part(v, input, c);
            map_input(if last { e.clamp(0, 255) } else { e }, input.mapping)
        })
    }
    fn product(&mut self, a: &[i32; 4], b: &[i32; 4], dot: bool, side: Side) -> [i32; 4] {
        if dot {
            [(0..3).map(|k| product(a[k], b[k])).sum(); 4]
        } else {
            lanes(side, 0, |c| product(a[c], b[c]))
        }
    }
    fn sum(&mut self, a: &[i32; 4], b: &[i32; 4], side: Side) -> [i32; 4] {
        lanes(side, 0, |c| a[c] + b[c])
    }
    fn test(&mut self, spare0: &[i32; 4]) -> bool {
        spare0[3] >= 128
    }
    fn mux(&mut self, test: &bool, ab: &[i32; 4], cd: &[i32; 4], _: Side) -> [i32; 4] {
        if *test {
            *cd
        } else {
            *ab
        }
    }
    fn output(&mut self, v: &[i32; 4], bias_half: bool, scale: Scale, side: Side) -> [i32; 4] {
        lanes(side, 0, |c| output(v[c], bias_half, scale))
    }
    fn write(&mut self, _: Reg, old: &[i32; 4], v: &[i32; 4], side: Side) -> [i32; 4] {
        written(old, v, side)
    }
    fn invert(&mut self, a: &[i32; 4]) -> [i32; 4] {
        a.map(|v| 255 - v)
    }
    fn finish(&mut self, rgb: [i32; 4], alpha: [i32; 4]) -> [u8; 4] {
        let byte = |v: i32| v.clamp(0, 255) as u8;
        [byte(rgb[0]), byte(rgb[1]), byte(rgb[2]), byte(alpha[3])]
    }
}

/// A component's dependencies: the bytes it reads (bit `c` texture 0's component
/// `c`, bit `4 + c` texture 1's) and its value where the constants fix it.
type Dep = (u8, Option<i32>);

/// The bytes each output reads, values known from the constants followed so that a
/// product with a zero factor reads nothing (`Combiner::dependencies`).
pub(crate) struct Dependencies;

/// The product of two components' dependencies.
fn times((ma, va): Dep, (mb, vb): Dep) -> Dep {
    match (va, vb) {
        (Some(0), _) | (_, Some(0)) => (0, Some(0)),
        (Some(a), Some(b)) => (0, Some(product(a, b))),
        _ => (ma | mb, None),
    }
}

/// The sum of two components' dependencies.
fn plus((ma, va): Dep, (mb, vb): Dep) -> Dep {
    (ma | mb, va.zip(vb).map(|(a, b)| a + b))
}

impl Domain for Dependencies {
    type Value = [Dep; 4];
    type Test = Dep;
    type Out = [u8; 4];
    fn texture(&mut self, unit: usize) -> [Dep; 4] {
        [1, 2, 4, 8].map(|m| (m << (4 * unit), None))
    }
    fn zero(&mut self) -> [Dep; 4] {
        [(0, Some(0)); 4]
    }
    fn constant(&mut self, _: Option<usize>, _: usize, bytes: [u8; 4]) -> [Dep; 4] {
        bytes.map(|v| (0, Some(i32::from(v))))
    }
    fn spares(&mut self, t0: &[Dep; 4]) -> [[Dep; 4]; 2] {
        let zero = (0, Some(0));
        [[zero, zero, zero, t0[3]], [zero; 4]]
    }
    fn read(&mut self, v: &[Dep; 4], input: Input, last: bool) -> [Dep; 4] {
        std::array::from_fn(|c| {
            let (m, v) = part(v, input, c);
            let v = v.map(|e| map_input(if last { e.clamp(0, 255) } else { e }, input.mapping));
            (m, v)
        })
    }
    fn product(&mut self, a: &[Dep; 4], b: &[Dep; 4], dot: bool, side: Side) -> [Dep; 4] {
        if dot {
            [(0..3).map(|k| times(a[k], b[k])).fold((0, Some(0)), plus); 4]
        } else {
            lanes(side, (0, Some(0)), |c| times(a[c], b[c]))
        }
    }
    fn sum(&mut self, a: &[Dep; 4], b: &[Dep; 4], side: Side) -> [Dep; 4] {
        lanes(side, (0, Some(0)), |c| plus(a[c], b[c]))
    }
    fn test(&mut self, spare0: &[Dep; 4]) -> Dep {
        spare0[3]
    }
    fn mux(&mut self, test: &Dep, ab: &[Dep; 4], cd: &[Dep; 4], side: Side) -> [Dep; 4] {
        let (mask, value) = *test;
        lanes(side, (0, Some(0)), |c| match value.map(|t| t >= 128) {
            Some(true) => cd[c],
            Some(false) => ab[c],
            None => {
                let (ab, cd) = (ab[c], cd[c]);
                (ab.0 | cd.0 | mask, ab.1.filter(|_| ab.1 == cd.1))
            }
        })
    }
    fn output(&mut self, v: &[Dep; 4], bias_half: bool, scale: Scale, side: Side) -> [Dep; 4] {
        lanes(side, (0, Some(0)), |c| {
            (v[c].0, v[c].1.map(|v| output(v, bias_half, scale)))
        })
    }
    fn write(&mut self, _: Reg, old: &[Dep; 4], v: &[Dep; 4], side: Side) -> [Dep; 4] {
        written(old, v, side)
    }
    fn invert(&mut self, a: &[Dep; 4]) -> [Dep; 4] {
        a.map(|(m, v)| (m, v.map(|v| 255 - v)))
    }
    fn finish(&mut self, rgb: [Dep; 4], alpha: [Dep; 4]) -> [u8; 4] {
        [rgb[0].0, rgb[1].0, rgb[2].0, alpha[3].0]
    }
}

/// What a packed domain's register holds: its value as each part reads it (RGB,
/// alpha, blue, in the order of [`Part`](super::Part)'s variants). A spare holds one
/// scalar, read alike by every part.
pub(crate) type Parts<T> = [T; 3];

/// Which of [`Parts`] `input` reads.
pub(crate) fn part_index(input: Input) -> usize {
    input.part as usize
}

/// Whether a packed setup's write of `side` to `reg` lands: only the RGB portion's,
/// and only in a spare (the other registers keep their bytes).
pub(crate) fn packed_lands(reg: Reg, side: Side) -> bool {
    side == Side::Rgb && matches!(reg, Reg::Spare0 | Reg::Spare1)
}

/// Section 6.1's packed 16.8 luminance (`Combiner::eval` of a packed setup): the
/// mux, bias and dot products have no packed meaning and are ignored (a validated
/// setup has none).
pub(crate) struct PackedEval {
    /// The two texels.
    pub(crate) texels: [[u8; 4]; 2],
}

/// A byte register's packed reads.
fn packed_parts(bytes: [u8; 4]) -> Parts<u32> {
    [
        super::pack(bytes),
        u32::from(bytes[3]) << 8,
        u32::from(bytes[2]) << 8,
    ]
}

impl Domain for PackedEval {
    type Value = Parts<u32>;
    type Test = ();
    type Out = [u8; 4];
    fn texture(&mut self, unit: usize) -> Parts<u32> {
        packed_parts(self.texels[unit])
    }
    fn zero(&mut self) -> Parts<u32> {
        [0; 3]
    }
    fn constant(&mut self, _: Option<usize>, _: usize, bytes: [u8; 4]) -> Parts<u32> {
        packed_parts(bytes)
    }
    fn spares(&mut self, _: &Parts<u32>) -> [Parts<u32>; 2] {
        [[0; 3]; 2]
    }
    fn read(&mut self, v: &Parts<u32>, input: Input, _: bool) -> Parts<u32> {
        [packed_map(v[part_index(input)], input.mapping); 3]
    }
    fn product(&mut self, a: &Parts<u32>, b: &Parts<u32>, _: bool, _: Side) -> Parts<u32> {
        [packed_product(a[0], b[0]); 3]
    }
    fn sum(&mut self, a: &Parts<u32>, b: &Parts<u32>, _: Side) -> Parts<u32> {
        [(a[0] + b[0]).min(PACKED_MAX); 3]
    }
    fn test(&mut self, _: &Parts<u32>) {}
    fn mux(&mut self, _: &(), ab: &Parts<u32>, cd: &Parts<u32>, side: Side) -> Parts<u32> {
        self.sum(ab, cd, side)
    }
    fn output(&mut self, v: &Parts<u32>, _: bool, scale: Scale, _: Side) -> Parts<u32> {
        [packed_scale(v[0], scale); 3]
    }
    fn write(&mut self, reg: Reg, old: &Parts<u32>, v: &Parts<u32>, side: Side) -> Parts<u32> {
        if packed_lands(reg, side) {
            *v
        } else {
            *old
        }
    }
    fn invert(&mut self, a: &Parts<u32>) -> Parts<u32> {
        [packed_map(a[0], Mapping::UnsignedInvert); 3]
    }
    fn finish(&mut self, rgb: Parts<u32>, alpha: Parts<u32>) -> [u8; 4] {
        let l = rgb[0];
        [
            (l >> 16) as u8,
            (l >> 8) as u8,
            l as u8,
            (alpha[0] >> 8).min(255) as u8,
        ]
    }
}

/// The bytes each output of a packed setup reads (`Combiner::dependencies`): every
/// byte an input reads, followed through the spares.
pub(crate) struct PackedDependencies;

impl Domain for PackedDependencies {
    type Value = Parts<u8>;
    type Test = ();
    type Out = [u8; 4];
    fn texture(&mut self, unit: usize) -> Parts<u8> {
        [0b0111, 0b1000, 0b0100].map(|m| m << (4 * unit))
    }
    fn zero(&mut self) -> Parts<u8> {
        [0; 3]
    }
    fn constant(&mut self, _: Option<usize>, _: usize, _: [u8; 4]) -> Parts<u8> {
        [0; 3]
    }
    fn spares(&mut self, _: &Parts<u8>) -> [Parts<u8>; 2] {
        [[0; 3]; 2]
    }
    fn read(&mut self, v: &Parts<u8>, input: Input, _: bool) -> Parts<u8> {
        [v[part_index(input)]; 3]
    }
    fn product(&mut self, a: &Parts<u8>, b: &Parts<u8>, _: bool, _: Side) -> Parts<u8> {
        [a[0] | b[0]; 3]
    }
    fn sum(&mut self, a: &Parts<u8>, b: &Parts<u8>, _: Side) -> Parts<u8> {
        [a[0] | b[0]; 3]
    }
    fn test(&mut self, _: &Parts<u8>) {}
    fn mux(&mut self, _: &(), ab: &Parts<u8>, cd: &Parts<u8>, side: Side) -> Parts<u8> {
        self.sum(ab, cd, side)
    }
    fn output(&mut self, v: &Parts<u8>, _: bool, _: Scale, _: Side) -> Parts<u8> {
        *v
    }
    fn write(&mut self, reg: Reg, old: &Parts<u8>, v: &Parts<u8>, side: Side) -> Parts<u8> {
        if packed_lands(reg, side) {
            *v
        } else {
            *old
        }
    }
    fn invert(&mut self, a: &Parts<u8>) -> Parts<u8> {
        *a
    }
    fn finish(&mut self, rgb: Parts<u8>, alpha: Parts<u8>) -> [u8; 4] {
        [rgb[0], rgb[0], rgb[0], alpha[0]]
    }
}

/// [`Eval`] or [`PackedEval`] of `combiner`, as its `packed` says.
pub(crate) fn eval(combiner: &Combiner, texels: [[u8; 4]; 2]) -> [u8; 4] {
    if combiner.packed {
        walk(combiner, &mut PackedEval { texels })
    } else {
        walk(combiner, &mut Eval { texels })
    }
}

/// [`Dependencies`] or [`PackedDependencies`] of `combiner`.
pub(crate) fn dependencies(combiner: &Combiner) -> [u8; 4] {
    if combiner.packed {
        walk(combiner, &mut PackedDependencies)
    } else {
        walk(combiner, &mut Dependencies)
    }
}
