//! The planner: rewrites of a [`Program`] that keep every byte of its output.

use super::eval::{Eval, Node};
use super::fuse::Shape;
use super::lower::lower;
use super::op::{ColorMask, Op, TexId};
use super::program::Program;
use super::Blend;
use crate::rules::Rules;

/// Folds each CopyPixels that directly follows a plain draw into that draw.
///
/// `blendtex(x)` (identity, no map, replace, all channels) leaves the framebuffer equal
/// to `x`, byte for byte; a CopyPixels through a transfer and map then computes, per
/// channel, exactly what drawing `x` through them computes. So the pair becomes one
/// draw: one pass fewer, the same framebuffer and the same saves.
///
/// Returns the new program and, for every op count `n` of the old one, the op count of
/// the new one at the same point (`positions[n]`), to carry marks over.
pub fn fold_transfers(program: &Program) -> (Program, Vec<usize>) {
    let mut out = program.prefix(0);
    let ops = program.ops();
    let mut positions = Vec::with_capacity(ops.len() + 1);
    positions.push(0);
    let mut i = 0;
    while i < ops.len() {
        if let (
            Op::Draw {
                src,
                transfer,
                map: None,
                blend: Blend::Replace,
                mask: ColorMask::ALL,
            },
            Some(&Op::CopyPixels {
                transfer: t,
                map: m,
            }),
        ) = (&ops[i], ops.get(i + 1))
        {
            if transfer.is_identity() {
                out.push(Op::Draw {
                    src: *src,
                    transfer: t,
                    map: m,
                    blend: Blend::Replace,
                    mask: ColorMask::ALL,
                });
                // The point between the pair's two ops has no counterpart; it maps to
                // just before the folded draw.
                positions.push(out.ops().len() - 1);
                positions.push(out.ops().len());
                i += 2;
                continue;
            }
        }
        out.push(ops[i].clone());
        positions.push(out.ops().len());
        i += 1;
    }
    (out, positions)
}

/// What a caller reads after a run: textures and their channels.
pub type Reads = [(TexId, ColorMask)];

/// What running a program costs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Cost {
    /// Render passes.
    pub passes: usize,
    /// Texture copies.
    pub copies: usize,
    /// Texels shaded or copied: the passes and copies times the texels each covers.
    pub texels: u64,
}

impl Cost {
    /// The cost of `program` over its whole framebuffer.
    pub fn of(program: &Program) -> Cost {
        let area = u64::from(program.width()) * u64::from(program.height());
        Cost {
            passes: program.passes(),
            copies: program.copies(),
            texels: (program.passes() + program.copies()) as u64 * area,
        }
    }
}

/// A program pruned by [`prune`], with its cost before and after.
#[derive(Debug, Clone, PartialEq)]
pub struct Pruned {
    /// The pruned program.
    pub program: Program,
    /// The cost of the program as given.
    pub before: Cost,
    /// The cost of the pruned program.
    pub after: Cost,
    /// Ops that changed nothing (their surfaces already held what they wrote).
    pub no_ops: usize,
    /// Passes whose result is one colour at every texel, made clears.
    pub cleared: usize,
    /// Ops whose result nobody reads.
    pub dead: usize,
}

/// A liveness bit beyond the four channels: the texture is drawn by a kept op, which
/// may read none of its channels (a combiner stage that multiplies them by 0) but
/// needs it saved before.
const REFERENCED: u8 = 16;

