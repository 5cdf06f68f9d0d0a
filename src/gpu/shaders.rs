//! The WGSL sources in `shaders/`, one file per operation kind, each prefixed with
//! the shared full-screen vertex stage.

/// `shaders/fullscreen.wgsl`: the vertex stage every op shares.
pub const FULLSCREEN: &str = include_str!("../../shaders/fullscreen.wgsl");

/// `shaders/transfer.wgsl`: a draw through a PixelTransfer (scale and bias).
pub const TRANSFER: &str = include_str!("../../shaders/transfer.wgsl");

/// `shaders/lookup.wgsl`: a draw through a PixelTransfer and a PixelMap.
pub const LOOKUP: &str = include_str!("../../shaders/lookup.wgsl");

/// Every op shader as `(file name, fragment source)`, for validation and caching.
pub const OPS: &[(&str, &str)] = &[("transfer.wgsl", TRANSFER), ("lookup.wgsl", LOOKUP)];

/// The complete module source of an op: the vertex stage, then the op's fragment stage.
pub fn module_source(op: &str) -> String {
    format!("{FULLSCREEN}\n{op}")
}
