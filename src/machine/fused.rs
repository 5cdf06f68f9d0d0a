//! The fused CPU machine: see [`FusedMachine`].

use super::lanes::{Kernel, LaneOp, Lanes};
use super::{check_run, Machine, Target};
use crate::fb::{ByteLoop, Rules};
use crate::pass::fuse::{Axes, Data, Form, Inst, Plan, Ref, Shape, ALONG_X, ALONG_Y};
use crate::pass::Blend;
use crate::pass::{Image, Program, TexId};
use crate::ProgramError;
use crate::Result;

/// Texels per tile.
const TILE: usize = 512;

#[derive(Debug)]
struct Compiled {
    program: Program,
    plan: Plan,
    /// The uniform values the data was prepared for, the data, its tables' forms
    /// and the instructions they leave live.
    data: Option<(Vec<Option<u8>>, Prepared)>,
}

/// One run's tables and what they make of the plan, made when the uniform values
/// change.
#[derive(Debug)]
struct Prepared {
    data: Data,
    forms: Vec<Form>,
    live: Vec<bool>,
}

/// Runs pass programs fused on the CPU.
///
/// [`FusedMachine`]: a whole program per texel on the CPU, byte for byte the
/// [`SoftMachine`](super::SoftMachine)'s multipass run under the same rules.
///
/// The program is fused into a [`Plan`] (see [`fuse`](crate::pass::fuse)): what is
/// constant per texel is folded into tables once per run, and what remains runs as a
/// short list of instructions over tiles of texels, each instruction one tight loop
/// over the tile (the blends vectorize; the lookups are 256-entry tables of bytes).
/// Tiles are split between threads. Only the program's outputs
/// ([`Program::outputs`]) are computed; every other texture stays in registers.
#[derive(Debug)]
pub struct FusedMachine {
    rules: Rules,
    threads: usize,
    lanes: Lanes,
    compiled: Option<Compiled>,
    outputs: Vec<(Option<TexId>, Vec<u8>)>,
    size: (u32, u32),
    ran: bool,
    /// The registers the last run's threads held.
    registers: u64,
}

impl Default for FusedMachine {
    fn default() -> Self {
        Self::new()
    }
}

impl FusedMachine {
    /// A machine with the `exact` rules, using every available core.
    pub fn new() -> Self {
        Self::with_rules(Rules::default())
    }

    /// A machine with the given rules, using every available core.
    pub fn with_rules(rules: Rules) -> Self {
        Self {
            rules,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            lanes: Lanes::best(),
            compiled: None,
            outputs: Vec::new(),
            size: (0, 0),
            ran: false,
            registers: 0,
        }
    }

    /// The same machine using `threads` threads (1 to [`MAX_THREADS`](super::MAX_THREADS);
    /// a run uses no more than it has tiles, and runs on fewer where the OS gives
    /// fewer).
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = threads.clamp(1, super::MAX_THREADS);
        self
    }

    /// The same machine on `lanes` where the CPU has them, else the widest below
    /// ([`Lanes::or_below`]); every lane width gives the same bytes. The default is
    /// [`Lanes::best`].
    pub fn lanes(mut self, lanes: Lanes) -> Self {
        self.lanes = lanes.or_below();
        self
    }

    /// The lanes this machine runs on.
    pub fn lanes_used(&self) -> Lanes {
        self.lanes
    }

    /// The rules this machine follows.
    pub fn rules(&self) -> &Rules {
        &self.rules
    }

    /// The plan of the last run, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.compiled.as_ref().map(|c| &c.plan)
    }
}

/// One tile: loads the inputs' channels, runs the instructions, writes the outputs.
struct Tile<'a> {
    plan: &'a Plan,
    data: &'a Data,
    rules: Rules,
    /// Registers: the plan's vars, then its uniforms, then one per instruction.
    regs: Vec<u8>,
    var_slot: Vec<usize>,
    /// Per lookup table, its form this run.
    forms: &'a [Form],
    /// The lanes' lookups.
    kernel: Kernel,
}

