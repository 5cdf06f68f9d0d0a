//! The soft machine: see [`SoftMachine`].

use super::{check_run, Machine, Target};
use crate::pass::{
    combiner::Combiner, lower, Blend, ColorMask, Image, PixelMap, Program, Shade, Source, Step,
};
use crate::programs::sgi::SgiOptions;
use crate::rules::{ByteLoop, Rules};
use crate::ProgramError;
use crate::Result;
use std::sync::Arc;

/// Texels per tile: 4 KiB of each texture, so a whole program's tiles stay in cache.
const TILE_TEXELS: usize = 1024;

/// What a draw computes from its source texel.
#[derive(Debug, Clone)]
enum Kernel {
    /// The bytes as they are.
    Identity,
    /// One table per channel.
    Table(Box<[[u8; 256]; 4]>),
    /// [`Rules::draw_texel`], texel by texel.
    Texel(Shade),
    /// [`Rules::draw_combined`], texel by texel: the setup and texture 1.
    Combine(Box<Combiner>, Option<usize>),
    /// A combiner setup whose every channel reads at most two source bytes, as one
    /// table per channel ([`Combiner::dependencies`]), and texture 1.
    CombineTable(Arc<SetupTables>, Option<usize>),
}

/// One output channel of a tabulated combiner setup: the source bytes it reads
/// (`0..4` texture 0's components, `4..8` texture 1's) and its value for each of
/// their combinations, the first byte high.
#[derive(Debug, Clone)]
struct ChannelTable {
    reads: Vec<usize>,
    table: Vec<u8>,
    /// An earlier channel with the same table and reads: its lookup gives this
    /// channel's value too.
    twin: Option<usize>,
}

/// A tabulated combiner setup: its channel tables, and the same channels on grey
/// sources (R = G = B in both textures), where every read of R, G or B of one
/// texture is one byte (read as R), so a channel that reads two of them is a table
/// of one byte, and channels that compute the same thing share one lookup.
#[derive(Debug, Clone)]
struct SetupTables {
    plain: [ChannelTable; 4],
    grey: [ChannelTable; 4],
}

impl SetupTables {
    /// The tables of `c`, or `None` where a channel reads more than two bytes.
    fn of(c: &Combiner) -> Option<Arc<SetupTables>> {
        let deps = c.dependencies();
        if deps.iter().any(|d| d.count_ones() > 2) {
            return None;
        }
        // A channel's table over `reads`, each read setting the bytes `sets` names.
        let tabulate = |ch: usize, reads: &[usize], sets: &dyn Fn(usize) -> Vec<usize>| {
            let n = 1usize << (8 * reads.len());
            (0..n)
                .map(|i| {
                    let mut t = [[0u8; 4]; 2];
                    for (j, &r) in reads.iter().enumerate() {
                        let byte = (i >> (8 * (reads.len() - 1 - j))) as u8;
                        for b in sets(r) {
                            t[b / 4][b % 4] = byte;
                        }
                    }
                    c.eval(t[0], t[1])[ch]
                })
                .collect::<Vec<u8>>()
        };
        let plain: [ChannelTable; 4] = std::array::from_fn(|ch| {
            let reads: Vec<usize> = (0..8).filter(|b| deps[ch] >> b & 1 == 1).collect();
            ChannelTable {
                table: tabulate(ch, &reads, &|r| vec![r]),
                reads,
                twin: None,
            }
        });
        let grey: [ChannelTable; 4] = std::array::from_fn(|ch| {
            // R, G and B of a texture read as its R.
            let mut reads: Vec<usize> = plain[ch]
                .reads
                .iter()
                .map(|&r| if r % 4 < 3 { r - r % 4 } else { r })
                .collect();
            reads.dedup();
            let table = if reads.len() == plain[ch].reads.len() {
                plain[ch].table.clone()
            } else {
                tabulate(ch, &reads, &|r| {
                    if r % 4 == 3 {
                        vec![r]
                    } else {
                        vec![r, r + 1, r + 2]
                    }
                })
            };
            ChannelTable {
                reads,
                table,
                twin: None,
            }
        });
        let mut t = SetupTables { plain, grey };
        for set in [&mut t.plain, &mut t.grey] {
            for c in 1..4 {
                set[c].twin = (0..c).find(|&e| {
                    !set[e].reads.is_empty()
                        && set[e].reads == set[c].reads
                        && set[e].table == set[c].table
                });
            }
        }
        Some(Arc::new(t))
    }

