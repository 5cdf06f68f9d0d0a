//! The wgpu side: a device [`Context`], the [`GpuMachine`] that runs pass programs,
//! and the [`probe`] that measures an adapter's 8-bit [`Rules`](crate::fb::Rules).

pub mod context;
pub mod fused;
pub mod machine;
pub mod probe;
pub mod shaders;

pub use context::{Context, ADAPTER_VAR, FORMAT};
pub use fused::FusedGpu;
pub use machine::{GpuMachine, GpuOptions, PassGrouping, Precision};
pub use probe::{Probe, ProbePart};
pub use shaders::DrawParams;