/// What a slot holds before a tile's instructions run: a row of values computed once
/// (from the tile's first texel on), or one value.
enum Fill<'a> {
    /// A row segment, from the tile's first texel.
    Row(&'a [u8]),
    /// One value.
    Const(u8),
    /// A whole row of the image, once for each of the tile's rows.
    Rows(&'a [u8]),
    /// One value per row of the tile, each over a row of `usize` texels.
    Column(&'a [u8], usize),
}

impl<'a> Tile<'a> {
    fn new(plan: &'a Plan, prepared: &'a Prepared, kernel: Kernel) -> Self {
        let data = &prepared.data;
        let mut var_slot = vec![
            usize::MAX;
            plan.vars()
                .iter()
                .map(|&v| usize::from(v) + 1)
                .max()
                .unwrap_or(0)
        ];
        for (i, &v) in plan.vars().iter().enumerate() {
            var_slot[usize::from(v)] = i;
        }
        let slots = plan.vars().len() + data.uniforms.len() + plan.insts().len();
        let mut regs = vec![0u8; slots * TILE];
        let base = plan.vars().len();
        for (k, &u) in data.uniforms.iter().enumerate() {
            regs[(base + k) * TILE..(base + k + 1) * TILE].fill(u);
        }
        Tile {
            plan,
            data,
            rules: *plan.rules(),
            regs,
            var_slot,
            forms: &prepared.forms,
            kernel,
        }
    }

    fn slot(&self, r: Ref) -> usize {
        match r {
            Ref::Var(v) => self.var_slot[usize::from(v)],
            Ref::Uniform(k) => self.plan.vars().len() + k as usize,
            Ref::Inst(k) => self.plan.vars().len() + self.data.uniforms.len() + k as usize,
        }
    }

    /// Runs texels `start..start + n` (n <= TILE) of `inputs` into `outputs` (each
    /// the whole image's RGBA, offset by the caller): the vars `load` marks read from
    /// the inputs, the slots of `prefill` set, then the instructions `live` marks.
    /// Inlined into [`Lanes::run`]'s closure, so its loops are compiled for the lanes.
    #[inline(always)]
    fn run(
        &mut self,
        (inputs, start, n): (&[&[u8]], usize, usize),
        (load, live): (&[bool], &[bool]),
        prefill: &[(usize, Fill<'_>)],
        outputs: &mut [&mut [u8]],
    ) {
        let t = TILE;
        for &(slot, ref fill) in prefill {
            let r = &mut self.regs[slot * t..slot * t + n];
            match *fill {
                Fill::Row(row) => r.copy_from_slice(&row[..n]),
                Fill::Const(c) => r.fill(c),
                Fill::Rows(row) => {
                    for seg in r.chunks_mut(row.len().max(1)) {
                        seg.copy_from_slice(&row[..seg.len()]);
                    }
                }
                Fill::Column(values, w) => {
                    for (seg, &v) in r.chunks_mut(w.max(1)).zip(values) {
                        seg.fill(v);
                    }
                }
            }
        }
        for (i, &v) in self.plan.vars().iter().enumerate() {
            if !load[i] {
                continue;
            }
            let (p, c) = (usize::from(v) / 4, usize::from(v) % 4);
            let src = &inputs[p][4 * start..4 * (start + n)];
            for (d, s) in self.regs[i * t..i * t + n]
                .iter_mut()
                .zip(src.chunks_exact(4))
            {
                *d = s[c];
            }
        }
        let first = self.plan.vars().len() + self.data.uniforms.len();
        for (k, inst) in self.plan.insts().iter().enumerate() {
            if !live[k] {
                continue;
            }
            let (before, after) = self.regs.split_at_mut((first + k) * t);
            let out = &mut after[..n];
            let arg = |r: Ref| -> &[u8] {
                let s = match r {
                    Ref::Var(v) => self.var_slot[usize::from(v)],
                    Ref::Uniform(u) => self.plan.vars().len() + u as usize,
                    Ref::Inst(i) => first + i as usize,
                };
                &before[s * t..s * t + n]
            };
            match *inst {
                Inst::Lookup { table, x } => match self.forms[table as usize] {
                    Form::Identity => out.copy_from_slice(arg(x)),
                    Form::Const(c) => out.fill(c),
                    Form::Modulate(c) => blend(
                        self.kernel,
                        &self.rules,
                        Blend::Modulate,
                        arg(x),
                        &[c; TILE][..n],
                        out,
                    ),
                    Form::Table => {
                        self.kernel
                            .lookup(&self.data.lookups[table as usize], arg(x), out)
                    }
                },
                Inst::Blend { op, s, d } => {
                    blend(self.kernel, &self.rules, op, arg(s), arg(d), out)
                }
                Inst::Table2 { table, s, d } => {
                    let lut = self.plan.table2(table);
                    for ((o, &s), &d) in out.iter_mut().zip(arg(s)).zip(arg(d)) {
                        *o = lut[usize::from(s) << 8 | usize::from(d)];
                    }
                }
                Inst::Combine {
                    combiner,
                    channel,
                    inputs,
                } => {
                    let c = self.plan.combiner(combiner);
                    let ins = inputs.map(arg);
                    // `None` marks an empty slot: every u64 is some key.
                    let mut cache: [Option<(u64, u8)>; 256] = [None; 256];
                    for (i, o) in out.iter_mut().enumerate() {
                        let v: [u8; 8] = std::array::from_fn(|k| ins[k][i]);
                        let key = u64::from_le_bytes(v);
                        let h = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize;
                        *o = match cache[h] {
                            Some((k, r)) if k == key => r,
                            _ => {
                                let r = c.eval([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]])
                                    [usize::from(channel)];
                                cache[h] = Some((key, r));
                                r
                            }
                        };
                    }
                }
            }
        }
        for (o, refs) in outputs.iter_mut().zip(self.plan.outputs()) {
            let dst = &mut o[4 * start..4 * (start + n)];
            let [r, g, b, a] = refs.map(|r| {
                let s = self.slot(r);
                &self.regs[s * t..s * t + n]
            });
            // One pass, a texel's four bytes at once.
            for ((((d, &r), &g), &b), &a) in dst.chunks_exact_mut(4).zip(r).zip(g).zip(b).zip(a) {
                d.copy_from_slice(&[r, g, b, a]);
            }
        }
    }
}

/// Runs `plan` over `inputs` of `width` x `height` into `outputs`, what depends on one
/// axis once: each slot (var or instruction) varies along the axes of what it reads
/// (the inputs' as [`Shape::of_images`] measured them); those that vary along x only are computed over the first
/// row, those along y only over the first column, and each tile of a row (on
/// `threads` threads, in bands of rows) computes only what varies along both, reading
/// the others from those rows and columns. The same instructions on the same bytes:
/// the bytes of a run tile by tile. Returns the bytes of registers the threads held.
fn run_hoisted(
    plan: &Plan,
    data: &Prepared,
    (inputs, shape): (&[&[u8]], &Shape),
    (w, h): (usize, usize),
    (threads, lanes): (usize, Lanes),
    outputs: &mut [(Option<TexId>, Vec<u8>)],
) -> u64 {
    let (nv, nu) = (plan.vars().len(), data.data.uniforms.len());
    let slots = nv + nu + plan.insts().len();
    let slot = |r: Ref| match r {
        Ref::Var(v) => plan.vars().iter().position(|&x| x == v).unwrap_or(0),
        Ref::Uniform(k) => nv + k as usize,
        Ref::Inst(k) => nv + nu + k as usize,
    };
    // Along which axes each slot varies.
    let mut axes: Vec<Axes> = vec![0; slots];
    for (i, &v) in plan.vars().iter().enumerate() {
        axes[i] = shape.axes(usize::from(v) / 4);
    }
    for (k, inst) in plan.insts().iter().enumerate() {
        let reads: Vec<Ref> = match *inst {
            Inst::Lookup { table, .. } if matches!(data.forms[table as usize], Form::Const(_)) => {
                Vec::new()
            }
            ref inst => inst.args(),
        };
        axes[nv + nu + k] = reads.into_iter().fold(0, |a, r| a | axes[slot(r)]);
    }
    let inst_axes = |k: usize| axes[nv + nu + k];
    let live = &data.live;
    // Slots that vary along y only are Y; the rest that vary along both are XY;
    // everything else (x only, or neither) is X.
    let y_only = |a: Axes| a == ALONG_Y;
    let both = ALONG_X | ALONG_Y;
    let live_x: Vec<bool> = (0..live.len())
        .map(|k| live[k] && inst_axes(k) & ALONG_Y == 0)
        .collect();
    let live_y: Vec<bool> = (0..live.len())
        .map(|k| live[k] && inst_axes(k) & ALONG_X == 0)
        .collect();
    let live_xy: Vec<bool> = (0..live.len())
        .map(|k| live[k] && inst_axes(k) == both)
        .collect();
    // The slots the XY pass reads (its instructions' arguments and the outputs) that
    // it does not compute.
    let mut read = vec![false; slots];
    for (_, inst) in plan.insts().iter().enumerate().filter(|&(k, _)| live_xy[k]) {
        for r in inst.args() {
            read[slot(r)] = true;
        }
    }
    for r in plan.outputs().iter().flatten() {
        read[slot(*r)] = true;
    }
    let hoisted: Vec<usize> = (0..slots)
        .filter(|&s| read[s] && (s < nv || s >= nv + nu) && axes[s] != both)
        .collect();
    // The X slots over the first row, the Y slots over the first column.
    let mut xs: Vec<Vec<u8>> = vec![Vec::new(); slots];
    let mut ys: Vec<Vec<u8>> = vec![Vec::new(); slots];
    let column: Vec<Vec<u8>> = inputs
        .iter()
        .map(|i| {
            (0..h)
                .flat_map(|y| i[4 * y * w..4 * y * w + 4].to_vec())
                .collect()
        })
        .collect();
    let column: Vec<&[u8]> = column.iter().map(Vec::as_slice).collect();
    let load_all = vec![true; nv];
    let mut tile = Tile::new(plan, data, Kernel::Scalar);
    for (along, len, live_pass, ins) in [
        (false, w, &live_x, inputs.to_vec()),
        (true, h, &live_y, column.clone()),
    ] {
        let mine: Vec<usize> = hoisted
            .iter()
            .copied()
            .filter(|&s| y_only(axes[s]) == along)
            .collect();
        for &s in &mine {
            let v = if along { &mut ys[s] } else { &mut xs[s] };
            v.resize(len, 0);
        }
        let mut start = 0;
        while start < len {
            let n = TILE.min(len - start);
            tile.run((&ins, start, n), (&load_all, live_pass), &[], &mut []);
            for &s in &mine {
                let v = if along { &mut ys[s] } else { &mut xs[s] };
                v[start..start + n].copy_from_slice(&tile.regs[s * TILE..s * TILE + n]);
            }
            start += n;
        }
    }
    let load_xy: Vec<bool> = (0..nv).map(|i| axes[i] == both).collect();
    // Bands of whole rows per thread.
    let band = h.div_ceil(threads.max(1)).max(1);
    let mut parts: Vec<std::slice::ChunksMut<'_, u8>> = outputs
        .iter_mut()
        .map(|(_, o)| o.chunks_mut(band * w * 4))
        .collect();
    let work: Vec<_> = (0..h)
        .step_by(band)
        .map(|y0| {
            let outs: Vec<&mut [u8]> = parts
                .iter_mut()
                .map(|p| p.next().unwrap_or_default())
                .collect();
            (outs, y0, band.min(h - y0))
        })
        .collect();
    let bands = work.len() as u64;
    super::parallel(work, threads, |(mut outs, y0, rows)| {
        lanes.run(XyBand {
            plan,
            data,
            hoisted: (&hoisted, &axes, &xs, &ys),
            rows: (inputs, w, y0, rows),
            masks: (&load_xy, &live_xy),
            outs: &mut outs,
        })
    });
    (slots * TILE) as u64 * bands
}

/// The XY pass over rows `y0 .. y0 + rows` (of `w` texels) into `outs`, the hoisted
/// slots read from their rows and columns, as one [`LaneOp`].
#[allow(clippy::type_complexity)]
struct XyBand<'a, 'o> {
    plan: &'a Plan,
    data: &'a Prepared,
    hoisted: (&'a [usize], &'a [Axes], &'a [Vec<u8>], &'a [Vec<u8>]),
    rows: (&'a [&'a [u8]], usize, usize, usize),
    masks: (&'a [bool], &'a [bool]),
    outs: &'a mut [&'o mut [u8]],
}

impl LaneOp for XyBand<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run(self, kernel: Kernel) {
        xy_band(
            self.plan,
            self.data,
            kernel,
            self.hoisted,
            self.rows,
            self.masks,
            self.outs,
        )
    }
}

