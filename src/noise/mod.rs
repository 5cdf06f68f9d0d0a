//! [`Noise`]: one entry point for applications.

use crate::accuracy::LsbError;
use crate::fixed::FixedPoint;
use crate::lattice::{Hash, Interp, Octaves, Sum};
use crate::machine::{Machine, Target};
use crate::pass::fuse::Shape;
use crate::pass::planner::{prune, Compaction, Cost};
use crate::point::{Sampler, WgslOptions};
use crate::rules::Precision;
use crate::rules::Rules;
use crate::scene::Coordinates;
use crate::slice::{self, Method, ProgramOptions, Slice, SliceProgram, SliceSpec};
use crate::ProgramError;
use crate::Result;

mod backend;
#[cfg(feature = "gpu")]
mod gpu;
pub use backend::{Backend, Runner, SceneRender, Timing};

use crate::limits::MAX_DEPTH;
#[cfg(feature = "gpu")]
pub use gpu::GpuTarget;

/// [`Noise`]: one entry point for applications.
///
/// A builder names what to compute (the method, interpolation, octaves and their sum)
/// and how (multipass or fused, the framebuffer format, pruned or not); it builds the
/// pass program, plans it with the pruner ([`prune`]) for the slice it will render,
/// and runs it on the soft machine, on the application's GPU, or into the
/// application's own texture:
///
/// ```no_run
/// # fn main() -> mpnoise::Result<()> {
/// use mpnoise::Noise;
/// let noise = Noise::sgi().octaves(4).beta(1.0);
/// let slice = noise.render(256, 256, 0.0)?; // the soft machine, 8-bit exact
/// println!("{} passes (of {})", slice.after.passes, slice.before.passes);
/// # Ok(()) }
/// ```
///
/// On a GPU, [`Noise::render_gpu`] reads the slice back and [`Noise::render_into`]
/// copies it into a texture the application made, on its borrowed `Device` and
/// `Queue` ([`Context::from_device`](crate::gpu::Context::from_device)).
#[derive(Debug, Clone, PartialEq)]
pub struct Noise {
    method: Method,
    format: FixedPoint,
    programs: ProgramOptions,
    fused: bool,
    precision: Precision,
    prune: bool,
    band_limit: bool,
    rules: Option<Rules>,
    unverified: bool,
}

impl Default for Noise {
    /// [`Noise::sgi`].
    fn default() -> Self {
        Self::sgi()
    }
}

/// A planned slice: the program to run (pruned where asked), its inputs, and its cost
/// before and after pruning.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The program, its inputs, the output texture and the model's values.
    pub slice: SliceProgram,
    /// The cost of the program as built.
    pub before: Cost,
    /// The cost of the program that runs.
    pub after: Cost,
    /// The first octave band-limited ([`Noise::band_limit`]), if any.
    pub band_limit: Option<u32>,
}

/// A rendered slice with its cost and its error against the f64 model.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The slice: values in [0, 1] and grey levels.
    pub slice: Slice,
    /// The cost of the program as built.
    pub before: Cost,
    /// The cost of the program that ran.
    pub after: Cost,
    /// The first octave band-limited ([`Noise::band_limit`]), if any.
    pub band_limit: Option<u32>,
    /// The error against the f64 model, in LSB.
    pub error: LsbError,
}

/// A volume of slices ([`Noise::render_volume`], [`Runner::render_volume`]): slice `k`
/// at `r0 + k 2^-b_f`, one lattice code apart.
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    /// The slices, front to back.
    pub slices: Vec<Slice>,
    /// What they cost.
    pub cost: VolumeCost,
}

/// What the programs that rendered a volume cost, summed ([`Noise::render_volume`]
/// and the GPU's `render_volume_into`). A CPU machine renders a stack of slices as
/// one program (as tall as they are together), a GPU one slice at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VolumeCost {
    /// How many slices.
    pub slices: u32,
    /// How many programs ran.
    pub runs: u32,
    /// The programs as built.
    pub before: Cost,
    /// The programs that ran (each pruned for its slices, where asked).
    pub after: Cost,
    /// The first octave band-limited, if any.
    pub band_limit: Option<u32>,
}

