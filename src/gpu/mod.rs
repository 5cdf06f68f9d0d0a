//! The wgpu side: a device [`Context`] and the [`GpuMachine`] that runs pass programs.

pub mod context;
pub mod machine;
pub mod shaders;

pub use context::{Context, FORMAT};
pub use machine::{GpuMachine, GpuOptions, PassGrouping};
