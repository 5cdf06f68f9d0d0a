//! Fusion: a whole [`Program`] as one function per texel, with the 8-bit result of
//! every op kept exactly.
//!
//! Every step of a lowered program is pointwise, so each channel of each texture and
//! of the framebuffer, at every point of the program, is a function of the texel's
//! input bytes. [`Graph::build`] runs the program symbolically (through the evaluator the
//! planner's [`prune`](super::planner::prune) runs too): each channel becomes a
//! node of a hash-consed graph whose leaves are input channels and constants, and
//! whose inner nodes are the per-texel meaning of a draw under one [`Rules`] set (a
//! 256-entry table of one byte, a byte blend of two, a 65 536-entry table of two, a
//! register-combiner channel). Identical work is one node, so repeated lookups are
//! shared and channels that compute the same thing (R, G and B of a grey image) are
//! computed once.
//!
//! [`FusedProgram::new`] then folds what is constant per texel. Input channels that are the
//! same at every texel are *uniform*; a node whose inputs are uniform is computed once
//! per run; a node that depends, beyond uniforms, on one value only (an input channel,
//! or an earlier node that had to be computed per texel) is one lookup in a 256-entry
//! table of that value, whatever the chain of ops that made it. What remains per texel
//! is a short list of [`Inst`]ructions: lookups, byte blends and combiner channels of
//! two or more such values. [`FusedProgram::prepare`] fills the tables for one run's uniform
//! values; the CPU ([`FusedMachine`](crate::machine::FusedMachine)) and the GPU
//! ([`FusedGpu`](crate::gpu::FusedGpu)) run the instructions in integers, so the bytes
//! are the multipass run's (on an adapter that follows the same rules).

use super::combiner::Combiner;
pub use super::eval::{Graph, Node, NodeId};
use super::op::TexId;
use super::program::Program;
use super::Blend;
use crate::rules::Rules;
use std::collections::HashMap;

/// Along which axes of the image a value varies: bit 0 along x, bit 1 along y.
pub(crate) type Axes = u8;
/// Varies along x.
pub(crate) const ALONG_X: Axes = 1;
/// Varies along y.
pub(crate) const ALONG_Y: Axes = 2;

/// An input channel that is a coordinate: the same in every row (column) and
/// `(x + k) mod 256` along it (`(y + k) mod 256`), as a slice's `tex_s` and `tex_t` are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Ramp {
    /// `(x + k) mod 256`.
    X(u8),
    /// `(y + k) mod 256`.
    Y(u8),
}

/// Which input channels are the same at every texel, and which equal another; with
/// the images' sizes ([`Shape::of_images`]), along which axes each input varies and
/// which channels are coordinate ramps.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Shape {
    /// Per input channel: `None` where it varies, `Some(v)` where it is uniform
    /// (`v` is its value, used only by [`FusedProgram::prepare`]).
    uniform: Vec<Option<u8>>,
    /// Per input channel: the channel it equals at every texel (itself if none
    /// earlier of its input does).
    alias: Vec<u16>,
    /// Per input: the axes it varies along (both where not measured).
    axes: Vec<Axes>,
    /// Per input channel: a ramp, where it is one (none where not measured).
    ramps: Vec<Option<Ramp>>,
}

impl Shape {
    /// How many input images the shape measured.
    pub fn inputs(&self) -> usize {
        self.uniform.len() / 4
    }

