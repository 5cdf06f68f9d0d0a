//! The probe of an adapter: see [`Probe`].

use super::context::{extent, Context, FORMAT};
use super::machine::{begin_pass, FactsFrom, GpuMachine, GpuOptions, PassGrouping};
use super::probed::{Facts, Probe, ProbePart};
use super::shaders;
use crate::machine::{Machine, Target};
use crate::pass::{Blend, ColorMask, Image, Op, PixelMap, Program, TexId, Transfer};
use crate::rules::{
    BlendSource, Modulate, ModulateTable, Read, ReadTable, Round, Rules, Store, Thresholds,
};
use crate::GpuError;
use crate::Result;
use std::time::Instant;

/// Channel offsets of the probe's byte rows, so that a channel mix-up shows.
const OFFSETS: [usize; 4] = [0, 85, 170, 37];

/// A `256 x 1` image whose channel `c` runs through every byte, offset by `OFFSETS[c]`.
fn byte_row() -> Image {
    let rgba = (0..256)
        .flat_map(|i| OFFSETS.map(|o| ((i + o) % 256) as u8))
        .collect();
    Image::new(256, 1, rgba).expect("256 texels of 4 bytes")
}

/// Every (source, destination) byte pair: texel (x, y) of a 256x256 image has source x
/// and destination y in R; the other channels are permuted so channels cannot mix.
pub(crate) fn byte_pairs() -> (Image, Image) {
    let (mut s, mut d) = (Vec::new(), Vec::new());
    for y in 0..256u32 {
        for x in 0..256u32 {
            s.extend([x, 255 - x, (x + 77) % 256, (x * 7) % 256].map(|v| v as u8));
            d.extend([y, (y + 128) % 256, 255 - y, (y * 3) % 256].map(|v| v as u8));
        }
    }
    (
        Image::new(256, 256, s).expect("65 536 texels"),
        Image::new(256, 256, d).expect("65 536 texels"),
    )
}

/// Compares each candidate with the measured cases: `wrong(candidate)` is the number
/// of cases it gets wrong and the first of them, described.
struct Matcher {
    parts: Vec<ProbePart>,
    differences: Vec<String>,
    /// Whether candidates are tried at all (with `false`, every part that has a
    /// measured form is measured).
    candidates: bool,
}