/// How many slices of `width` x `height` a CPU machine renders as one program: as
/// many as make at most 2^20 texels (at least one), in at most
/// [`MAX_SIDE`](crate::limits::MAX_SIDE) rows. A run's planning (its inputs, pruning
/// and the machine's own plan) is then paid once for them all, and a run's images stay
/// at 4 MiB each.
pub(crate) fn stack_depth(width: u32, height: u32) -> u32 {
    let by_texels = (1u64 << 20) / (u64::from(width) * u64::from(height)).max(1);
    let by_rows = crate::limits::MAX_SIDE / height.max(1);
    (by_texels.min(u64::from(by_rows)) as u32).max(1)
}

impl VolumeCost {
    /// Adds a program that rendered `slices` slices.
    fn add_costs(&mut self, slices: u32, (before, after): (&Cost, &Cost), band_limit: Option<u32>) {
        let sum = |a: &mut Cost, b: &Cost| {
            a.passes += b.passes;
            a.copies += b.copies;
            a.texels += b.texels;
        };
        sum(&mut self.before, before);
        sum(&mut self.after, after);
        self.slices += slices;
        self.runs += 1;
        self.band_limit = band_limit;
    }

    /// Adds a planned program that rendered `slices` slices.
    pub(crate) fn add(&mut self, slices: u32, plan: &Planned) {
        self.add_costs(slices, (&plan.before, &plan.after), plan.band_limit);
    }
}

impl Noise {
    /// The `r` of slice `k` of a volume from `r0`: one lattice code (`2^-b_f`) apart.
    pub(crate) fn slice_r(&self, r0: f64, k: u32) -> f64 {
        r0 + f64::from(k) / f64::from(self.format.shift())
    }

    /// Renders `depth` slices of `width` x `height` from `r0` on the CPU (the soft
    /// machine, or fused on all threads, under [`Noise::rules`]), in stacks of slices
    /// ([`Runner::render_volume`]): the same bytes as rendering each slice alone.
    pub fn render_volume(&self, width: u32, height: u32, depth: u32, r0: f64) -> Result<Volume> {
        let backend = match self.fused {
            true => Backend::FusedCpu { threads: 0 },
            false => Backend::Soft,
        };
        Runner::cpu(backend, self.rules.unwrap_or_default())?.render_volume(
            self,
            (width, height, depth),
            r0,
            &mut |_| {},
        )
    }

    fn of(method: Method) -> Self {
        Self {
            method,
            format: FixedPoint::default(),
            programs: ProgramOptions::default(),
            fused: false,
            precision: Precision::Unorm8,
            prune: true,
            band_limit: false,
            rules: None,
            unverified: false,
        }
    }

    /// Any method by its [`Method`]: a pass program, or a reference (Rayshade, value
    /// noise, the paper's model), which a [`Runner`] samples directly and which has
    /// no program to plan ([`ProgramError::NotAProgram`] from [`Noise::plan`]).
    pub fn of_method(method: Method) -> Self {
        Self::of(method)
    }

    /// The SGI PixelTransfer/PixelMap program (section 4).
    pub fn sgi() -> Self {
        Self::of(Method::Sgi)
    }

    /// The general program of Figure 3 on one RGB texture.
    pub fn general() -> Self {
        Self::of(Method::General)
    }

    /// The GeForce2 register-combiner program (section 5).
    pub fn combiner() -> Self {
        Self::of(Method::Combiner)
    }

    /// 2D noise over (s, t) ([`plane`](crate::programs::plane)): the SGI program with
    /// two axes and four corners; `r` is not used.
    pub fn plane() -> Self {
        Self::of(Method::Plane)
    }

    /// Linear or cubic (`SCURVE`) weights.
    pub fn interp(mut self, interp: Interp) -> Self {
        self.programs.sgi.interp = interp;
        self.programs.combiner.interp = interp;
        self
    }

    /// The fixed-point split of the coordinates (default 4.4).
    pub fn split(mut self, format: FixedPoint) -> Self {
        self.format = format;
        self
    }

    /// How many octaves (1 to 8), checked when a slice is planned.
    pub fn octaves(mut self, count: u32) -> Self {
        self.programs.octaves.count = count;
        self
    }

    /// The spectral exponent of the octave sum (amplitude `2^(-beta i)`).
    pub fn beta(mut self, beta: f64) -> Self {
        self.programs.octaves.beta = beta;
        self
    }

