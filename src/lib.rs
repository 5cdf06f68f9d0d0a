#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod accuracy;
pub mod error;
pub mod fb;
pub mod fixed;
pub mod float;
pub mod gpu;
#[cfg(feature = "io")]
pub mod io;
pub mod lattice;
pub mod limits;
pub mod machine;
pub mod noise;
pub mod pass;
pub mod programs;
pub mod reference;
pub mod scene;
pub mod slice;

pub use error::{Error, Result};
pub use fixed::FixedPoint;
pub use noise::Noise;
