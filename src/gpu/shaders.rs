//! The WGSL sources in `shaders/`, one file per operation kind, each prefixed with
//! `common.wgsl` (the full-screen vertex stage and the bindings every op shares).

/// `shaders/common.wgsl`: the vertex stage, source texture and draw parameters every
/// op shares.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// `shaders/transfer.wgsl`: a draw through a PixelTransfer (scale and bias).
pub const TRANSFER: &str = include_str!("../../shaders/transfer.wgsl");

/// `shaders/lookup.wgsl`: a draw through a PixelTransfer and a PixelMap.
pub const LOOKUP: &str = include_str!("../../shaders/lookup.wgsl");

/// Every op shader as `(file name, fragment source)`, for validation and caching.
pub const OPS: &[(&str, &str)] = &[("transfer.wgsl", TRANSFER), ("lookup.wgsl", LOOKUP)];

/// The complete module source of an op: the common part, then the op's own.
pub fn module_source(op: &str) -> String {
    format!("{COMMON}\n{op}")
}
