//! The fused CPU machine: see [`FusedMachine`].

use super::lanes::{ChainStep, Kernel, LaneOp, LaneTable, Lanes, StepArg};
use super::{check_run, Machine, Target};
use crate::pass::combiner::Combiner;
use crate::pass::fuse::{Axes, Data, Form, FusedProgram, Inst, Ref, Shape, ALONG_X, ALONG_Y};
use crate::pass::Blend;
use crate::pass::{Image, Program, TexId};
use crate::rules::{ByteLoop, Modulate, Rules};
use crate::ProgramError;
use crate::Result;
use std::collections::HashMap;
use std::sync::Arc;

/// Texels per tile.
pub(super) const TILE: usize = 2048;

/// Bytes from one register to the next: a tile and a cache line, so that registers
/// that an instruction reads and writes at the same texel do not lie a multiple of
/// 4 KiB apart (where a load waits on an unrelated store).
const STRIDE: usize = TILE + 64;

#[derive(Debug)]
struct Compiled {
    program: Program,
    plan: FusedProgram,
    /// The uniform values the data was prepared for, the data, its tables' forms
    /// and the instructions they leave live.
    data: Option<(Vec<Option<u8>>, Prepared)>,
}

/// One run's tables and what they make of the plan, made when the uniform values
/// change.
#[derive(Debug)]
pub(super) struct Prepared {
    data: Data,
    forms: Vec<Form>,
    pub(super) live: Vec<bool>,
    /// Per instruction, the lanes' table of a [`Form::Table`] lookup, for the indices
    /// it can be given ([`ranges`]).
    tables: Vec<Option<LaneTable>>,
    /// Per instruction, the table of a combiner channel of two registers.
    combines: Vec<Option<CombineTable>>,
    /// Per instruction, its part in one evaluation of a combiner for several channels.
    shared: Vec<Option<Shared>>,
    /// How many evaluations are shared ([`Shared`]).
    shared_count: usize,
}

/// The part of a live combiner channel that is evaluated per texel (not tabled) and
/// reads the same combiner on the same inputs as another: the first evaluates all
/// four channels into shared buffer `q`, the others read theirs from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shared {
    First(usize),
    Then(usize),
}

impl Prepared {
    /// The plan's tables for `data`, for runs of `texels` texels.
    fn new(plan: &FusedProgram, data: Data, texels: usize) -> Prepared {
        Self::for_roots(plan, data, texels, None)
    }

    /// [`Prepared::new`] for the values `roots` only, where given (else the plan's
    /// outputs).
    pub(super) fn for_roots(
        plan: &FusedProgram,
        data: Data,
        texels: usize,
        roots: Option<&[Ref]>,
    ) -> Prepared {
        let forms = data.forms(plan.rules());
        let live = match roots {
            Some(roots) => plan.live_for(&forms, roots.iter().copied()),
            None => plan.live(&forms),
        };
        let mut combines = CombineTables::new(plan, texels >= super::COMBINE_TABLE_TEXELS);
        let ranges = ranges(plan, &data, &forms, &mut combines);
        let tables = plan
            .insts()
            .iter()
            .zip(&ranges)
            .map(|(inst, &(_, index))| match *inst {
                Inst::Lookup { table, .. } if forms[table as usize] == Form::Table => {
                    Some(LaneTable::new(&data.lookups[table as usize], index))
                }
                _ => None,
            })
            .collect();
        // Channels evaluated per texel that share a combiner and inputs.
        let mut by_inputs: HashMap<(u16, [Ref; 8]), Vec<usize>> = HashMap::new();
        for (k, inst) in plan.insts().iter().enumerate() {
            if let (
                Inst::Combine {
                    combiner, inputs, ..
                },
                true,
                None,
            ) = (inst, live[k], &combines.per_inst[k])
            {
                by_inputs.entry((*combiner, *inputs)).or_default().push(k);
            }
        }
        let mut shared = vec![None; plan.insts().len()];
        let mut shared_count = 0;
        for ks in by_inputs.values().filter(|ks| ks.len() > 1) {
            shared[ks[0]] = Some(Shared::First(shared_count));
            for &k in &ks[1..] {
                shared[k] = Some(Shared::Then(shared_count));
            }
            shared_count += 1;
        }
        Prepared {
            data,
            forms,
            live,
            tables,
            combines: combines.per_inst,
            shared,
            shared_count,
        }
    }
}

/// A combiner channel ([`Inst::Combine`]) whose inputs are uniforms and at most two
/// registers `s` and `d`, as a table: the channel is `table[s << 8 | d]` (`s` and `d`
/// one register where it reads one). Filled only where the registers' ranges reach.
#[derive(Debug, Clone)]
struct CombineTable {
    table: Table2,
    s: Ref,
    d: Ref,
}

/// A table of two bytes, indexed `s << 8 | d`.
type Table2 = Arc<[u8; 1 << 16]>;

/// Which of a combiner's eight inputs is which: a uniform's byte, or register 0 or 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum CombineInput {
    Byte(u8),
    Reg(u8),
}

/// The combiner tables of a run's instructions, made as [`ranges`] reaches them
/// (where `build`): one evaluation of the combiners gives all four channels, so the
/// channels of one combiner on the same inputs share their evaluations.
struct CombineTables<'p> {
    plan: &'p FusedProgram,
    build: bool,
    /// Per combiner, inputs and ranges: each channel's table.
    made: HashMap<(u16, [CombineInput; 8], [Range; 2]), [Table2; 4]>,
    per_inst: Vec<Option<CombineTable>>,
}