impl Matcher {
    /// [`Matcher::part`], but where no candidate agrees (or candidates are off) the
    /// part's `measure` gives the rule, recorded as measured; a measurement that is no
    /// function of its inputs is a difference.
    fn part_or_measured<T: Copy>(
        &mut self,
        name: &'static str,
        cases: usize,
        candidates: &[(&'static str, T)],
        wrong: impl Fn(T) -> (usize, String),
        measure: impl FnOnce() -> Result<std::result::Result<T, String>>,
    ) -> Result<Option<T>> {
        let tried = match self.candidates {
            true => candidates,
            false => &[],
        };
        let differences = self.differences.len();
        if let Some(found) = self.part(name, cases, tried, wrong) {
            return Ok(Some(found));
        }
        // Where a measured rule serves, the candidates' misses are no difference.
        self.differences.truncate(differences);
        let part = self.parts.last_mut().expect("pushed");
        match measure()? {
            Ok(rule) => {
                part.rule = "measured";
                part.measured = true;
                Ok(Some(rule))
            }
            Err(why) => {
                part.rule = "none";
                self.differences
                    .push(format!("{name}: not a function of its inputs: {why}"));
                Ok(None)
            }
        }
    }

    /// The first candidate that agrees with every case, recorded as the part's rule
    /// (`none` where none does, with the closest one's misses as a difference).
    fn part<T: Copy>(
        &mut self,
        name: &'static str,
        cases: usize,
        candidates: &[(&'static str, T)],
        wrong: impl Fn(T) -> (usize, String),
    ) -> Option<T> {
        let results: Vec<_> = candidates.iter().map(|&(n, c)| (n, c, wrong(c))).collect();
        let matched: Vec<&'static str> = results
            .iter()
            .filter(|r| r.2 .0 == 0)
            .map(|r| r.0)
            .collect();
        self.parts.push(ProbePart {
            name,
            cases,
            rule: matched.first().copied().unwrap_or("none"),
            matched,
            measured: false,
        });
        if let Some(r) = results.iter().find(|r| r.2 .0 == 0) {
            return Some(r.1);
        }
        let best = results.iter().min_by_key(|r| r.2 .0);
        if let Some((n, _, (count, example))) = best {
            self.differences.push(format!(
                "{name}: no candidate matches all {cases} cases; the closest, {n}, differs on {count} (first: {example})"
            ));
        }
        None
    }
}

/// The facts of the probe's own machines: their grouping is explicit, and the
/// second texture is what a part measures.
const MEASURING: Facts = Facts {
    merge_draws: true,
    second_texture: true,
};

/// What the probe asks of an adapter, one measurement a call: [`Context`] answers on
/// its device, through the multipass machine and `shaders/probe.wgsl`; a test can
/// answer as a hypothetical adapter would, to see what rules [`probe_target`] builds.
pub trait ProbeTarget {
    /// The adapter's name and its backend.
    fn adapter(&self) -> (String, String);
    /// The bits of the f32 that each byte of `row` reads as, channel by channel.
    fn read_bits(&mut self, row: &Image) -> Result<Vec<u32>>;
    /// The byte stored for each value output by a fragment shader.
    fn store(&mut self, values: &[f32]) -> Result<Vec<u8>>;
    /// The PixelMap index that the lookup shader computes for each value.
    fn map_index(&mut self, values: &[f32]) -> Result<Vec<u8>>;
    /// `row` drawn through each transfer (and `map`, if any), each saved: the bytes.
    fn transfers(
        &mut self,
        row: &Image,
        transfers: &[Transfer],
        map: Option<&PixelMap>,
    ) -> Result<Vec<Image>>;
    /// `dst` drawn plainly, then `src` blended onto it, once per blend: the bytes.
    fn blends(&mut self, src: &Image, dst: &Image, blends: &[Blend]) -> Result<Vec<Image>>;
    /// `row` modulated twice onto a framebuffer cleared to `under`, both draws in one
    /// render pass, or each in a pass of its own (`apart`).
    fn modulate_chain(&mut self, row: &Image, under: u8, apart: bool) -> Result<Image>;
    /// `row` through `transfer`, blended by `blend` onto a framebuffer cleared to
    /// `under` (in a pass of its own where `apart`).
    fn blend_over(
        &mut self,
        row: &Image,
        draw: (Transfer, Blend),
        under: [u8; 4],
        apart: bool,
    ) -> Result<Image>;
    /// A 1x1 framebuffer cleared to each colour: the bytes stored.
    fn clears(&mut self, colors: &[[u8; 4]]) -> Result<Vec<[u8; 4]>>;
    /// Whether a pipeline reads its second texture through its own binding.
    fn second_texture(&mut self) -> Result<bool>;
}

/// The probe's questions answered on a device.
struct OnDevice<'a> {
    ctx: &'a Context,
    merged: GpuMachine,
    apart: GpuMachine,
}

impl OnDevice<'_> {
    fn machine(&mut self, apart: bool) -> &mut GpuMachine {
        match apart {
            true => &mut self.apart,
            false => &mut self.merged,
        }
    }
}

impl ProbeTarget for OnDevice<'_> {
    fn adapter(&self) -> (String, String) {
        (
            self.ctx.adapter_name().to_owned(),
            self.ctx.backend().to_owned(),
        )
    }
    fn read_bits(&mut self, row: &Image) -> Result<Vec<u32>> {
        read_bits(self.ctx, row)
    }
    fn store(&mut self, values: &[f32]) -> Result<Vec<u8>> {
        store_bytes(self.ctx, values, "fs_store")
    }
    fn map_index(&mut self, values: &[f32]) -> Result<Vec<u8>> {
        store_bytes(self.ctx, values, "fs_index")
    }
    fn transfers(
        &mut self,
        row: &Image,
        transfers: &[Transfer],
        map: Option<&PixelMap>,
    ) -> Result<Vec<Image>> {
        run_transfers(&mut self.merged, row, transfers, map.cloned())
    }
    fn blends(&mut self, src: &Image, dst: &Image, blends: &[Blend]) -> Result<Vec<Image>> {
        run_blends(&mut self.merged, src, dst, blends)
    }
    fn modulate_chain(&mut self, row: &Image, under: u8, apart: bool) -> Result<Image> {
        run_modulate_chain(self.machine(apart), row, under)
    }
    fn blend_over(
        &mut self,
        row: &Image,
        (transfer, blend): (Transfer, Blend),
        under: [u8; 4],
        apart: bool,
    ) -> Result<Image> {
        run_blend_over(self.machine(apart), row, transfer, blend, under)
    }
    fn clears(&mut self, colors: &[[u8; 4]]) -> Result<Vec<[u8; 4]>> {
        run_clears(&mut self.merged, colors)
    }
    fn second_texture(&mut self) -> Result<bool> {
        second_texture(&mut self.merged)
    }
}

impl Context {
    /// The rules of this adapter, measured by [`Context::probe_fresh`] on the first
    /// call and kept (or those given to [`Context::use_probe`]).
    pub fn probe(&self) -> Result<Probe> {
        self.check_device()?;
        // Held while probing: threads that ask at once wait for the one probe. A probe
        // that panicked left no result (it is stored only once complete), so the next
        // call probes again.
        let mut cached = self
            .probe
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(p) = cached.0.as_ref() {
            return Ok(p.clone());
        }
        cached.1 += 1;
        let p = self.probe_fresh()?;
        cached.0 = Some(p.clone());
        Ok(p)
    }

    /// Takes `probe` as this adapter's probe from now on, instead of measuring: a
    /// probe kept from an earlier run of the same adapter and driver (it costs a few
    /// dozen draws at start-up), or a test's stand-in.
    pub fn use_probe(&self, probe: Probe) {
        let mut cached = self
            .probe
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        cached.0 = Some(probe);
    }

    /// The soft machine that is this adapter's twin: the rules
    /// [`Context::probe`] matched or measured on it (probed once
    /// per context). [`GpuError::UnmatchedRules`] if some part has neither, with what
    /// differed.
    pub fn twin(&self) -> Result<crate::machine::SoftMachine> {
        Ok(crate::machine::SoftMachine::with_rules(
            self.probe()?.rules()?,
        ))
    }

    /// How many times this context (and its clones) ran the probe: 1 once probed,
    /// however many threads asked.
    pub fn probes_run(&self) -> u32 {
        self.probe
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .1
    }
}

impl GpuMachine {
    /// A machine with the default options.
    pub fn new(ctx: &Context) -> Result<Self> {
        Self::with_options(ctx, GpuOptions::default())
    }