    /// fBm or turbulence.
    pub fn sum(mut self, sum: Sum) -> Self {
        self.programs.octaves.sum = sum;
        self
    }

    /// The summed (the paper's) or exclusive-or hash of the SGI program.
    pub fn hash(mut self, hash: Hash) -> Self {
        self.programs.sgi.hash = hash;
        self
    }

    /// How the SGI, general and combiner programs weight and sum their corners: the
    /// paper's 8-bit blends, or section 6.1's packed 16.8 combiners.
    pub fn accumulate(mut self, accumulate: crate::programs::Accumulate) -> Self {
        self.programs.sgi.accumulate = accumulate;
        self.programs.combiner.accumulate = accumulate;
        self
    }

    /// General combiner stages per pass of the combiner program (2 or 8).
    pub fn stages(mut self, stages: usize) -> Self {
        self.programs.combiner.stages = stages;
        self
    }

    /// Every program option at once (the SGI variants, tables, weights, rounding).
    pub fn programs(mut self, programs: ProgramOptions) -> Self {
        self.programs = programs;
        self
    }

    /// Run the whole program per texel ([`FusedMachine`](crate::machine::FusedMachine), [`FusedGpu`](crate::gpu::FusedGpu)): the same
    /// bytes as the multipass run, much faster.
    pub fn fused(mut self, on: bool) -> Self {
        self.fused = on;
        self
    }

    /// The multipass GPU machine's framebuffer format (the precision sweep); the float
    /// formats are not pruned, as the pruner's constants are 8-bit ones.
    pub fn precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// The 8-bit rule set the noise is computed under, on every backend (by default
    /// the CPU's `exact` set, and on a GPU the adapter's probed rules): the CPU
    /// machines and the fused GPU machine compute these rules' bytes on any adapter;
    /// the multipass GPU machine computes the adapter's own, so it takes only the
    /// probed set ([`GpuError::MultipassRules`](crate::GpuError::MultipassRules)
    /// otherwise). Pruning follows the rules of the machine that runs.
    pub fn rules(mut self, rules: Rules) -> Self {
        self.rules = Some(rules);
        self
    }

    /// The rule set named by [`Noise::rules`], if any.
    pub fn rule_set(&self) -> Option<Rules> {
        self.rules
    }

    /// Run the multipass GPU machine even on an adapter whose probe found no rule set,
    /// so that no soft twin vouches for its bytes (default off:
    /// [`GpuError::Unverified`](crate::GpuError::Unverified) names the choices).
    pub fn unverified(mut self, on: bool) -> Self {
        self.unverified = on;
        self
    }

    /// Whether [`Noise::unverified`] opted in.
    pub fn allows_unverified(&self) -> bool {
        self.unverified
    }

    /// Prune the program for the slice (default on): the same output bytes, fewer
    /// passes.
    pub fn prune(mut self, on: bool) -> Self {
        self.prune = on;
        self
    }

    /// Band-limit the octave sum (default off): octaves too fine for the sampling
    /// ([`Octaves::nyquist_limit`]: one code per texel for a slice, the atlas's largest
    /// step between neighbouring texels for an atlas) add their mean over the lattice
    /// instead of aliasing, and cost no noise passes. This changes the bytes (it is
    /// judged against [`PaperModel::eval_octaves_limited`](crate::reference::PaperModel::eval_octaves_limited)),
    /// so it is a setting, not a pruning.
    pub fn band_limit(mut self, on: bool) -> Self {
        self.band_limit = on;
        self
    }

    /// The first octave band-limited for a sampling of `step` codes per texel, if any.
    fn limit_for(&self, step: f64) -> Option<u32> {
        let limit = Octaves::nyquist_limit(self.format, step);
        (self.band_limit && limit < self.programs.octaves.count).then_some(limit)
    }

    /// The programs' options with the band limit of a sampling of `step`.
    fn programs_for(&self, step: f64) -> ProgramOptions {
        ProgramOptions {
            band_limit: self.limit_for(step),
            ..self.programs.clone()
        }
    }

    /// The octaves asked for.
    pub fn octave_settings(&self) -> Octaves {
        self.programs.octaves
    }

    fn spec(&self, width: u32, height: u32, r: f64) -> SliceSpec {
        SliceSpec {
            method: self.method,
            width,
            height,
            r,
            format: self.format,
        }
    }