    /// The most bytes one setup's tables take: eight channel tables of two bytes'
    /// combinations.
    const MAX_BYTES: u64 = 8 * 65536;

    /// The bytes its tables take.
    fn bytes(&self) -> usize {
        self.plain
            .iter()
            .chain(&self.grey)
            .map(|t| t.table.len())
            .sum()
    }
}

/// The host bytes the soft machine holds to run `program`, counted before it makes
/// any: its framebuffer and textures, a table per draw and the combiner setups'
/// tables (at their largest), and a tile of scratch per core. `None` beyond `u64`.
pub fn run_bytes(program: &Program) -> Option<u64> {
    let images = crate::limits::rgba_bytes(
        program.width(),
        program.height(),
        program.textures().len() as u64 + 1,
    )?;
    let draws = program.ops().iter().filter(|o| o.is_pass()).count() as u64;
    let tables = (program.combiners().len() as u64)
        .checked_mul(SetupTables::MAX_BYTES)?
        .checked_add(draws.checked_mul(1024 + 64)?)?;
    images.checked_add(tables)
}

#[derive(Debug, Clone)]
enum SoftStep {
    Clear([u8; 4]),
    Draw {
        /// `None`: the framebuffer itself.
        src: Option<usize>,
        kernel: Kernel,
        blend: Blend,
        mask: ColorMask,
    },
    Save(usize),
}

#[derive(Debug)]
struct Compiled {
    program: Program,
    steps: Vec<SoftStep>,
    unsaved: Vec<usize>,
    /// The setups evaluated texel by texel where tables could serve (their indices):
    /// after a run they count as seen, and the next run of the program tabulates them.
    untabled: Vec<usize>,
    /// A run has evaluated a setup of `untabled`: the next run compiles again.
    retabulate: bool,
}

/// Runs pass programs on the CPU, byte for byte as an adapter with its [`Rules`].
///
/// [`SoftMachine`]: a byte-exact CPU model of the 8-bit framebuffer of one rule set.
///
/// Every step of a [lowered](crate::pass::lower) program is pointwise (texel `i` of the
/// result depends only on texel `i` of the framebuffer and of the textures), so a
/// program runs tile by tile: all steps over one small tile while its bytes stay in
/// cache, the tiles split between threads. A draw whose shade is a function of each
/// channel's byte becomes a 256-entry table per channel (built from
/// [`Rules::shade_channel`], so it is the per-texel arithmetic, tabulated) followed by
/// the rules' byte blend; a draw that is not ([`Rules::tabulates`]), and every draw
/// with [`SoftMachine::per_texel`], is evaluated texel by texel by
/// [`Rules::draw_texel`]. A register-combiner setup whose every channel reads at most
/// two bytes is tabulated, one table per channel, where its draws cover at least
/// 65 536 texels in all ([`SoftMachine::tabulate_combiners_from`]), or where it is run
/// again (an earlier run evaluated it); else it is evaluated texel by texel. Tables
/// are kept between programs. Nothing is allocated per pass.
///
/// Every run starts from the same state: a transparent black framebuffer, and black
/// in every texture the program never saves.
#[derive(Debug)]
pub struct SoftMachine {
    rules: Rules,
    threads: usize,
    per_texel: bool,
    tabulate_from: u64,
    /// The setups some run evaluated texel by texel (the most recent
    /// [`SEEN_SETUPS`]): a later run tabulates them.
    seen: Vec<Combiner>,
    compiled: Option<Compiled>,
    /// Tabulated combiner setups kept between programs.
    setups: Vec<(Combiner, Option<Arc<SetupTables>>)>,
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
    /// A machine with the `exact` rules, using every available core.
    pub fn new() -> Self {
        Self::with_rules(Rules::default())
    }

