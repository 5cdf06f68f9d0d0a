//! The integration tests, one binary: every module links the crate, wgpu and naga
//! once. `cargo test --release` runs them all; `cargo test --release -- sgi::` one
//! module (`--test it` names the binary).

mod common;

mod bare;
mod combiner;
mod combiner_program;
mod copies;
mod float32;
mod fused;
mod general;
mod gpu;
mod machines;
mod measured;
mod noise;
mod packed;
mod pass;
mod plane;
mod point;
mod precision;
mod prune;
mod rayshade;
mod reference;
mod rules;
mod scene;
mod sgi;
mod shaders;
mod slices;
mod sphere;
mod trust;
mod turbulence;
mod viewer;
mod vouch;
mod xor;
