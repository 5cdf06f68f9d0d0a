//! The fused CPU machine: see [`FusedMachine`].

use super::{check_run, Machine, Target};
use crate::fb::{ByteLoop, Rules};
use crate::pass::fuse::{Data, Form, Inst, Plan, Ref, Shape};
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
    /// Per lookup table, its form this run; per instruction, whether it is needed.
    forms: &'a [Form],
    live: &'a [bool],
}

impl<'a> Tile<'a> {
    fn new(plan: &'a Plan, prepared: &'a Prepared) -> Self {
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
            live: &prepared.live,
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
    /// the whole image's RGBA, offset by the caller).
    fn run(&mut self, inputs: &[&[u8]], start: usize, n: usize, outputs: &mut [&mut [u8]]) {
        let t = TILE;
        for (i, &v) in self.plan.vars().iter().enumerate() {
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
            if !self.live[k] {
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
                    Form::Modulate(c) => self.rules.dispatch_blend(
                        Blend::Modulate,
                        BlendTile {
                            out,
                            s: arg(x),
                            d: &[c; TILE][..n],
                        },
                    ),
                    Form::Table => {
                        let lut = &self.data.lookups[table as usize];
                        for (o, &x) in out.iter_mut().zip(arg(x)) {
                            *o = lut[usize::from(x)];
                        }
                    }
                },
                Inst::Blend { op, s, d } => {
                    let (s, d) = (arg(s), arg(d));
                    self.rules.dispatch_blend(op, BlendTile { out, s, d })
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
            for (c, &r) in refs.iter().enumerate() {
                let s = self.slot(r);
                let src = &self.regs[s * t..s * t + n];
                for (d, &v) in dst.chunks_exact_mut(4).zip(src) {
                    d[c] = v;
                }
            }
        }
    }
}

/// Whether a fused machine must plan `program` afresh for inputs of `shape`, given
/// the program and plan it holds.
pub(crate) fn stale(held: Option<(&Program, &Plan)>, program: &Program, shape: &Shape) -> bool {
    held.is_none_or(|(p, plan)| p != program || !plan.fits(shape))
}

/// One blend over a tile, as a [`ByteLoop`].
struct BlendTile<'a> {
    out: &'a mut [u8],
    s: &'a [u8],
    d: &'a [u8],
}

impl ByteLoop for BlendTile<'_> {
    #[inline]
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
        let shape = Shape::of(&rgba);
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
        // Whole tiles per thread.
        let tiles = texels.div_ceil(TILE);
        let per_thread = tiles.div_ceil(self.threads) * TILE;
        let slots = plan.vars().len() + data.data.uniforms.len() + plan.insts().len();
        let registers = (slots * TILE * texels.div_ceil(per_thread.max(1))) as u64;
        let mut parts: Vec<std::slice::ChunksMut<'_, u8>> = self
            .outputs
            .iter_mut()
            .map(|(_, o)| o.chunks_mut(per_thread * 4))
            .collect();
        let work: Vec<_> = (0..texels)
            .step_by(per_thread.max(1))
            .map(|first| {
                let outs: Vec<&mut [u8]> = parts
                    .iter_mut()
                    .map(|p| p.next().unwrap_or_default())
                    .collect();
                let inputs: Vec<&[u8]> = rgba
                    .iter()
                    .map(|i| &i[4 * first..4 * (first + per_thread).min(texels)])
                    .collect();
                (outs, inputs, per_thread.min(texels - first))
            })
            .collect();
        super::parallel(work, self.threads, |(mut outs, inputs, n)| {
            let mut tile = Tile::new(plan, data);
            let mut start = 0;
            while start < n {
                let len = TILE.min(n - start);
                tile.run(&inputs, start, len, &mut outs);
                start += len;
            }
        });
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
