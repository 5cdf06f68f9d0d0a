//! Pass programs as data: the paper's "assembly language" of framebuffer operations.
//!
//! An [`Op`] draws a texture through a PixelTransfer ([`Transfer`]) and/or a PixelMap
//! ([`PixelMap`]) with a [`Blend`] and a [`ColorMask`], copies the framebuffer onto
//! itself through them (`CopyPixels`), saves it into a texture (`savetex`) or clears
//! it. A [`Program`] is a list of ops over named textures; a
//! [`Machine`](crate::machine::Machine) runs it, through its [`lower`]ed form.

pub mod combiner;
mod eval;
pub mod fuse;
mod image;
mod lower;
mod op;
pub mod planner;
mod program;
mod texel;

pub use crate::rules::Blend;
pub use image::Image;
pub use lower::{lower, Draw, Lowered, Shade, Source, Step};
pub use op::{ColorMask, CombinerId, MapId, Op, PixelMap, TexId, Transfer};
pub use program::{Program, Recorder, Section, TextureInfo};
