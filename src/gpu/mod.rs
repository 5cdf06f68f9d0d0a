//! The wgpu side (the `gpu` feature, on by default): a device [`Context`], the
//! [`GpuMachine`] that runs pass programs, [`FusedGpu`] and [`Fused32Gpu`], the
//! scene's raster ([`scene`]), and the [`Probe`] that measures an adapter's 8-bit
//! [`Rules`](crate::rules::Rules).

pub(crate) mod context;
pub(crate) mod fused;
mod fused32;
pub(crate) mod machine;
pub(crate) mod probe;
mod probed;
pub mod scene;
pub mod shaders;

pub use context::{
    f16_value, Context, ADAPTER_VAR, BACKENDS, DEFAULT_TIMEOUT, FORMAT, TEXEL_BYTES,
    UNCAPTURED_KEPT,
};
pub use fused::{validate_wgsl, FusedGpu, TableMemory, PIPELINE_CACHE};
pub use fused32::Fused32Gpu;
pub use machine::{GpuMachine, GpuOptions, PassGrouping, CACHE_LIMIT};
pub use probe::{blends_program, modulate_chain, probe_target, ProbeTarget};
pub use probed::{Probe, ProbePart};
