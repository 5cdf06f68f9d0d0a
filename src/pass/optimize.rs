//! Rewrites of a [`Program`] that keep every byte of its output.

use super::fuse::Shape;
use super::lower::Shade;
use super::op::{Blend, ColorMask, Op, PixelMap, TexId};
use super::program::Program;
use crate::fb::Rules;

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

/// The value a channel of a surface holds at a point of the program, per texel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Val {
    /// The same byte at every texel.
    Const(u8),
    /// Something per texel: an input channel, or the result of op `n`'s channel `c`
    /// (numbered, so two are equal only if they are the same computation).
    Var(u32),
    /// A texture never saved yet (distinct from everything).
    Unset(u16),
}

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
    let ops = program.ops();
    let maps = program.maps();
    let ntex = program.textures().len();
    let mut textures: Vec<[Val; 4]> = (0..ntex).map(|i| [Val::Unset(i as u16); 4]).collect();
    let mut next = 0u32;
    let mut fresh = || {
        next += 1;
        Val::Var(next)
    };
    for (p, t) in program.inputs().into_iter().enumerate() {
        textures[usize::from(t.0)] = std::array::from_fn(|c| match shape.uniform(4 * p + c) {
            Some(v) => Val::Const(v),
            None => fresh(),
        });
    }
    let mut fb = [Val::Const(0); 4];
    // Step 1 and 2: a rewritten op list (None: dropped as a no-op).
    // Each op as rewritten, with the channels it changes (of the framebuffer, or of a
    // saved texture); `None` where it is dropped as a no-op.
    let mut kept: Vec<Option<(Op, u8)>> = Vec::with_capacity(ops.len());
    let (mut no_ops, mut cleared) = (0, 0);
    for op in ops {
        let before = fb;
        let mut written: &mut [Val; 4] = &mut fb;
        let mut after = before;
        match *op {
            Op::Clear { color } => after = color.map(Val::Const),
            Op::Save { dst } => {
                written = &mut textures[usize::from(dst.0)];
                after = fb;
            }
            Op::Draw {
                src,
                transfer,
                map,
                blend,
                mask,
            } => {
                let shade = Shade::of(transfer, map);
                let s = textures[usize::from(src.0)];
                for c in (0..4).filter(|&c| mask.writes(c)) {
                    after[c] = unary(rules, &shade, maps, blend, c, s[c], before[c], &mut fresh);
                }
            }
            Op::CopyPixels { transfer, map } => {
                let shade = Shade::of(transfer, map);
                for c in 0..4 {
                    after[c] = unary(
                        rules,
                        &shade,
                        maps,
                        Blend::Replace,
                        c,
                        before[c],
                        before[c],
                        &mut fresh,
                    );
                }
            }
            Op::Combine {
                tex0,
                tex1,
                combiner,
                blend,
                mask,
            } => {
                let t0 = textures[usize::from(tex0.0)];
                let t1 = tex1.map_or([Val::Const(0); 4], |t| textures[usize::from(t.0)]);
                let setup = &program.combiners()[usize::from(combiner.0)];
                let deps = setup.dependencies();
                let known = |v: Val| match v {
                    Val::Const(b) => Some(b),
                    _ => None,
                };
                for c in (0..4).filter(|&c| mask.writes(c)) {
                    let reads_var = (0..8).any(|k| {
                        deps[c] >> k & 1 == 1
                            && known(if k < 4 { t0[k] } else { t1[k - 4] }).is_none()
                    });
                    let dst_known = blend == Blend::Replace || known(before[c]).is_some();
                    after[c] = if reads_var || !dst_known {
                        fresh()
                    } else {
                        let b0 = t0.map(|v| known(v).unwrap_or(0));
                        let b1 = t1.map(|v| known(v).unwrap_or(0));
                        let d = before.map(|v| known(v).unwrap_or(0));
                        Val::Const(rules.draw_combined(setup, blend, b0, b1, d)[c])
                    };
                }
            }
        }
        if *written == after {
            no_ops += 1;
            kept.push(None);
            continue;
        }
        let changes = (0..4).fold(0u8, |m, c| m | u8::from(written[c] != after[c]) << c);
        *written = after;
        let constant = after.iter().all(|v| matches!(v, Val::Const(_)));
        if op.is_pass() && constant && !matches!(op, Op::Clear { .. }) {
            cleared += 1;
            let clear = Op::Clear {
                color: after.map(|v| match v {
                    Val::Const(b) => b,
                    _ => 0,
                }),
            };
            kept.push(Some((clear, changes)));
        } else {
            kept.push(Some((op.clone(), changes)));
        }
    }
    // Step 3: liveness, per channel of every texture and of the framebuffer.
    let mut live = vec![0u8; ntex];
    let mut live_fb = 0u8;
    if reads.is_empty() {
        if program.outputs().is_empty() {
            live_fb = ColorMask::ALL.0;
        }
        for t in program.outputs() {
            live[usize::from(t.0)] = ColorMask::ALL.0;
        }
    } else {
        for (t, m) in reads {
            if let Some(l) = live.get_mut(usize::from(t.0)) {
                *l |= m.0;
            }
        }
    }
    // An op is kept where it changes a channel read later. A kept op computes every
    // channel it writes, so what those channels are made from is read, changed or not.
    let mut dead = 0;
    let mut needed = vec![false; kept.len()];
    for (n, op) in kept.iter().enumerate().rev() {
        let Some((op, changes)) = op else { continue };
        let changes = *changes;
        let keep = match *op {
            Op::Clear { .. } => {
                let keep = live_fb & changes != 0;
                if keep {
                    live_fb = 0;
                }
                keep
            }
            Op::Save { dst } => {
                let l = &mut live[usize::from(dst.0)];
                let keep = *l & changes != 0 || *l == REFERENCED;
                if keep {
                    live_fb |= *l & ColorMask::ALL.0;
                    *l = 0;
                }
                keep
            }
            Op::Draw {
                src, blend, mask, ..
            } => {
                let used = live_fb & mask.0;
                let keep = used & changes != 0;
                if keep {
                    live_fb &= !mask.0;
                    if blend != Blend::Replace {
                        live_fb |= used;
                    }
                    live[usize::from(src.0)] |= used | REFERENCED;
                }
                keep
            }
            Op::CopyPixels { .. } => live_fb & changes != 0,
            Op::Combine {
                tex0,
                tex1,
                combiner,
                blend,
                mask,
            } => {
                let used = live_fb & mask.0;
                let keep = used & changes != 0;
                if keep {
                    let deps = program.combiners()[usize::from(combiner.0)].dependencies();
                    let read = (0..4)
                        .filter(|&c| used >> c & 1 == 1)
                        .fold(0u8, |m, c| m | deps[c]);
                    live_fb &= !mask.0;
                    if blend != Blend::Replace {
                        live_fb |= used;
                    }
                    live[usize::from(tex0.0)] |= read & 15 | REFERENCED;
                    if let Some(t1) = tex1 {
                        live[usize::from(t1.0)] |= read >> 4 | REFERENCED;
                    }
                }
                keep
            }
        };
        needed[n] = keep;
        if !keep {
            dead += 1;
        }
    }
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