    /// A machine with the given options. What it needs to know of the adapter
    /// (whether draws share a pass, whether a second texture binds) it takes from
    /// [`Context::probe`] when a run first needs it.
    ///
    /// On 8-bit framebuffers the machine's bytes are the adapter's own arithmetic, so
    /// the crate vouches for them only where the probe found the adapter's rules (a
    /// soft twin computes the same bytes): where it did not,
    /// [`GpuError::Unverified`] unless [`GpuOptions::unverified`] opts in.
    pub fn with_options(ctx: &Context, options: GpuOptions) -> Result<Self> {
        if options.precision == crate::rules::Precision::Unorm8 && !options.unverified {
            let probe = ctx.probe()?;
            if probe.rules.is_none() {
                return Err(GpuError::Unverified {
                    adapter: probe.adapter.clone(),
                    differences: probe.differences.join("; "),
                }
                .into());
            }
        }
        Self::with_facts(
            ctx,
            options,
            FactsFrom::Probe(|ctx| Ok(ctx.probe()?.facts())),
        )
    }
}

impl Context {
    /// Measures the rules of this adapter anew (see [`Probe`]), a few dozen small draws
    /// and readbacks, without keeping them: [`Context::probe`] measures once and keeps.
    pub fn probe_fresh(&self) -> Result<Probe> {
        probe_target(&mut on_device(self)?, true)
    }

    /// [`Context::probe_fresh`] with the candidates ignored: every part that has a
    /// measured form (read, store, map index, modulate) is measured, as on an adapter
    /// that matches no named set. On an adapter that does, these rules give the named
    /// set's bytes.
    pub fn probe_measured(&self) -> Result<Probe> {
        probe_target(&mut on_device(self)?, false)
    }
}

fn on_device(ctx: &Context) -> Result<OnDevice<'_>> {
    let machine = |grouping| {
        let options = GpuOptions {
            grouping,
            unverified: true,
            ..GpuOptions::default()
        };
        GpuMachine::with_facts(ctx, options, FactsFrom::Known(MEASURING))
    };
    Ok(OnDevice {
        ctx,
        merged: machine(PassGrouping::Merged)?,
        apart: machine(PassGrouping::OnePerOp)?,
    })
}