    /// Builds the slice's program and, where pruning is on, prunes it for a machine
    /// that follows `rules` (`None`: not pruned), reading the noise's red channel.
    pub fn plan(&self, width: u32, height: u32, r: f64, rules: Option<&Rules>) -> Result<Planned> {
        self.plan_for((width, height, r), rules, &|_| Some(0), true)
    }

    /// [`Noise::plan`] for a machine taking `machine_bytes` of host memory
    /// ([`Machine::host_bytes`]), refused before the inputs are made where the run
    /// would exceed [`MAX_BYTES`](crate::limits::MAX_BYTES).
    fn plan_for(
        &self,
        (width, height, r): (u32, u32, f64),
        rules: Option<&Rules>,
        machine_bytes: &slice::MachineBytes<'_>,
        judged: bool,
    ) -> Result<Planned> {
        let spec = self.spec(width, height, r);
        let programs = self.programs_for(1.0);
        let sp = slice::stack_program(&spec, &[spec.r], &programs, machine_bytes, judged)?;
        self.pruned(sp, programs.band_limit, rules)
    }

    /// The slice program `sp` (`None`: this noise has none) pruned, where pruning is on,
    /// for a machine that follows `rules`.
    fn pruned(
        &self,
        sp: Option<slice::SliceProgram>,
        band_limit: Option<u32>,
        rules: Option<&Rules>,
    ) -> Result<Planned> {
        let mut sp = sp.ok_or(ProgramError::NotAProgram {
            method: self.method.name(),
        })?;
        let before = Cost::of(&sp.program);
        let mut after = before;
        if let (true, Some(rules), Precision::Unorm8) = (self.prune, rules, self.precision) {
            // Measured once: the machine that runs the inputs reads the same measure.
            let pruned = prune(
                &sp.program,
                rules,
                &Shape::of_images(&sp.input_refs()),
                &[(sp.noise, sp.noise_channels())],
            )?;
            after = pruned.after;
            sp.program = pruned.program;
        }
        Ok(Planned {
            slice: sp,
            before,
            after,
            band_limit,
        })
    }

    /// Renders a stack of slices of `width` x `height`, one at each r of `rs`, as one
    /// program on `machine` ([`slice::stack_program`]), unjudged: the slices, and the
    /// plan's costs and band limit.
    pub(crate) fn render_stack_on(
        &self,
        machine: &mut dyn Machine,
        rules: Option<&Rules>,
        (width, height): (u32, u32),
        rs: &[f64],
    ) -> Result<(Vec<Slice>, Planned)> {
        let spec = self.spec(width, height, rs.first().copied().unwrap_or(0.0));
        let programs = self.programs_for(1.0);
        let bytes = |p: &crate::pass::Program| machine.host_bytes(p);
        let sp = slice::stack_program(&spec, rs, &programs, &bytes, false)?;
        let plan = self.pruned(sp, programs.band_limit, rules)?;
        machine.run(&plan.slice.program, &plan.slice.input_refs())?;
        let stack = plan.slice.read_unjudged(machine)?;
        let n = width as usize * height as usize;
        let slices = (0..rs.len())
            .map(|k| Slice {
                width,
                height,
                values: stack.values[k * n..(k + 1) * n].to_vec(),
                grey: stack.grey[k * n..(k + 1) * n].to_vec(),
            })
            .collect();
        Ok((slices, plan))
    }

    /// The error of `volume` (as [`Noise::render_volume`] renders it from `r0`) against
    /// the f64 model, over every texel of every slice, in LSB of its values.
    /// A reference method has no error of its own (an empty measure), as a slice of it
    /// has none.
    pub fn volume_error(&self, volume: &Volume, r0: f64) -> Result<LsbError> {
        if !self.method.is_program() {
            return Ok(LsbError::default());
        }
        // The volume is the caller's: its sizes are checked before any expected value
        // is made.
        if volume.slices.len() > MAX_DEPTH as usize {
            return Err(crate::ProgramError::InvalidVolume {
                width: volume.slices.first().map_or(0, |s| s.width),
                height: volume.slices.first().map_or(0, |s| s.height),
                depth: u32::try_from(volume.slices.len()).unwrap_or(u32::MAX),
                max: MAX_DEPTH,
            }
            .into());
        }
        for s in &volume.slices {
            crate::limits::check_side(s.width, s.height)?;
            let what = "a volume slice's values";
            crate::error::check_data_len(what, s.values.len(), s.width, s.height, 1)?;
        }
        let programs = self.programs_for(1.0);
        let mut error = LsbError::default();
        for (k, s) in (0u32..).zip(&volume.slices) {
            let spec = self.spec(s.width, s.height, self.slice_r(r0, k));
            let expected = slice::expected_of(&spec, &programs)?;
            error.merge(&LsbError::measure_values(&s.values, &expected)?);
        }
        Ok(error)
    }