    /// A machine with the given rules, using every available core.
    pub fn with_rules(rules: Rules) -> Self {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self {
            rules,
            threads,
            per_texel: false,
            tabulate_from: super::COMBINE_TABLE_TEXELS as u64,
            seen: Vec::new(),
            compiled: None,
            setups: Vec::new(),
            framebuffer: Vec::new(),
            textures: Vec::new(),
            size: (0, 0),
            ran: false,
        }
    }

    /// A machine with the `exact` rules using `threads` threads (at least 1).
    pub fn with_threads(threads: usize) -> Self {
        Self::new().threads(threads)
    }

    /// The same machine using `threads` threads (1 to [`MAX_THREADS`](super::MAX_THREADS);
    /// a run uses no more than it has tiles, and runs on fewer where the OS gives
    /// fewer).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = threads.clamp(1, super::MAX_THREADS);
        self
    }

    /// The same machine evaluating every draw texel by texel ([`Rules::draw_texel`])
    /// instead of through 256-entry tables: slower, the same bytes; the path that
    /// draws over two textures take.
    pub fn per_texel(mut self, on: bool) -> Self {
        self.per_texel = on;
        self.compiled = None;
        self
    }

    /// The same machine tabulating a register-combiner setup where its draws cover
    /// at least `texels` texels in all (the default is 65 536, the entries of one
    /// channel's table over two bytes; 0 tabulates every setup that can be): the same
    /// bytes either way. Below the bound a setup is evaluated texel by texel in its
    /// first run, and tabulated from its second on (a one-off small render makes no
    /// tables; a repeated one pays for them once).
    pub fn tabulate_combiners_from(mut self, texels: u64) -> Self {
        self.tabulate_from = texels;
        self.compiled = None;
        self
    }

    /// The rules this machine follows.
    pub fn rules(&self) -> &Rules {
        &self.rules
    }

    fn compile(&mut self, program: &Program) -> Compiled {
        let lowered = lower(program);
        let maps = program.maps();
        // Each setup tabulated once, however many draws use it, and kept between
        // programs (bounded: see `SETUP_CACHE_BYTES`).
        let mut tabulated: Vec<Option<Option<Arc<SetupTables>>>> = program
            .combiners()
            .iter()
            .map(|c| {
                self.setups
                    .iter()
                    .find(|(k, _)| k == c && !self.per_texel)
                    .map(|(_, t)| t.clone())
            })
            .collect();
        // A setup not kept from an earlier program is tabulated where its draws cover
        // as many texels as one two-byte table has entries, or where an earlier run
        // evaluated it texel by texel (it is run again); else the tables would cost
        // more than they save, and it is evaluated texel by texel (the same bytes).
        let texels = u64::from(program.width()) * u64::from(program.height());
        let mut draws = vec![0u64; program.combiners().len()];
        for step in &lowered.steps {
            if let Step::Draw(d) = step {
                if let Shade::Combine { combiner, .. } = d.shade {
                    draws[usize::from(combiner.0)] += 1;
                }
            }
        }
        let worth: Vec<bool> = program
            .combiners()
            .iter()
            .zip(&draws)
            .map(|(c, &n)| texels * n >= self.tabulate_from || self.seen.contains(c))
            .collect();
        let steps = lowered
            .steps
            .iter()
            .map(|step| match *step {
                Step::Draw(d) if matches!(d.shade, Shade::Combine { .. }) => {
                    let Shade::Combine { combiner, tex1 } = d.shade else {
                        unreachable!("matched above")
                    };
                    let i = usize::from(combiner.0);
                    let c = &program.combiners()[i];
                    let tables = match tabulated[i].clone() {
                        Some(tables) => tables,
                        None if self.per_texel || !worth[i] => None,
                        None => tabulated[i].insert(SetupTables::of(c)).clone(),
                    };
                    let tex1 = tex1.map(|t| usize::from(t.0));
                    SoftStep::Draw {
                        src: match d.src {
                            Source::Texture(t) => Some(usize::from(t.0)),
                            Source::Framebuffer => None,
                        },
                        kernel: match tables {
                            Some(tables) => Kernel::CombineTable(tables, tex1),
                            None => Kernel::Combine(Box::new(c.clone()), tex1),
                        },
                        blend: d.blend,
                        mask: d.mask,
                    }
                }
                Step::Clear(color) => SoftStep::Clear(color),
                Step::Save(t) => SoftStep::Save(usize::from(t.0)),
                Step::Draw(d) => SoftStep::Draw {
                    src: match d.src {
                        Source::Texture(t) => Some(usize::from(t.0)),
                        Source::Framebuffer => None,
                    },
                    kernel: if self.per_texel || !self.rules.tabulates(&d.shade, d.blend) {
                        Kernel::Texel(d.shade)
                    } else {
                        self.rules
                            .table(&d.shade, maps)
                            .map_or(Kernel::Identity, Kernel::Table)
                    },
                    blend: d.blend,
                    mask: d.mask,
                },
            })
            .collect();
        let untabled = match self.per_texel {
            true => Vec::new(),
            false => (0..draws.len())
                .filter(|&i| tabulated[i].is_none() && draws[i] > 0)
                .collect(),
        };
        if !self.per_texel {
            for (c, t) in program.combiners().iter().zip(tabulated) {
                if let Some(t) = t.filter(|_| !self.setups.iter().any(|(k, _)| k == c)) {
                    self.setups.push((c.clone(), t));
                }
            }
            // Oldest first out, down to the bound.
            let bytes = |s: &[(Combiner, Option<Arc<SetupTables>>)]| -> usize {
                s.iter()
                    .map(|(_, t)| t.as_ref().map_or(0, |t| t.bytes()))
                    .sum()
            };
            while bytes(&self.setups) > SETUP_CACHE_BYTES && !self.setups.is_empty() {
                self.setups.remove(0);
            }
        }
        Compiled {
            program: program.clone(),
            steps,
            unsaved: lowered.unsaved.iter().map(|t| usize::from(t.0)).collect(),
            untabled,
            retabulate: false,
        }
    }

    /// Counts the setups a run evaluated texel by texel as seen, so that the next run
    /// of the program, or of any program with them, tabulates them.
    fn see_untabled(&mut self) {
        let Some(compiled) = self.compiled.as_mut() else {
            return;
        };
        for &i in &compiled.untabled {
            let c = &compiled.program.combiners()[i];
            if !self.seen.contains(c) {
                if self.seen.len() == SEEN_SETUPS {
                    self.seen.remove(0);
                }
                self.seen.push(c.clone());
            }
        }
        compiled.retabulate = !compiled.untabled.is_empty();
    }
}

