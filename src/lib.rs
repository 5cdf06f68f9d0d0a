//! John C. Hart's *Perlin Noise Pixel Shaders* (Graphics Hardware 2001) computes
//! Perlin noise with 2001-era framebuffer operations only: textures drawn through a
//! per-channel scale and bias (PixelTransfer) or a lookup table (PixelMap), blended
//! into an 8-bit framebuffer, masked by channel and saved back into textures, pass
//! after pass (the SGI program of section 4, the GeForce2 register combiners of
//! section 5, Figure 3's general algorithm). `mpnoise` runs those programs as data on
//! wgpu (every op a WGSL draw over `Rgba8Unorm` textures, every save a texture copy)
//! and on a pure-Rust soft machine with the same bytes, beside references that supply
//! expected values: Rayshade's noise bit for bit, Figure 2's value noise, and an f64
//! model of each program.
//!
//! ```no_run
//! # fn app(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> mpnoise::Result<()> {
//! let noise = mpnoise::Noise::sgi().octaves(4).fused(true); // fBm of the SGI program
//! let slice = noise.render(256, 256, 0.5)?; // on the CPU: 8-bit grey, its error against the model
//! let ctx = mpnoise::gpu::Context::from_device(device, queue, "my adapter"); // borrowed
//! noise.render_into(&ctx, texture, 0.5)?; // into the application's Rgba8Unorm texture
//! # Ok(()) }
//! ```
//!
//! **The guarantee.** On every adapter whose probe matches a rule set
//! ([`rules::Rules`], [`gpu::Probe`]), the GPU machines give the soft twin's bytes in every
//! texture, for the paper's programs and for generated programs of every op kind; the
//! tests hold this on Mesa's lavapipe (Vulkan) and softpipe (OpenGL). Bad input is a
//! typed [`Error`] before any work, never a panic; files are written whole or not at
//! all. The README and `docs/` give the measurements and the design.
//!
//! ## Modules
//!
//! - [`Noise`]: the builder applications use; [`slice`](mod@slice) and [`scene`] beneath it.
//! - [`reference`](mod@reference): Rayshade, value noise and the f64 models; [`lattice`] their tables.
//! - [`pass`] (programs as data) and [`programs`] (the paper's); [`rules`] the 8-bit
//!   rules of each adapter; [`FixedPoint`] the fixed-point split.
//! - [`machine`]: the soft and fused CPU machines; [`gpu`]: the wgpu machines and the
//!   probe; [`float`]: Fused32.
//! - [`accuracy`], [`limits`], [`Error`] (one enum per layer), and `io` (PNG and EXR, the `io` feature).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod accuracy;
mod error;
mod fixed;
pub mod float;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(feature = "io")]
pub mod io;
pub mod lattice;
pub mod limits;
pub mod machine;
mod noise;
pub mod pass;
pub mod point;
pub mod programs;
pub mod reference;
pub mod rules;
pub mod scene;
pub mod slice;
mod wgsl;

#[cfg(test)]
mod structure;

pub use error::{Error, GpuError, IoError, ProgramError, Result, SceneError};
pub use fixed::FixedPoint;
#[cfg(feature = "gpu")]
pub use noise::GpuTarget;
pub use noise::{
    Backend, Noise, Planned, Rendered, RenderedAtlas, Runner, SceneRender, Timing, Volume,
    VolumeCost,
};