    /// Renders a slice on `machine`, which follows `rules` (`None` where they are not
    /// known: the program then runs unpruned).
    pub fn render_on(
        &self,
        machine: &mut dyn Machine,
        rules: Option<&Rules>,
        width: u32,
        height: u32,
        r: f64,
    ) -> Result<Rendered> {
        let plan = self.plan_for((width, height, r), rules, &|p| machine.host_bytes(p), true)?;
        let (slice, error) = plan.slice.run_on(machine)?;
        Ok(Rendered {
            slice,
            before: plan.before,
            after: plan.after,
            band_limit: plan.band_limit,
            error,
        })
    }

    /// Renders a slice on the CPU: the soft machine, or fused on all threads, under
    /// the noise's rule set ([`Noise::rules`]; `exact` by default); a reference
    /// method sampled directly.
    pub fn render(&self, width: u32, height: u32, r: f64) -> Result<Rendered> {
        if !self.method.is_program() {
            return self.sampled(width, height, r);
        }
        let rules = self.rules.unwrap_or_default();
        let mut machine: Box<dyn Machine> = match self.fused {
            true => Box::new(crate::machine::FusedMachine::with_rules(rules)),
            false => Box::new(crate::machine::SoftMachine::with_rules(rules)),
        };
        self.render_on(machine.as_mut(), Some(&rules), width, height, r)
    }

    /// A reference method's slice, sampled on the CPU: no program, no error of its
    /// own.
    pub(crate) fn sampled(&self, width: u32, height: u32, r: f64) -> Result<Rendered> {
        Ok(Rendered {
            slice: slice::render(&self.spec(width, height, r))?,
            before: Cost::default(),
            after: Cost::default(),
            band_limit: None,
            error: LsbError::default(),
        })
    }
}

/// Samplers made for [`Noise::sample_code`] and its kin, most recent last: a noise's
/// plan and tables are made once, not per point.
static SAMPLERS: std::sync::Mutex<Vec<(Noise, std::sync::Arc<Sampler>)>> =
    std::sync::Mutex::new(Vec::new());

/// The most samplers [`SAMPLERS`] keeps.
const SAMPLERS_KEPT: usize = 8;

/// Noise in an application's own shader, and its CPU twin (see [`crate::point`]).
impl Noise {
    /// What a point function of this noise computes, in words.
    fn point_name(&self) -> String {
        let o = self.programs.octaves;
        let mut name = format!(
            "{} noise at {} fraction bits",
            self.method.name(),
            self.format.frac_bits()
        );
        if self.method == Method::Combiner {
            let _ = std::fmt::Write::write_fmt(
                &mut name,
                format_args!(", {} stages", self.programs.combiner.stages),
            );
        }
        if !o.is_plain() {
            let _ = std::fmt::Write::write_fmt(
                &mut name,
                format_args!(", {} octaves of {:?} at beta {}", o.count, o.sum, o.beta),
            );
        }
        if self.programs.sgi.hash == Hash::Xor {
            name.push_str(", the exclusive-or hash");
        }
        name
    }

    /// This noise as a function of one point on the CPU, under its rule set
    /// ([`Noise::rules`]; the default where none is set): the bytes of its WGSL
    /// module ([`Noise::wgsl`]) and of its slices. A reference method, another
    /// precision than 8 bits and a packed noise have none (a typed error naming why).
    pub fn sampler(&self) -> Result<Sampler> {
        if self.precision != Precision::Unorm8 {
            return Err(ProgramError::NoPointFunction {
                what: self.point_name(),
                why: "its bytes are 8-bit framebuffers; use Precision::Unorm8",
            }
            .into());
        }
        if !self.method.is_program() {
            return Err(ProgramError::NoPointFunction {
                what: self.point_name(),
                why:
                    "a reference method is not a pass program; use sgi, general, combiner or plane",
            }
            .into());
        }
        // A point is sampled as a slice's texel is: one code a texel.
        Sampler::new(
            self.point_name(),
            (self.method, self.format),
            &self.programs_for(1.0),
            self.rules.unwrap_or_default(),
        )
    }