/// The most bytes of combiner tables a soft machine keeps between programs.
const SETUP_CACHE_BYTES: usize = 64 << 20;

/// The most setups evaluated texel by texel that a soft machine remembers.
const SEEN_SETUPS: usize = 256;

/// Applies `f(shaded source, destination)` to every written channel of a tile.
#[inline]
fn draw_tile(
    dst: &mut [u8],
    src: &[u8],
    kernel: &Kernel,
    mask: ColorMask,
    f: impl Fn(u8, u8) -> u8,
) {
    let mask = [0, 1, 2, 3].map(|c| mask.writes(c));
    match kernel {
        Kernel::Identity if mask == [true; 4] => {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = f(s, *d);
            }
        }
        Kernel::Identity => {
            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
                for c in 0..4 {
                    if mask[c] {
                        d[c] = f(s[c], d[c]);
                    }
                }
            }
        }
        Kernel::Table(lut) if mask == [true; 4] => {
            let lut: &[[u8; 256]; 4] = lut;
            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
                d[0] = f(lut[0][usize::from(s[0])], d[0]);
                d[1] = f(lut[1][usize::from(s[1])], d[1]);
                d[2] = f(lut[2][usize::from(s[2])], d[2]);
                d[3] = f(lut[3][usize::from(s[3])], d[3]);
            }
        }
        Kernel::Table(lut) => {
            let lut: &[[u8; 256]; 4] = lut;
            for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
                for c in 0..4 {
                    if mask[c] {
                        d[c] = f(lut[c][usize::from(s[c])], d[c]);
                    }
                }
            }
        }
        // Drawn texel by texel, before any blend is chosen (see `run_tile`).
        Kernel::Texel(_) | Kernel::Combine(..) | Kernel::CombineTable(..) => {}
    }
}