/// The part of a program the output depends on, for inputs of `shape` and a machine
/// that follows `rules`, when the caller reads only `reads` (every channel of
/// [`Program::outputs`] where empty).
///
/// It follows every channel of every texture and of the framebuffer through the
/// program, knowing which hold one byte at every texel (uniform input channels, clears,
/// and what is computed from them alone, evaluated by `rules` exactly as the machines
/// compute it) and which equal another channel. Then:
///
/// 1. an op that leaves every surface it writes as it was is dropped: a modulate by a
///    weight of 1, an add of 0, a save of what the texture holds already;
/// 2. a pass whose framebuffer is one colour at every texel becomes a clear to it;
///    this cuts what it read loose (a decomposition of a uniform `r`, a lookup of
///    constant indices);
/// 3. working back from what the caller reads, channel by channel, every op whose
///    written channels nobody reads afterwards is dropped: the corners whose weight
///    is 0 at every texel (4 of the 8 in a slice at integer `r`), octaves whose weight
///    is under half an LSB, saves and channels nobody reads.
///
/// So the read channels come out with the same bytes on every machine that follows
/// `rules` (the planner does not change a single op that is kept, other than a pass
/// made a clear to the colour it left). The shape is the one the run will have: a
/// program pruned for `r` at an integer is wrong for other `r`.
///
/// An invalid program ([`Program::validate`]), a shape of another number of inputs, or
/// a read of a texture the program does not declare is an error.
pub fn prune(
    program: &Program,
    rules: &Rules,
    shape: &Shape,
    reads: &Reads,
) -> crate::Result<Pruned> {
    shape.check(program)?;
    let textures = program.textures().len();
    if let Some(&(t, _)) = reads.iter().find(|(t, _)| usize::from(t.0) >= textures) {
        return Err(crate::ProgramError::UnknownId {
            what: "texture",
            index: usize::from(t.0),
            op: program.ops().len(),
        }
        .into());
    }
    Ok(prune_checked(program, rules, shape, reads))
}

fn prune_checked(program: &Program, rules: &Rules, shape: &Shape, reads: &Reads) -> Pruned {
    let (kept, no_ops, cleared) = rewrite(program, rules, shape);
    let mut live = Live::read(program, reads);
    // An op is kept where it changes a channel read later, walking back from the end.
    let mut needed = vec![false; kept.len()];
    for (n, op) in kept.iter().enumerate().rev() {
        if let Some((op, changes)) = op {
            needed[n] = live.keeps(program, op, *changes);
        }
    }
    let dead = kept
        .iter()
        .zip(&needed)
        .filter(|(op, &keep)| op.is_some() && !keep)
        .count();
    let mut out = program.prefix(0);
    for (op, keep) in kept.into_iter().zip(needed) {
        if let (Some((op, _)), true) = (op, keep) {
            out.push(op);
        }
    }
    Pruned {
        before: Cost::of(program),
        after: Cost::of(&out),
        program: out,
        no_ops,
        cleared,
        dead,
    }
}

/// An op as rewritten and the channels it changes: one per op of the program.
type Kept = Vec<Option<(Op, u8)>>;

/// Rewrites 1 and 2: each op of `program` run through the evaluator under `rules`
/// and `shape`'s uniform channels, with the channels it changes (of the framebuffer,
/// or of a saved texture); `None` where it is dropped as a no-op, a clear where its
/// pass leaves a known framebuffer. With the counts of each.
fn rewrite(program: &Program, rules: &Rules, shape: &Shape) -> (Kept, usize, usize) {
    let ops = program.ops();
    // Uniform input channels are their constants; the others are distinct unknowns.
    let mut ev = Eval::new(program, rules, |v| match shape.uniform(usize::from(v)) {
        Some(b) => Node::Const(b),
        None => Node::Input(v),
    });
    let mut saved: Vec<bool> = program.textures().iter().map(|t| t.input).collect();
    let steps = lower(program).steps;
    // Lowering adds a clear where the program begins with none: one step per op after.
    let first = steps.len() - ops.len();
    for step in &steps[..first] {
        ev.step(step);
    }
    let mut kept: Kept = Vec::with_capacity(ops.len());
    let (mut no_ops, mut cleared) = (0, 0);
    for (op, step) in ops.iter().zip(&steps[first..]) {
        let surface = |ev: &Eval| match *op {
            Op::Save { dst } => ev.textures[usize::from(dst.0)],
            _ => ev.fb,
        };
        let before = surface(&ev);
        ev.step(step);
        let after = surface(&ev);
        // A texture saved for the first time changes, whatever it held.
        let first_save = match *op {
            Op::Save { dst } => !std::mem::replace(&mut saved[usize::from(dst.0)], true),
            _ => false,
        };
        if before == after && !first_save {
            no_ops += 1;
            kept.push(None);
            continue;
        }
        let changes = (0..4).fold(0u8, |m, c| {
            m | u8::from(first_save || before[c] != after[c]) << c
        });
        let constant = after.map(|id| ev.graph.constant(id));
        if op.is_pass() && constant.iter().all(Option::is_some) && !matches!(op, Op::Clear { .. }) {
            cleared += 1;
            let clear = Op::Clear {
                color: constant.map(|b| b.unwrap_or(0)),
            };
            kept.push(Some((clear, changes)));
        } else {
            kept.push(Some((op.clone(), changes)));
        }
    }
    (kept, no_ops, cleared)
}