impl<'p> CombineTables<'p> {
    fn new(plan: &'p FusedProgram, build: bool) -> Self {
        CombineTables {
            plan,
            build,
            made: HashMap::new(),
            per_inst: vec![None; plan.insts().len()],
        }
    }

    /// Instruction `k`, channel `channel` of `combiner` on `inputs` (a uniform's value
    /// and a register's range from `of`): tabled where it reads at most two registers,
    /// with the range of the bytes it gives; `None` (any byte) otherwise.
    fn add(
        &mut self,
        k: usize,
        (combiner, channel, inputs): (u16, u8, [Ref; 8]),
        of: impl Fn(Ref) -> Range,
    ) -> Option<Range> {
        if !self.build {
            return None;
        }
        let c = self.plan.combiner(combiner);
        // The inputs the channel reads ([`Combiner::dependencies`]); the others are 0,
        // as the soft machine's tables set them.
        let reads = c.dependencies()[usize::from(channel) % 4];
        let mut regs: Vec<Ref> = Vec::with_capacity(2);
        let mut pattern = [CombineInput::Byte(0); 8];
        for (b, (p, &r)) in pattern.iter_mut().zip(&inputs).enumerate() {
            *p = match r {
                _ if reads >> b & 1 == 0 => CombineInput::Byte(0),
                Ref::Uniform(_) => CombineInput::Byte(of(r).0),
                reg => {
                    let at = regs.iter().position(|&x| x == reg).unwrap_or(regs.len());
                    if at == regs.len() {
                        regs.push(reg);
                    }
                    CombineInput::Reg(at as u8)
                }
            };
        }
        if regs.len() > 2 {
            return None;
        }
        let (s, d) = match regs[..] {
            [] => (inputs[0], inputs[0]),
            [s] => (s, s),
            [s, d] => (s, d),
            _ => return None,
        };
        let ranges = [of(s), of(d)];
        let one = regs.len() < 2;
        let tables = self
            .made
            .entry((combiner, pattern, ranges))
            .or_insert_with(|| {
                let mut t: [Box<[u8; 1 << 16]>; 4] =
                    std::array::from_fn(|_| Box::new([0u8; 1 << 16]));
                let [(s0, s1), (d0, d1)] = ranges;
                for a in s0..=s1 {
                    let bs = match one {
                        true => a..=a,
                        false => d0..=d1,
                    };
                    for b in bs {
                        let v: [u8; 8] = pattern.map(|p| match p {
                            CombineInput::Byte(u) => u,
                            CombineInput::Reg(0) => a,
                            CombineInput::Reg(_) => b,
                        });
                        let out = c.eval([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]]);
                        let at = usize::from(a) << 8 | usize::from(b);
                        for (t, o) in t.iter_mut().zip(out) {
                            t[at] = o;
                        }
                    }
                }
                t.map(Arc::from)
            });
        let table = Arc::clone(&tables[usize::from(channel) % 4]);
        // The bytes it gives: the least to the greatest entry it was filled with.
        let [(s0, s1), (d0, d1)] = ranges;
        let (mut lo, mut hi) = (255u8, 0u8);
        for a in s0..=s1 {
            let row = &table[usize::from(a) << 8..];
            let (b0, b1) = match one {
                true => (a, a),
                false => (d0, d1),
            };
            for &v in &row[usize::from(b0)..=usize::from(b1)] {
                (lo, hi) = (lo.min(v), hi.max(v));
            }
        }
        self.per_inst[k] = Some(CombineTable { table, s, d });
        Some((lo, hi))
    }
}

/// The least and the greatest byte a value may be.
type Range = (u8, u8);

/// Per instruction, the range of the bytes it gives and of the index it looks up (the
/// whole range where it looks up none), from this run's tables and uniforms: a var
/// may be any byte, a lookup gives the least to the greatest entry over its index's
/// range, and a blend, which is monotone in each argument (all but the exclusive-or,
/// which may be any byte), the least to the greatest of its four corners.
fn ranges(
    plan: &FusedProgram,
    data: &Data,
    forms: &[Form],
    combines: &mut CombineTables<'_>,
) -> Vec<(Range, Range)> {
    let full: Range = (0, 255);
    let modulate = plan.rules().multiply();
    let mut out: Vec<(Range, Range)> = Vec::with_capacity(plan.insts().len());
    for (k, inst) in plan.insts().iter().enumerate() {
        let of = |r: Ref, out: &[(Range, Range)]| match r {
            Ref::Var(_) => full,
            Ref::Uniform(k) => {
                let u = data.uniforms[k as usize];
                (u, u)
            }
            Ref::Inst(i) => out[i as usize].0,
        };
        let range = match *inst {
            Inst::Lookup { table, x } => {
                let (lo, hi) = of(x, &out);
                let t = &data.lookups[table as usize][usize::from(lo)..=usize::from(hi)];
                let given = match forms[table as usize] {
                    Form::Const(c) => (c, c),
                    _ => (
                        t.iter().copied().min().unwrap_or(0),
                        t.iter().copied().max().unwrap_or(255),
                    ),
                };
                (given, (lo, hi))
            }
            Inst::Blend { op: Blend::Xor, .. } => (full, full),
            Inst::Blend { op, s, d } => {
                let (s, d) = (of(s, &out), of(d, &out));
                let corners = [(s.0, d.0), (s.0, d.1), (s.1, d.0), (s.1, d.1)]
                    .map(|(a, b)| crate::rules::blend_bytes(op, modulate, a, b));
                let lo = corners.iter().copied().min().unwrap_or(0);
                let hi = corners.iter().copied().max().unwrap_or(255);
                ((lo, hi), full)
            }
            Inst::Combine {
                combiner,
                channel,
                inputs,
            } => {
                let given = combines.add(k, (combiner, channel, inputs), |r| of(r, &out));
                (given.unwrap_or(full), full)
            }
            Inst::Table2 { .. } => (full, full),
        };
        out.push(range);
    }
    out
}