/// [`XyBand`]'s work.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn xy_band(
    plan: &Plan,
    data: &Prepared,
    kernel: Kernel,
    (hoisted, axes, xs, ys): (&[usize], &[Axes], &[Vec<u8>], &[Vec<u8>]),
    (inputs, w, y0, rows): (&[&[u8]], usize, usize, usize),
    (load_xy, live_xy): (&[bool], &[bool]),
    outs: &mut [&mut [u8]],
) {
    let y_only = |a: Axes| a == ALONG_Y;
    let mut tile = Tile::new(plan, data, kernel);
    let ins: Vec<&[u8]> = inputs
        .iter()
        .map(|i| &i[4 * y0 * w..4 * (y0 + rows) * w])
        .collect();
    let mut prefill = Vec::with_capacity(hoisted.len());
    if w < TILE {
        // Rows narrower than a tile: whole rows per tile.
        let per = TILE / w.max(1);
        let mut y = 0;
        while y < rows {
            let k = per.min(rows - y);
            prefill.clear();
            prefill.extend(hoisted.iter().map(|&s| match y_only(axes[s]) {
                true => (s, Fill::Column(&ys[s][y0 + y..y0 + y + k], w)),
                false => (s, Fill::Rows(&xs[s][..w])),
            }));
            tile.run((&ins, y * w, k * w), (load_xy, live_xy), &prefill, outs);
            y += k;
        }
        return;
    }
    for y in 0..rows {
        let mut x0 = 0;
        while x0 < w {
            let n = TILE.min(w - x0);
            prefill.clear();
            prefill.extend(hoisted.iter().map(|&s| match y_only(axes[s]) {
                true => (s, Fill::Const(ys[s][y0 + y])),
                false => (s, Fill::Row(&xs[s][x0..])),
            }));
            tile.run((&ins, y * w + x0, n), (load_xy, live_xy), &prefill, outs);
            x0 += n;
        }
    }
}

