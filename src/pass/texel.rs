//! The per-texel meaning of every lowered draw ([`Draw`](super::Draw)) under a rule
//! set: the shades as the [`Rules`] compute them, channel by channel, and the blend of
//! their output onto the framebuffer. The rules themselves (reads, stores, blends)
//! are stated in [`crate::rules`]; this module composes them with a draw's shade.

use super::combiner::Combiner;
use super::{Blend, PixelMap, Shade};
use crate::rules::{BlendSource, Rules};

impl Rules {
    /// Channel `c` (0 = R .. 3 = A) of a draw's colour before blending, for source
    /// byte `v`: the per-texel form of every [`Shade`].
    #[inline]
    pub fn shade_channel(&self, shade: &Shade, maps: &[PixelMap], c: usize, v: u8) -> u8 {
        match shade {
            // The combiners are not a function of one channel: see `draw_combined`.
            Shade::Copy | Shade::Combine { .. } => v,
            Shade::Transfer(t) => self.transfer(v, t.scale[c], t.bias[c]),
            Shade::Lookup { transfer: t, map } => {
                let index = self.map_index(self.transfer_value(v, t.scale[c], t.bias[c]));
                maps[usize::from(map.0)].table(c)[usize::from(index)]
            }
        }
    }

    /// The f32 a shade outputs for channel `c` of source byte `v`, before the store.
    #[inline]
    pub fn shade_value(&self, shade: &Shade, maps: &[PixelMap], c: usize, v: u8) -> f32 {
        match shade {
            Shade::Copy | Shade::Combine { .. } => self.read(v),
            Shade::Transfer(t) => self.transfer_value(v, t.scale[c], t.bias[c]),
            // The shader outputs the entry as the correctly rounded `e / 255`.
            Shade::Lookup { .. } => Rules::EXACT.read(self.shade_channel(shade, maps, c, v)),
        }
    }

    /// The per-texel meaning of a draw: the bytes it leaves on destination texel `dst`
    /// for source texel `src` (before the colour mask).
    #[inline]
    pub fn draw_texel(
        &self,
        shade: &Shade,
        maps: &[PixelMap],
        blend: Blend,
        src: [u8; 4],
        dst: [u8; 4],
    ) -> [u8; 4] {
        std::array::from_fn(|c| match (self.blend_source, blend) {
            (BlendSource::Byte, _) | (_, Blend::Replace) => {
                self.blend(blend, self.shade_channel(shade, maps, c, src[c]), dst[c])
            }
            (BlendSource::Float, _) => {
                let v = self.shade_value(shade, maps, c, src[c]);
                self.blend_float(
                    blend,
                    if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) },
                    dst[c],
                )
            }
        })
    }

    /// The per-texel meaning of a register-combiner draw: texels `t0` and `t1` through
    /// the combiners ([`Combiner::eval`]), whose output `n / 255` the shader writes
    /// exactly, blended onto `dst` (before the colour mask).
    pub fn draw_combined(
        &self,
        combiner: &Combiner,
        blend: Blend,
        t0: [u8; 4],
        t1: [u8; 4],
        dst: [u8; 4],
    ) -> [u8; 4] {
        let out = combiner.eval(t0, t1);
        std::array::from_fn(|c| self.blend_exact(blend, out[c], dst[c]))
    }

    /// Whether a draw with this shade and blend is, per channel, a table of the source
    /// byte followed by a byte blend ([`Rules::table`], [`Rules::blend`]): always with
    /// byte sources, and with f32 sources where the shade outputs bytes already or
    /// nothing is blended.
    pub fn tabulates(&self, shade: &Shade, blend: Blend) -> bool {
        !matches!(shade, Shade::Combine { .. })
            && (self.blend_source == BlendSource::Byte
                || blend == Blend::Replace
                || !matches!(shade, Shade::Transfer(_)) && self.blends_bytes(blend))
    }

    /// The shade as four 256-entry tables, one per channel, where it is a function of
    /// each channel's byte alone (every shade so far); `None` for the identity.
    pub fn table(&self, shade: &Shade, maps: &[PixelMap]) -> Option<Box<[[u8; 256]; 4]>> {
        if matches!(shade, Shade::Copy) {
            return None;
        }
        let mut out = Box::new([[0u8; 256]; 4]);
        for (c, row) in out.iter_mut().enumerate() {
            for (v, slot) in row.iter_mut().enumerate() {
                *slot = self.shade_channel(shade, maps, c, v as u8);
            }
        }
        Some(out)
    }
}