/// The most steps a [`Chain`] takes.
const MAX_STEPS: usize = 8;

/// A chain of products that the XY pass runs as one instruction: `start` multiplied by
/// each step's operand in turn (by 255 minus it where the step is inverse), the
/// products kept in 16-bit lanes between the steps ([`Kernel::chain`]).
#[derive(Debug, Clone)]
pub(super) struct Chain {
    start: Ref,
    steps: Vec<(Operand, bool)>,
}

/// A [`Chain`] step's operand: a register, or a constant (a lookup whose table is a
/// product, [`Form::Modulate`]).
#[derive(Debug, Clone, Copy)]
enum Operand {
    Reg(Ref),
    Const(u8),
}

/// The chains of products among the instructions `live` marks: a product (a
/// modulate blend, an inverse one, or a lookup of [`Form::Modulate`]) of a product
/// that nothing else reads (no other live instruction, no output) continues its chain,
/// and the product it continues is no longer run on its own (`live` is cleared for
/// it). Per instruction, the chain it ends, where the chain has two steps or more.
pub(super) fn chains(
    plan: &FusedProgram,
    data: &Prepared,
    live: &mut [bool],
) -> Vec<Option<Chain>> {
    let insts = plan.insts();
    let mut uses = vec![0usize; insts.len()];
    let reads = insts
        .iter()
        .enumerate()
        .filter(|&(k, _)| live[k])
        .flat_map(|(_, inst)| inst.args())
        .chain(plan.outputs().iter().flatten().flat_map(|&r| [r, r]));
    for r in reads {
        if let Ref::Inst(j) = r {
            uses[j as usize] += 1;
        }
    }
    let mut chains: Vec<Option<Chain>> = vec![None; insts.len()];
    for (k, inst) in insts.iter().enumerate() {
        if !live[k] {
            continue;
        }
        let continues = |r: Ref, chains: &[Option<Chain>]| match r {
            Ref::Inst(j) => {
                let j = j as usize;
                live[j]
                    && uses[j] == 1
                    && chains[j]
                        .as_ref()
                        .is_some_and(|c| c.steps.len() < MAX_STEPS)
            }
            _ => false,
        };
        // The product's running value, and the step that multiplies it.
        let (prev, operand, inverse) = match *inst {
            Inst::Blend {
                op: Blend::Modulate,
                s,
                d,
            } if !continues(d, &chains) && continues(s, &chains) => (s, Operand::Reg(d), false),
            Inst::Blend {
                op: Blend::Modulate,
                s,
                d,
            } => (d, Operand::Reg(s), false),
            Inst::Blend {
                op: Blend::ModulateInverse,
                s,
                d,
            } => (d, Operand::Reg(s), true),
            Inst::Lookup { table, x } => match data.forms[table as usize] {
                Form::Modulate(c) => (x, Operand::Const(c), false),
                _ => continue,
            },
            _ => continue,
        };
        let mut chain = Chain {
            start: prev,
            steps: Vec::new(),
        };
        if continues(prev, &chains) {
            if let Ref::Inst(j) = prev {
                if let Some(c) = chains[j as usize].take() {
                    live[j as usize] = false;
                    chain = c;
                }
            }
        }
        chain.steps.push((operand, inverse));
        chains[k] = Some(chain);
    }
    // A chain of one step is the instruction itself.
    for c in &mut chains {
        if c.as_ref().is_some_and(|c| c.steps.len() < 2) {
            *c = None;
        }
    }
    chains
}

/// Runs pass programs fused on the CPU.
///
/// [`FusedMachine`]: a whole program per texel on the CPU, byte for byte the
/// [`SoftMachine`](super::SoftMachine)'s multipass run under the same rules.
///
/// The program is fused into a [`FusedProgram`] (see [`fuse`](crate::pass::fuse)): what is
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
    /// The outputs' bytes, shared with the images [`Machine::read`] gave: a run writes
    /// them again where no image holds them, else into new bytes.
    outputs: Vec<(Option<TexId>, Arc<Vec<u8>>)>,
    size: (u32, u32),
    ran: bool,
    /// The registers the last run's threads held.
    registers: u64,
    /// The workers' registers, kept between runs (a tile's registers are more than a
    /// hundred KiB: allocated afresh, each run would fault their pages in again).
    pool: Pool,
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
            threads: std::thread::available_parallelism()
                .map_or(1, |n| n.get())
                .min(super::MAX_THREADS),
            lanes: Lanes::best(),
            compiled: None,
            outputs: Vec::new(),
            size: (0, 0),
            ran: false,
            registers: 0,
            pool: Pool::default(),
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
    pub fn plan(&self) -> Option<&FusedProgram> {
        self.compiled.as_ref().map(|c| &c.plan)
    }
}

