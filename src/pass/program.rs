//! A [`Program`]: ops over named textures, and a [`Recorder`] that writes one in the
//! paper's own words.

use super::combiner::Combiner;
use super::op::{ColorMask, CombinerId, MapId, Op, PixelMap, TexId, Transfer};
use super::Blend;
use crate::ProgramError;
use crate::Result;

/// A texture a program declares.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TextureInfo {
    /// Its name, used in labels, figures and errors.
    pub name: String,
    /// Whether the caller supplies it (an input) rather than the program saving it.
    pub input: bool,
}

/// A pass program: the paper's framebuffer "assembly language" as data.
///
/// Textures are declared by name, inputs first or in any order; the ops run in
/// sequence on one framebuffer of the program's size. Pass and copy counts, validation
/// and (later) pruning are functions of this data; machines run it.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    width: u32,
    height: u32,
    textures: Vec<TextureInfo>,
    maps: Vec<PixelMap>,
    combiners: Vec<Combiner>,
    ops: Vec<Op>,
    outputs: Vec<TexId>,
    sections: Vec<Section>,
}

/// A run of a program's ops that one part of the paper describes, named for it
/// ([`Program::sections`]).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Section {
    /// The index of its first op.
    pub start: usize,
    /// The paper's section and what the ops do, e.g. `§4.2 Logical shift operations:
    /// s integer part`.
    pub name: String,
}