/// [`draw_tile`] as a [`ByteLoop`], for [`Rules::dispatch_blend`].
struct DrawTile<'a> {
    dst: &'a mut [u8],
    src: &'a [u8],
    kernel: &'a Kernel,
    mask: ColorMask,
}

impl ByteLoop for DrawTile<'_> {
    #[inline]
    fn run<F: Fn(u8, u8) -> u8 + Copy>(self, f: F) {
        draw_tile(self.dst, self.src, self.kernel, self.mask, f);
    }
}

/// A draw texel by texel through [`Rules::draw_texel`].
fn draw_texels(
    dst: &mut [u8],
    src: &[u8],
    shade: &Shade,
    (rules, maps): (&Rules, &[PixelMap]),
    blend: Blend,
    mask: ColorMask,
) {
    let mask = [0, 1, 2, 3].map(|c| mask.writes(c));
    for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4)) {
        let v = rules.draw_texel(
            shade,
            maps,
            blend,
            [s[0], s[1], s[2], s[3]],
            [d[0], d[1], d[2], d[3]],
        );
        for c in 0..4 {
            if mask[c] {
                d[c] = v[c];
            }
        }
    }
}

/// A register-combiner draw texel by texel through [`Rules::draw_combined`], the
/// combiners' output remembered for the last texel pairs seen (a direct-mapped cache
/// of 256 entries: the paper's images repeat few distinct texels).
fn draw_combined(
    dst: &mut [u8],
    t0: &[u8],
    t1: Option<&[u8]>,
    combiner: &Combiner,
    rules: &Rules,
    blend: Blend,
    mask: ColorMask,
) {
    let mask = [0, 1, 2, 3].map(|c| mask.writes(c));
    let texel = |s: &[u8], i: usize| [s[i], s[i + 1], s[i + 2], s[i + 3]];
    // `None` marks an empty slot: every u64 is some texel pair's key (two all-0xFF
    // texels make u64::MAX), so no key value can stand for "empty".
    let mut cache: [Option<(u64, [u8; 4])>; 256] = [None; 256];
    for (n, d) in dst.chunks_exact_mut(4).enumerate() {
        let i = 4 * n;
        let a = texel(t0, i);
        let b = t1.map_or([0; 4], |t| texel(t, i));
        let key = u64::from(u32::from_le_bytes(a)) | u64::from(u32::from_le_bytes(b)) << 32;
        let slot = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize;
        let out = match cache[slot] {
            Some((k, out)) if k == key => out,
            _ => {
                let out = combiner.eval(a, b);
                cache[slot] = Some((key, out));
                out
            }
        };
        for c in 0..4 {
            if mask[c] {
                d[c] = rules.blend_exact(blend, out[c], d[c]);
            }
        }
    }
}

/// A tabulated register-combiner draw.
#[allow(clippy::too_many_arguments)]
fn draw_combined_table(
    dst: &mut [u8],
    t0: &[u8],
    t1: Option<&[u8]>,
    tables: &SetupTables,
    rules: &Rules,
    blend: Blend,
    mask: ColorMask,
    grey: bool,
) {
    let tables = if grey { &tables.grey } else { &tables.plain };
    if blend == Blend::Replace && mask == ColorMask::ALL && word_loop(dst, t0, t1, tables) {
        return;
    }
    if blend == Blend::Replace {
        table_loops(dst, t0, t1, tables, mask, |v, _| v);
    } else {
        table_loops(dst, t0, t1, tables, mask, |v, d| {
            rules.blend_exact(blend, v, d)
        });
    }
}