/// One tile: loads the inputs' channels, runs the instructions, writes the outputs.
pub(super) struct Tile<'a> {
    plan: &'a FusedProgram,
    data: &'a Data,
    rules: Rules,
    /// Registers: the plan's vars, then its uniforms, then one per instruction, each
    /// [`STRIDE`] bytes from the last, from `base` (a cache line's boundary: no
    /// vector load splits a line).
    pub(super) regs: Vec<u8>,
    base: usize,
    var_slot: Vec<usize>,
    /// Per lookup table, its form this run.
    forms: &'a [Form],
    /// Per instruction, its lanes' table.
    tables: &'a [Option<LaneTable>],
    /// Per instruction, its combiner table.
    combines: &'a [Option<CombineTable>],
    /// Per instruction, its part in a shared evaluation, and the four channels of
    /// each shared evaluation over the tile.
    shared: (&'a [Option<Shared>], Vec<Vec<[u8; 4]>>),
    /// Per instruction, the chain of products it ends, run in its place ([`chains`]).
    chains: &'a [Option<Chain>],
    /// The lanes' lookups.
    kernel: Kernel,
}

/// What a slot holds before a tile's instructions run: a row of values computed once
/// (from the tile's first texel on), or one value.
pub(super) enum Fill<'a> {
    /// The tile's values, from its first texel.
    Row(&'a [u8]),
    /// One value.
    Const(u8),
    /// One value per row of the tile, each over a row of `usize` texels.
    Column(&'a [u8], usize),
}

impl<'a> Tile<'a> {
    pub(super) fn new(
        plan: &'a FusedProgram,
        prepared: &'a Prepared,
        (chains, regs): (&'a [Option<Chain>], Vec<u8>),
        kernel: Kernel,
    ) -> Self {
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
        let mut regs = regs;
        regs.resize(slots * STRIDE + 64, 0);
        let base = regs.as_ptr().align_offset(64).min(64);
        let first = plan.vars().len();
        for (k, &u) in data.uniforms.iter().enumerate() {
            let at = base + (first + k) * STRIDE;
            regs[at..at + TILE].fill(u);
        }
        Tile {
            plan,
            data,
            rules: *plan.rules(),
            regs,
            base,
            var_slot,
            forms: &prepared.forms,
            tables: &prepared.tables,
            combines: &prepared.combines,
            shared: (
                &prepared.shared,
                vec![vec![[0; 4]; TILE]; prepared.shared_count],
            ),
            chains,
            kernel,
        }
    }

    /// The first `n` bytes of register `slot`.
    pub(super) fn reg(&self, slot: usize, n: usize) -> &[u8] {
        let at = self.base + slot * STRIDE;
        &self.regs[at..at + n]
    }

    pub(super) fn slot(&self, r: Ref) -> usize {
        let nv = self.plan.vars().len();
        slot_of((&self.var_slot, nv, nv + self.data.uniforms.len()), r)
    }

    /// Runs texels `start..start + n` (n <= TILE) of `inputs` into `outputs` (each
    /// the whole image's RGBA, offset by the caller): the vars `load` marks read from
    /// the inputs, the slots of `prefill` set, then the instructions `live` marks.
    /// Inlined into [`Lanes::run`]'s closure, so its loops are compiled for the lanes.
    #[inline(always)]
    pub(super) fn run(
        &mut self,
        (inputs, start, n): (&[&[u8]], usize, usize),
        (load, live): (&[bool], &[bool]),
        prefill: &[(usize, Fill<'_>)],
        outputs: &mut [&mut [u8]],
    ) {
        let t = STRIDE;
        let regs = &mut self.regs[self.base..];
        fill_slots(regs, prefill, n);
        load_vars(regs, (self.plan.vars(), load), (inputs, start, n));
        let first = self.plan.vars().len() + self.data.uniforms.len();
        for (k, inst) in self.plan.insts().iter().enumerate() {
            if !live[k] {
                continue;
            }
            let (before, after) = regs.split_at_mut((first + k) * t);
            let out = &mut after[..n];
            let (var_slot, nv) = (&self.var_slot[..], self.plan.vars().len());
            let arg = |r: Ref| -> &[u8] { register(before, (var_slot, nv, first), r, n) };
            if let Some(chain) = self.chains.get(k).and_then(Option::as_ref) {
                run_chain(self.kernel, self.rules.multiply(), chain, arg, out);
                continue;
            }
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
                    Form::Table => match &self.tables[k] {
                        Some(t) => self.kernel.lookup(t, arg(x), out),
                        None => {
                            let lut = &self.data.lookups[table as usize];
                            for (o, &i) in out.iter_mut().zip(arg(x)) {
                                *o = lut[usize::from(i)];
                            }
                        }
                    },
                },
                Inst::Blend { op, s, d } => {
                    blend(self.kernel, &self.rules, op, arg(s), arg(d), out)
                }
                Inst::Table2 { table, s, d } => {
                    look_up2(self.plan.table2(table), arg(s), arg(d), out);
                }
                Inst::Combine { .. } if self.combines[k].is_some() => {
                    if let Some(ct) = &self.combines[k] {
                        look_up2(&ct.table, arg(ct.s), arg(ct.d), out);
                    }
                }
                Inst::Combine {
                    combiner,
                    channel,
                    inputs,
                } => {
                    let c = usize::from(channel) % 4;
                    let (roles, quads) = &mut self.shared;
                    if let Some(Shared::Then(q)) = roles[k] {
                        for (o, quad) in out.iter_mut().zip(&quads[q]) {
                            *o = quad[c];
                        }
                        continue;
                    }
                    let quad = match roles[k] {
                        Some(Shared::First(q)) => Some(&mut quads[q][..n]),
                        _ => None,
                    };
                    let setup = self.plan.combiner(combiner);
                    combine_texels(setup, inputs.map(arg), (c, quad), out);
                }
            }
        }
        for (o, refs) in outputs.iter_mut().zip(self.plan.outputs()) {
            let dst = &mut o[4 * start..4 * (start + n)];
            let [r, g, b, a] = refs.map(|r| self.reg(self.slot(r), n));
            // One pass, a texel's four bytes at once.
            for ((((d, &r), &g), &b), &a) in dst.chunks_exact_mut(4).zip(r).zip(g).zip(b).zip(a) {
                d.copy_from_slice(&[r, g, b, a]);
            }
        }
    }
}

/// Sets the first `n` bytes of each slot of `prefill` in `regs` (registers
/// [`STRIDE`] bytes apart) to its fill.
#[inline(always)]
fn fill_slots(regs: &mut [u8], prefill: &[(usize, Fill<'_>)], n: usize) {
    for &(slot, ref fill) in prefill {
        let r = &mut regs[slot * STRIDE..slot * STRIDE + n];
        match *fill {
            Fill::Row(row) => r.copy_from_slice(&row[..n]),
            Fill::Const(c) => r.fill(c),
            Fill::Column(values, w) => {
                for (seg, &v) in r.chunks_mut(w.max(1)).zip(values) {
                    seg.fill(v);
                }
            }
        }
    }
}

/// Reads var `i` (input `v / 4`, channel `v % 4`) of texels `start..start + n` into
/// register `i` where `load[i]`.
#[inline(always)]
fn load_vars(
    regs: &mut [u8],
    (vars, load): (&[u16], &[bool]),
    (inputs, start, n): (&[&[u8]], usize, usize),
) {
    for (i, &v) in vars.iter().enumerate() {
        if !load[i] {
            continue;
        }
        let (p, c) = (usize::from(v) / 4, usize::from(v) % 4);
        let src = &inputs[p][4 * start..4 * (start + n)];
        for (d, s) in regs[i * STRIDE..i * STRIDE + n]
            .iter_mut()
            .zip(src.chunks_exact(4))
        {
            *d = s[c];
        }
    }
}

/// Runs `chain` (its start's bytes, each step's register or constant, from `arg`)
/// into `out` on the lanes of `kernel`, with the products of `multiply`.
#[inline(always)]
fn run_chain<'r>(
    kernel: Kernel,
    multiply: Modulate,
    chain: &Chain,
    arg: impl Fn(Ref) -> &'r [u8],
    out: &mut [u8],
) {
    let mut steps = [ChainStep {
        arg: StepArg::Const(0),
        inverse: false,
    }; MAX_STEPS];
    for (st, &(operand, inverse)) in steps.iter_mut().zip(&chain.steps) {
        let arg = match operand {
            Operand::Reg(r) => StepArg::Bytes(arg(r)),
            Operand::Const(c) => StepArg::Const(c),
        };
        *st = ChainStep { arg, inverse };
    }
    let steps = &steps[..chain.steps.len().min(MAX_STEPS)];
    kernel.chain(multiply, arg(chain.start), steps, out);
}

/// Channel `c` of `setup` evaluated at each texel of its eight input registers
/// `ins` into `out` (all four channels into `quad` too, where other instructions
/// share the evaluation), with a cache of the last 256 distinct inputs.
#[inline(always)]
fn combine_texels(
    setup: &Combiner,
    ins: [&[u8]; 8],
    (c, mut quad): (usize, Option<&mut [[u8; 4]]>),
    out: &mut [u8],
) {
    // `None` marks an empty slot: every u64 is some key.
    let mut cache: [Option<(u64, [u8; 4])>; 256] = [None; 256];
    for (i, o) in out.iter_mut().enumerate() {
        let v: [u8; 8] = std::array::from_fn(|k| ins[k][i]);
        let key = u64::from_le_bytes(v);
        let h = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize;
        let all = match cache[h] {
            Some((k, r)) if k == key => r,
            _ => {
                let r = setup.eval([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]]);
                cache[h] = Some((key, r));
                r
            }
        };
        if let Some(q) = quad.as_deref_mut() {
            q[i] = all;
        }
        *o = all[c];
    }
}

/// `out[i] = table[s[i] << 8 | d[i]]`: a two-byte table's lookups (the index is a
/// `u16`, so none is checked).
#[inline(always)]
fn look_up2(table: &[u8; 1 << 16], s: &[u8], d: &[u8], out: &mut [u8]) {
    for ((o, &s), &d) in out.iter_mut().zip(s).zip(d) {
        *o = table[usize::from(u16::from_be_bytes([s, d]))];
    }
}

/// The first `n` bytes of the register of `r` ([`slot_of`]) in `regs` (registers
/// [`STRIDE`] bytes apart). A function, not a closure, so that it is inlined.
#[inline(always)]
fn register<'r>(
    regs: &'r [u8],
    (var_slot, nv, first): (&[usize], usize, usize),
    r: Ref,
    n: usize,
) -> &'r [u8] {
    let s = slot_of((var_slot, nv, first), r);
    &regs[s * STRIDE..s * STRIDE + n]
}