/// Whether a fused machine must plan `program` afresh for inputs of `shape`, given
/// the program and plan it holds.
pub(crate) fn stale(held: Option<(&Program, &Plan)>, program: &Program, shape: &Shape) -> bool {
    held.is_none_or(|(p, plan)| p != program || !plan.fits(shape))
}

/// The blend `op` of `s` onto `d` into `out` under `rules`: on the kernel's lanes,
/// the rest (a remainder, or all where the lanes have no form of it) by the rule.
#[inline(always)]
fn blend(kernel: Kernel, rules: &Rules, op: Blend, s: &[u8], d: &[u8], out: &mut [u8]) {
    let done = kernel.blend((op, rules.multiply()), s, d, out);
    if done < out.len() {
        rules.dispatch_blend(
            op,
            BlendTile {
                out: &mut out[done..],
                s: &s[done..],
                d: &d[done..],
            },
        );
    }
}

/// One blend over a tile, as a [`ByteLoop`].
struct BlendTile<'a> {
    out: &'a mut [u8],
    s: &'a [u8],
    d: &'a [u8],
}

impl ByteLoop for BlendTile<'_> {
    #[inline(always)]
    fn run<F: Fn(u8, u8) -> u8 + Copy>(self, f: F) {
        for ((o, &s), &d) in self.out.iter_mut().zip(self.s).zip(self.d) {
            *o = f(s, d);
        }
    }
}