impl Program {
    /// An empty program over a `width` x `height` framebuffer.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            textures: Vec::new(),
            maps: Vec::new(),
            combiners: Vec::new(),
            ops: Vec::new(),
            outputs: Vec::new(),
            sections: Vec::new(),
        }
    }

    /// Starts a section named `name` at the next op: it runs until the next one
    /// starts. A section started where another starts replaces it.
    pub fn begin_section(&mut self, name: impl Into<String>) {
        self.name_section(self.ops.len(), name.into());
    }

    /// Names the ops from `start` on (until the next section) `name`.
    pub(crate) fn name_section(&mut self, start: usize, name: String) {
        self.sections.retain(|s| s.start != start);
        let at = self.sections.partition_point(|s| s.start < start);
        self.sections.insert(at, Section { start, name });
    }

    /// The sections, in op order. A program the planner rewrote has none.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// The name of the section op `op` belongs to, if any.
    pub fn section_at(&self, op: usize) -> Option<&str> {
        let at = self.sections.partition_point(|s| s.start <= op);
        at.checked_sub(1).map(|i| self.sections[i].name.as_str())
    }

    /// Framebuffer width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Framebuffer height.
    pub fn height(&self) -> u32 {
        self.height
    }

    fn declare(&mut self, name: &str, input: bool) -> TexId {
        self.textures.push(TextureInfo {
            name: name.to_owned(),
            input,
        });
        TexId((self.textures.len() - 1) as u16)
    }

    /// Declares an input texture, supplied to every run in declaration order.
    pub fn input(&mut self, name: &str) -> TexId {
        self.declare(name, true)
    }

    /// Declares a texture the program saves into.
    pub fn texture(&mut self, name: &str) -> TexId {
        self.declare(name, false)
    }

    /// Adds a PixelMap table set (the same set added twice is stored once).
    pub fn map(&mut self, map: PixelMap) -> MapId {
        let i = match self.maps.iter().position(|m| *m == map) {
            Some(i) => i,
            None => {
                self.maps.push(map);
                self.maps.len() - 1
            }
        };
        MapId(i as u16)
    }

    /// Adds a register-combiner setup (the same setup added twice is stored once).
    pub fn combiner(&mut self, combiner: Combiner) -> CombinerId {
        let i = match self.combiners.iter().position(|c| *c == combiner) {
            Some(i) => i,
            None => {
                self.combiners.push(combiner);
                self.combiners.len() - 1
            }
        };
        CombinerId(i as u16)
    }

    /// Declares a texture the caller reads after a run (as the program leaves it at
    /// its end). Multipass machines keep every texture anyway; fused ones
    /// ([`crate::machine::FusedMachine`], [`crate::gpu::FusedGpu`]) compute only the
    /// outputs and keep the rest in registers.
    pub fn output(&mut self, tex: TexId) {
        if !self.outputs.contains(&tex) {
            self.outputs.push(tex);
        }
    }

    /// The declared outputs, in declaration order (none: the framebuffer).
    pub fn outputs(&self) -> &[TexId] {
        &self.outputs
    }

    /// The register-combiner setups, indexed by [`CombinerId`].
    pub fn combiners(&self) -> &[Combiner] {
        &self.combiners
    }

    /// Appends an op.
    pub fn push(&mut self, op: Op) {
        self.ops.push(op);
    }

    /// The ops.
    pub fn ops(&self) -> &[Op] {
        &self.ops
    }

    /// The declared textures, indexed by [`TexId`].
    pub fn textures(&self) -> &[TextureInfo] {
        &self.textures
    }

    /// The PixelMaps, indexed by [`MapId`].
    pub fn maps(&self) -> &[PixelMap] {
        &self.maps
    }

    /// The input textures, in the order a run takes their images.
    pub fn inputs(&self) -> Vec<TexId> {
        (0..self.textures.len())
            .filter(|&i| self.textures[i].input)
            .map(|i| TexId(i as u16))
            .collect()
    }

    /// The texture of that name, if declared.
    pub fn find(&self, name: &str) -> Option<TexId> {
        self.textures
            .iter()
            .position(|t| t.name == name)
            .map(|i| TexId(i as u16))
    }

    /// A texture's name (`?` for an undeclared id).
    pub fn name(&self, id: TexId) -> &str {
        self.textures
            .get(usize::from(id.0))
            .map_or("?", |t| t.name.as_str())
    }

    /// Render passes: every draw, clear and CopyPixels.
    pub fn passes(&self) -> usize {
        self.ops.iter().filter(|o| o.is_pass()).count()
    }

    /// Framebuffer-to-texture copies: one for every save.
    pub fn copies(&self) -> usize {
        self.ops.len() - self.passes()
    }

    /// Checks the program before any work: a non-empty size, at most
    /// [`MAX_IDS`](crate::limits::MAX_IDS) textures, PixelMaps and combiner setups (more
    /// would alias 16-bit ids) and [`MAX_OPS`](crate::limits::MAX_OPS) ops, declared
    /// ids, finite transfers, and no draw from a texture that is neither an input nor
    /// saved earlier.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(ProgramError::EmptySize {
                width: self.width,
                height: self.height,
            }
            .into());
        }
        let counts = [
            ("textures", self.textures.len(), crate::limits::MAX_IDS),
            ("PixelMaps", self.maps.len(), crate::limits::MAX_IDS),
            (
                "register-combiner setups",
                self.combiners.len(),
                crate::limits::MAX_IDS,
            ),
            ("ops", self.ops.len(), crate::limits::MAX_OPS),
        ];
        if let Some(&(what, count, max)) = counts.iter().find(|(_, n, max)| n > max) {
            return Err(ProgramError::TooMany { what, count, max }.into());
        }
        let mut written: Vec<bool> = self.textures.iter().map(|t| t.input).collect();
        let tex = |id: TexId, op: usize| -> Result<usize> {
            let i = usize::from(id.0);
            if i >= self.textures.len() {
                return Err(ProgramError::UnknownId {
                    what: "texture",
                    index: i,
                    op,
                }
                .into());
            }
            Ok(i)
        };
        let map = |id: Option<MapId>, op: usize| -> Result<()> {
            match id {
                Some(MapId(m)) if usize::from(m) >= self.maps.len() => {
                    Err(ProgramError::UnknownId {
                        what: "lookup table",
                        index: usize::from(m),
                        op,
                    }
                    .into())
                }
                _ => Ok(()),
            }
        };
        for (n, op) in self.ops.iter().enumerate() {
            if let Op::Draw { transfer, .. } | Op::CopyPixels { transfer, .. } = op {
                let values = transfer.scale.iter().map(|v| ("scale", v));
                let mut values = values.chain(transfer.bias.iter().map(|v| ("bias", v)));
                if let Some((what, &value)) = values.find(|(_, v)| !v.is_finite()) {
                    return Err(ProgramError::NonFiniteTransfer { op: n, what, value }.into());
                }
            }
            let xor_draw_ok = match *op {
                Op::Draw {
                    blend: Blend::Xor,
                    transfer,
                    map,
                    ..
                } => transfer.is_identity() && map.is_none(),
                Op::Combine {
                    blend: Blend::Xor, ..
                } => false,
                _ => true,
            };
            if !xor_draw_ok {
                return Err(ProgramError::XorDraw { op: n }.into());
            }
            match *op {
                Op::Clear { .. } => {}
                Op::Draw { src, map: m, .. } => {
                    let i = tex(src, n)?;
                    map(m, n)?;
                    if !written[i] {
                        return Err(ProgramError::UnsavedTexture {
                            name: self.textures[i].name.clone(),
                            op: n,
                        }
                        .into());
                    }
                }
                Op::CopyPixels { map: m, .. } => map(m, n)?,
                Op::Combine {
                    tex0,
                    tex1,
                    combiner,
                    ..
                } => {
                    let c = self.combiners.get(usize::from(combiner.0)).ok_or(
                        ProgramError::UnknownId {
                            what: "register-combiner setup",
                            index: usize::from(combiner.0),
                            op: n,
                        },
                    )?;
                    c.validate(Combiner::MAX_STAGES)?;
                    for t in std::iter::once(tex0).chain(tex1) {
                        let i = tex(t, n)?;
                        if !written[i] {
                            return Err(ProgramError::UnsavedTexture {
                                name: self.textures[i].name.clone(),
                                op: n,
                            }
                            .into());
                        }
                    }
                }
                Op::Save { dst } => written[tex(dst, n)?] = true,
            }
        }
        for &t in &self.outputs {
            tex(t, self.ops.len())?;
        }
        Ok(())
    }

    /// Appends `other`'s ops (of the same framebuffer size), `other`'s texture `i`
    /// read and written as this program's `textures[i]`, its maps and combiner setups
    /// added ([`Program::map`], [`Program::combiner`]), its sections named
    /// `"{name}{suffix}"`. How a program is run inside another: once per octave of an
    /// [`OctaveSum`](crate::programs::turbulence::OctaveSum), on its coordinates.
    pub(crate) fn append(&mut self, other: &Program, textures: &[TexId], suffix: &str) {
        let t = |id: TexId| textures[usize::from(id.0)];
        let maps: Vec<MapId> = other.maps.iter().map(|m| self.map(m.clone())).collect();
        let combiners: Vec<CombinerId> = other
            .combiners
            .iter()
            .map(|c| self.combiner(c.clone()))
            .collect();
        let m = |id: Option<MapId>| id.map(|id| maps[usize::from(id.0)]);
        let start = self.ops.len();
        for s in &other.sections {
            self.name_section(start + s.start, format!("{}{suffix}", s.name));
        }
        self.ops.extend(other.ops.iter().map(|op| match *op {
            Op::Clear { color } => Op::Clear { color },
            Op::Save { dst } => Op::Save { dst: t(dst) },
            Op::Draw {
                src,
                transfer,
                map,
                blend,
                mask,
            } => Op::Draw {
                src: t(src),
                transfer,
                map: m(map),
                blend,
                mask,
            },
            Op::CopyPixels { transfer, map } => Op::CopyPixels {
                transfer,
                map: m(map),
            },
            Op::Combine {
                tex0,
                tex1,
                combiner,
                blend,
                mask,
            } => Op::Combine {
                tex0: t(tex0),
                tex1: tex1.map(t),
                combiner: combiners[usize::from(combiner.0)],
                blend,
                mask,
            },
        }));
    }

    /// The same program cut after its first `n` ops (all of it if `n` is larger): the
    /// framebuffer after running it is the framebuffer at that point of the whole.
    pub fn prefix(&self, n: usize) -> Program {
        let mut p = self.clone();
        p.ops.truncate(n);
        p.sections.retain(|s| s.start < n);
        p
    }

    /// A one-line summary per op, for logs and figures.
    pub fn listing(&self) -> String {
        let mut out = String::new();
        for (n, op) in self.ops.iter().enumerate() {
            let line = match op {
                Op::Clear { color } => format!("clear {color:?}"),
                Op::Draw {
                    src,
                    transfer,
                    map,
                    blend,
                    mask,
                } => format!(
                    "draw {} transfer {:?}/{:?} map {map:?} blend {blend:?} mask {:04b}",
                    self.name(*src),
                    transfer.scale,
                    transfer.bias,
                    mask.0
                ),
                Op::CopyPixels { transfer, map } => format!(
                    "copypixels transfer {:?}/{:?} map {map:?}",
                    transfer.scale, transfer.bias
                ),
                Op::Combine {
                    tex0,
                    tex1,
                    combiner,
                    blend,
                    mask,
                } => format!(
                    "blend2tex {} {} combiner {} ({} stages) blend {blend:?} mask {:04b}",
                    self.name(*tex0),
                    tex1.map_or("-", |t| self.name(t)),
                    combiner.0,
                    self.combiners
                        .get(usize::from(combiner.0))
                        .map_or(0, |c| c.stages.len()),
                    mask.0
                ),
                Op::Save { dst } => format!("savetex {}", self.name(*dst)),
            };
            out.push_str(&format!("{n:4} {line}\n"));
        }
        out
    }
}