/// Rewrite 3's liveness, per channel (a mask) of every texture and of the
/// framebuffer, as it walks back over the ops.
struct Live {
    textures: Vec<u8>,
    fb: u8,
}

impl Live {
    /// What the caller reads after the program: `reads`, or (where it names none) the
    /// program's outputs, or the framebuffer of a program without outputs.
    fn read(program: &Program, reads: &Reads) -> Live {
        let mut live = Live {
            textures: vec![0u8; program.textures().len()],
            fb: 0,
        };
        if reads.is_empty() {
            if program.outputs().is_empty() {
                live.fb = ColorMask::ALL.0;
            }
            for t in program.outputs() {
                live.textures[usize::from(t.0)] = ColorMask::ALL.0;
            }
        }
        for (t, m) in reads {
            if let Some(l) = live.textures.get_mut(usize::from(t.0)) {
                *l |= m.0;
            }
        }
        live
    }

    /// Whether `op`, which changes the channels `changes`, changes one read later;
    /// if so, the channels it computes its written ones from become live (changed or
    /// not: a kept op computes every channel it writes), and those it overwrites dead.
    fn keeps(&mut self, program: &Program, op: &Op, changes: u8) -> bool {
        match *op {
            Op::Clear { .. } => {
                let keep = self.fb & changes != 0;
                if keep {
                    self.fb = 0;
                }
                keep
            }
            Op::Save { dst } => {
                let l = &mut self.textures[usize::from(dst.0)];
                let keep = *l & changes != 0 || *l == REFERENCED;
                if keep {
                    self.fb |= *l & ColorMask::ALL.0;
                    *l = 0;
                }
                keep
            }
            Op::Draw {
                src, blend, mask, ..
            } => {
                let used = self.fb & mask.0;
                let keep = used & changes != 0;
                if keep {
                    self.draw(blend, mask, used);
                    self.textures[usize::from(src.0)] |= used | REFERENCED;
                }
                keep
            }
            Op::CopyPixels { .. } => self.fb & changes != 0,
            Op::Combine {
                tex0,
                tex1,
                combiner,
                blend,
                mask,
            } => {
                let used = self.fb & mask.0;
                let keep = used & changes != 0;
                if keep {
                    let deps = program.combiners()[usize::from(combiner.0)].dependencies();
                    let read = (0..4)
                        .filter(|&c| used >> c & 1 == 1)
                        .fold(0u8, |m, c| m | deps[c]);
                    self.draw(blend, mask, used);
                    self.textures[usize::from(tex0.0)] |= read & 15 | REFERENCED;
                    if let Some(t1) = tex1 {
                        self.textures[usize::from(t1.0)] |= read >> 4 | REFERENCED;
                    }
                }
                keep
            }
        }
    }

    /// A kept draw's framebuffer channels: those it writes are dead before it, unless
    /// it blends onto them (`used`: its written channels read later).
    fn draw(&mut self, blend: Blend, mask: ColorMask, used: u8) {
        self.fb &= !mask.0;
        if blend != Blend::Replace {
            self.fb |= used;
        }
    }
}

/// The covered texels of an image packed densely, row by row: every op of a program
/// is pointwise, so a program run over the packed texels computes, at each, what it
/// computes at the texel's place in the whole image, over fewer texels.
///
/// This is how a program is restricted to the texels an atlas covers: no machine
/// needs a scissor or a stencil, and the bytes are those of the whole image's run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Compaction {
    width: u32,
    height: u32,
    texels: Vec<u32>,
}

impl Compaction {
    /// Packs the texels where `coverage` is true into rows of at most `width`
    /// (the whole image's width, say); [`SceneError::EmptyCoverage`](crate::SceneError::EmptyCoverage) if none is.
    pub fn new(coverage: &[bool], width: u32) -> crate::Result<Compaction> {
        let texels: Vec<u32> = (0..coverage.len() as u32)
            .filter(|&i| coverage[i as usize])
            .collect();
        if texels.is_empty() {
            return Err(crate::SceneError::EmptyCoverage.into());
        }
        let width = width.clamp(1, texels.len() as u32);
        let height = (texels.len() as u32).div_ceil(width);
        Ok(Compaction {
            width,
            height,
            texels,
        })
    }