/// The probe of [`Context::probe`] on any [`ProbeTarget`]: each part matched against
/// its candidates (where `candidates`), else measured where it has a measured form.
pub fn probe_target(target: &mut dyn ProbeTarget, candidates: bool) -> Result<Probe> {
    let start = Instant::now();
    let mut p = Probing {
        target,
        m: Matcher {
            parts: Vec::new(),
            differences: Vec::new(),
            candidates,
        },
        row: byte_row(),
        inexact: Vec::new(),
    };
    let read = p.read()?;
    let store = p.store()?;
    let base = Rules {
        read: read.unwrap_or(Read::Exact),
        store: store.unwrap_or(Store::HalfEven),
        ..Rules::EXACT
    };
    let fused = p.fused(&base)?;
    let base = Rules {
        fused: fused.unwrap_or(false),
        ..base
    };
    let map_index = p.map_index(&base)?;
    let modulate = p.blends(&base)?;
    let base = Rules {
        map_index: map_index.unwrap_or(Round::HalfEven),
        modulate: modulate.unwrap_or(Modulate::Nearest),
        ..base
    };
    let merge_draws = p.merge_draws(&base)?;
    let blend_source = p.blend_source(&base, merge_draws == Some(false))?;
    p.clears()?;
    let rules = match (
        read,
        store,
        fused,
        map_index,
        modulate,
        blend_source,
        merge_draws,
    ) {
        (
            Some(read),
            Some(store),
            Some(fused),
            Some(map_index),
            Some(modulate),
            Some(blend_source),
            Some(merge_draws),
        ) if p.m.differences.is_empty() => Some(Rules {
            read,
            store,
            map_index,
            blend_source,
            modulate,
            fused,
            merge_draws,
        }),
        _ => None,
    };
    let second_texture = p.target.second_texture()?;
    let (adapter, backend) = p.target.adapter();
    Ok(Probe {
        adapter,
        backend,
        second_texture,
        inexact_bytes: p.inexact,
        rules,
        parts: p.m.parts,
        differences: p.m.differences,
        millis: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// A probe under way: the target, what the parts found, the byte row they draw.
struct Probing<'a> {
    target: &'a mut dyn ProbeTarget,
    m: Matcher,
    row: Image,
    /// What the fused GPU machine would not compute exactly ([`Probe::inexact_bytes`]).
    inexact: Vec<String>,
}

/// Where two measurements of the same cases differ: the first few, described.
fn repeat_differs<T: PartialEq + std::fmt::Debug>(what: &str, a: &[T], b: &[T]) -> Option<String> {
    let cases: Vec<String> = a
        .iter()
        .zip(b)
        .enumerate()
        .filter(|(_, (x, y))| x != y)
        .take(4)
        .map(|(i, (x, y))| format!("{what} case {i}: {x:?}, then {y:?}"))
        .collect();
    (!cases.is_empty() || a.len() != b.len()).then(|| cases.join("; "))
}

impl Probing<'_> {
    /// Part 1: Reads: every byte in every channel, twice.
    fn read(&mut self) -> Result<Option<Read>> {
        let row = &self.row;
        let seen = self.target.read_bits(row)?;
        let again = self.target.read_bits(row)?;
        // Every byte, in each of the four channels it is drawn in.
        for (&c, &bits) in row.rgba().iter().zip(&seen) {
            let v = f32::from_bits(bits);
            if !((v * 255.0).round() == f32::from(c)) && self.inexact.len() < 4 {
                self.inexact.push(format!("byte {c} reads as {v:e}"));
            }
        }
        let candidates = [("reciprocal", Read::Reciprocal), ("exact", Read::Exact)];
        self.m.part_or_measured(
            "read",
            seen.len(),
            &candidates,
            |read| {
                let r = Rules {
                    read,
                    ..Rules::EXACT
                };
                first_wrong(row.rgba().iter().zip(&seen), |(&c, &bits)| {
                    (r.read(c).to_bits() != bits)
                        .then(|| format!("byte {c} read as {}", f32::from_bits(bits)))
                })
            },
            || {
                if let Some(why) = repeat_differs("read", &seen, &again) {
                    return Ok(Err(why));
                }
                let mut bits = [None; 256];
                for (&c, &b) in row.rgba().iter().zip(&seen) {
                    match bits[usize::from(c)].replace(b) {
                        Some(before) if before != b => {
                            return Ok(Err(format!(
                                "byte {c} read as {} in one channel and {} in another",
                                f32::from_bits(before),
                                f32::from_bits(b)
                            )))
                        }
                        _ => {}
                    }
                }
                Ok(Ok(Read::Measured(ReadTable::measured(
                    bits.map(|b| b.unwrap_or(0)),
                ))))
            },
        )
    }

    /// Part 2: Stores: the chosen values, twice; measured as the least value of each byte,
    /// by bisection on the adapter, checked against the chosen values.
    fn store(&mut self) -> Result<Option<Store>> {
        let values = store_values();
        let stored = self.target.store(&values)?;
        let again = self.target.store(&values)?;
        for (&v, &b) in values.iter().zip(&stored) {
            // `n / 255` (either rounding of it), which the fused shader outputs.
            let n = (v * 255.0).round();
            if (0.0..=1.0).contains(&v)
                && (f64::from(v) * 255.0 - f64::from(n)).abs() < 1e-4
                && f32::from(b) != n
                && self.inexact.len() < 8
            {
                self.inexact.push(format!("{v:e} = {n} / 255 stores {b}"));
            }
        }
        let candidates = [
            ("half-even", Store::HalfEven),
            ("half-up", Store::HalfUp),
            ("fp16-toward-zero", Store::Fp16TowardZero),
        ];
        let target = &mut *self.target;
        self.m.part_or_measured(
            "store",
            values.len(),
            &candidates,
            |store| {
                let r = Rules {
                    store,
                    ..Rules::EXACT
                };
                first_wrong(values.iter().zip(&stored), |(&v, &b)| {
                    (r.store(v) != b).then(|| format!("{v:e} = {} LSB stored {b}", v * 255.0))
                })
            },
            || {
                if let Some(why) = repeat_differs("store", &stored, &again) {
                    return Ok(Err(why));
                }
                let t = Thresholds::measured(Thresholds::bisect(|v| target.store(v))?);
                let r = Rules {
                    store: Store::Measured(t),
                    ..Rules::EXACT
                };
                Ok(
                    match first_wrong(values.iter().zip(&stored), |(&v, &b)| {
                        (r.store(v) != b).then(|| format!("{v:e} stored {b}, not {}", r.store(v)))
                    }) {
                        (0, _) => Ok(Store::Measured(t)),
                        (n, first) => Err(format!(
                            "{n} values stored against the order of their bytes (first: {first})"
                        )),
                    },
                )
            },
        )
    }

    /// Part 3: Fusion of the transfer's multiply and add.
    fn fused(&mut self, base: &Rules) -> Result<Option<bool>> {
        let transfers = fusion_cases(base);
        let row = &self.row;
        let drawn = self.target.transfers(row, &transfers, None)?;
        Ok(self.m.part(
            "fused",
            drawn.len() * row.rgba().len(),
            &[("unfused", false), ("fused", true)],
            |fused| {
                let r = Rules { fused, ..*base };
                first_wrong(
                    transfer_cases(row, &transfers, &drawn),
                    |(c, t, ch, got)| {
                        let want = r.transfer(c, t.scale[ch], t.bias[ch]);
                        (want != got).then(|| {
                            format!(
                                "byte {c} * {:e} + {:e} stored {got}, not {want}",
                                t.scale[ch], t.bias[ch]
                            )
                        })
                    },
                )
            },
        ))
    }

    /// Part 4: The PixelMap index, through an identity table; measured as the least value
    /// of each index, by bisection of the lookup shader's index on the adapter,
    /// checked against the lookups.
    fn map_index(&mut self, base: &Rules) -> Result<Option<Round>> {
        let transfers = tie_transfers();
        let identity: Vec<u8> = (0..=255).collect();
        let map = PixelMap::luminance(&identity)?;
        let row = &self.row;
        let looked = self.target.transfers(row, &transfers, Some(&map))?;
        let wrong = |map_index| {
            let r = Rules { map_index, ..*base };
            first_wrong(
                transfer_cases(row, &transfers, &looked),
                |(c, t, ch, got)| {
                    let want = r.map_index(r.transfer_value(c, t.scale[ch], t.bias[ch]));
                    (want != got).then(|| {
                        format!(
                            "byte {c} * {:e} + {:e} indexed {got}, not {want}",
                            t.scale[ch], t.bias[ch]
                        )
                    })
                },
            )
        };
        let target = &mut *self.target;
        self.m.part_or_measured(
            "map index",
            looked.len() * row.rgba().len(),
            &[("half-even", Round::HalfEven), ("half-up", Round::HalfUp)],
            wrong,
            || {
                let measured = Round::Measured(Thresholds::measured(Thresholds::bisect(|v| {
                    target.map_index(v)
                })?));
                Ok(match wrong(measured) {
                    (0, _) => Ok(measured),
                    (n, first) => Err(format!(
                        "{n} lookups differ from the index of their value (first: {first})"
                    )),
                })
            },
        )
    }

    /// Part 5: Blends on every byte pair: each pair four times (once a channel, at other
    /// texels), then the modulates again in a program of their own, in the other
    /// order. The modulate is measured as its tables where no formula matches.
    fn blends(&mut self, base: &Rules) -> Result<Option<Modulate>> {
        let (src, dst) = byte_pairs();
        let blends = [
            Blend::Add,
            Blend::Subtract,
            Blend::ReverseSubtract,
            Blend::Modulate,
            Blend::ModulateInverse,
        ];
        let blended = self.target.blends(&src, &dst, &blends)?;
        let mut again =
            self.target
                .blends(&src, &dst, &[Blend::ModulateInverse, Blend::Modulate])?;
        again.reverse();
        let pairs = |range: std::ops::Range<usize>| {
            let blended = &blended;
            let (src, dst) = (&src, &dst);
            range.flat_map(move |b| {
                src.rgba()
                    .iter()
                    .zip(dst.rgba())
                    .zip(blended[b].rgba())
                    .map(move |((&s, &d), &o)| (blends[b], s, d, o))
            })
        };
        let cases = src.rgba().len();
        self.m
            .part("add and subtract", 3 * cases, &[("saturating", ())], |()| {
                first_wrong(pairs(0..3), |(b, s, d, o)| {
                    let want = Rules::EXACT.blend(b, s, d);
                    (want != o).then(|| format!("{b:?} of {s} onto {d} gave {o}, not {want}"))
                })
            });
        let candidates = [
            ("llvmpipe", Modulate::Llvmpipe),
            ("nearest", Modulate::Nearest),
            ("floor", Modulate::Floor),
        ];
        self.m.part_or_measured(
            "modulate",
            2 * cases,
            &candidates,
            |modulate| {
                let r = Rules { modulate, ..*base };
                first_wrong(pairs(3..5), |(b, s, d, o)| {
                    let want = r.blend(b, s, d);
                    (want != o).then(|| format!("{b:?} of {s} onto {d} gave {o}, not {want}"))
                })
            },
            || {
                let (a, b) = (&blended[3..5], &again[..]);
                let (a, b): (Vec<&[u8]>, Vec<&[u8]>) = (
                    a.iter().map(Image::rgba).collect(),
                    b.iter().map(Image::rgba).collect(),
                );
                if let Some(why) = repeat_differs("modulate", &a.concat(), &b.concat()) {
                    return Ok(Err(format!("a second program gave other bytes: {why}")));
                }
                let mut tables = [vec![None; 1 << 16], vec![None; 1 << 16]];
                for (_, s, d, o) in pairs(3..4) {
                    tables[0][usize::from(s) << 8 | usize::from(d)].get_or_insert(o);
                }
                for (_, s, d, o) in pairs(4..5) {
                    tables[1][usize::from(s) << 8 | usize::from(d)].get_or_insert(o);
                }
                let t = ModulateTable::of(
                    |s, d| tables[0][usize::from(s) << 8 | usize::from(d)].unwrap_or(0),
                    |s, d| tables[1][usize::from(s) << 8 | usize::from(d)].unwrap_or(0),
                );
                let r = Rules {
                    modulate: Modulate::Measured(t),
                    ..*base
                };
                Ok(
                    match first_wrong(pairs(3..5), |(b, s, d, o)| {
                        let want = r.blend(b, s, d);
                        (want != o).then(|| {
                            format!(
                                "{b:?} of {s} onto {d} gave {o} at one texel and {want} at another"
                            )
                        })
                    }) {
                        (0, _) => Ok(Modulate::Measured(t)),
                        (_, first) => Err(first),
                    },
                )
            },
        )
    }

    /// Part 6: Whether draws in one render pass meet an 8-bit framebuffer: two modulates
    /// of every byte onto 215 in one pass, then in a pass each.
    fn merge_draws(&mut self, base: &Rules) -> Result<Option<bool>> {
        let row = &self.row;
        let want: Vec<u8> = row
            .rgba()
            .iter()
            .map(|&c| base.blend(Blend::Modulate, c, base.blend(Blend::Modulate, c, 215)))
            .collect();
        let in_one = self.target.modulate_chain(row, 215, false)?;
        let quantized = |got: &Image| {
            first_wrong(
                row.rgba().iter().zip(got.rgba()).zip(&want),
                |((&c, &o), &w)| {
                    (o != w).then(|| format!("{c} modulated twice onto 215 gave {o}, not {w}"))
                },
            )
        };
        let one_pass = quantized(&in_one);
        let merge_draws = self.m.part(
            "draws in one pass",
            want.len(),
            &[
                ("8-bit between draws", true),
                ("wider between draws", false),
            ],
            |merge| match (merge, one_pass.0) {
                (true, _) => one_pass.clone(),
                (false, 0) => (want.len(), "every product was rounded to 8 bits".into()),
                (false, _) => (0, String::new()),
            },
        );
        let in_each = self.target.modulate_chain(row, 215, true)?;
        self.m.part(
            "draws in passes of their own",
            want.len(),
            &[("8-bit between passes", ())],
            |()| quantized(&in_each),
        );
        Ok(merge_draws)
    }

    /// Part 7: What the blend combines: transferred sources between bytes, blended, each
    /// draw in a pass of its own where draws cannot share one.
    fn blend_source(&mut self, base: &Rules, apart: bool) -> Result<Option<BlendSource>> {
        let between = [Transfer::uniform(0.75, 0.1), Transfer::uniform(0.3, 0.37)];
        let blends = [
            Blend::Add,
            Blend::Subtract,
            Blend::ReverseSubtract,
            Blend::Modulate,
            Blend::ModulateInverse,
        ];
        let under = [200u8, 10, 128, 77];
        let mut sourced = Vec::new();
        for &t in &between {
            for b in blends {
                let img = self.target.blend_over(&self.row, (t, b), under, apart)?;
                sourced.push((t, b, img));
            }
        }
        let row = &self.row;
        Ok(self.m.part(
            "blend source",
            sourced.len() * row.rgba().len(),
            &[("byte", BlendSource::Byte), ("float", BlendSource::Float)],
            |blend_source| {
                let r = Rules {
                    blend_source,
                    ..*base
                };
                let shade = |t| crate::pass::Shade::Transfer(t);
                first_wrong(
                    sourced.iter().flat_map(|(t, b, img)| {
                        row.rgba()
                            .chunks_exact(4)
                            .zip(img.rgba().chunks_exact(4))
                            .map(move |(s, o)| (*t, *b, [s[0], s[1], s[2], s[3]], [o[0], o[1], o[2], o[3]]))
                    }),
                    |(t, b, s, o)| {
                        let want = r.draw_texel(&shade(t), &[], b, s, under);
                        (want != o).then(|| format!("{b:?} of {s:?} through {t:?} onto {under:?} gave {o:?}, not {want:?}"))
                    },
                )
            },
        ))
    }

    /// Part 8: Clears.
    fn clears(&mut self) -> Result<()> {
        let colors: Vec<[u8; 4]> = [0u8, 1, 127, 128, 254, 255, 63, 192]
            .into_iter()
            .map(|base| {
                [
                    base,
                    base.wrapping_add(37),
                    base.wrapping_add(101),
                    255 - base,
                ]
            })
            .collect();
        let cleared = self.target.clears(&colors)?;
        self.m
            .part("clear", 4 * colors.len(), &[("exact", ())], |()| {
                first_wrong(colors.iter().zip(&cleared), |(want, got)| {
                    (want != got).then(|| format!("clear {want:?} stored {got:?}"))
                })
            });
        Ok(())
    }
}

/// Whether a register-combiner draw reads texture 1's own texels: texture 0 holds 10,
/// texture 1 holds 200 and the combiners output texture 1.
fn second_texture(gpu: &mut GpuMachine) -> Result<bool> {
    use crate::pass::combiner::{Combiner, FinalCombiner, Input, Portion, Reg, Stage};
    let mut p = Program::new(4, 1);
    let a = p.input("texture 0");
    let b = p.input("texture 1");
    let c = p.combiner(Combiner {
        packed: false,
        stages: vec![Stage {
            rgb: Portion::product(Input::rgb(Reg::Texture1), Input::ONE, Reg::Spare0),
            alpha: Portion::product(Input::alpha(Reg::Texture1), Input::one_alpha(), Reg::Spare0),
            constants: None,
        }],
        final_combiner: FinalCombiner::passing(Reg::Spare0),
        ..Combiner::default()
    });
    p.push(Op::Combine {
        tex0: a,
        tex1: Some(b),
        combiner: c,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    let ia = Image::new(4, 1, vec![10; 16])?;
    let ib = Image::new(4, 1, vec![200; 16])?;
    gpu.run(&p, &[&ia, &ib])?;
    let out = gpu.read(Target::Framebuffer)?;
    Ok(out.rgba().iter().all(|&v| v == 200))
}

/// How many items `wrong` describes, and the first description.
fn first_wrong<I: IntoIterator>(
    items: I,
    wrong: impl Fn(I::Item) -> Option<String>,
) -> (usize, String) {
    let mut count = 0;
    let mut first = String::new();
    for item in items {
        if let Some(w) = wrong(item) {
            if count == 0 {
                first = w;
            }
            count += 1;
        }
    }
    (count, first)
}

/// The f32 values of the store probe.
fn store_values() -> Vec<f32> {
    let mut v = Vec::new();
    for k in 0..=255u16 {
        let k = f64::from(k);
        v.push((k / 255.0) as f32);
        v.push(k as f32 * (1.0 / 255.0));
        if k < 255.0 {
            let tie = ((k + 0.5) / 255.0) as f32;
            v.extend([tie.next_down(), tie, tie.next_up()]);
            for lsb in [0.02, 0.06, 0.1, 0.3] {
                v.push(((k + 0.5 + lsb) / 255.0) as f32);
                v.push(((k + 0.5 - lsb) / 255.0) as f32);
            }
        }
    }
    v.extend([-1.0, -0.0, 1.0, 1.5, 1e-9, 0.5]);
    v
}

/// The f32 that `fs_read` saw for each byte of `row`, channel by channel.
fn read_bits(ctx: &Context, row: &Image) -> Result<Vec<u32>> {
    let w = row.width();
    let src = ctx.create_texture("mpnoise probe bytes", w, 1)?;
    ctx.upload(&src, row.rgba())?;
    let out = probe_texture(
        ctx,
        "mpnoise probe read bits",
        w,
        wgpu::TextureFormat::Rgba32Uint,
    )?;
    draw_probe(ctx, "fs_read", &src, wgpu::TextureFormat::Rgba32Uint, &out)?;
    let bytes = ctx.read_texture(&out)?;
    Ok(bytes
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// The byte that `entry` gave for each of `values`: `fs_store` stores each value
/// into an `Rgba8Unorm` target, `fs_index` writes the lookup shader's index of each
/// into an `Rgba32Uint` one.
fn store_bytes(ctx: &Context, values: &[f32], entry: &str) -> Result<Vec<u8>> {
    let w = values.len().div_ceil(4) as u32;
    let src = probe_texture(
        ctx,
        "mpnoise probe store values",
        w,
        wgpu::TextureFormat::Rgba32Uint,
    )?;
    let mut bits: Vec<u8> = values
        .iter()
        .flat_map(|v| v.to_bits().to_le_bytes())
        .collect();
    bits.resize(w as usize * 16, 0);
    ctx.scoped("probe upload", || {
        ctx.queue().write_texture(
            src.as_image_copy(),
            &bits,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 16),
                rows_per_image: Some(1),
            },
            extent(w, 1),
        )
    })?;
    if entry == "fs_index" {
        let format = wgpu::TextureFormat::Rgba32Uint;
        let out = probe_texture(ctx, "mpnoise probe indices", w, format)?;
        draw_probe(ctx, entry, &src, format, &out)?;
        let words = ctx.read_texture(&out)?;
        return Ok(words
            .chunks_exact(4)
            .take(values.len())
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]).min(255) as u8)
            .collect());
    }
    let out = ctx.create_texture("mpnoise probe stored bytes", w, 1)?;
    draw_probe(ctx, entry, &src, FORMAT, &out)?;
    let mut bytes = ctx.read_texture(&out)?;
    bytes.truncate(values.len());
    Ok(bytes)
}

