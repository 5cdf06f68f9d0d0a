//! [`SoftMachine`]: a byte-exact CPU model of the 8-bit framebuffer.
//!
//! Every op of the pass language is pointwise (texel `i` of the result depends only on
//! texel `i` of the framebuffer and of the textures), so a program runs tile by tile:
//! all ops over one small tile while its bytes stay in cache, the tiles split between
//! threads. Each draw becomes a 256-entry table per channel (transfer, then PixelMap,
//! exactly by [`fb::source`]) and a blend from [`fb`]; nothing is allocated per pass.

use super::{check_run, Machine, Target};
use crate::fb;
use crate::pass::{Blend, ColorMask, Image, Op, Program};
use crate::{Error, Result};

/// The largest side the soft machine takes, as a GPU's usual texture limit.
pub const MAX_SIDE: u32 = 16384;

/// The most host memory the soft machine allocates for one program's textures.
pub const MAX_BYTES: u64 = 8 << 30;

/// Texels per tile: 4 KiB of each texture, so a whole program's tiles stay in cache.
const TILE_TEXELS: usize = 1024;

/// A draw or CopyPixels reduced to tables.
#[derive(Debug, Clone)]
enum SoftOp {
    Clear([u8; 4]),
    Draw {
        /// `None`: the framebuffer itself (CopyPixels).
        src: Option<usize>,
        /// `None`: the identity on every channel.
        lut: Option<Box<[[u8; 256]; 4]>>,
        blend: Blend,
        mask: ColorMask,
    },
    Save(usize),
}

#[derive(Debug)]
struct Compiled {
    program: Program,
    ops: Vec<SoftOp>,
}

/// Runs pass programs on the CPU, byte for byte as the GPU machine on lavapipe.
#[derive(Debug)]
pub struct SoftMachine {
    threads: usize,
    compiled: Option<Compiled>,
    framebuffer: Vec<u8>,
    textures: Vec<Vec<u8>>,
    size: (u32, u32),
    ran: bool,
}

impl Default for SoftMachine {
    fn default() -> Self {
        Self::new()
    }
}

impl SoftMachine {
    /// A machine using every available core.
    pub fn new() -> Self {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::with_threads(threads)
    }

    /// A machine using `threads` threads (at least 1).
    pub fn with_threads(threads: usize) -> Self {
        Self {
            threads: threads.max(1),
            compiled: None,
            framebuffer: Vec::new(),
            textures: Vec::new(),
            size: (0, 0),
            ran: false,
        }
    }

    fn compile(program: &Program) -> Compiled {
        let lut = |transfer: crate::pass::Transfer, map: Option<crate::pass::MapId>| {
            if transfer.is_identity() && map.is_none() {
                return None;
            }
            let table = map.map(|m| &program.maps()[usize::from(m.0)]);
            let mut out = Box::new([[0u8; 256]; 4]);
            for (c, row) in out.iter_mut().enumerate() {
                for (v, slot) in row.iter_mut().enumerate() {
                    *slot = fb::source(
                        v as u8,
                        transfer.scale[c],
                        transfer.bias[c],
                        table.map(|t| t.table(c)),
                    );
                }
            }
            Some(out)
        };
        let ops = program
            .ops()
            .iter()
            .map(|op| match *op {
                Op::Clear { color } => SoftOp::Clear(color),
                Op::Draw {
                    src,
                    transfer,
                    map,
                    blend,
                    mask,
                } => SoftOp::Draw {
                    src: Some(usize::from(src.0)),
                    lut: lut(transfer, map),
                    blend,
                    mask,
                },
                Op::CopyPixels { transfer, map } => SoftOp::Draw {
                    src: None,
                    lut: lut(transfer, map),
                    blend: Blend::Replace,
                    mask: ColorMask::ALL,
                },
                Op::Save { dst } => SoftOp::Save(usize::from(dst.0)),
            })
            .collect();
        Compiled {
            program: program.clone(),
            ops,
        }
    }
}

/// Applies `f(source, destination)` to every written channel of a tile.
#[inline]
fn blend_tile(
    dst: &mut [u8],
    src: &[u8],
    lut: Option<&[[u8; 256]; 4]>,
    mask: ColorMask,
    f: impl Fn(u8, u8) -> u8,
) {
    let mask = [0, 1, 2, 3].map(|c| mask.writes(c));
    match lut {
        None if mask == [true; 4] => {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = f(s, *d);
            }
        }
        None => {
            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
                for c in 0..4 {
                    if mask[c] {
                        d[c] = f(s[c], d[c]);
                    }
                }
            }
        }
        Some(lut) => {
            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
                for c in 0..4 {
                    if mask[c] {
                        d[c] = f(lut[c][usize::from(s[c])], d[c]);
                    }
                }
            }
        }
    }
}