/// A replacing draw whose R, G and B are one lookup and whose alpha is a constant,
/// written a texel word at a time; `false` (nothing done) for any other setup.
fn word_loop(dst: &mut [u8], t0: &[u8], t1: Option<&[u8]>, tables: &[ChannelTable; 4]) -> bool {
    let rgb_one = tables[1].twin == Some(0) && tables[2].twin == Some(0);
    if !rgb_one || !tables[3].reads.is_empty() {
        return false;
    }
    let alpha = u32::from(tables[3].table[0]) << 24;
    let source = |r: usize| -> Option<(&[u8], usize)> {
        match r {
            0..4 => Some((t0, r)),
            _ => t1.map(|t| (t, r - 4)),
        }
    };
    let word = |v: u8| ((u32::from(v) * 0x01_0101) | alpha).to_le_bytes();
    let texels = dst.chunks_exact_mut(4);
    match tables[0].reads[..] {
        [a] => {
            let (Ok(t), Some((sa, ca))) = (<&[u8; 256]>::try_from(&tables[0].table[..]), source(a))
            else {
                return false;
            };
            for (d, x) in texels.zip(sa.chunks_exact(4)) {
                d.copy_from_slice(&word(t[usize::from(x[ca])]));
            }
        }
        [a, b] => {
            let (Ok(t), Some((sa, ca)), Some((sb, cb))) = (
                <&[u8; 65536]>::try_from(&tables[0].table[..]),
                source(a),
                source(b),
            ) else {
                return false;
            };
            for ((d, x), y) in texels.zip(sa.chunks_exact(4)).zip(sb.chunks_exact(4)) {
                d.copy_from_slice(&word(t[usize::from(x[ca]) << 8 | usize::from(y[cb])]));
            }
        }
        _ => return false,
    }
    true
}