fn probe_texture(
    ctx: &Context,
    label: &str,
    w: u32,
    format: wgpu::TextureFormat,
) -> Result<wgpu::Texture> {
    ctx.check_size(w, 1)?;
    ctx.scoped("probe texture", || {
        ctx.device().create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: extent(w, 1),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        })
    })
}

/// One full-screen draw of a `probe.wgsl` entry point from `src` into `out`.
fn draw_probe(
    ctx: &Context,
    entry: &str,
    src: &wgpu::Texture,
    format: wgpu::TextureFormat,
    out: &wgpu::Texture,
) -> Result<()> {
    let device = ctx.device();
    ctx.scoped("probe draw", || {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mpnoise probe shader"),
            source: wgpu::ShaderSource::Wgsl(
                shaders::module_source(match entry {
                    "fs_index" => shaders::LOOKUP,
                    _ => shaders::PROBE,
                })
                .into(),
            ),
        });
        let target = wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        };
        let pipeline = shaders::fullscreen_pipeline(
            device,
            "mpnoise probe pipeline",
            None,
            &module,
            entry,
            target,
        );
        let view = |t: &wgpu::Texture, label| {
            t.create_view(&wgpu::TextureViewDescriptor {
                label: Some(label),
                ..Default::default()
            })
        };
        let src_view = view(src, "mpnoise probe source view");
        let out_view = view(out, "mpnoise probe target view");
        let binding = match entry {
            "fs_read" => 0,
            "fs_index" => 2,
            _ => 1,
        };
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mpnoise probe bind group"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding,
                resource: wgpu::BindingResource::TextureView(&src_view),
            }],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("mpnoise probe encoder"),
        });
        {
            let load = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
            let mut pass = begin_pass(&mut encoder, "mpnoise probe pass", &out_view, load);
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        ctx.queue().submit([encoder.finish()]);
    })
}