    /// The sampler of this noise, made once and kept ([`SAMPLERS`]).
    fn shared_sampler(&self) -> Result<std::sync::Arc<Sampler>> {
        let lock = || SAMPLERS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, s)) = lock().iter().find(|(n, _)| n == self) {
            return Ok(s.clone());
        }
        let sampler = std::sync::Arc::new(self.sampler()?);
        let mut kept = lock();
        if kept.len() >= SAMPLERS_KEPT {
            kept.remove(0);
        }
        kept.push((self.clone(), sampler.clone()));
        Ok(sampler)
    }

    /// The noise byte at lattice codes `c` on the CPU ([`Sampler::code`]): the
    /// module's `noise_code(c)` on every adapter. Codes wrap at 256; a plane noise
    /// ignores `c[2]`. The texel `(x, y)` of the slice at `r` is the code
    /// `(x, y, floor(r 2^b_f))`.
    pub fn sample_code(&self, c: [i32; 3]) -> Result<u8> {
        Ok(self.shared_sampler()?.code(c))
    }

    /// The noise byte at the point `p` on the CPU ([`Sampler::point`]): the module's
    /// `noise(p)` times 255. Non-finite coordinates and coordinates past
    /// [`POINT_CODE_LIMIT`](crate::point::POINT_CODE_LIMIT) codes are typed errors.
    pub fn sample(&self, p: [f32; 3]) -> Result<u8> {
        self.shared_sampler()?.point(p)
    }

    /// [`Noise::sample`] of every point of `points` into `out` (as long): every point
    /// is checked before a byte is written.
    pub fn sample_points(&self, points: &[[f32; 3]], out: &mut [u8]) -> Result<()> {
        self.shared_sampler()?.points(points, out)
    }

    /// A self-contained WGSL module of this noise for an application's own shader:
    /// `fn noise_code(c: vec3<i32>) -> u32`, the byte at lattice codes `c`, and
    /// `fn noise(p: vec3<f32>) -> f32`, the byte at the point `p` over 255, with the
    /// program, split, octaves, hash and rule set of this noise. Integer arithmetic
    /// only, the tables constants: no texture, binding or blend to make, and the bytes
    /// of [`Noise::sample_code`] on every adapter.
    pub fn wgsl(&self) -> Result<String> {
        self.wgsl_with(&WgslOptions::default())
    }

    /// [`Noise::wgsl`] with `options`: a prefix on its names, an import path.
    pub fn wgsl_with(&self, options: &WgslOptions) -> Result<String> {
        Ok(self.shared_sampler()?.wgsl(options))
    }

    /// [`Noise::wgsl`] beginning `#define_import_path {path}`, for Bevy's composer
    /// (naga_oil): a material `#import`s it and calls `{path}::noise(p)`.
    pub fn wgsl_import(&self, path: &str) -> Result<String> {
        self.wgsl_with(&WgslOptions {
            import_path: Some(path.to_owned()),
            ..WgslOptions::default()
        })
    }
}

/// Noise over an atlas ([`Noise::render_atlas`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedAtlas {
    /// The noise byte per atlas texel (0 where no chart covers it).
    pub noise: Vec<u8>,
    /// The cost of the program as built, over the whole atlas.
    pub before: Cost,
    /// The cost of the program that ran (pruned to the covered texels, where asked).
    pub after: Cost,
    /// The first octave band-limited ([`Noise::band_limit`]), if any.
    pub band_limit: Option<u32>,
    /// The error against the f64 model at the covered texels, in LSB.
    pub error: LsbError,
}

