//! Output files: 8-bit PNG and f32 EXR, each written atomically (to a temporary name
//! beside the target, then renamed), so a failure never leaves a half-written file.
//!
//! Behind the default `io` feature: a crate that only wants noise on the GPU can turn
//! it off and build neither `image` nor `exr`.

use crate::error::check_data_len;
use crate::{Error, Result};
use std::path::Path;

/// Writes `path` by writing a temporary file beside it and renaming it into place,
/// so a failure never leaves a half-written file at `path`.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<()> {
    let err = |message: String| Error::Write {
        path: path.display().to_string(),
        message,
    };
    let name = path
        .file_name()
        .ok_or_else(|| err("the path has no file name".into()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e.to_string())
    })
}

/// Writes 8-bit grey levels as a PNG, atomically.
pub fn write_png(path: &Path, width: u32, height: u32, grey: &[u8]) -> Result<()> {
    write_png_as(path, width, height, grey, image::ExtendedColorType::L8)
}

/// Writes 8-bit RGB texels as a PNG, atomically.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    write_png_as(path, width, height, rgb, image::ExtendedColorType::Rgb8)
}

fn write_png_as(
    path: &Path,
    width: u32,
    height: u32,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<()> {
    let channels = usize::from(color.channel_count());
    check_data_len("PNG data", data.len(), width, height, channels)?;
    write_atomic(path, |tmp| {
        image::save_buffer_with_format(tmp, data, width, height, color, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
}

/// Writes f32 values as a one-channel (`Y`) EXR, atomically.
pub fn write_exr(path: &Path, width: u32, height: u32, values: &[f32]) -> Result<()> {
    use exr::prelude::*;
    check_data_len("EXR data", values.len(), width, height, 1)?;
    write_atomic(path, |tmp| {
        let channel = AnyChannel::new("Y", FlatSamples::F32(values.to_vec()));
        let layer = Layer::new(
            (width as usize, height as usize),
            LayerAttributes::named("slice"),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(SmallVec::from_vec(vec![channel])),
        );
        Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| e.to_string())
    })
}
