#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod error;
pub mod fb;
pub mod fixed;
pub mod gpu;
pub mod reference;
pub mod slice;

pub use error::{Error, Result};
pub use fixed::FixedPoint;
