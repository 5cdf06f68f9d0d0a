//! Pass programs of the paper, built as [`Program`](crate::pass::Program) data.

pub mod combiner;
pub mod general;
pub mod sgi;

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
