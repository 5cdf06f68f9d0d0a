//! The wgpu side: a device [`Context`], the op shaders and their passes.

pub mod context;
pub mod shaders;
pub mod transfer;

pub use context::{Context, FORMAT};
pub use transfer::{TransferParams, TransferPass};