/// Eight transfers, four channels each, whose (byte, scale, bias) cases store one byte
/// when `read(c) * scale + bias` is fused and another when it is not, under `base`'s
/// read and store rules.
fn fusion_cases(base: &Rules) -> Vec<Transfer> {
    let unfused = Rules {
        fused: false,
        ..*base
    };
    let fused = Rules {
        fused: true,
        ..*base
    };
    let mut cases = Vec::new();
    let mut n = 0u32;
    while cases.len() < 32 && n < 4096 {
        n += 1;
        let c = (37 + 23 * n) % 255 + 1;
        let scale = 0.618_034_f32 + n as f32 * 0.013_7;
        let x = base.read(c as u8);
        let exact = f64::from(x) * f64::from(scale);
        let rounded = f64::from(x * scale);
        if exact == rounded {
            continue;
        }
        // The store's flip nearest the product: the first f32 that stores one more.
        let low = unfused.store(rounded as f32);
        let mut hi = ((f64::from(low) + 0.5) / 255.0) as f32;
        while unfused.store(hi) > low {
            hi = hi.next_down();
        }
        while unfused.store(hi) <= low {
            hi = hi.next_up();
        }
        let mid = (f64::from(hi) + f64::from(hi.next_down())) / 2.0;
        // A bias that puts the exact and the rounded product either side of the flip.
        let b = (mid - (exact + rounded) / 2.0) as f32;
        for bias in [b, b.next_up(), b.next_down()] {
            if unfused.transfer(c as u8, scale, bias) != fused.transfer(c as u8, scale, bias) {
                cases.push((scale, bias));
                break;
            }
        }
    }
    cases
        .chunks(4)
        .map(|q| {
            let mut t = Transfer::IDENTITY;
            for (ch, &(s, b)) in q.iter().enumerate() {
                t.scale[ch] = s;
                t.bias[ch] = b;
            }
            t
        })
        .collect()
}