/// The register of `r`: vars by `var_slot`, then from `nv` the uniforms, from `first`
/// the instructions.
#[inline(always)]
fn slot_of((var_slot, nv, first): (&[usize], usize, usize), r: Ref) -> usize {
    match r {
        Ref::Var(v) => var_slot[usize::from(v)],
        Ref::Uniform(u) => nv + u as usize,
        Ref::Inst(i) => first + i as usize,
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
    plan: &FusedProgram,
    data: &Prepared,
    (inputs, shape): (&[&[u8]], &Shape),
    (w, h): (usize, usize),
    (threads, lanes, pool): (usize, Lanes, &Pool),
    outputs: &mut [&mut [u8]],
) -> u64 {
    let nv = plan.vars().len();
    let slots = nv + data.data.uniforms.len() + plan.insts().len();
    let axes = slot_axes(plan, data, shape);
    let [live_x, live_y, mut live_xy] = pass_masks(plan, data, &axes);
    let hoisted = hoisted_slots(plan, data, &axes, &live_xy);
    let (xs, ys) = first_row_and_column(
        plan,
        data,
        (inputs, (w, h), pool),
        &axes,
        &hoisted,
        [&live_x, &live_y],
    );
    let load_xy: Vec<bool> = (0..nv).map(|i| axes[i] == ALONG_X | ALONG_Y).collect();
    // Chains run on the lanes; without them each product is its own loop, which the
    // compiler vectorizes.
    let chains = match lanes.or_below() {
        Lanes::Scalar => Vec::new(),
        _ => chains(plan, data, &mut live_xy),
    };
    let (work, workers) = row_bands(outputs, (w, h), threads);
    let bands = work.len() as u64;
    // Each worker holds one tile's registers and takes the next band until none is
    // left.
    let queue = std::sync::Mutex::new(work.into_iter());
    super::parallel((0..workers).collect(), workers, |_| {
        lanes.run(XyBands {
            plan,
            data,
            hoisted: (&hoisted, &axes, &xs, &ys),
            rows: (inputs, w),
            masks: (&load_xy, &live_xy),
            chains: &chains,
            queue: &queue,
            pool,
        })
    });
    (slots * STRIDE) as u64 * bands.min(workers as u64)
}

/// The register of `r` in a hoisted run: the vars in order, then the uniforms, then
/// the instructions.
fn hoisted_slot(plan: &FusedProgram, data: &Prepared, r: Ref) -> usize {
    let (nv, nu) = (plan.vars().len(), data.data.uniforms.len());
    match r {
        Ref::Var(v) => plan.vars().iter().position(|&x| x == v).unwrap_or(0),
        Ref::Uniform(k) => nv + k as usize,
        Ref::Inst(k) => nv + nu + k as usize,
    }
}

/// Along which axes each slot varies: a var as its input does ([`Shape::axes`]), an
/// instruction as everything it reads (a constant lookup reads nothing).
fn slot_axes(plan: &FusedProgram, data: &Prepared, shape: &Shape) -> Vec<Axes> {
    let (nv, nu) = (plan.vars().len(), data.data.uniforms.len());
    let mut axes: Vec<Axes> = vec![0; nv + nu + plan.insts().len()];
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
        axes[nv + nu + k] = reads
            .into_iter()
            .fold(0, |a, r| a | axes[hoisted_slot(plan, data, r)]);
    }
    axes
}