/// Channel `c` of a draw with `shade` and `blend` from source value `s` onto
/// destination value `d`: a constant where both are known (or the one that matters),
/// the other value where the draw is the identity on it, a new value otherwise.
#[allow(clippy::too_many_arguments)]
fn unary(
    rules: &Rules,
    shade: &Shade,
    maps: &[PixelMap],
    blend: Blend,
    c: usize,
    s: Val,
    d: Val,
    fresh: &mut impl FnMut() -> Val,
) -> Val {
    let f = |s: u8, d: u8| rules.draw_texel(shade, maps, blend, [s; 4], [d; 4])[c];
    let d = if blend == Blend::Replace {
        Val::Const(0)
    } else {
        d
    };
    match (s, d) {
        (Val::Const(s), Val::Const(d)) => Val::Const(f(s, d)),
        (Val::Const(s), var) => function_of(|x| f(s, x), var, fresh),
        (var, Val::Const(d)) => function_of(|x| f(x, d), var, fresh),
        _ => fresh(),
    }
}

/// `g(x)` for a value `x` known only per texel: a constant if `g` is, `x` itself if
/// `g` is the identity, a new value otherwise.
fn function_of(g: impl Fn(u8) -> u8, x: Val, fresh: &mut impl FnMut() -> Val) -> Val {
    let first = g(0);
    if (0..=255u8).all(|v| g(v) == first) {
        Val::Const(first)
    } else if (0..=255u8).all(|v| g(v) == v) {
        x
    } else {
        fresh()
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
