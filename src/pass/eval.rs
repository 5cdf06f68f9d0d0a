//! The one symbolic evaluator of programs: the planner ([`prune`](super::planner::prune))
//! and the fuser ([`Graph::build`]) both run a program through [`Eval`].
//!
//! Every step of a lowered program is pointwise, so each channel of each texture and
//! of the framebuffer, at every point of the program, is a function of the texel's
//! input bytes. The evaluator keeps each such channel as a node of a hash-consed graph
//! whose leaves are input channels and constants, and whose inner nodes are the
//! per-texel meaning of a draw under one [`Rules`] set. Interning a node folds what is
//! known: a node of constants is the constant it computes, and a node of one unknown
//! value that computes a constant or that value itself (a modulate by 255, an add of
//! 0, an identity table) is that constant or that value. So two channels that hold the
//! same function of the inputs are the same node, and both users ask the same
//! questions of it: the planner whether an op changed a node or left a constant, the
//! fuser what to compute per texel.

use super::combiner::Combiner;
use super::lower::{Shade, Source, Step};
use super::op::PixelMap;
use super::program::Program;
use super::Blend;
use crate::rules::Rules;
use std::collections::HashMap;

/// A node of a [`Graph`].
pub type NodeId = u32;

/// What a node computes.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant byte.
    Const(u8),
    /// Input channel `var`: channel `var % 4` of the program's input `var / 4` (in the
    /// order of [`Program::inputs`]).
    Input(u16),
    /// `tables[table][x]`.
    Table(u32, NodeId),
    /// A byte blend ([`Rules::blend`]; never [`Blend::Replace`]) of a source onto a
    /// destination.
    Blend(Blend, NodeId, NodeId),
    /// `tables2[table][s << 8 | d]`: a draw that is not a table and a byte blend (a
    /// blend of an f32 source).
    Table2(u32, NodeId, NodeId),
    /// Channel `channel` of combiner setup `combiner` for texture 0 and 1 texels of
    /// these eight nodes (the ones the channel does not read are constant 0).
    Combine(u16, u8, [NodeId; 8]),
}

impl Node {
    /// The nodes this one reads.
    pub(crate) fn args(&self) -> Vec<NodeId> {
        match *self {
            Node::Const(_) | Node::Input(_) => Vec::new(),
            Node::Table(_, x) => vec![x],
            Node::Blend(_, s, d) | Node::Table2(_, s, d) => vec![s, d],
            Node::Combine(_, _, ins) => ins.to_vec(),
        }
    }
}

/// What a two-byte node computes: channel `channel` of a draw of `shade` with
/// `blend`, either of the source byte as the draw reads it (`exact: false`,
/// [`Rules::draw_texel`]) or of the exact byte a lookup or the combiners output
/// (`exact: true`, [`Rules::blend_exact`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Binary {
    shade: Shade,
    blend: Blend,
    channel: usize,
    exact: bool,
}

/// The symbolic run of a program: every channel of every output as a node.
#[derive(Debug, Clone)]
pub struct Graph {
    pub(crate) nodes: Vec<Node>,
    index: HashMap<Node, NodeId>,
    tables: Vec<[u8; 256]>,
    table_index: HashMap<Box<[u8; 256]>, u32>,
    binaries: Vec<Binary>,
    /// The binaries as 65 536-entry tables, where [`Graph::build`] made them.
    pub(crate) tables2: Vec<Box<[u8; 1 << 16]>>,
    maps: Vec<PixelMap>,
    pub(crate) combiners: Vec<Combiner>,
    pub(crate) rules: Rules,
    /// Per output (the program's [`Program::outputs`], or the framebuffer), the nodes
    /// of its four channels.
    pub(crate) outputs: Vec<[NodeId; 4]>,
}

impl Graph {
    /// The program run symbolically under `rules`; its outputs are
    /// [`Program::outputs`] (the framebuffer where it declares none). Input channel
    /// `v` is read as the channel `alias(v)` (a channel equal to it at every texel).
    pub fn build(program: &Program, rules: &Rules, alias: impl Fn(u16) -> u16) -> Graph {
        let mut ev = Eval::new(program, rules, |v| Node::Input(alias(v)));
        for step in super::lower::lower(program).steps {
            ev.step(&step);
        }
        ev.graph.outputs = if program.outputs().is_empty() {
            vec![ev.fb]
        } else {
            program
                .outputs()
                .iter()
                .map(|t| ev.textures[usize::from(t.0)])
                .collect()
        };
        let mut g = ev.graph;
        g.tables2 = (0..g.binaries.len())
            .map(|b| {
                let mut t = Box::new([0u8; 1 << 16]);
                for (i, e) in t.iter_mut().enumerate() {
                    *e = g.binary(b as u32, (i >> 8) as u8, i as u8);
                }
                t
            })
            .collect();
        g
    }

