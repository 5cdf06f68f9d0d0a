//! The wgpu side (the `gpu` feature, on by default): a device [`Context`], the
//! [`GpuMachine`] that runs pass programs, [`FusedGpu`] and [`Float32Gpu`], the
//! scene's raster ([`scene`]), and the [`probe`] that measures an adapter's 8-bit
//! [`Rules`](crate::fb::Rules).

pub mod context;
mod float32;
pub mod fused;
pub mod machine;
pub mod probe;
pub mod scene;
pub mod shaders;

pub use context::{Context, ADAPTER_VAR, FORMAT};
pub use float32::Float32Gpu;
pub use fused::FusedGpu;
pub use machine::{GpuMachine, GpuOptions, PassGrouping};
pub use probe::{Probe, ProbePart};
pub use shaders::DrawParams;