impl Machine for FusedMachine {
    fn memory_bytes(&self) -> u64 {
        let outputs: usize = self.outputs.iter().map(|(_, o)| o.len()).sum();
        outputs as u64 + self.registers
    }

    fn describe(&self) -> String {
        format!(
            "fused8 cpu ({} rules, {} threads)",
            self.rules, self.threads
        )
    }

    fn host_bytes(&self, program: &Program) -> Option<u64> {
        // The outputs (the framebuffer where none is declared); the registers are a
        // tile's.
        let outputs = program.outputs().len().max(1) as u64;
        crate::limits::rgba_bytes(program.width(), program.height(), outputs)
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        // A rejected run leaves nothing to read, not the previous run's bytes.
        self.ran = false;
        check_run(program, inputs)?;
        let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
        let shape = Shape::of_images(inputs);
        if stale(
            self.compiled.as_ref().map(|c| (&c.program, &c.plan)),
            program,
            &shape,
        ) {
            self.compiled = Some(Compiled {
                program: program.clone(),
                plan: Plan::new(program, &self.rules, &shape)?,
                data: None,
            });
        }
        let compiled = self.compiled.as_mut().ok_or(ProgramError::NotRun)?;
        let values = shape.values();
        if compiled.data.as_ref().map(|(v, _)| v) != Some(&values) {
            let data = compiled.plan.prepare(&shape);
            let forms = data.forms(compiled.plan.rules());
            let live = compiled.plan.live(&forms);
            compiled.data = Some((values, Prepared { data, forms, live }));
        }
        let compiled = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
        let (plan, data) = (
            &compiled.plan,
            &compiled.data.as_ref().ok_or(ProgramError::NotRun)?.1,
        );
        let (w, h) = (program.width(), program.height());
        let texels = w as usize * h as usize;
        let targets = crate::pass::fuse::output_targets(program);
        if self.size != (w, h) || self.outputs.len() != targets.len() {
            let bytes = texels as u64 * 4 * targets.len() as u64;
            let mut outs = Vec::new();
            for _ in &targets {
                let mut v = Vec::new();
                v.try_reserve_exact(texels * 4)
                    .map_err(|_| ProgramError::OutOfMemory { bytes })?;
                v.resize(texels * 4, 0);
                outs.push(v);
            }
            self.outputs = targets.iter().copied().zip(outs).collect();
            self.size = (w, h);
        } else {
            for (o, t) in self.outputs.iter_mut().zip(&targets) {
                o.0 = *t;
            }
        }
        let registers = run_hoisted(
            plan,
            data,
            (&rgba, &shape),
            (w as usize, h as usize),
            (self.threads, self.lanes),
            &mut self.outputs,
        );
        self.ran = true;
        self.registers = registers;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }

    fn read(&mut self, target: Target) -> Result<Image> {
        if !self.ran {
            return Err(ProgramError::NotRun.into());
        }
        let want = match target {
            Target::Framebuffer => None,
            Target::Texture(t) => Some(t),
        };
        let (w, h) = self.size;
        match self.outputs.iter().find(|(t, _)| *t == want) {
            Some((_, bytes)) => Image::new(w, h, bytes.clone()),
            None => Err(super::not_an_output(target)),
        }
    }
}
