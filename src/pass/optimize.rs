//! Rewrites of a [`Program`] that keep every byte of its output.

use super::op::{Blend, ColorMask, Op};
use super::program::Program;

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