    /// Checks `program` ([`Program::validate`]) and that the shape measured as many
    /// inputs as it declares ([`crate::ProgramError::InputCount`] otherwise).
    pub fn check(&self, program: &Program) -> crate::Result<()> {
        program.validate()?;
        let declared = program.inputs();
        if declared.len() != self.inputs() {
            return Err(crate::ProgramError::InputCount {
                expected: declared.len(),
                got: self.inputs(),
                names: declared
                    .iter()
                    .map(|&t| program.name(t))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
            .into());
        }
        Ok(())
    }

    /// Measures the inputs of one run: uniform channels and G or B equal to R. One
    /// pass over each input's texel words with no early exit, so it vectorizes: the
    /// bits where any texel differs from the first, and where G or B differs from R.
    /// Without the images' width it measures no axes or ramps ([`Shape::of_images`]).
    pub fn of(inputs: &[&[u8]]) -> Shape {
        let mut shape = Shape::of_images(&[]);
        for rgba in inputs {
            shape.push(&Measured::of(rgba, None));
        }
        shape
    }

    /// [`Shape::of`] the images, with their layout: along which axes each varies, and
    /// which channels are coordinate ramps. Still one pass over the texels, row by row
    /// (each row also compared with the first), once per image: an image keeps what
    /// it measured, so a machine that runs the same inputs again reads none of them.
    pub fn of_images(inputs: &[&super::Image]) -> Shape {
        let mut shape = Shape {
            uniform: Vec::with_capacity(inputs.len() * 4),
            alias: Vec::with_capacity(inputs.len() * 4),
            axes: Vec::with_capacity(inputs.len()),
            ramps: Vec::with_capacity(inputs.len() * 4),
        };
        for image in inputs {
            shape.push(&image.measured());
        }
        shape
    }

    /// Appends one input's measures.
    fn push(&mut self, m: &Measured) {
        let p = self.axes.len() as u16;
        self.axes.push(m.axes);
        self.uniform.extend(m.uniform);
        self.alias.extend(m.alias.map(|c| 4 * p + u16::from(c)));
        self.ramps.extend(m.ramps);
    }

    /// Along which axes input `p` varies (both where the layout was not measured).
    pub(crate) fn axes(&self, p: usize) -> Axes {
        self.axes.get(p).copied().unwrap_or(ALONG_X | ALONG_Y)
    }

    /// The ramp input channel `var` is, if any.
    #[cfg_attr(not(feature = "gpu"), allow(dead_code))]
    pub(crate) fn ramp(&self, var: usize) -> Option<Ramp> {
        self.ramps.get(var).copied().flatten()
    }

    /// The shape without the values: what decides the plan's structure.
    fn structure(&self) -> Shape {
        Shape {
            uniform: self.uniform.iter().map(|u| u.map(|_| 0)).collect(),
            alias: self.alias.clone(),
            axes: Vec::new(),
            ramps: Vec::new(),
        }
    }

    /// Whether two runs' inputs give the same plan.
    pub fn same_structure(&self, other: &Shape) -> bool {
        self.alias == other.alias
            && self.uniform.len() == other.uniform.len()
            && self
                .uniform
                .iter()
                .zip(&other.uniform)
                .all(|(a, b)| a.is_some() == b.is_some())
    }

    /// Input channel `var`'s value where it is uniform.
    pub fn uniform(&self, var: usize) -> Option<u8> {
        self.uniform.get(var).copied().flatten()
    }

    /// The uniform values, per input channel.
    pub fn values(&self) -> Vec<Option<u8>> {
        self.uniform.clone()
    }
}

/// What one input image measures (its part of a [`Shape`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct Measured {
    /// Per channel: its value where uniform.
    uniform: [Option<u8>; 4],
    /// Per channel: the channel of the same image it equals (itself if none earlier).
    alias: [u8; 4],
    /// The axes the image varies along.
    axes: Axes,
    /// Per channel: its ramp, if it is one.
    ramps: [Option<Ramp>; 4],
}

