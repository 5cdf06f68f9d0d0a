//! Pure-Rust references that supply expected values. Nothing here depends on a machine.

pub mod combiner;
pub mod model;
pub mod rayshade;
pub mod value;

pub use combiner::CombinerModel;
pub use model::{Decomposition, PaperModel};
pub use rayshade::Rayshade;
pub use value::ValueNoise;