/// Whether every texel of a tile has `R = G = B` (one pass with no early exit, so
/// it vectorizes).
fn is_grey(tile: &[u8]) -> bool {
    tile.chunks_exact(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
        .fold(0u32, |acc, w| acc | ((w ^ (w >> 8)) & 0xFFFF))
        == 0
}

/// The channels of a tabulated combiner draw, one tight loop of lookups per group of
/// channels that share a value (a channel and its twins), `f` combining the
/// looked-up byte with the framebuffer's.
#[inline]
fn table_loops(
    dst: &mut [u8],
    t0: &[u8],
    t1: Option<&[u8]>,
    tables: &[ChannelTable; 4],
    mask: ColorMask,
    f: impl Fn(u8, u8) -> u8,
) {
    let zero = vec![0u8; if t1.is_none() { t0.len() } else { 0 }];
    let t1 = t1.unwrap_or(&zero);
    let source = |r: usize| -> (&[u8], usize) {
        if r < 4 {
            (t0, r)
        } else {
            (t1, r - 4)
        }
    };
    for (c, table) in tables.iter().enumerate() {
        if !mask.writes(c) {
            continue;
        }
        // A twin whose own lookup is made (written by the mask) writes this one.
        if table.twin.is_some_and(|e| mask.writes(e)) {
            continue;
        }
        let mut group = [c; 4];
        let mut len = 1;
        for (e, t) in tables.iter().enumerate().skip(c + 1) {
            if t.twin == Some(c) && mask.writes(e) {
                group[len] = e;
                len += 1;
            }
        }
        match len {
            1 => lookup_loop(dst, [group[0]], table, &source, &f),
            2 => lookup_loop(dst, [group[0], group[1]], table, &source, &f),
            3 => lookup_loop(dst, [group[0], group[1], group[2]], table, &source, &f),
            _ => lookup_loop(dst, group, table, &source, &f),
        }
    }
}

/// One channel table's lookups over a tile, the value written to the `N` channels of
/// `group`.
#[inline]
fn lookup_loop<'a, const N: usize>(
    dst: &mut [u8],
    group: [usize; N],
    table: &ChannelTable,
    source: &impl Fn(usize) -> (&'a [u8], usize),
    f: &impl Fn(u8, u8) -> u8,
) {
    let texels = dst.chunks_exact_mut(4);
    match table.reads[..] {
        [] => {
            let v = table.table[0];
            texels.for_each(|d| group.iter().for_each(|&g| d[g] = f(v, d[g])));
        }
        [a] => {
            let Ok(t) = <&[u8; 256]>::try_from(&table.table[..]) else {
                return;
            };
            let (sa, ca) = source(a);
            for (d, x) in texels.zip(sa.chunks_exact(4)) {
                let v = t[usize::from(x[ca])];
                group.iter().for_each(|&g| d[g] = f(v, d[g]));
            }
        }
        [a, b] => {
            let Ok(t) = <&[u8; 65536]>::try_from(&table.table[..]) else {
                return;
            };
            let ((sa, ca), (sb, cb)) = (source(a), source(b));
            for ((d, x), y) in texels.zip(sa.chunks_exact(4)).zip(sb.chunks_exact(4)) {
                let v = t[usize::from(x[ca]) << 8 | usize::from(y[cb])];
                group.iter().for_each(|&g| d[g] = f(v, d[g]));
            }
        }
        _ => {}
    }
}

/// Runs every step over one tile: `fb_tile` is the framebuffer's tile, `tex[i]`
/// texture i's.
fn run_tile(
    steps: &[SoftStep],
    ctx: (&Rules, &[PixelMap]),
    fb_tile: &mut [u8],
    tex: &mut [&mut [u8]],
    scratch: &mut [u8],
) {
    // Whether each texture's tile is grey, found when first needed or carried over
    // from the framebuffer by a save. The framebuffer's is known after a clear and
    // after a combiner draw that wrote R, G and B from one lookup onto a grey tile;
    // `None` where it is not known.
    let mut grey: Vec<Option<bool>> = vec![None; tex.len()];
    let mut fb_grey: Option<bool> = None;
    let rgb = |m: ColorMask| (0..3).filter(|&c| m.writes(c)).count();
    for step in steps {
        match step {
            SoftStep::Clear(color) => {
                for px in fb_tile.chunks_exact_mut(4) {
                    px.copy_from_slice(color);
                }
                fb_grey = Some(color[0] == color[1] && color[1] == color[2]);
            }
            SoftStep::Save(dst) => {
                tex[*dst].copy_from_slice(fb_tile);
                grey[*dst] = fb_grey;
            }
            SoftStep::Draw {
                src,
                kernel,
                blend,
                mask,
            } => {
                let src_id = *src;
                let src: &[u8] = match src {
                    Some(i) => &tex[*i][..],
                    None => {
                        scratch.copy_from_slice(fb_tile);
                        &scratch[..]
                    }
                };
                let (m, k) = (*mask, kernel);
                let fb_was = fb_grey;
                fb_grey = if rgb(m) == 0 { fb_was } else { None };
                if let Kernel::CombineTable(tables, tex1) = k {
                    let t1: Option<&[u8]> = tex1.map(|i| &tex[i][..]);
                    let mut is = |i: usize| *grey[i].get_or_insert_with(|| is_grey(&tex[i][..]));
                    let src_grey = match src_id {
                        Some(i) => is(i),
                        None => fb_was.unwrap_or_else(|| is_grey(src)),
                    };
                    let g = src_grey && tex1.is_none_or(&mut is);
                    draw_combined_table(fb_tile, src, t1, tables, ctx.0, *blend, m, g);
                    // R, G and B one value, onto a grey tile or replacing it.
                    let one = |c: usize| c == 0 || tables.grey[c].twin == Some(0);
                    if g && rgb(m) == 3 && (0..3).all(one) {
                        fb_grey = match (blend, fb_was) {
                            (Blend::Replace, _) | (_, Some(true)) => Some(true),
                            _ => None,
                        };
                    }
                    continue;
                }
                if let Kernel::Combine(combiner, tex1) = k {
                    let t1: Option<&[u8]> = tex1.map(|i| &tex[i][..]);
                    draw_combined(fb_tile, src, t1, combiner, ctx.0, *blend, m);
                    continue;
                }
                if let Kernel::Texel(shade) = k {
                    draw_texels(fb_tile, src, shade, ctx, *blend, m);
                    continue;
                }
                // One monomorphized loop per blend and multiply.
                ctx.0.dispatch_blend(
                    *blend,
                    DrawTile {
                        dst: fb_tile,
                        src,
                        kernel: k,
                        mask: m,
                    },
                );
            }
        }
    }
}

impl Machine for SoftMachine {
    fn memory_bytes(&self) -> u64 {
        if self.compiled.is_none() {
            return 0;
        }
        let images = self.framebuffer.len() + self.textures.iter().map(Vec::len).sum::<usize>();
        let tables: usize = self
            .setups
            .iter()
            .map(|(_, t)| t.as_ref().map_or(0, |t| t.bytes()))
            .sum();
        // Plus one tile of scratch per thread.
        (images + tables + self.threads * TILE_TEXELS * 4) as u64
    }

    fn describe(&self) -> String {
        format!("soft ({} rules, {} threads)", self.rules, self.threads)
    }

    fn host_bytes(&self, program: &Program) -> Option<u64> {
        run_bytes(program)
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        // A rejected run leaves nothing to read, not the previous run's bytes.
        self.ran = false;
        check_run(program, inputs)?;
        let (w, h) = (program.width(), program.height());
        let bytes = w as usize * h as usize * 4;
        let total = run_bytes(program);
        crate::limits::check_bytes(total)?;
        let total = total.unwrap_or(u64::MAX);
        let same = |c: &Compiled| &c.program == program && !c.retabulate;
        if !self.compiled.as_ref().is_some_and(same) {
            self.compiled = None;
            self.compiled = Some(self.compile(program));
        }
        if self.size != (w, h) || self.textures.len() != program.textures().len() {
            // Allocate fallibly: a program too large for memory is an error, not an abort.
            let buffer = || -> Result<Vec<u8>> {
                let mut v = Vec::new();
                v.try_reserve_exact(bytes)
                    .map_err(|_| ProgramError::OutOfMemory { bytes: total })?;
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
        let compiled = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
        for (tex, image) in program.inputs().into_iter().zip(inputs) {
            // check_run made sure every image is the program's size.
            self.textures[usize::from(tex.0)].copy_from_slice(image.rgba());
        }
        for &t in &compiled.unsaved {
            self.textures[t].fill(0);
        }
        let steps = &compiled.steps;
        let ctx = (&self.rules, program.maps());
        let tile = TILE_TEXELS * 4;
        // Hand each thread a contiguous run of whole tiles of every buffer.
        let tiles = bytes.div_ceil(tile);
        let per_thread = tiles.div_ceil(self.threads) * tile;
        let mut tex_parts: Vec<_> = self
            .textures
            .iter_mut()
            .map(|t| t.chunks_mut(per_thread))
            .collect();
        let parts: Vec<(&mut [u8], Vec<&mut [u8]>)> = self
            .framebuffer
            .chunks_mut(per_thread)
            .map(|fb_part| {
                let texs = tex_parts
                    .iter_mut()
                    .map(|it| it.next().unwrap_or_default())
                    .collect();
                (fb_part, texs)
            })
            .collect();
        super::parallel(parts, self.threads, |(fb_part, mut parts)| {
            let mut scratch = vec![0u8; tile];
            let n = fb_part.len();
            let mut start = 0;
            while start < n {
                let end = (start + tile).min(n);
                let mut views: Vec<&mut [u8]> =
                    parts.iter_mut().map(|p| &mut p[start..end]).collect();
                run_tile(
                    steps,
                    ctx,
                    &mut fb_part[start..end],
                    &mut views,
                    &mut scratch[..end - start],
                );
                start = end;
            }
        });
        self.see_untabled();
        self.ran = true;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }

    fn read(&mut self, target: Target) -> Result<Image> {
        if !self.ran {
            return Err(ProgramError::NotRun.into());
        }
        let (w, h) = self.size;
        let bytes = match target {
            Target::Framebuffer => self.framebuffer.clone(),
            Target::Texture(t) => self
                .textures
                .get(usize::from(t.0))
                .ok_or(ProgramError::UnknownTarget {
                    index: usize::from(t.0),
                    textures: self.textures.len(),
                })?
                .clone(),
        };
        Image::new(w, h, bytes)
    }
}

/// The integer part the SGI program's shift (section 4.2) computes for each of the
/// 256 codes on the soft machine under `rules`:
/// [`FixedPoint::int_part`](crate::FixedPoint::int_part) of each where the shift is
/// exact, another where its bias rounds a tie the wrong way (the paper's `-0.5/255`,
/// [`ShiftRounding::Paper`](crate::programs::sgi::ShiftRounding::Paper)).
pub fn integer_parts(options: &SgiOptions, rules: Rules) -> Result<Vec<u8>> {
    let codes: Vec<u8> = (0..=255).collect();
    let img = Image::luminance(256, 1, &codes)?;
    let p = crate::programs::sgi::program(256, 1, options)?;
    let mut soft = SoftMachine::with_rules(rules);
    soft.run(&p.program, &[&img, &img, &img])?;
    soft.read(Target::Texture(p.textures.int[0]))?.channel(0)
}