/// The live instructions of each pass: X (varying along x only, or neither: over the
/// first row), Y (along y only: over the first column), XY (along both: every tile).
fn pass_masks(plan: &FusedProgram, data: &Prepared, axes: &[Axes]) -> [Vec<bool>; 3] {
    let first = plan.vars().len() + data.data.uniforms.len();
    let live = &data.live;
    let mask = |keep: &dyn Fn(Axes) -> bool| -> Vec<bool> {
        (0..live.len())
            .map(|k| live[k] && keep(axes[first + k]))
            .collect()
    };
    [
        mask(&|a| a & ALONG_Y == 0),
        mask(&|a| a & ALONG_X == 0),
        mask(&|a| a == ALONG_X | ALONG_Y),
    ]
}

/// The slots the XY pass reads (its instructions' arguments and the outputs) that it
/// does not compute: vars and instructions that vary along one axis or none.
fn hoisted_slots(
    plan: &FusedProgram,
    data: &Prepared,
    axes: &[Axes],
    live_xy: &[bool],
) -> Vec<usize> {
    let (nv, nu) = (plan.vars().len(), data.data.uniforms.len());
    let mut read = vec![false; axes.len()];
    for (_, inst) in plan.insts().iter().enumerate().filter(|&(k, _)| live_xy[k]) {
        for r in inst.args() {
            read[hoisted_slot(plan, data, r)] = true;
        }
    }
    for r in plan.outputs().iter().flatten() {
        read[hoisted_slot(plan, data, *r)] = true;
    }
    (0..axes.len())
        .filter(|&s| read[s] && (s < nv || s >= nv + nu) && axes[s] != ALONG_X | ALONG_Y)
        .collect()
}