impl Measured {
    /// Measures RGBA bytes of rows of `width` texels, or with no layout (every texel
    /// one row: both axes, no ramps).
    pub(crate) fn of(rgba: &[u8], width: Option<usize>) -> Measured {
        let first: [u8; 4] = std::array::from_fn(|c| rgba.get(c).copied().unwrap_or(0));
        let f = u32::from_le_bytes(first);
        let row_bytes = 4 * width.unwrap_or(rgba.len() / 4).max(1);
        let first_row = &rgba[..row_bytes.min(rgba.len())];
        // The bits where a texel differs from the first, G from R and B from R, and a
        // texel from its row's first; whether a row differs from the first row.
        let (mut diff, mut g_r, mut b_r, mut in_row) = (0u32, 0u32, 0u32, 0u32);
        let mut along_y = false;
        for row in rgba.chunks(row_bytes) {
            along_y |= row != first_row;
            let fold = |acc: (u32, u32, u32, u32), w: u32, r0: u32| {
                (
                    acc.0 | (w ^ f),
                    acc.1 | (w ^ (w >> 8)),
                    acc.2 | (w ^ (w >> 16)),
                    acc.3 | (w ^ r0),
                )
            };
            let acc = (diff, g_r, b_r, in_row);
            // As words where the bytes are aligned (as allocations are), so the fold
            // vectorizes; byte by byte otherwise.
            (diff, g_r, b_r, in_row) = match bytemuck::try_cast_slice::<u8, u32>(row) {
                Ok(words) => {
                    let r0 = words.first().map_or(0, |&w| u32::from_le(w));
                    words.iter().fold(acc, |a, &w| fold(a, u32::from_le(w), r0))
                }
                Err(_) => {
                    let word = |t: &[u8]| u32::from_le_bytes([t[0], t[1], t[2], t[3]]);
                    let r0 = row.get(..4).map_or(0, word);
                    row.chunks_exact(4).fold(acc, |a, t| fold(a, word(t), r0))
                }
            };
        }
        let axes = match width {
            Some(_) => {
                (if in_row != 0 { ALONG_X } else { 0 }) | (if along_y { ALONG_Y } else { 0 })
            }
            None => ALONG_X | ALONG_Y,
        };
        let uniform: [Option<u8>; 4] =
            std::array::from_fn(|c| (diff >> (8 * c) & 0xFF == 0).then_some(first[c]));
        let alias: [u8; 4] = std::array::from_fn(|c| match c {
            1 if g_r & 0xFF == 0 => 0,
            2 if b_r & 0xFF == 0 => 0,
            c => c as u8,
        });
        // A ramp shows in the first row (column), where the input varies along x (y)
        // only.
        let ramps = std::array::from_fn(|c| {
            let value = first[c];
            let ramp_along = |step: usize, n: usize| {
                (0..n).all(|i| rgba.get(step * i + c) == Some(&value.wrapping_add(i as u8)))
            };
            match axes {
                _ if uniform[c].is_some() || width.is_none() => None,
                ALONG_X if ramp_along(4, row_bytes / 4) => Some(Ramp::X(value)),
                ALONG_Y if ramp_along(row_bytes, rgba.len() / row_bytes) => Some(Ramp::Y(value)),
                _ => None,
            }
        });
        Measured {
            uniform,
            alias,
            axes,
            ramps,
        }
    }
}

/// Where an instruction's operand comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ref {
    /// An input channel, per texel.
    Var(u16),
    /// A value computed once per run ([`Data::uniforms`]).
    Uniform(u32),
    /// An earlier instruction's result.
    Inst(u32),
}

/// One per-texel instruction of a [`FusedProgram`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Inst {
    /// `lookups[table][x]` ([`Data::lookups`]).
    Lookup {
        /// The table.
        table: u32,
        /// Its index.
        x: Ref,
    },
    /// A byte blend.
    Blend {
        /// The blend ([`Rules::blend`]).
        op: Blend,
        /// Source.
        s: Ref,
        /// Destination.
        d: Ref,
    },
    /// `tables2[table][s << 8 | d]` ([`FusedProgram::table2`]).
    Table2 {
        /// The table.
        table: u32,
        /// High byte of the index.
        s: Ref,
        /// Low byte.
        d: Ref,
    },
    /// A register-combiner channel ([`FusedProgram::combiner`]).
    Combine {
        /// The setup.
        combiner: u16,
        /// The output channel.
        channel: u8,
        /// Texture 0's and texture 1's components.
        inputs: [Ref; 8],
    },
}

impl Inst {
    /// The operands the instruction reads.
    pub(crate) fn args(&self) -> Vec<Ref> {
        match *self {
            Inst::Lookup { x, .. } => vec![x],
            Inst::Blend { s, d, .. } | Inst::Table2 { s, d, .. } => vec![s, d],
            Inst::Combine { inputs, .. } => inputs.to_vec(),
        }
    }
}

