//! Output files: 8-bit PNG and f32 EXR, each written atomically (to a temporary name
//! beside the target, then renamed), so a failure never leaves a half-written file.
//!
//! Every error surfaces. The encoders write into memory first, so nothing they finish
//! in a destructor can fail unseen; the bytes are then written, flushed and synced to
//! the temporary file before the rename, so a full disk is an
//! [`IoError::Write`] and never a truncated file in place.
//!
//! Behind the default `io` feature: a crate that only wants noise on the GPU can turn
//! it off and build neither `image` nor `exr`.

use crate::error::check_data_len;
use crate::IoError;
use crate::{Error, Result};
use std::io::Write;
use std::path::Path;

fn write_error(path: &Path, message: impl ToString) -> Error {
    IoError::Write {
        path: path.display().to_string(),
        message: message.to_string(),
    }
    .into()
}

/// Writes `path` by writing a temporary file beside it, syncing it to the disk,
/// renaming it into place and syncing the folder, so a failure never leaves a
/// half-written file at `path`. `write` writes the content; its error, and any error
/// of the flush, the sync or the rename, is returned and the temporary file removed.
///
/// The temporary file has a name of its own, created exclusively (`tempfile`'s
/// `NamedTempFile`): writers of the same path at once each write their own file, and
/// the last rename wins whole; a link planted at some name is never followed.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let err = |message: String| write_error(path, message);
    let name = path
        .file_name()
        .ok_or_else(|| err("the path has no file name".into()))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(name);
    prefix.push(".");
    let mut tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| err(e.to_string()))?;
    let written = (|| -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut out)?;
        out.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    // On an error the temporary file is removed as `tmp` drops.
    written.map_err(|e| err(e.to_string()))?;
    tmp.persist(path).map_err(|e| err(e.error.to_string()))?;
    sync_dir(dir).map_err(|e| err(format!("syncing the folder after the rename: {e}")))
}

/// Syncs a folder, so that a rename into it is on the disk (where folders can be
/// opened and synced; elsewhere the rename is as durable as the system makes it).
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    std::fs::File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Writes 8-bit grey levels as a PNG, atomically.
pub fn write_png(path: &Path, width: u32, height: u32, grey: &[u8]) -> Result<()> {
    let bytes = encode_png(width, height, grey, image::ExtendedColorType::L8)?;
    write_atomic(path, |w| w.write_all(&bytes))
}

/// Writes 8-bit RGB texels as a PNG, atomically.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    let bytes = encode_png(width, height, rgb, image::ExtendedColorType::Rgb8)?;
    write_atomic(path, |w| w.write_all(&bytes))
}

/// Writes 8-bit grey levels as a PNG into `out` and flushes it: every error of the
/// writer, the final flush included, is returned ([`IoError::Write`], naming `what`).
pub fn write_png_to(
    out: &mut dyn Write,
    what: &str,
    width: u32,
    height: u32,
    grey: &[u8],
) -> Result<()> {
    let bytes = encode_png(width, height, grey, image::ExtendedColorType::L8)?;
    out.write_all(&bytes)
        .and_then(|()| out.flush())
        .map_err(|e| write_error(Path::new(what), e))
}

/// The PNG file of `data`, in memory.
fn encode_png(
    width: u32,
    height: u32,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let channels = usize::from(color.channel_count());
    check_data_len("PNG data", data.len(), width, height, channels)?;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(data, width, height, color)
        .map_err(|e| write_error(Path::new("PNG data"), e))?;
    Ok(bytes)
}

/// Writes f32 values as a one-channel (`Y`) EXR, atomically.
pub fn write_exr(path: &Path, width: u32, height: u32, values: &[f32]) -> Result<()> {
    use exr::prelude::*;
    check_data_len("EXR data", values.len(), width, height, 1)?;
    let channel = AnyChannel::new("Y", FlatSamples::F32(values.to_vec()));
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("slice"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(vec![channel])),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| write_error(path, e))?;
    let bytes = bytes.into_inner();
    write_atomic(path, |w| w.write_all(&bytes))
}

/// Writes a slice as `dir/{stem}.png` (its grey levels) and `dir/{stem}.exr` (its
/// values), each atomically, creating `dir` where it is missing; returns the two
/// paths.
pub fn write_slice(
    dir: &Path,
    stem: &str,
    slice: &crate::slice::Slice,
) -> Result<[std::path::PathBuf; 2]> {
    std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
    let (png, exr) = (
        dir.join(format!("{stem}.png")),
        dir.join(format!("{stem}.exr")),
    );
    write_png(&png, slice.width, slice.height, &slice.grey)?;
    write_exr(&exr, slice.width, slice.height, &slice.values)?;
    Ok([png, exr])
}

/// Checks before any work that files can be written into `dir` (created where it is
/// missing), by writing and removing an empty file there.
pub fn check_writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e))?;
    let probe = dir.join(format!(".mpnoise-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| write_error(dir, e))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}
