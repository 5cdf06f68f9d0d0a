//! Pass programs of the paper, built as [`Program`](crate::pass::Program) data.

pub mod combiner;
pub mod general;
pub mod sgi;
pub mod turbulence;

pub use crate::lattice::Interp;
use crate::pass::{Blend, Recorder, TexId};

/// The framebuffer holds a weight `u`: save it into `weight`, and for cubic
/// interpolation replace it by `SCURVE(u)` with PixelTransfers: `3/4 - u/2` by a
/// CopyPixels, two modulate blends by `u`, a CopyPixels scaled by 4, saved again.
pub(crate) fn cubic_weight(rec: &mut Recorder, interp: Interp, weight: TexId) {
    rec.savetex(weight);
    if interp == Interp::Cubic {
        rec.set_pixel_transfer(-0.5, 0.75)
            .copy_pixels()
            .reset_pixel_transfer()
            .blend(Blend::Modulate)
            .blendtex(weight)
            .blendtex(weight)
            .blend(Blend::Replace)
            .set_pixel_transfer(4.0, 0.0)
            .savetex(weight)
            .reset_pixel_transfer();
    }
}

/// The framebuffer holds corner `hi`'s random value: weight it by each axis's weight
/// (a modulate blend by `w`, or by `1 - w` for the low corner), add it into `noise` and
/// save that. Returns the op counts after the first, second and third weight, for
/// marks.
pub(crate) fn weigh_and_add(
    rec: &mut Recorder,
    hi: [bool; 3],
    weights: [TexId; 3],
    noise: TexId,
) -> [usize; 3] {
    let mut after = [0; 3];
    for a in 0..3 {
        rec.blend(if hi[a] {
            Blend::Modulate
        } else {
            Blend::ModulateInverse
        })
        .blendtex(weights[a]);
        after[a] = rec.len();
    }
    rec.blend(Blend::Add)
        .blendtex(noise)
        .blend(Blend::Replace)
        .savetex(noise);
    after
}