/// The hoisted slots' values: those of the X pass over the first row (repeated to a
/// tile's length where a row is shorter), those varying along y only over the first
/// column; every other slot's is empty.
fn first_row_and_column(
    plan: &FusedProgram,
    data: &Prepared,
    (inputs, (w, h), pool): (&[&[u8]], (usize, usize), &Pool),
    axes: &[Axes],
    hoisted: &[usize],
    [live_x, live_y]: [&[bool]; 2],
) -> (Vec<Vec<u8>>, Vec<Vec<u8>>) {
    let slots = axes.len();
    let mut xs: Vec<Vec<u8>> = vec![Vec::new(); slots];
    let mut ys: Vec<Vec<u8>> = vec![Vec::new(); slots];
    let column: Vec<Vec<u8>> = inputs
        .iter()
        .map(|i| {
            (0..h)
                .flat_map(|y| i[4 * y * w..4 * y * w + 4].iter().copied())
                .collect()
        })
        .collect();
    let column: Vec<&[u8]> = column.iter().map(Vec::as_slice).collect();
    let load_all = vec![true; plan.vars().len()];
    let mut tile = Tile::new(plan, data, (&[], pool.take()), Kernel::Scalar);
    for (along, len, live_pass, ins) in [(false, w, live_x, inputs), (true, h, live_y, &column[..])]
    {
        let mine: Vec<usize> = hoisted
            .iter()
            .copied()
            .filter(|&s| (axes[s] == ALONG_Y) == along)
            .collect();
        let values = if along { &mut ys } else { &mut xs };
        for &s in &mine {
            values[s].resize(len, 0);
        }
        let mut start = 0;
        while start < len {
            let n = TILE.min(len - start);
            tile.run((ins, start, n), (&load_all, live_pass), &[], &mut []);
            for &s in &mine {
                values[s][start..start + n].copy_from_slice(tile.reg(s, n));
            }
            start += n;
        }
    }
    pool.give(tile.regs);
    if w < TILE {
        // A tile of whole rows reads each X slot's row once per row.
        for x in xs.iter_mut().filter(|x| !x.is_empty()) {
            *x = x.repeat(TILE / w.max(1));
        }
    }
    (xs, ys)
}

/// A band of rows of every output, its first row and its rows.
type Band<'o> = (Vec<&'o mut [u8]>, usize, usize);

/// The outputs cut into bands of whole rows, four per thread where there are several
/// (a thread that starts late, or is slowed, leaves its bands to the others), and the
/// workers that take them: no more threads than there are four tiles for each, since
/// starting one costs more than a few tiles.
fn row_bands<'o>(
    outputs: &'o mut [&mut [u8]],
    (w, h): (usize, usize),
    threads: usize,
) -> (Vec<Band<'o>>, usize) {
    let threads = threads.min((w * h / (4 * TILE)).max(1));
    let bands = match threads {
        0 | 1 => 1,
        t => 4 * t,
    };
    let band = h.div_ceil(bands).max(1);
    let mut parts: Vec<std::slice::ChunksMut<'_, u8>> = outputs
        .iter_mut()
        .map(|o| o.chunks_mut(band * w * 4))
        .collect();
    let work: Vec<Band<'o>> = (0..h)
        .step_by(band)
        .map(|y0| {
            let outs: Vec<&mut [u8]> = parts
                .iter_mut()
                .map(|p| p.next().unwrap_or_default())
                .collect();
            (outs, y0, band.min(h - y0))
        })
        .collect();
    let workers = threads.clamp(1, work.len().max(1));
    (work, workers)
}

/// The host memory a run of `plan` takes on `threads` threads, once planned: the
/// outputs, a register file per worker and for the row pass, the two-byte tables and
/// the combiner channels' tables (64 KiB each, at most one per channel).
fn plan_bytes(plan: &FusedProgram, program: &Program, threads: usize) -> Option<u64> {
    let (w, h) = (program.width(), program.height());
    let outputs = crate::limits::rgba_bytes(w, h, plan.outputs().len().max(1) as u64)?;
    let slots = (plan.vars().len() + plan.uniform_count() + plan.insts().len()) as u64;
    let registers = slots
        .checked_mul(STRIDE as u64 + 64)?
        .checked_mul(threads as u64 + 1)?;
    let combines = plan
        .insts()
        .iter()
        .filter(|i| matches!(i, Inst::Combine { .. }))
        .count();
    let tables = (plan.table2_count() + combines) as u64 * (1 << 16);
    outputs.checked_add(registers)?.checked_add(tables)
}

/// Register files kept for the next run's tiles: no more than the machine's threads
/// and the row pass use at once, and emptied when the program changes.
#[derive(Debug, Default)]
pub(super) struct Pool(std::sync::Mutex<Vec<Vec<u8>>>);

impl Pool {
    /// A register file (empty where none is kept).
    pub(super) fn take(&self) -> Vec<u8> {
        let mut kept = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        kept.pop().unwrap_or_default()
    }

    /// Keeps `regs` for a later tile, where fewer than [`MAX_THREADS`](super::MAX_THREADS)
    /// + 1 are kept.
    pub(super) fn give(&self, regs: Vec<u8>) {
        let mut kept = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if kept.len() <= super::MAX_THREADS {
            kept.push(regs);
        }
    }
}

/// Bands of rows, `(outputs, y0, rows)`, for the workers to take.
type Bands<'o> = std::sync::Mutex<std::vec::IntoIter<(Vec<&'o mut [u8]>, usize, usize)>>;

/// The XY pass over the bands of rows (of `w` texels) that a worker takes from the
/// queue, the hoisted slots read from their rows and columns, as one [`LaneOp`].
#[allow(clippy::type_complexity)]
struct XyBands<'a, 'o> {
    plan: &'a FusedProgram,
    data: &'a Prepared,
    hoisted: (&'a [usize], &'a [Axes], &'a [Vec<u8>], &'a [Vec<u8>]),
    rows: (&'a [&'a [u8]], usize),
    masks: (&'a [bool], &'a [bool]),
    chains: &'a [Option<Chain>],
    queue: &'a Bands<'o>,
    pool: &'a Pool,
}