    /// The nodes, in an order where every node's arguments come first.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The constant a node is, if it is one.
    pub(crate) fn constant(&self, id: NodeId) -> Option<u8> {
        match self.nodes[id as usize] {
            Node::Const(c) => Some(c),
            _ => None,
        }
    }

    fn binary(&self, b: u32, s: u8, d: u8) -> u8 {
        if let Some(t) = self.tables2.get(b as usize) {
            return t[usize::from(s) << 8 | usize::from(d)];
        }
        let Binary {
            shade,
            blend,
            channel,
            exact,
        } = self.binaries[b as usize];
        if exact {
            self.rules.blend_exact(blend, s, d)
        } else {
            self.rules
                .draw_texel(&shade, &self.maps, blend, [s; 4], [d; 4])[channel]
        }
    }

    /// The value of a node (0 for an input) from the values of its arguments.
    #[inline]
    pub(crate) fn apply(&self, node: &Node, arg: impl Fn(NodeId) -> u8) -> u8 {
        match *node {
            Node::Const(c) => c,
            Node::Input(_) => 0,
            Node::Table(t, x) => self.tables[t as usize][usize::from(arg(x))],
            Node::Blend(op, s, d) => self.rules.blend(op, arg(s), arg(d)),
            Node::Table2(t, s, d) => self.binary(t, arg(s), arg(d)),
            Node::Combine(c, ch, ins) => {
                let v = ins.map(&arg);
                self.combiners[usize::from(c)]
                    .eval([v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]])[usize::from(ch)]
            }
        }
    }

    /// Interns `node`, folded: a node of constants is its constant, and a node of one
    /// unknown value `x` that is a constant or `x` itself for every byte of `x` is that.
    fn node(&mut self, node: Node) -> NodeId {
        let args = node.args();
        let mut unknown = args.iter().copied().filter(|&a| self.constant(a).is_none());
        let first = unknown.next();
        let single = first.filter(|&x| unknown.all(|a| a == x));
        if !args.is_empty() && (first.is_none() || single.is_some()) {
            let at = |v: u8| self.apply(&node, |a| self.constant(a).unwrap_or(v));
            let c = at(0);
            match single {
                None => return self.intern(Node::Const(c)),
                Some(_) if (1..=255u8).all(|v| at(v) == c) => return self.intern(Node::Const(c)),
                Some(x) if (0..=255u8).all(|v| at(v) == v) => return x,
                Some(_) => {}
            }
        }
        self.intern(node)
    }

    fn intern(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = self.nodes.len() as NodeId;
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    fn binary_id(&mut self, binary: Binary) -> u32 {
        match self.binaries.iter().position(|b| *b == binary) {
            Some(k) => k as u32,
            None => {
                self.binaries.push(binary);
                self.binaries.len() as u32 - 1
            }
        }
    }

    fn table(&mut self, table: &[u8; 256], x: NodeId) -> NodeId {
        let next = self.tables.len() as u32;
        let id = match self.table_index.get(table) {
            Some(&id) => id,
            None => {
                self.tables.push(*table);
                self.table_index.insert(Box::new(*table), next);
                next
            }
        };
        self.node(Node::Table(id, x))
    }
}

/// A program's state, run step by step: the node of every channel of every texture
/// and of the framebuffer.
pub(crate) struct Eval {
    pub(crate) graph: Graph,
    /// Per texture, its channels (a texture not saved yet reads as black).
    pub(crate) textures: Vec<[NodeId; 4]>,
    /// The framebuffer's channels.
    pub(crate) fb: [NodeId; 4],
    deps: Vec<[u8; 4]>,
    /// Each draw's tables, once per distinct shade.
    shade_tables: Vec<(Shade, Box<[[u8; 256]; 4]>)>,
}

impl Eval {
    /// The state before `program`'s first step under `rules`: input channel `v` (of
    /// the program's inputs, in order) is the node `input(v)`, everything else black.
    pub(crate) fn new(
        program: &Program,
        rules: &Rules,
        mut input: impl FnMut(u16) -> Node,
    ) -> Eval {
        let mut graph = Graph {
            nodes: Vec::new(),
            index: HashMap::new(),
            tables: Vec::new(),
            table_index: HashMap::new(),
            binaries: Vec::new(),
            tables2: Vec::new(),
            maps: program.maps().to_vec(),
            combiners: program.combiners().to_vec(),
            rules: *rules,
            outputs: Vec::new(),
        };
        let zero = graph.intern(Node::Const(0));
        let mut textures = vec![[zero; 4]; program.textures().len()];
        for (p, t) in program.inputs().into_iter().enumerate() {
            textures[usize::from(t.0)] =
                std::array::from_fn(|c| graph.intern(input((4 * p + c) as u16)));
        }
        Eval {
            graph,
            textures,
            fb: [zero; 4],
            deps: program
                .combiners()
                .iter()
                .map(|c| c.dependencies())
                .collect(),
            shade_tables: Vec::new(),
        }
    }