/// Writes a [`Program`] the way the paper's listings read: state set by
/// `set_pixel_transfer`, `set_pixel_map`, `blend` and `color_mask`, then `blendtex`,
/// `copy_pixels` and `savetex`.
///
/// - `blendtex` draws a texture as a textured quad: like OpenGL's, it does not go
///   through the pixel transfer or map, only through the blend and mask.
/// - `copy_pixels` goes through the transfer and map and replaces every channel.
/// - `savetex` is OpenGL's `CopyTexSubImage`, which also goes through the pixel
///   transfer. With a transfer or map set, it is recorded as a CopyPixels through
///   them followed by a plain save, so every save stays one explicit texture copy. The
///   framebuffer then holds the transferred values afterwards, where OpenGL's would
///   not; the paper's programs draw over it next, so their output is the same.
#[derive(Debug)]
pub struct Recorder<'a> {
    program: &'a mut Program,
    transfer: Transfer,
    map: Option<MapId>,
    blend: Blend,
    mask: ColorMask,
}

impl<'a> Recorder<'a> {
    /// Starts recording at the end of `program`, with all state reset.
    pub fn new(program: &'a mut Program) -> Self {
        Self {
            program,
            transfer: Transfer::IDENTITY,
            map: None,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        }
    }

    /// Starts a section of the program at the next op ([`Program::begin_section`]).
    pub fn section(&mut self, name: impl Into<String>) -> &mut Self {
        self.program.begin_section(name);
        self
    }

