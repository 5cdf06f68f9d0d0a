//! The fused CPU machine over points in any order: one value of a plan, for codes
//! that a caller gives tile by tile ([`PointBatch`]), on one thread and the lanes.
//! The plan's vars are the codes' axes, so no input image is made and nothing is
//! planned per call.

use super::fused::{chains, Chain, Fill, Pool, Prepared, Tile, TILE};
use super::lanes::{Kernel, LaneOp, Lanes};
use super::COMBINE_TABLE_TEXELS;
use crate::pass::fuse::{Data, FusedProgram, Ref};

/// Where a batch's codes come from: [`CodeSource::fill`] writes the three axes' codes
/// of points `start..start + n` (n <= [`TILE`]), one plane per axis. Inlined into the
/// function compiled for the lanes, so a conversion's loop is compiled for them.
pub(crate) trait CodeSource {
    /// The codes of points `start..start + planes[a].len()`, axis `a` into `planes[a]`.
    fn fill(&self, start: usize, planes: [&mut [u8]; 3]);
}

/// One value of a plan over points ([`PointBatch::run`]): its tables, made once, and
/// the register files of earlier runs.
#[derive(Debug)]
pub(crate) struct PointBatch {
    prepared: Prepared,
    chains: Vec<Option<Chain>>,
    live: Vec<bool>,
    /// Per var slot, the code axis it holds.
    axes: Vec<u8>,
    root: Ref,
    lanes: Lanes,
    pool: Pool,
}

impl PointBatch {
    /// The value `root` of `plan` on `data`, the plan's input channel `v` holding code
    /// axis `axis[v]`, on `lanes`; `large` where runs are many points (its combiner
    /// channels are then tabled, which costs up to 65 536 evaluations each).
    pub(crate) fn new(
        plan: &FusedProgram,
        data: Data,
        (root, axis): (Ref, &[u8]),
        lanes: Lanes,
        large: bool,
    ) -> PointBatch {
        let texels = if large { COMBINE_TABLE_TEXELS } else { TILE };
        let prepared = Prepared::for_roots(plan, data, texels, Some(&[root]));
        let mut live = prepared.live.clone();
        let lanes = lanes.or_below();
        // As the slices' XY pass: chains on the lanes, each product its own loop
        // without them.
        let chains = match lanes {
            Lanes::Scalar => Vec::new(),
            _ => chains(plan, &prepared, &mut live),
        };
        let axes = plan
            .vars()
            .iter()
            .map(|&v| axis.get(usize::from(v)).copied().unwrap_or(0))
            .collect();
        PointBatch {
            prepared,
            chains,
            live,
            axes,
            root,
            lanes,
            pool: Pool::default(),
        }
    }

    /// The value at each point of `codes` into `out` (as long as `codes`), tile by
    /// tile: the tile's codes into the var registers, then the live instructions.
    pub(crate) fn run(&self, plan: &FusedProgram, codes: &impl CodeSource, out: &mut [u8]) {
        self.lanes.run(PointTiles {
            plan,
            batch: self,
            codes,
            out,
        });
    }
}

/// [`PointBatch::run`]'s work, as one [`LaneOp`].
struct PointTiles<'a, S> {
    plan: &'a FusedProgram,
    batch: &'a PointBatch,
    codes: &'a S,
    out: &'a mut [u8],
}

impl<S: CodeSource> LaneOp for PointTiles<'_, S> {
    type Output = ();

    #[inline(always)]
    fn run(self, kernel: Kernel) {
        let batch = self.batch;
        let regs = batch.pool.take();
        let mut tile = Tile::new(self.plan, &batch.prepared, (&batch.chains, regs), kernel);
        let root = tile.slot(batch.root);
        let no_load = vec![false; batch.axes.len()];
        let mut planes = vec![0u8; 3 * TILE];
        for (k, out) in self.out.chunks_mut(TILE).enumerate() {
            let n = out.len();
            {
                let (s, rest) = planes.split_at_mut(TILE);
                let (t, r) = rest.split_at_mut(TILE);
                self.codes
                    .fill(k * TILE, [&mut s[..n], &mut t[..n], &mut r[..n]]);
            }
            let prefill: Vec<(usize, Fill<'_>)> = batch
                .axes
                .iter()
                .enumerate()
                .map(|(slot, &a)| {
                    let at = usize::from(a) * TILE;
                    (slot, Fill::Row(&planes[at..at + n]))
                })
                .collect();
            tile.run((&[], 0, n), (&no_load, &batch.live), &prefill, &mut []);
            out.copy_from_slice(tile.reg(root, n));
        }
        batch.pool.give(tile.regs);
    }
}