/// Transfers that put many bytes on exact rounding ties: halving and the shifts right
/// of every split, with and without the paper's biases.
fn tie_transfers() -> Vec<Transfer> {
    let mut v: Vec<Transfer> = (1..=8)
        .map(|k| Transfer::uniform(0.5f32.powi(k), 0.0))
        .collect();
    v.push(Transfer {
        scale: [1.0 / 16.0, 1.0 / 16.0, 0.25, 1.0],
        bias: [-0.5 / 255.0, 0.5 / 255.0, -0.5 / 255.0, 1.0 / 255.0],
    });
    v.push(Transfer::uniform(1.5, -0.25));
    v
}

/// Draws `row` through each transfer (and the map, if any) into its own texture;
/// the textures' bytes, in order.
fn run_transfers(
    gpu: &mut GpuMachine,
    row: &Image,
    transfers: &[Transfer],
    map: Option<PixelMap>,
) -> Result<Vec<Image>> {
    let mut p = Program::new(row.width(), row.height());
    let src = p.input("probe bytes");
    let map = map.map(|m| p.map(m));
    let outs: Vec<TexId> = (0..transfers.len())
        .map(|i| p.texture(&format!("probe transfer {i}")))
        .collect();
    for (t, &out) in transfers.iter().zip(&outs) {
        p.push(Op::Draw {
            src,
            transfer: *t,
            map,
            blend: Blend::Replace,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: out });
    }
    gpu.run(&p, &[row])?;
    outs.iter().map(|&t| gpu.read(Target::Texture(t))).collect()
}

