//! Pure-Rust references that supply expected values. Nothing here depends on a machine.

mod combiner;
mod model;
pub mod rayshade;
mod value;

pub use combiner::{BitOrder, CombinerModel, Randomization};
pub use model::{Decomposition, PaperModel};
pub use value::ValueNoise;