impl Noise {
    /// Runs the noise over the solid coordinates of an atlas ([`Coordinates`]) on
    /// `machine` (which follows `rules`, where known). Pruned, the program runs over
    /// the covered texels alone ([`Compaction`]) and is pruned as [`Noise::plan`]
    /// prunes; the covered texels' bytes are the unpruned run's either way.
    pub fn render_atlas(
        &self,
        machine: &mut dyn Machine,
        rules: Option<&Rules>,
        coords: &Coordinates,
    ) -> Result<RenderedAtlas> {
        let (width, height) = (coords.width, coords.height);
        let n = width as usize * height as usize;
        if coords.codes.len() != n || coords.coverage.len() != n {
            return Err(ProgramError::LengthMismatch {
                what: "atlas codes and coverage against texels",
                a: coords.codes.len().min(coords.coverage.len()),
                b: n,
            }
            .into());
        }
        let area = |w: u32, h: u32| u64::from(w) * u64::from(h);
        let programs = self.programs_for(largest_step(coords));
        let band_limit = programs.band_limit;
        let (sp, before, after, compaction) = if self.prune {
            let c = Compaction::new(&coords.coverage, width)?;
            let codes = c.gather(&coords.codes);
            let mut sp = slice::program_over(
                self.method,
                self.format,
                &programs,
                c.width(),
                c.height(),
                &codes,
            )?;
            let built = Cost::of(&sp.program);
            let before = Cost {
                texels: (built.passes + built.copies) as u64 * area(width, height),
                ..built
            };
            let mut after = built;
            if let Some(rules) = rules {
                let pruned = prune(
                    &sp.program,
                    rules,
                    &Shape::of_images(&sp.input_refs()),
                    &[(sp.noise, sp.noise_channels())],
                )?;
                after = pruned.after;
                sp.program = pruned.program;
            }
            (sp, before, after, Some(c))
        } else {
            let sp = slice::program_over(
                self.method,
                self.format,
                &programs,
                width,
                height,
                &coords.codes,
            )?;
            let cost = Cost::of(&sp.program);
            (sp, cost, cost, None)
        };
        machine.run(&sp.program, &sp.input_refs())?;
        let grey = machine.read(Target::Texture(sp.noise))?.channel(0)?;
        let (noise, expected) = match &compaction {
            Some(c) => (c.scatter(&grey, 0, n), c.scatter(&sp.expected, 0.0, n)),
            None => (grey, sp.expected),
        };
        let noise: Vec<u8> = noise
            .iter()
            .zip(&coords.coverage)
            .map(|(&v, &on)| if on { v } else { 0 })
            .collect();
        let covered: Vec<usize> = (0..n).filter(|&i| coords.coverage[i]).collect();
        let error = LsbError::measure(
            &covered.iter().map(|&i| noise[i]).collect::<Vec<_>>(),
            &covered.iter().map(|&i| expected[i]).collect::<Vec<_>>(),
        )?;
        Ok(RenderedAtlas {
            noise,
            before,
            after,
            band_limit,
            error,
        })
    }
}

/// The largest difference of a code between two covered texels side by side: the
/// atlas's sampling step, in codes per texel.
fn largest_step(coords: &Coordinates) -> f64 {
    let w = coords.width as usize;
    let mut step = 0u8;
    for i in 0..coords.codes.len() {
        if !coords.coverage[i] {
            continue;
        }
        for j in [i + 1, i + w] {
            let beside = j < coords.codes.len() && (j != i + 1 || j % w != 0);
            if beside && coords.coverage[j] {
                for a in 0..3 {
                    step = step.max(coords.codes[i][a].abs_diff(coords.codes[j][a]));
                }
            }
        }
    }
    f64::from(step)
}

impl Rendered {
    /// The slice as an RGBA image, every channel the grey level but alpha (255).
    pub fn image(&self) -> Result<crate::pass::Image> {
        let rgba = self
            .slice
            .grey
            .iter()
            .flat_map(|&g| [g, g, g, 255])
            .collect();
        crate::pass::Image::new(self.slice.width, self.slice.height, rgba)
    }
}

impl RenderedAtlas {
    /// The atlas as an RGBA image: the noise byte in R, G and B, alpha 255 where a
    /// chart covers the texel and 0 elsewhere.
    pub fn image(&self, coords: &Coordinates) -> Result<crate::pass::Image> {
        let rgba = self
            .noise
            .iter()
            .zip(&coords.coverage)
            .flat_map(|(&g, &on)| [g, g, g, if on { 255 } else { 0 }])
            .collect();
        crate::pass::Image::new(coords.width, coords.height, rgba)
    }
}