impl LaneOp for XyBands<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run(self, kernel: Kernel) {
        let regs = self.pool.take();
        let mut tile = Tile::new(self.plan, self.data, (self.chains, regs), kernel);
        let next = || {
            self.queue
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .next()
        };
        while let Some((mut outs, y0, rows)) = next() {
            let (inputs, w) = self.rows;
            xy_band(
                &mut tile,
                self.hoisted,
                (inputs, w, y0, rows),
                self.masks,
                &mut outs,
            )
        }
        self.pool.give(tile.regs);
    }
}

/// One band's work for [`XyBands`], on the worker's tile.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn xy_band(
    tile: &mut Tile<'_>,
    (hoisted, axes, xs, ys): (&[usize], &[Axes], &[Vec<u8>], &[Vec<u8>]),
    (inputs, w, y0, rows): (&[&[u8]], usize, usize, usize),
    (load_xy, live_xy): (&[bool], &[bool]),
    outs: &mut [&mut [u8]],
) {
    let y_only = |a: Axes| a == ALONG_Y;
    let ins: Vec<&[u8]> = inputs
        .iter()
        .map(|i| &i[4 * y0 * w..4 * (y0 + rows) * w])
        .collect();
    let mut prefill = Vec::with_capacity(hoisted.len());
    if w < TILE {
        // Rows narrower than a tile: whole rows per tile (the X rows repeated as many
        // times by the caller).
        let per = TILE / w.max(1);
        let mut y = 0;
        while y < rows {
            let k = per.min(rows - y);
            prefill.clear();
            prefill.extend(hoisted.iter().map(|&s| match y_only(axes[s]) {
                true => (s, Fill::Column(&ys[s][y0 + y..y0 + y + k], w)),
                false => (s, Fill::Row(&xs[s][..])),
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
pub(crate) fn stale(
    held: Option<(&Program, &FusedProgram)>,
    program: &Program,
    shape: &Shape,
) -> bool {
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
        // The outputs (the framebuffer where none is declared), and the registers of a
        // tile for each worker and the row pass, at most eight slots per op and four
        // per input (a draw writes four channels, each a table and a blend); the plan
        // itself is counted when made ([`FusedMachine::plan_bytes`]).
        let outputs = program.outputs().len().max(1) as u64;
        let slots = 8 * program.ops().len() as u64 + 4 * program.inputs().len() as u64;
        let registers = slots
            .checked_mul(STRIDE as u64)?
            .checked_mul(self.threads as u64 + 1)?;
        crate::limits::rgba_bytes(program.width(), program.height(), outputs)?
            .checked_add(registers)
    }

    fn run(&mut self, program: &Program, inputs: &[&Image]) -> Result<()> {
        // A rejected run leaves nothing to read, not the previous run's bytes.
        self.ran = false;
        check_run(program, inputs)?;
        let rgba: Vec<&[u8]> = inputs.iter().map(|i| i.rgba()).collect();
        let shape = Shape::of_images(inputs);
        crate::limits::check_bytes(self.host_bytes(program))?;
        if stale(
            self.compiled.as_ref().map(|c| (&c.program, &c.plan)),
            program,
            &shape,
        ) {
            // A new program's register files are of its size: the old ones go.
            self.pool = Pool::default();
            self.compiled = Some(Compiled {
                program: program.clone(),
                plan: FusedProgram::new(program, &self.rules, &shape)?,
                data: None,
            });
        }
        let compiled = self.compiled.as_mut().ok_or(ProgramError::NotRun)?;
        crate::limits::check_bytes(plan_bytes(&compiled.plan, program, self.threads))?;
        let values = shape.values();
        if compiled.data.as_ref().map(|(v, _)| v) != Some(&values) {
            let data = compiled.plan.prepare(&shape);
            let texels = program.width() as usize * program.height() as usize;
            compiled.data = Some((values, Prepared::new(&compiled.plan, data, texels)));
        }
        let compiled = self.compiled.as_ref().ok_or(ProgramError::NotRun)?;
        let (plan, data) = (
            &compiled.plan,
            &compiled.data.as_ref().ok_or(ProgramError::NotRun)?.1,
        );
        let (w, h) = (program.width(), program.height());
        let texels = w as usize * h as usize;
        let targets = crate::pass::fuse::output_targets(program);
        let bytes = texels as u64 * 4;
        let fresh = || -> Result<Arc<Vec<u8>>> {
            let mut v = Vec::new();
            v.try_reserve_exact(texels * 4)
                .map_err(|_| ProgramError::OutOfMemory { bytes })?;
            v.resize(texels * 4, 0);
            Ok(Arc::new(v))
        };
        if self.size != (w, h) || self.outputs.len() != targets.len() {
            self.outputs.clear();
            for &t in &targets {
                self.outputs.push((t, fresh()?));
            }
            self.size = (w, h);
        }
        for (o, t) in self.outputs.iter_mut().zip(&targets) {
            o.0 = *t;
            if Arc::get_mut(&mut o.1).is_none() {
                o.1 = fresh()?;
            }
        }
        let mut outs: Vec<&mut [u8]> = self
            .outputs
            .iter_mut()
            .map(|(_, o)| Arc::get_mut(o).map_or(&mut [][..], |v| v.as_mut_slice()))
            .collect();
        let registers = run_hoisted(
            plan,
            data,
            (&rgba, &shape),
            (w as usize, h as usize),
            (self.threads, self.lanes, &self.pool),
            &mut outs,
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
            Some((_, bytes)) => Image::shared(w, h, Arc::clone(bytes)),
            None => Err(super::not_an_output(target)),
        }
    }
}
