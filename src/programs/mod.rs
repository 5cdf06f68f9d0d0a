//! Pass programs of the paper, built as [`Program`](crate::pass::Program) data.

pub mod sgi;