/// What one run's uniform values make of a [`FusedProgram`]: the per-run constants and the
/// lookup tables.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Data {
    /// The values of [`Ref::Uniform`].
    pub uniforms: Vec<u8>,
    /// The tables of [`Inst::Lookup`].
    pub lookups: Vec<[u8; 256]>,
}

impl Data {
    /// What each lookup table of this run computes ([`Form::of`]).
    pub fn forms(&self, rules: &Rules) -> Vec<Form> {
        self.lookups.iter().map(|t| Form::of(t, rules)).collect()
    }
}

/// What a 256-entry lookup table of one run computes, read off its bytes: a code
/// generator may emit the cheaper form in its place (an identity or a constant costs
/// nothing, a multiply by a constant byte less than a table read on a machine that
/// gathers lane by lane), with the same bytes by construction. A table's form depends
/// on the run's uniform values: at an integer lattice coordinate the weights of one
/// side are 0 and of the other 255, so their corners' products are a constant 0 and
/// the identity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Form {
    /// A table lookup.
    Table,
    /// `T[x] = x`.
    Identity,
    /// `T[x] = c` for every `x`.
    Const(u8),
    /// `T[x] = x * c / 255` as the rules' blend unit multiplies ([`Rules::mul255`]).
    Modulate(u8),
}

impl Form {
    /// The cheapest form that gives every byte of `table` under `rules`.
    pub fn of(table: &[u8; 256], rules: &Rules) -> Form {
        if table.iter().enumerate().all(|(x, &t)| usize::from(t) == x) {
            return Form::Identity;
        }
        if table.iter().all(|&t| t == table[0]) {
            return Form::Const(table[0]);
        }
        // `x = 255` gives `c` under every formula's rounding of `255 c / 255` (a
        // measured modulate has no formula a generator could write).
        let c = table[255];
        if rules.multiply().is_formula()
            && (0..=255u8).all(|x| rules.mul255(x, c) == table[usize::from(x)])
        {
            return Form::Modulate(c);
        }
        Form::Table
    }