    /// Width of the packed image.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height of the packed image.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Covered texels.
    pub fn covered(&self) -> usize {
        self.texels.len()
    }

    /// The packed image of `values` (one per texel of the whole image): the covered
    /// ones in order, then the last of them again to fill the last row.
    pub fn gather<T: Copy>(&self, values: &[T]) -> Vec<T> {
        let n = self.width as usize * self.height as usize;
        let last = self.texels.len() - 1;
        (0..n)
            .map(|k| values[self.texels[k.min(last)] as usize])
            .collect()
    }

    /// The whole image (`len` texels) from a packed one: the packed values at their
    /// places, `fill` elsewhere.
    pub fn scatter<T: Copy>(&self, packed: &[T], fill: T, len: usize) -> Vec<T> {
        let mut out = vec![fill; len];
        for (k, &i) in self.texels.iter().enumerate() {
            if let (Some(o), Some(&v)) = (out.get_mut(i as usize), packed.get(k)) {
                *o = v;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::{FusedMachine, Machine, SoftMachine, Target};
    use crate::pass::combiner::tests::{setup, Rng};
    use crate::pass::fuse::Shape;
    use crate::pass::{Image, PixelMap, Recorder};

    const W: u32 = 8;
    const H: u32 = 4;

    /// An input image whose `uniform` channels hold one byte at every texel.
    fn image(rng: &mut Rng, uniform: [bool; 4]) -> Image {
        let fixed = rng.texel();
        let mut rgba = Vec::new();
        for _ in 0..W * H {
            let t = rng.texel();
            rgba.extend((0..4).map(|c| if uniform[c] { fixed[c] } else { t[c] }));
        }
        Image::new(W, H, rgba).expect("an image")
    }

    /// A random program of up to 24 ops over two inputs, two saved textures (both
    /// outputs), four maps and, in one program of three, two combiner setups (the soft
    /// machine tables a combiner draw from 65 536 texels, which is slow).
    fn program(rng: &mut Rng) -> Program {
        let mut p = Program::new(W, H);
        let inputs = [p.input("a"), p.input("b")];
        let saved = [p.texture("s"), p.texture("t")];
        let tables: [[u8; 256]; 4] = [
            std::array::from_fn(|i| i as u8),
            [rng.byte(); 256],
            std::array::from_fn(|_| rng.byte()),
            std::array::from_fn(|i| if i >= 128 { 255 } else { 0 }),
        ];
        let maps = tables.map(|t| p.map(PixelMap::luminance(&t).expect("a table")));
        let combiners = [false, rng.below(3) == 0].map(|packed| p.combiner(setup(rng, packed)));
        let textures = [inputs[0], inputs[1], saved[0], saved[1]];
        let transfers = [
            (1.0, 0.0),
            (0.5, 0.25),
            (2.0, -0.5),
            (0.0, 0.5),
            (-1.0, 1.0),
        ];
        let blends = [
            Blend::Replace,
            Blend::Add,
            Blend::Subtract,
            Blend::ReverseSubtract,
        ];
        let blends = [
            &blends[..],
            &[Blend::Modulate, Blend::ModulateInverse, Blend::Xor],
        ]
        .concat();
        let combine = rng.below(3) == 0;
        let mut r = Recorder::new(&mut p);
        r.clear(rng.texel()).savetex(saved[1]);
        for _ in 0..1 + rng.below(24) {
            match rng.below(if combine { 12 } else { 11 }) {
                0 => r.clear(rng.texel()),
                1 => r.set_pixel_transfer(rng.pick(&transfers).0, rng.pick(&transfers).1),
                2 => r.reset_pixel_transfer(),
                3 => r.set_pixel_map(rng.pick(&maps)),
                4 => r.blend(rng.pick(&blends)),
                5 => r.color_mask(ColorMask(1 + rng.below(15) as u8)),
                6 | 7 => r.blendtex(rng.pick(&textures)),
                8 => r.copy_pixels(),
                9 => r.savetex(rng.pick(&saved)),
                10 => r.draw_pixels(rng.pick(&textures)),
                _ => {
                    let tex1 =
                        (rng.below(4) > 0).then(|| rng.pick(&[saved[0], saved[1], inputs[1]]));
                    r.blend2tex(rng.pick(&combiners), rng.pick(&textures), tex1)
                }
            };
        }
        r.savetex(saved[0]);
        p.output(saved[0]);
        p.output(saved[1]);
        p
    }

    fn run(m: &mut dyn Machine, p: &Program, inputs: &[&Image]) -> Vec<Vec<u8>> {
        m.run(p, inputs).expect("a run");
        let outputs = p.outputs().iter();
        outputs
            .map(|&t| m.read(Target::Texture(t)).expect("an output").into_rgba())
            .collect()
    }

    /// Random programs on inputs with uniform channels, read whole or in part: the
    /// pruned program is valid, costs no more, and gives the read channels' bytes of
    /// the program as given, on the soft machine under each rule set (the fp16 store
    /// and a measured modulate among them, whose blends the evaluator tables); so does
    /// the fused machine (whose plan is the evaluator's graph) on the pruned program.
    #[test]
    fn pruned_random_programs_keep_the_bytes_read() {
        let mut rng = Rng(0x6a09_e667_f3bc_c908);
        let fused = Rules {
            fused: true,
            ..Rules::HALF_UP
        };
        let fp16 = Rules {
            store: crate::rules::Store::Fp16TowardZero,
            ..Rules::SOFTPIPE
        };
        let table = crate::rules::ModulateTable::of(|s, d| s & d, |s, d| s | d);
        let measured = Rules {
            modulate: crate::rules::Modulate::Measured(table),
            ..Rules::LAVAPIPE
        };
        let rule_sets = [Rules::LAVAPIPE, Rules::SOFTPIPE, fused, fp16, measured];
        let mut machines = rule_sets.map(SoftMachine::with_rules);
        let mut fused_machines = rule_sets.map(FusedMachine::with_rules);
        let (mut checked, mut pruned_some) = (0, 0);
        for _ in 0..1500 {
            let p = program(&mut rng);
            if p.validate().is_err() {
                continue;
            }
            let uniform: [[bool; 4]; 2] = [(); 2].map(|_| [(); 4].map(|_| rng.below(2) == 0));
            let inputs = uniform.map(|u| image(&mut rng, u));
            let refs: Vec<&Image> = inputs.iter().collect();
            let shape = Shape::of(&[inputs[0].rgba(), inputs[1].rgba()]);
            let reads: Vec<(TexId, ColorMask)> = match rng.below(3) {
                0 => vec![],
                _ => vec![(
                    p.outputs()[rng.below(2)],
                    ColorMask(1 + rng.below(15) as u8),
                )],
            };
            let which = rng.below(rule_sets.len());
            let (rules, m) = (rule_sets[which], &mut machines[which]);
            let fm = &mut fused_machines[which];
            let pruned = prune(&p, &rules, &shape, &reads).expect("a prune");
            let q = &pruned.program;
            q.validate()
                .unwrap_or_else(|e| panic!("{e}\n{}", q.listing()));
            assert!(pruned.after.passes <= pruned.before.passes);
            assert_eq!(pruned.after, Cost::of(q));
            pruned_some += usize::from(q.ops().len() < p.ops().len());
            let (want, got) = (run(m, &p, &refs), run(m, q, &refs));
            let fused_got = run(fm, q, &refs);
            for (o, &t) in p.outputs().iter().enumerate() {
                let mask = match reads.first() {
                    None => ColorMask::ALL,
                    Some(&(r, mask)) if r == t => mask,
                    Some(_) => continue,
                };
                for c in (0..4).filter(|&c| mask.writes(c)) {
                    let at = |v: &[u8]| v.iter().skip(c).step_by(4).copied().collect::<Vec<_>>();
                    let listing = || format!("{}\npruned:\n{}", p.listing(), q.listing());
                    assert!(
                        at(&want[o]) == at(&got[o]),
                        "{rules}: output {o} channel {c}\n{}",
                        listing()
                    );
                    assert!(
                        at(&want[o]) == at(&fused_got[o]),
                        "{rules}: fused, output {o} channel {c}\n{}",
                        listing()
                    );
                }
            }
            checked += 1;
        }
        assert!(
            checked > 400 && pruned_some > 100,
            "{checked} checked, {pruned_some} pruned"
        );
    }

    /// One uniform input (`u`, a single colour) and one that varies (`a`): the shape
    /// of such inputs.
    fn two_inputs(p: &mut Program, colour: [u8; 4]) -> (TexId, TexId, Shape) {
        let (a, u) = (p.input("a"), p.input("u"));
        let varying: Vec<u8> = (0..W * H * 4).map(|i| (i * 37 % 256) as u8).collect();
        let uniform: Vec<u8> = (0..W * H).flat_map(|_| colour).collect();
        (a, u, Shape::of(&[&varying, &uniform]))
    }

    /// What the documentation's three rewrites remove, op by op: ops whose result
    /// nobody reads, ops that leave what they write as it was, a pass of one colour
    /// made a clear; and a channel read only in part keeps the ops of that channel.
    #[test]
    fn the_planner_removes_dead_ops_no_ops_and_makes_uniform_passes_clears() {
        let rules = Rules::LAVAPIPE;
        let draw = |src, blend, mask| Op::Draw {
            src,
            transfer: crate::pass::Transfer::IDENTITY,
            map: None,
            blend,
            mask,
        };
        // Dead: everything after the save of the output, and the clear under a replace.
        let mut p = Program::new(W, H);
        let (a, _, shape) = two_inputs(&mut p, [255, 0, 255, 0]);
        let (s, t) = (p.texture("s"), p.texture("t"));
        Recorder::new(&mut p)
            .clear([1; 4])
            .blendtex(a)
            .savetex(s)
            .clear([2; 4])
            .blendtex(a)
            .savetex(t);
        p.output(s);
        let pruned = prune(&p, &rules, &shape, &[]).expect("a prune");
        let kept = [draw(a, Blend::Replace, ColorMask::ALL), Op::Save { dst: s }];
        assert_eq!(pruned.program.ops(), kept);
        assert_eq!((pruned.dead, pruned.no_ops, pruned.cleared), (4, 0, 0));
        assert_eq!(
            pruned.before,
            Cost {
                passes: 4,
                copies: 2,
                texels: 6 * 32
            }
        );
        assert_eq!(
            pruned.after,
            Cost {
                passes: 1,
                copies: 1,
                texels: 2 * 32
            }
        );
        // No-ops: a modulate by the 255 channels of `u` and an add of its 0 channels,
        // and a second save of what `s` holds. A blue-only read keeps only the ops
        // that write blue: the modulate of red by `a` goes too.
        let mut p = Program::new(W, H);
        let (a, u, shape) = two_inputs(&mut p, [255, 0, 255, 0]);
        let s = p.texture("s");
        let mut r = Recorder::new(&mut p);
        r.blendtex(a)
            .blend(Blend::Modulate)
            .color_mask(ColorMask::B)
            .blendtex(u);
        r.blend(Blend::Add).color_mask(ColorMask::G).blendtex(u);
        r.blend(Blend::Modulate)
            .color_mask(ColorMask::R)
            .blendtex(a);
        r.savetex(s).savetex(s);
        p.output(s);
        let pruned = prune(&p, &rules, &shape, &[(s, ColorMask::B)]).expect("a prune");
        assert_eq!(
            pruned.program.ops(),
            [draw(a, Blend::Replace, ColorMask::ALL), Op::Save { dst: s }]
        );
        assert_eq!((pruned.no_ops, pruned.dead, pruned.cleared), (3, 1, 0));
        // Read whole, the modulate of red stays.
        let whole = prune(&p, &rules, &shape, &[]).expect("a prune");
        assert_eq!(whole.program.ops().len(), 3);
        assert_eq!(
            whole.program.ops()[1],
            draw(a, Blend::Modulate, ColorMask::R)
        );
        // Passes of one colour: `u` drawn, then added onto itself, are clears (the
        // first then dead under the second, to the sum), and what they read is cut
        // loose.
        let mut p = Program::new(W, H);
        let (_, u, shape) = two_inputs(&mut p, [10, 20, 30, 40]);
        let s = p.texture("s");
        Recorder::new(&mut p)
            .blendtex(u)
            .blend(Blend::Add)
            .blendtex(u)
            .savetex(s);
        p.output(s);
        let pruned = prune(&p, &rules, &shape, &[]).expect("a prune");
        let cleared = [
            Op::Clear {
                color: [20, 40, 60, 80],
            },
            Op::Save { dst: s },
        ];
        assert_eq!(pruned.program.ops(), cleared);
        assert_eq!((pruned.cleared, pruned.dead), (2, 1));
        // A varying input through a map of one value is that value at every texel.
        let mut p = Program::new(W, H);
        let (a, _, shape) = two_inputs(&mut p, [0; 4]);
        let s = p.texture("s");
        let map = p.map(PixelMap::luminance(&[77; 256]).expect("a table"));
        let mut r = Recorder::new(&mut p);
        r.set_pixel_map(map)
            .draw_pixels(a)
            .reset_pixel_transfer()
            .savetex(s);
        p.output(s);
        let pruned = prune(&p, &rules, &shape, &[]).expect("a prune");
        assert_eq!(
            pruned.program.ops(),
            [Op::Clear { color: [77; 4] }, Op::Save { dst: s }]
        );
        assert_eq!(pruned.cleared, 1);
    }

    /// A combiner draw keeps live the channels of its textures that the channels it
    /// writes read (its setup's dependencies), and no others: a draw of the green of
    /// `s` keeps the add that made `s`'s green.
    #[test]
    fn a_combiner_draw_keeps_the_channels_it_reads() {
        use crate::pass::combiner::{Combiner, Input, Portion, Reg, Stage};
        let mut p = Program::new(W, H);
        let (a, u, shape) = two_inputs(&mut p, [50, 60, 70, 80]);
        let (s, t) = (p.texture("s"), p.texture("t"));
        let copy = Combiner {
            stages: vec![Stage {
                rgb: Portion::product(Input::rgb(Reg::Texture0), Input::ONE, Reg::Spare0),
                ..Stage::default()
            }],
            ..Combiner::default()
        };
        let k = p.combiner(copy);
        let mut r = Recorder::new(&mut p);
        r.blendtex(a)
            .blend(Blend::Add)
            .color_mask(ColorMask::G)
            .blendtex(u)
            .savetex(s);
        r.blend(Blend::Replace)
            .clear([0; 4])
            .blend2tex(k, s, None)
            .savetex(t);
        p.output(t);
        let rules = Rules::LAVAPIPE;
        let pruned = prune(&p, &rules, &shape, &[(t, ColorMask::G)]).expect("a prune");
        let add = Op::Draw {
            src: u,
            transfer: crate::pass::Transfer::IDENTITY,
            map: None,
            blend: Blend::Add,
            mask: ColorMask::G,
        };
        assert!(
            pruned.program.ops().contains(&add),
            "{}",
            pruned.program.listing()
        );
        let varying: Vec<u8> = (0..W * H * 4).map(|i| (i * 37 % 256) as u8).collect();
        let uniform: Vec<u8> = (0..W * H).flat_map(|_| [50, 60, 70, 80]).collect();
        let images = [varying, uniform].map(|v| Image::new(W, H, v).expect("an image"));
        let refs: Vec<&Image> = images.iter().collect();
        let mut m = SoftMachine::with_rules(rules);
        let (want, got) = (run(&mut m, &p, &refs), run(&mut m, &pruned.program, &refs));
        let green = |v: &[u8]| v.iter().skip(1).step_by(4).copied().collect::<Vec<_>>();
        assert_eq!(green(&want[0]), green(&got[0]));
        // A dot product reads s's red, green and blue on every channel: drawn into red
        // and green, both channels' reads together keep the add.
        let mut dot = p.combiners()[0].clone();
        dot.stages[0].rgb.dot_ab = true;
        let mut q = p.prefix(p.ops().len() - 2);
        let k = q.combiner(dot);
        let mut r = Recorder::new(&mut q);
        r.color_mask(ColorMask(3)).blend2tex(k, s, None).savetex(t);
        let pruned = prune(&q, &rules, &shape, &[(t, ColorMask(3))]).expect("a prune");
        assert!(
            pruned.program.ops().contains(&add),
            "{}",
            pruned.program.listing()
        );
    }

    /// The first save of a texture is kept even when what it saves is the zero that
    /// a texture never saved is taken to hold: a later draw that reads it needs the
    /// texture saved, or the pruned program reads a texture nothing wrote.
    #[test]
    fn a_first_save_of_zeros_read_later_is_kept() {
        use crate::pass::combiner::{Combiner, Input, Portion, Reg, Stage};
        let mut p = Program::new(W, H);
        let (a, _, shape) = two_inputs(&mut p, [0; 4]);
        let (s, t) = (p.texture("s"), p.texture("t"));
        // Texture 0 times texture 1: its channels read both, so it folds to nothing.
        let product = Combiner {
            stages: vec![Stage {
                rgb: Portion::product(
                    Input::rgb(Reg::Texture0),
                    Input::rgb(Reg::Texture1),
                    Reg::Spare0,
                ),
                ..Stage::default()
            }],
            ..Combiner::default()
        };
        let k = p.combiner(product);
        Recorder::new(&mut p)
            .clear([0; 4])
            .savetex(s)
            .blend2tex(k, a, Some(s))
            .savetex(t);
        p.output(t);
        let rules = Rules::LAVAPIPE;
        let pruned = prune(&p, &rules, &shape, &[]).expect("a prune");
        pruned.program.validate().expect("a valid pruned program");
        assert!(
            pruned.program.ops().contains(&Op::Save { dst: s }),
            "{}",
            pruned.program.listing()
        );
        let varying: Vec<u8> = (0..W * H * 4).map(|i| (i * 37 % 256) as u8).collect();
        let zeros = vec![0u8; (W * H * 4) as usize];
        let images = [varying, zeros].map(|v| Image::new(W, H, v).expect("an image"));
        let refs: Vec<&Image> = images.iter().collect();
        let mut m = SoftMachine::with_rules(rules);
        assert_eq!(run(&mut m, &p, &refs), run(&mut m, &pruned.program, &refs));
    }

    /// A plain draw followed by a CopyPixels through a transfer and a map is one draw
    /// through them, with the same bytes; the op counts map across, the point between
    /// the pair to just before the folded draw. A draw that blends is not folded.
    #[test]
    fn a_plain_draw_and_a_copy_through_a_transfer_fold_into_one_draw() {
        let mut p = Program::new(W, H);
        let a = p.input("a");
        let s = p.texture("s");
        let table: [u8; 256] = std::array::from_fn(|i| (255 - i) as u8);
        let map = p.map(PixelMap::luminance(&table).expect("a table"));
        let mut r = Recorder::new(&mut p);
        r.clear([3; 4])
            .blendtex(a)
            .set_pixel_transfer(0.5, 0.25)
            .set_pixel_map(map);
        r.copy_pixels().savetex(s);
        r.reset_pixel_transfer()
            .blend(Blend::Add)
            .blendtex(a)
            .copy_pixels();
        p.output(s);
        let (folded, positions) = fold_transfers(&p);
        let transfer = crate::pass::Transfer {
            scale: [0.5; 4],
            bias: [0.25; 4],
        };
        let one = Op::Draw {
            src: a,
            transfer,
            map: Some(map),
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        };
        assert_eq!(folded.ops().len(), p.ops().len() - 1);
        assert_eq!(folded.ops()[1], one);
        assert_eq!(folded.ops()[2..], p.ops()[3..]);
        // The save through the transfer is a CopyPixels and a save: 7 ops, 6 folded.
        assert_eq!(positions, [0, 1, 1, 2, 3, 4, 5, 6]);
        let input: Vec<u8> = (0..W * H * 4).map(|i| (i * 11 % 256) as u8).collect();
        let image = Image::new(W, H, input).expect("an image");
        let mut m = SoftMachine::with_rules(Rules::LAVAPIPE);
        assert_eq!(run(&mut m, &p, &[&image]), run(&mut m, &folded, &[&image]));
    }

    /// The covered texels packed into rows: the size, the count, the gather (the
    /// last covered texel fills the last row) and the scatter back.
    #[test]
    fn a_compaction_packs_the_covered_texels_and_puts_them_back() {
        let coverage: Vec<bool> = (0..20).map(|i| i % 3 != 1).collect();
        let c = Compaction::new(&coverage, 4).expect("some coverage");
        assert_eq!((c.width(), c.height(), c.covered()), (4, 4, 13));
        let values: Vec<u32> = (100..120).collect();
        let packed = c.gather(&values);
        let covered: Vec<u32> = (0..20).filter(|i| i % 3 != 1).map(|i| 100 + i).collect();
        assert_eq!(packed[..13], covered[..]);
        assert_eq!(packed[13..], [118; 3]);
        let back = c.scatter(&packed, 0, 20);
        let want: Vec<u32> = (0..20)
            .map(|i| if i % 3 != 1 { 100 + i } else { 0 })
            .collect();
        assert_eq!(back, want);
        assert_eq!(
            Compaction::new(&coverage, 100)
                .map(|c| (c.width(), c.height()))
                .ok(),
            Some((13, 1))
        );
        assert!(Compaction::new(&[false; 5], 4).is_err());
    }
}