    /// Runs one step.
    pub(crate) fn step(&mut self, step: &Step) {
        let d = match *step {
            Step::Clear(color) => {
                self.fb = color.map(|c| self.graph.intern(Node::Const(c)));
                return;
            }
            Step::Save(t) => {
                self.textures[usize::from(t.0)] = self.fb;
                return;
            }
            Step::Draw(d) => d,
        };
        let g = &mut self.graph;
        let zero = g.intern(Node::Const(0));
        let src = match d.src {
            Source::Texture(t) => self.textures[usize::from(t.0)],
            Source::Framebuffer => self.fb,
        };
        let before = self.fb;
        for c in (0..4).filter(|&c| d.mask.writes(c)) {
            let dst = before[c];
            let binary = |exact| Binary {
                shade: d.shade,
                blend: d.blend,
                channel: c,
                exact,
            };
            let value = match d.shade {
                Shade::Combine { combiner, tex1 } => {
                    let i = usize::from(combiner.0);
                    let t1 = tex1.map_or([zero; 4], |t| self.textures[usize::from(t.0)]);
                    let ins: [NodeId; 8] =
                        std::array::from_fn(|k| match (self.deps[i][c] >> k & 1 == 1, k < 4) {
                            (false, _) => zero,
                            (true, true) => src[k],
                            (true, false) => t1[k - 4],
                        });
                    g.node(Node::Combine(i as u16, c as u8, ins))
                }
                Shade::Copy => src[c],
                _ if g.rules.tabulates(&d.shade, d.blend) => {
                    let k = match self.shade_tables.iter().position(|(s, _)| *s == d.shade) {
                        Some(k) => k,
                        None => {
                            let t = Box::new(std::array::from_fn(|ch| {
                                std::array::from_fn(|v| {
                                    g.rules.shade_channel(&d.shade, &g.maps, ch, v as u8)
                                })
                            }));
                            self.shade_tables.push((d.shade, t));
                            self.shade_tables.len() - 1
                        }
                    };
                    g.table(&self.shade_tables[k].1[c], src[c])
                }
                _ => {
                    // An f32 source blended before it is stored: a function of both
                    // bytes.
                    let id = g.binary_id(binary(false));
                    self.fb[c] = g.node(Node::Table2(id, src[c], dst));
                    continue;
                }
            };
            self.fb[c] = match d.blend {
                Blend::Replace => value,
                op if g.rules.blends_bytes(op) && g.rules.blends_by_formula(op) => {
                    g.node(Node::Blend(op, value, dst))
                }
                _ => {
                    // An f32 blend that is no byte blend, or a measured modulate: the
                    // per-texel meaning of the draw, of the source as read (a copy) or
                    // of the exact byte a lookup or the combiners output.
                    let id = g.binary_id(binary(!matches!(d.shade, Shade::Copy)));
                    g.node(Node::Table2(id, value, dst))
                }
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pass::{lower, Recorder};

    /// The nodes of the framebuffer after `record`'s ops on one input `tex_a`.
    fn run(record: impl FnOnce(&mut Recorder<'_>, crate::pass::TexId)) -> (Graph, [NodeId; 4]) {
        let mut p = Program::new(4, 4);
        let a = p.input("tex_a");
        record(&mut Recorder::new(&mut p), a);
        let mut ev = Eval::new(&p, &Rules::LAVAPIPE, Node::Input);
        for step in lower(&p).steps {
            ev.step(&step);
        }
        (ev.graph, ev.fb)
    }

    #[test]
    fn what_the_rules_leave_unchanged_is_the_operand_and_known_bytes_fold() {
        // A modulate by 255 and an add of 0 leave the texture's own nodes.
        let (g, fb) = run(|r, a| {
            r.clear([255; 4])
                .blend(Blend::Modulate)
                .blendtex(a)
                .clear([0; 4])
                .blend(Blend::Add)
                .blendtex(a);
        });
        assert_eq!(
            fb.map(|id| g.nodes()[id as usize].clone()),
            [0, 1, 2, 3].map(Node::Input)
        );
        // A replace is its source, whatever was under it: nothing below it is live.
        let (g, fb) = run(|r, a| {
            r.clear([7; 4])
                .blend(Blend::Add)
                .blendtex(a)
                .blend(Blend::Replace)
                .blendtex(a);
        });
        assert_eq!(
            fb.map(|id| g.nodes()[id as usize].clone()),
            [0, 1, 2, 3].map(Node::Input)
        );
        // A transfer of a constant is the constant the rules compute.
        let (g, fb) = run(|r, _| {
            r.clear([100; 4]).set_pixel_transfer(0.5, 0.0).copy_pixels();
        });
        let half = Rules::LAVAPIPE.transfer(100, 0.5, 0.0);
        assert_eq!(fb.map(|id| g.constant(id)), [Some(half); 4]);
        // Two draws of one texture through one transfer are one node; a modulate of
        // two unknowns is a new one.
        let (g, fb) = run(|r, a| {
            r.set_pixel_transfer(0.5, 0.0)
                .draw_pixels(a)
                .blend(Blend::Modulate)
                .draw_pixels(a);
        });
        let Node::Blend(Blend::Modulate, s, d) = g.nodes()[fb[0] as usize] else {
            panic!("{:?}", g.nodes()[fb[0] as usize]);
        };
        assert_eq!(s, d);
        assert!(matches!(g.nodes()[s as usize], Node::Table(_, _)));
    }

    /// Every node the evaluator folds (or keeps) computes, for all 256 values of its
    /// one unknown input, what the soft machine computes: tables, every blend with a
    /// constant either side (among them `x - 254`, constant on every byte but one),
    /// the two-byte nodes of f32 sources, and combiner channels.
    #[test]
    fn folding_agrees_with_evaluation_on_every_value_of_the_unknown() {
        use crate::machine::{Machine, SoftMachine, Target};
        use crate::pass::combiner::{FinalCombiner, Input, Portion, Reg, Stage};
        use crate::pass::{ColorMask, Image, Op, Transfer};
        let image = Image::new(256, 1, (0..1024).map(|i| (i / 4) as u8).collect()).unwrap();
        let mut programs: Vec<Program> = Vec::new();
        for c in [0u8, 1, 127, 128, 254, 255] {
            for blend in Blend::ALL.into_iter().chain([Blend::Xor]) {
                for input_on_top in [true, false] {
                    let mut p = Program::new(256, 1);
                    let a = p.input("a");
                    let k = p.texture("k");
                    p.push(Op::Clear { color: [c; 4] });
                    p.push(Op::Save { dst: k });
                    let (under, over) = if input_on_top { (k, a) } else { (a, k) };
                    p.push(Op::plain(under));
                    p.push(Op::Draw {
                        src: over,
                        transfer: Transfer::IDENTITY,
                        map: None,
                        blend,
                        mask: ColorMask::ALL,
                    });
                    programs.push(p);
                }
            }
        }
        // Tables (a transfer), and a transfer blended, which is a two-byte node of an
        // f32 source under the softpipe rules.
        for (scale, bias, blend) in [
            (0.5, 0.0, Blend::Replace),
            (1.0, 0.5 / 255.0, Blend::Modulate),
            (0.3, 0.37, Blend::Add),
        ] {
            let mut p = Program::new(256, 1);
            let a = p.input("a");
            p.push(Op::Clear { color: [200; 4] });
            p.push(Op::Draw {
                src: a,
                transfer: Transfer::uniform(scale, bias),
                map: None,
                blend,
                mask: ColorMask::ALL,
            });
            programs.push(p);
        }
        // A combiner channel of one texture: its product with itself.
        let mut p = Program::new(256, 1);
        let a = p.input("a");
        let c = p.combiner(Combiner {
            packed: false,
            stages: vec![Stage {
                rgb: Portion::product(
                    Input::rgb(Reg::Texture0),
                    Input::rgb(Reg::Texture0),
                    Reg::Spare0,
                ),
                alpha: Portion::product(
                    Input::alpha(Reg::Texture0),
                    Input::one_alpha(),
                    Reg::Spare0,
                ),
                constants: None,
            }],
            final_combiner: FinalCombiner::passing(Reg::Spare0),
            ..Combiner::default()
        });
        p.push(Op::Combine {
            tex0: a,
            tex1: None,
            combiner: c,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        });
        programs.push(p);
        for rules in [Rules::LAVAPIPE, Rules::SOFTPIPE, Rules::HALF_UP] {
            for p in &programs {
                let g = Graph::build(p, &rules, |v| v);
                let mut soft = SoftMachine::with_rules(rules);
                soft.run(p, &[&image]).unwrap();
                let want = soft.read(Target::Framebuffer).unwrap().into_rgba();
                for x in 0..=255u8 {
                    let mut value = vec![0u8; g.nodes().len()];
                    for (i, n) in g.nodes().iter().enumerate() {
                        value[i] = match n {
                            // Every channel of the one input holds x.
                            Node::Input(_) => x,
                            n => g.apply(n, |a| value[a as usize]),
                        };
                    }
                    for ch in 0..4 {
                        let got = value[g.outputs[0][ch] as usize];
                        let w = want[4 * usize::from(x) + ch];
                        assert_eq!(got, w, "{rules}: input {x} channel {ch}\n{}", p.listing());
                    }
                }
            }
        }
    }
}