    /// The form with its constant dropped where a generator reads the constant at
    /// run time ([`Form::Modulate`]): equal keys, the same generated code.
    pub fn key(self) -> Form {
        match self {
            Form::Modulate(_) => Form::Modulate(0),
            f => f,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Dead,
    Uniform,
    /// A function of base `b` (and uniforms).
    Unary(u32),
}

/// A program fused for one input [`Shape`]: the per-texel instructions, what fills
/// their tables, and the outputs.
#[derive(Debug, Clone)]
pub struct FusedProgram {
    graph: Graph,
    shape: Shape,
    class: Vec<Class>,
    /// Per base: the node it is (an input or a computed node) and how to read it.
    bases: Vec<(NodeId, Ref)>,
    insts: Vec<Inst>,
    /// Per lookup table: its node and base.
    lookups: Vec<(NodeId, u32)>,
    /// Per uniform: its node.
    uniforms: Vec<NodeId>,
    outputs: Vec<[Ref; 4]>,
    vars: Vec<u16>,
}

impl FusedProgram {
    /// Fuses `program` under `rules` for inputs of `shape`: the program's errors
    /// ([`Program::validate`]) and a shape of another number of inputs are refused.
    pub fn new(program: &Program, rules: &Rules, shape: &Shape) -> crate::Result<FusedProgram> {
        shape.check(program)?;
        Ok(Self::new_checked(program, rules, shape))
    }

    /// [`FusedProgram::new`] of a program and shape already checked.
    pub(crate) fn new_checked(program: &Program, rules: &Rules, shape: &Shape) -> FusedProgram {
        let shape = shape.structure();
        let graph = Graph::build(program, rules, |v| {
            shape.alias.get(usize::from(v)).copied().unwrap_or(v)
        });
        let n = graph.nodes.len();
        // Only what an output needs.
        let mut live = vec![false; n];
        let mut stack: Vec<NodeId> = graph.outputs.iter().flatten().copied().collect();
        while let Some(id) = stack.pop() {
            if !std::mem::replace(&mut live[id as usize], true) {
                stack.extend(graph.nodes[id as usize].args());
            }
        }
        let mut plan = FusedProgram {
            class: vec![Class::Dead; n],
            bases: Vec::new(),
            insts: Vec::new(),
            lookups: Vec::new(),
            uniforms: Vec::new(),
            outputs: Vec::new(),
            vars: Vec::new(),
            shape,
            graph,
        };
        let mut lookup_of: HashMap<NodeId, u32> = HashMap::new();
        let mut uniform_of: HashMap<NodeId, u32> = HashMap::new();
        for id in 0..n as NodeId {
            if !live[id as usize] {
                continue;
            }
            let node = plan.graph.nodes[id as usize].clone();
            let class = match node {
                Node::Const(_) => Class::Uniform,
                Node::Input(v) if plan.shape.uniform[usize::from(v)].is_some() => Class::Uniform,
                Node::Input(v) => {
                    plan.vars.push(v);
                    plan.bases.push((id, Ref::Var(v)));
                    Class::Unary(plan.bases.len() as u32 - 1)
                }
                _ => {
                    let args = node.args();
                    let mut bases: Vec<u32> = args
                        .iter()
                        .filter_map(|&a| match plan.class[a as usize] {
                            Class::Unary(b) => Some(b),
                            _ => None,
                        })
                        .collect();
                    bases.sort_unstable();
                    bases.dedup();
                    match bases[..] {
                        [] => Class::Uniform,
                        [b] => Class::Unary(b),
                        _ => {
                            let mut r =
                                |a: NodeId| plan.operand(a, &mut lookup_of, &mut uniform_of);
                            let inst = match node {
                                Node::Blend(op, s, d) => Inst::Blend {
                                    op,
                                    s: r(s),
                                    d: r(d),
                                },
                                Node::Table2(table, s, d) => Inst::Table2 {
                                    table,
                                    s: r(s),
                                    d: r(d),
                                },
                                Node::Combine(combiner, channel, ins) => Inst::Combine {
                                    combiner,
                                    channel,
                                    inputs: ins.map(r),
                                },
                                Node::Const(_) | Node::Input(_) | Node::Table(..) => {
                                    unreachable!("one argument has one base")
                                }
                            };
                            plan.insts.push(inst);
                            let k = plan.insts.len() as u32 - 1;
                            plan.bases.push((id, Ref::Inst(k)));
                            Class::Unary(plan.bases.len() as u32 - 1)
                        }
                    }
                }
            };
            plan.class[id as usize] = class;
        }
        plan.outputs = plan
            .graph
            .outputs
            .clone()
            .iter()
            .map(|o| o.map(|id| plan.operand(id, &mut lookup_of, &mut uniform_of)))
            .collect();
        plan
    }

    /// How an instruction reads node `id`: a uniform, a base itself, or a lookup.
    fn operand(
        &mut self,
        id: NodeId,
        lookup_of: &mut HashMap<NodeId, u32>,
        uniform_of: &mut HashMap<NodeId, u32>,
    ) -> Ref {
        match self.class[id as usize] {
            Class::Dead | Class::Uniform => {
                let next = self.uniforms.len() as u32;
                let k = *uniform_of.entry(id).or_insert(next);
                if k == next {
                    self.uniforms.push(id);
                }
                Ref::Uniform(k)
            }
            Class::Unary(b) => {
                let (node, r) = self.bases[b as usize];
                if node == id {
                    return r;
                }
                if let Some(&k) = lookup_of.get(&id) {
                    return Ref::Inst(k);
                }
                self.lookups.push((id, b));
                self.insts.push(Inst::Lookup {
                    table: self.lookups.len() as u32 - 1,
                    x: r,
                });
                let k = self.insts.len() as u32 - 1;
                lookup_of.insert(id, k);
                Ref::Inst(k)
            }
        }
    }

    /// Which instructions the outputs need when the lookups take `forms` (one per
    /// lookup table, [`Data::forms`]): a lookup of constant form reads nothing, so
    /// what only fed it (a corner of weight 0) is dead.
    pub fn live(&self, forms: &[Form]) -> Vec<bool> {
        self.live_for(forms, self.outputs.iter().flatten().copied())
    }

    /// [`FusedProgram::live`] for the values `roots` only (one channel of one output).
    pub fn live_for(&self, forms: &[Form], roots: impl IntoIterator<Item = Ref>) -> Vec<bool> {
        let mut live = vec![false; self.insts.len()];
        let mut stack: Vec<u32> = roots
            .into_iter()
            .filter_map(|r| match r {
                Ref::Inst(k) => Some(k),
                _ => None,
            })
            .collect();
        while let Some(k) = stack.pop() {
            if std::mem::replace(&mut live[k as usize], true) {
                continue;
            }
            let reads: Vec<Ref> = match self.insts[k as usize] {
                Inst::Lookup { table, .. }
                    if matches!(forms.get(table as usize), Some(Form::Const(_))) =>
                {
                    Vec::new()
                }
                ref inst => inst.args(),
            };
            stack.extend(reads.into_iter().filter_map(|r| match r {
                Ref::Inst(i) => Some(i),
                _ => None,
            }));
        }
        live
    }

    /// The per-texel instructions, each reading only earlier ones.
    pub fn insts(&self) -> &[Inst] {
        &self.insts
    }

    /// Per output, how to read its four channels.
    pub fn outputs(&self) -> &[[Ref; 4]] {
        &self.outputs
    }

    /// The input channels read per texel.
    pub fn vars(&self) -> &[u16] {
        &self.vars
    }

    /// The number of uniforms.
    pub fn uniform_count(&self) -> usize {
        self.uniforms.len()
    }

    /// The number of lookup tables.
    pub fn lookup_count(&self) -> usize {
        self.lookups.len()
    }

    /// A two-byte table of [`Inst::Table2`], indexed `s << 8 | d`.
    pub fn table2(&self, table: u32) -> &[u8; 1 << 16] {
        &self.graph.tables2[table as usize]
    }

    /// The number of two-byte tables.
    pub fn table2_count(&self) -> usize {
        self.graph.tables2.len()
    }

    /// A combiner setup of [`Inst::Combine`].
    pub fn combiner(&self, combiner: u16) -> &Combiner {
        &self.graph.combiners[usize::from(combiner)]
    }

    /// The rules the plan computes.
    pub fn rules(&self) -> &Rules {
        &self.graph.rules
    }

    /// The uniforms and lookup tables for inputs of `shape` (of this plan's
    /// structure): every node computed once, or once per value of its base.
    pub fn prepare(&self, shape: &Shape) -> Data {
        let g = &self.graph;
        let n = g.nodes.len();
        // Uniform nodes, in order.
        let mut uval = vec![0u8; n];
        for id in 0..n {
            if self.class[id] != Class::Uniform {
                continue;
            }
            uval[id] = match g.nodes[id] {
                Node::Input(v) => shape.uniform[usize::from(v)].unwrap_or(0),
                ref node => g.apply(node, |a| uval[a as usize]),
            };
        }
        // Per base with lookups, the nodes the lookups need, over 256 lanes.
        let mut lookups = vec![[0u8; 256]; self.lookups.len()];
        let mut needed = vec![false; n];
        let mut lanes: HashMap<NodeId, Box<[u8; 256]>> = HashMap::new();
        for b in 0..self.bases.len() as u32 {
            let mine: Vec<usize> = (0..self.lookups.len())
                .filter(|&k| self.lookups[k].1 == b)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let base = self.bases[b as usize].0;
            let mut stack: Vec<NodeId> = mine.iter().map(|&k| self.lookups[k].0).collect();
            let mut ids = Vec::new();
            while let Some(id) = stack.pop() {
                if self.class[id as usize] != Class::Unary(b) || needed[id as usize] {
                    continue;
                }
                needed[id as usize] = true;
                ids.push(id);
                if id != base {
                    stack.extend(g.nodes[id as usize].args());
                }
            }
            ids.sort_unstable();
            lanes.clear();
            for &id in &ids {
                let mut out = Box::new([0u8; 256]);
                if id == base {
                    for (i, o) in out.iter_mut().enumerate() {
                        *o = i as u8;
                    }
                } else {
                    let node = &g.nodes[id as usize];
                    for (lane, o) in out.iter_mut().enumerate() {
                        *o = g.apply(node, |a| match self.class[a as usize] {
                            Class::Unary(_) => lanes[&a][lane],
                            _ => uval[a as usize],
                        });
                    }
                }
                lanes.insert(id, out);
            }
            for &k in &mine {
                lookups[k] = *lanes[&self.lookups[k].0];
            }
            for &id in &ids {
                needed[id as usize] = false;
            }
        }
        Data {
            uniforms: self.uniforms.iter().map(|&id| uval[id as usize]).collect(),
            lookups,
        }
    }

    /// Whether inputs of `shape` run on this plan.
    pub fn fits(&self, shape: &Shape) -> bool {
        self.shape.same_structure(shape)
    }
}

/// The texture each output of a fused program is: [`Program::outputs`], or `None`
/// for the framebuffer where the program declares none.
pub fn output_targets(program: &Program) -> Vec<Option<TexId>> {
    if program.outputs().is_empty() {
        vec![None]
    } else {
        program.outputs().iter().copied().map(Some).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pass::Image;

    /// A slice's inputs measure as the planner needs them: `tex_s` a ramp along x
    /// (wrapping at 256), `tex_t` one along y, `tex_r` uniform; an offset ramp keeps
    /// its offset; one texel off the ramp, or a row that differs, makes none.
    #[test]
    fn slice_inputs_measure_as_ramps_along_their_axes() {
        let (w, h) = (300u32, 5u32);
        let [s, t, r] = crate::programs::sgi::slice_inputs(w, h, 9).unwrap();
        let shape = Shape::of_images(&[&s, &t, &r]);
        assert_eq!(shape.axes(0), ALONG_X);
        assert_eq!(shape.axes(1), ALONG_Y);
        assert_eq!(shape.axes(2), 0);
        for c in 0..3 {
            assert_eq!(shape.ramp(c), Some(Ramp::X(0)));
            assert_eq!(shape.ramp(4 + c), Some(Ramp::Y(0)));
            assert_eq!(shape.ramp(8 + c), None);
            assert_eq!(shape.uniform(8 + c), Some(9));
        }
        // Alpha is uniform (255), never a ramp.
        assert_eq!(shape.ramp(3), None);
        // The same bytes without the layout: no axes or ramps, the same uniforms.
        let flat = Shape::of(&[s.rgba(), t.rgba(), r.rgba()]);
        assert_eq!(flat.axes(0), ALONG_X | ALONG_Y);
        assert_eq!(flat.ramp(0), None);
        assert_eq!(flat.values(), shape.values());
        let image = |f: &dyn Fn(u32, u32) -> u8| {
            let l: Vec<u8> = (0..w * h).map(|i| f(i % w, i / w)).collect();
            Image::luminance(w, h, &l).unwrap()
        };
        let offset = image(&|x, _| (x + 37) as u8);
        let off_ramp = image(&|x, y| if (x, y) == (299, 4) { 0 } else { x as u8 });
        let row_differs = image(&|x, y| (x + u32::from(y == 3)) as u8);
        let column = image(&|_, y| (2 * y) as u8);
        let shape = Shape::of_images(&[&offset, &off_ramp, &row_differs, &column]);
        assert_eq!(shape.ramp(0), Some(Ramp::X(37)));
        assert_eq!(shape.ramp(4), None);
        assert_eq!(shape.axes(1), ALONG_X | ALONG_Y);
        assert_eq!(shape.ramp(8), None);
        assert_eq!(shape.axes(3), ALONG_Y);
        assert_eq!(shape.ramp(12), None, "a step of 2 is no ramp");
    }
}