/// Runs every op over one tile: `fb` is the framebuffer's tile, `tex[i]` texture i's.
fn run_tile(ops: &[SoftOp], fb_tile: &mut [u8], tex: &mut [&mut [u8]], scratch: &mut [u8]) {
    for op in ops {
        match op {
            SoftOp::Clear(color) => {
                for px in fb_tile.chunks_exact_mut(4) {
                    px.copy_from_slice(color);
                }
            }
            SoftOp::Save(dst) => tex[*dst].copy_from_slice(fb_tile),
            SoftOp::Draw {
                src,
                lut,
                blend,
                mask,
            } => {
                let src: &[u8] = match src {
                    Some(i) => &tex[*i][..],
                    None => {
                        scratch.copy_from_slice(fb_tile);
                        &scratch[..]
                    }
                };
                let lut = lut.as_deref();
                match blend {
                    Blend::Replace => blend_tile(fb_tile, src, lut, *mask, |s, _| s),
                    Blend::Add => blend_tile(fb_tile, src, lut, *mask, fb::add),
                    Blend::Subtract => blend_tile(fb_tile, src, lut, *mask, fb::subtract),
                    Blend::ReverseSubtract => {
                        blend_tile(fb_tile, src, lut, *mask, fb::reverse_subtract)
                    }
                    Blend::Modulate => blend_tile(fb_tile, src, lut, *mask, fb::modulate),
                    Blend::ModulateInverse => {
                        blend_tile(fb_tile, src, lut, *mask, fb::modulate_inverse)
                    }
                }
            }
        }
    }
}

impl Machine for SoftMachine {
    fn describe(&self) -> String {
        format!("soft ({} threads)", self.threads)
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        check_run(program, inputs)?;
        let max = MAX_SIDE;
        if program.width() > max || program.height() > max {
            return Err(Error::InvalidSize {
                width: program.width(),
                height: program.height(),
                max,
            });
        }
        self.ran = false;
        if self.compiled.as_ref().map(|c| &c.program) != Some(program) {
            self.compiled = Some(Self::compile(program));
        }
        let (w, h) = (program.width(), program.height());
        let bytes = w as usize * h as usize * 4;
        let total = bytes as u64 * (program.textures().len() as u64 + 1);
        if total > MAX_BYTES {
            return Err(Error::OutOfMemory { bytes: total });
        }
        if self.size != (w, h) || self.textures.len() != program.textures().len() {
            // Allocate fallibly: a program too large for memory is an error, not an abort.
            let buffer = || -> Result<Vec<u8>> {
                let mut v = Vec::new();
                v.try_reserve_exact(bytes)
                    .map_err(|_| Error::OutOfMemory { bytes: total })?;
                v.resize(bytes, 0);
                Ok(v)
            };
            self.size = (0, 0);
            self.framebuffer = Vec::new();
            self.textures = Vec::new();
            self.framebuffer = buffer()?;
            self.textures = (0..program.textures().len())
                .map(|_| buffer())
                .collect::<Result<_>>()?;
            self.size = (w, h);
        }
        for (tex, image) in program.inputs().into_iter().zip(inputs) {
            self.textures[usize::from(tex.0)].copy_from_slice(&image.rgba);
        }
        let ops = &self.compiled.as_ref().ok_or(Error::NotRun)?.ops;
        let tile = TILE_TEXELS * 4;
        // Hand each thread a contiguous run of whole tiles of every buffer.
        let tiles = bytes.div_ceil(tile);
        let per_thread = tiles.div_ceil(self.threads) * tile;
        let fb_parts = self.framebuffer.chunks_mut(per_thread);
        let mut tex_parts: Vec<_> = self
            .textures
            .iter_mut()
            .map(|t| t.chunks_mut(per_thread))
            .collect();
        std::thread::scope(|scope| {
            for fb_part in fb_parts {
                let mut parts: Vec<&mut [u8]> = tex_parts
                    .iter_mut()
                    .map(|it| it.next().unwrap_or_default())
                    .collect();
                let mut work = move || {
                    let mut scratch = vec![0u8; tile];
                    let n = fb_part.len();
                    let mut start = 0;
                    while start < n {
                        let end = (start + tile).min(n);
                        let mut views: Vec<&mut [u8]> =
                            parts.iter_mut().map(|p| &mut p[start..end]).collect();
                        run_tile(
                            ops,
                            &mut fb_part[start..end],
                            &mut views,
                            &mut scratch[..end - start],
                        );
                        start = end;
                    }
                };
                if per_thread >= bytes {
                    work();
                } else {
                    scope.spawn(work);
                }
            }
        });
        self.ran = true;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }

    fn read(&mut self, target: Target) -> Result<Image> {
        if !self.ran {
            return Err(Error::NotRun);
        }
        let (w, h) = self.size;
        let bytes = match target {
            Target::Framebuffer => self.framebuffer.clone(),
            Target::Texture(t) => self
                .textures
                .get(usize::from(t.0))
                .ok_or(Error::UnknownId {
                    what: "texture",
                    index: usize::from(t.0),
                    op: 0,
                })?
                .clone(),
        };
        Image::new(w, h, bytes)
    }
}