/// Every (byte, transfer, channel, result) of [`run_transfers`].
fn transfer_cases<'a>(
    row: &'a Image,
    transfers: &'a [Transfer],
    out: &'a [Image],
) -> impl Iterator<Item = (u8, Transfer, usize, u8)> + 'a {
    transfers.iter().zip(out).flat_map(move |(t, img)| {
        row.rgba()
            .iter()
            .zip(img.rgba())
            .enumerate()
            .map(move |(i, (&c, &o))| (c, *t, i % 4, o))
    })
}

/// A program over inputs `src` and `dst` that draws `dst` plainly, then blends `src`
/// onto it, once per blend, each result saved into an output of its own: the probe's
/// blends of every byte pair.
pub fn blends_program(width: u32, height: u32, blends: &[Blend]) -> Program {
    let mut p = Program::new(width, height);
    let (s, d) = (p.input("probe source"), p.input("probe destination"));
    for &blend in blends {
        let out = p.texture(&format!("probe {blend:?}"));
        p.push(Op::plain(d));
        p.push(Op::Draw {
            src: s,
            transfer: Transfer::IDENTITY,
            map: None,
            blend,
            mask: ColorMask::ALL,
        });
        p.push(Op::Save { dst: out });
        p.output(out);
    }
    p
}

/// `dst` drawn plainly, then `src` blended onto it, once per blend.
fn run_blends(
    gpu: &mut GpuMachine,
    src: &Image,
    dst: &Image,
    blends: &[Blend],
) -> Result<Vec<Image>> {
    let p = blends_program(src.width(), src.height(), blends);
    gpu.run(&p, &[src, dst])?;
    p.outputs()
        .iter()
        .map(|&t| gpu.read(Target::Texture(t)))
        .collect()
}

/// `row` through `transfer`, blended by `blend` onto a framebuffer cleared to `under`.
fn run_blend_over(
    gpu: &mut GpuMachine,
    row: &Image,
    transfer: Transfer,
    blend: Blend,
    under: [u8; 4],
) -> Result<Image> {
    let mut p = Program::new(row.width(), row.height());
    let src = p.input("probe bytes");
    p.push(Op::Clear { color: under });
    p.push(Op::Draw {
        src,
        transfer,
        map: None,
        blend,
        mask: ColorMask::ALL,
    });
    gpu.run(&p, &[row])?;
    gpu.read(Target::Framebuffer)
}

/// A program that modulates its one input twice onto a framebuffer cleared to
/// `under`: two draws in a row, which tell an 8-bit framebuffer between draws from a
/// wider one.
pub fn modulate_chain(width: u32, height: u32, under: u8) -> Program {
    let mut p = Program::new(width, height);
    let src = p.input("probe bytes");
    p.push(Op::Clear { color: [under; 4] });
    for _ in 0..2 {
        p.push(Op::Draw {
            src,
            transfer: Transfer::IDENTITY,
            map: None,
            blend: Blend::Modulate,
            mask: ColorMask::ALL,
        });
    }
    p
}

/// `row` modulated twice onto a framebuffer cleared to `under`.
fn run_modulate_chain(gpu: &mut GpuMachine, row: &Image, under: u8) -> Result<Image> {
    let p = modulate_chain(row.width(), row.height(), under);
    gpu.run(&p, &[row])?;
    gpu.read(Target::Framebuffer)
}

/// A 1x1 framebuffer cleared to each colour and saved; the saved texels.
fn run_clears(gpu: &mut GpuMachine, colors: &[[u8; 4]]) -> Result<Vec<[u8; 4]>> {
    let mut p = Program::new(1, 1);
    let outs: Vec<TexId> = (0..colors.len())
        .map(|i| p.texture(&format!("probe clear {i}")))
        .collect();
    for (&color, &out) in colors.iter().zip(&outs) {
        p.push(Op::Clear { color });
        p.push(Op::Save { dst: out });
    }
    gpu.run(&p, &[])?;
    outs.iter()
        .map(|&t| {
            let img = gpu.read(Target::Texture(t))?;
            let b = img.rgba();
            Ok([b[0], b[1], b[2], b[3]])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A thread that panicked holding the probe's lock leaves no result behind (one is
    /// stored only once complete), so a later call probes again instead of failing
    /// for good.
    #[test]
    fn a_probe_lock_poisoned_by_a_panic_is_probed_again() {
        let ctx = match Context::new_headless() {
            Ok(ctx) => ctx,
            Err(e) if std::env::var("MPNOISE_REQUIRE_GPU").as_deref() == Ok("1") => {
                panic!("MPNOISE_REQUIRE_GPU=1 but {e}")
            }
            Err(_) => return,
        };
        let other = ctx.clone();
        let panicked = std::thread::spawn(move || {
            let _held = other.probe.lock();
            panic!("a probe that panics");
        })
        .join();
        assert!(panicked.is_err());
        assert!(ctx.probe.is_poisoned());
        let probe = ctx.probe().unwrap();
        assert!(probe.rules.is_some(), "{}", probe.summary());
        assert_eq!(ctx.probes_run(), 1);
    }
}