    /// `setPixelTransfer(scale, bias)` on all channels.
    pub fn set_pixel_transfer(&mut self, scale: f32, bias: f32) -> &mut Self {
        self.transfer = Transfer::uniform(scale, bias);
        self
    }

    /// A per-channel PixelTransfer.
    pub fn set_transfer(&mut self, transfer: Transfer) -> &mut Self {
        self.transfer = transfer;
        self
    }

    /// `setPixelMap(table)`.
    pub fn set_pixel_map(&mut self, map: MapId) -> &mut Self {
        self.map = Some(map);
        self
    }

    /// `resetPixelTransfer()`: identity transfer, no map.
    pub fn reset_pixel_transfer(&mut self) -> &mut Self {
        self.transfer = Transfer::IDENTITY;
        self.map = None;
        self
    }

    /// The blend of the following draws ([`Blend::Replace`] is blending off).
    pub fn blend(&mut self, blend: Blend) -> &mut Self {
        self.blend = blend;
        self
    }

    /// `glColorMask`.
    pub fn color_mask(&mut self, mask: ColorMask) -> &mut Self {
        self.mask = mask;
        self
    }

    /// `blendtex(tex)`: draw a texture, blended and masked.
    pub fn blendtex(&mut self, tex: TexId) -> &mut Self {
        self.program.push(Op::Draw {
            src: tex,
            transfer: Transfer::IDENTITY,
            map: None,
            blend: self.blend,
            mask: self.mask,
        });
        self
    }

    /// Adds a register-combiner setup to the program ([`Program::combiner`]).
    pub fn combiner(&mut self, combiner: Combiner) -> CombinerId {
        self.program.combiner(combiner)
    }

    /// `blend2tex(tex0, tex1)` through a register-combiner setup, blended and masked.
    pub fn blend2tex(
        &mut self,
        combiner: CombinerId,
        tex0: TexId,
        tex1: Option<TexId>,
    ) -> &mut Self {
        self.program.push(Op::Combine {
            tex0,
            tex1,
            combiner,
            blend: self.blend,
            mask: self.mask,
        });
        self
    }

    /// `DrawPixels`: draw a texture through the transfer and map, blended and masked.
    pub fn draw_pixels(&mut self, tex: TexId) -> &mut Self {
        self.program.push(Op::Draw {
            src: tex,
            transfer: self.transfer,
            map: self.map,
            blend: self.blend,
            mask: self.mask,
        });
        self
    }

    /// `CopyPixels`: the framebuffer through the transfer and map onto itself.
    pub fn copy_pixels(&mut self) -> &mut Self {
        self.program.push(Op::CopyPixels {
            transfer: self.transfer,
            map: self.map,
        });
        self
    }

    /// `savetex(tex)`: save the framebuffer (through the transfer and map, if set).
    pub fn savetex(&mut self, tex: TexId) -> &mut Self {
        if !self.transfer.is_identity() || self.map.is_some() {
            self.copy_pixels();
        }
        self.program.push(Op::Save { dst: tex });
        self
    }

    /// How many ops the program has so far.
    pub fn len(&self) -> usize {
        self.program.ops.len()
    }

    /// Whether the program has no ops yet.
    pub fn is_empty(&self) -> bool {
        self.program.ops.is_empty()
    }

    /// Clear the framebuffer.
    pub fn clear(&mut self, color: [u8; 4]) -> &mut Self {
        self.program.push(Op::Clear { color });
        self
    }
}
