#![doc = include_str!("../README.md")]
//! ## Modules
//!
//! - [`Noise`]: the builder applications use; [`slice`](mod@slice) and [`scene`] beneath it.
//! - [`reference`](mod@reference): Rayshade, value noise and the f64 models; [`lattice`] their tables.
//! - [`pass`] (programs as data) and [`programs`] (the paper's); [`fb`] the 8-bit
//!   rules of each adapter; [`FixedPoint`] the fixed-point split.
//! - [`machine`]: the soft and fused CPU machines; [`gpu`]: the wgpu machines and the
//!   probe; [`float`]: Fused32.
//! - [`accuracy`], [`limits`], [`Error`] (one enum per layer), and `io` (PNG and EXR, the `io` feature).
#![warn(missing_docs)]

pub mod accuracy;
mod error;
pub mod fb;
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
pub mod programs;
pub mod reference;
pub mod scene;
pub mod slice;

pub use error::{Error, GpuError, IoError, ProgramError, Result, SceneError};
pub use fixed::FixedPoint;
#[cfg(feature = "gpu")]
pub use noise::GpuTarget;
pub use noise::{Noise, Planned, Rendered, RenderedAtlas};
