//! Slices of the noise field through the plane `r = const`, as images.
//!
//! Pixel `(x, y)` samples the solid point `s = x * 2^-b_f`, `t = y * 2^-b_f`, `r`, so a
//! 256-pixel side spans the 8-bit lattice once at `b_f = 4`. Each method's raw value
//! (f32, written to EXR) maps to a grey level by a fixed affine map
//! ([`Method::unit_map`]), never by per-image min/max, so neighbouring tiles match.
//! The references are evaluated on the CPU; the SGI pass program runs on a
//! [`Machine`] ([`render_on`], [`render_with`]) and reports its passes, copies and
//! error against the f64 model ([`ProgramStats`]).

use crate::accuracy::LsbError;
use crate::fixed::FixedPoint;
use crate::lattice::Octaves;
use crate::lattice::{LatticeTables, WeightScale};
use crate::machine::{Machine, SoftMachine, Target};
use crate::programs::combiner::CombinerOptions;
use crate::programs::general::GeneralOptions;
use crate::programs::plane::PlaneOptions;
use crate::programs::sgi::SgiOptions;
use crate::programs::turbulence::OctaveSum;
use crate::programs::{Accumulate, Built, NoiseProgram, RowCodes};
use crate::reference::rayshade::Rayshade;
use crate::reference::{PaperModel, ValueNoise};
use crate::ProgramError;
use crate::Result;
use glam::DVec3;

/// What computes a slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Rayshade's `Noise3`, bit for bit.
    Rayshade,
    /// Figure 2b: value noise, linear interpolation.
    ValueLinear,
    /// Figure 2a: value noise, SCURVE interpolation.
    ValueCubic,
    /// The f64 model of the paper's algorithm (default tables, fracshift weights).
    Model,
    /// The SGI pass program (section 4) on a machine, 8 bits throughout.
    Sgi,
    /// The GeForce2 register-combiner program (section 5) on a machine.
    Combiner,
    /// Figure 3's general program on one RGB texture, on a machine.
    General,
    /// 2D noise over (s, t): the SGI program with two axes and four corners
    /// ([`plane`](crate::programs::plane)); `r` is not used.
    Plane,
}

impl Method {
    /// Every method: the references, then the pass programs.
    pub const ALL: [Method; 8] = [
        Method::Rayshade,
        Method::ValueCubic,
        Method::ValueLinear,
        Method::Model,
        Method::Sgi,
        Method::Combiner,
        Method::General,
        Method::Plane,
    ];

    /// The method of a name ([`Method::name`]), if any.
    pub fn named(name: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the method is a pass program run on a machine (it has a
    /// [`Method::program`]).
    pub fn is_program(self) -> bool {
        self.registration().is_some()
    }

    /// The method's name, as file names and reports use it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rayshade => "rayshade",
            Self::ValueLinear => "value-linear",
            Self::ValueCubic => "value-cubic",
            Self::Model => "model",
            Self::Sgi => "sgi",
            Self::Combiner => "combiner",
            Self::General => "general",
            Self::Plane => "plane",
        }
    }

    /// The fixed map `grey = clamp(a * v + b, 0, 1)` from the method's value to a grey
    /// level, as `(a, b)`: Rayshade's signed `[-1, 1]` becomes `[0, 1]` by `(0.5, 0.5)`;
    /// the others are already in [0, 1].
    pub fn unit_map(self) -> (f64, f64) {
        match self {
            Self::Rayshade => (0.5, 0.5),
            _ => (1.0, 0.0),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One slice to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceSpec {
    /// The method.
    pub method: Method,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The solid coordinate `r` of the slice plane.
    pub r: f64,
    /// The fixed-point split that maps pixels to coordinates.
    pub format: FixedPoint,
}

impl SliceSpec {
    /// Checks the size (1..=[`MAX_SIDE`](crate::limits::MAX_SIDE)) and that `r` is
    /// finite.
    pub fn validate(&self) -> Result<()> {
        crate::limits::check_side(self.width, self.height)?;
        if !self.r.is_finite() {
            return Err(ProgramError::NonFinite {
                what: "slice coordinate r",
                value: self.r,
            }
            .into());
        }
        Ok(())
    }

    /// The solid point pixel `(x, y)` samples.
    pub fn point(&self, x: u32, y: u32) -> DVec3 {
        let step = 1.0 / f64::from(self.format.shift());
        DVec3::new(f64::from(x) * step, f64::from(y) * step, self.r)
    }
}

/// A rendered slice: raw values and grey levels, rows top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The method's raw value per pixel.
    pub values: Vec<f32>,
    /// The grey level per pixel, by the method's [`Method::unit_map`].
    pub grey: Vec<u8>,
}

impl Slice {
    /// A slice of `spec`'s size holding `values`, grey by the method's unit map.
    pub fn of_values(spec: &SliceSpec, values: Vec<f32>) -> Slice {
        let map = spec.method.unit_map();
        let grey = values.iter().map(|&v| to_grey(f64::from(v), map)).collect();
        Slice {
            width: spec.width,
            height: spec.height,
            values,
            grey,
        }
    }
}

/// The grey level of `v` under the map `(a, b)`: `round_half_even(255 * clamp(a v + b))`.
pub fn to_grey(v: f64, (a, b): (f64, f64)) -> u8 {
    let u = (a * v + b).clamp(0.0, 1.0);
    (u * 255.0).round_ties_even() as u8
}

/// What a pass program's slice cost and how far it is from the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramStats {
    /// Render passes of the program.
    pub passes: usize,
    /// Texture copies of the program.
    pub copies: usize,
    /// The error of the 8-bit result against [`PaperModel`] (same tables and weights).
    pub error: LsbError,
}

/// Renders a slice: the references on the CPU, a pass program on a [`SoftMachine`].
pub fn render(spec: &SliceSpec) -> Result<Slice> {
    render_on(spec, &mut SoftMachine::new()).map(|(s, _)| s)
}

/// Renders a pass-program slice on `machine`; the reference methods ignore the
/// machine and report no program statistics.
pub fn render_on(
    spec: &SliceSpec,
    machine: &mut dyn Machine,
) -> Result<(Slice, Option<ProgramStats>)> {
    render_with(spec, machine, &ProgramOptions::default())
}

/// How the pass programs of [`render_with`] are built: the SGI and general programs
/// from `sgi`, the combiner program from `combiner` (each `format` replaced by the
/// spec's).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProgramOptions {
    /// The SGI program's options (also the general program's tables, weights,
    /// rounding and interpolation).
    pub sgi: SgiOptions,
    /// The combiner program's options.
    pub combiner: CombinerOptions,
    /// The octaves of a 1/f^beta sum ([`OctaveSum`]) of the program; the default, one
    /// octave of fBm, is the program itself.
    pub octaves: Octaves,
    /// Band-limit the octave sum from this octave on ([`OctaveSum::band_limit`]);
    /// `None`: sample every octave.
    pub band_limit: Option<u32>,
}

/// As [`render_on`], with the programs built from `programs`.
pub fn render_with(
    spec: &SliceSpec,
    machine: &mut dyn Machine,
    programs: &ProgramOptions,
) -> Result<(Slice, Option<ProgramStats>)> {
    spec.validate()?;
    if let Some(eval) = reference(spec)? {
        return Ok((sample(spec, eval), None));
    }
    let Some(sp) = stack_program(spec, &[spec.r], programs, &|p| machine.host_bytes(p), true)?
    else {
        return Err(ProgramError::NotAProgram {
            method: spec.method.name(),
        }
        .into());
    };
    let (slice, error) = sp.run_on(machine)?;
    let stats = ProgramStats {
        passes: sp.program.passes(),
        copies: sp.program.copies(),
        error,
    };
    Ok((slice, Some(stats)))
}

/// A pass program of a slice, ready to run: the program, its input images and the
/// texture that holds the noise, with the f64 model's value per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceProgram {
    /// The program.
    pub program: crate::pass::Program,
    /// Its inputs, in order.
    pub inputs: Vec<crate::pass::Image>,
    /// The noise texture (the program's output).
    pub noise: crate::pass::TexId,
    /// The model's value per pixel.
    pub expected: Vec<f64>,
    /// Whether the noise is packed 16.8 luminance ([`Accumulate::Packed24`]).
    pub packed: bool,
}

impl SliceProgram {
    /// The inputs as a machine takes them.
    pub fn input_refs(&self) -> Vec<&crate::pass::Image> {
        self.inputs.iter().collect()
    }

    /// The channels of the noise texture a reader needs: the grey noise's R, or R,
    /// G and B of a packed one (for [`crate::pass::planner::prune`]).
    pub fn noise_channels(&self) -> crate::pass::ColorMask {
        if self.packed {
            crate::pass::ColorMask::ALL
        } else {
            crate::pass::ColorMask::R
        }
    }

    /// Runs the program on `machine` and reads the noise back: the slice of its 8-bit
    /// values (raw value `byte / 255`; a packed noise's `L / 65280`, grey the nearest
    /// byte), and their error against the model.
    pub fn run_on(&self, machine: &mut dyn Machine) -> Result<(Slice, LsbError)> {
        machine.run(&self.program, &self.input_refs())?;
        self.read_from(machine)
    }

    /// The noise of the program's last run on `machine`, as [`SliceProgram::run_on`]
    /// reads it, without running it again.
    pub fn read_from(&self, machine: &mut dyn Machine) -> Result<(Slice, LsbError)> {
        let image = machine.read(Target::Texture(self.noise))?;
        let error = match self.packed {
            true => LsbError::measure_packed(&image, &self.expected)?,
            false => LsbError::measure(&image.channel(0)?, &self.expected)?,
        };
        Ok((self.slice_of(&image)?, error))
    }

    /// The noise of the program's last run on `machine`, unjudged (a program built
    /// without expected values).
    pub(crate) fn read_unjudged(&self, machine: &mut dyn Machine) -> Result<Slice> {
        self.slice_of(&machine.read(Target::Texture(self.noise))?)
    }

    /// The slice of the noise texture's bytes `image`: its grey (red) channel, or its
    /// packed 16.8 codes.
    fn slice_of(&self, image: &crate::pass::Image) -> Result<Slice> {
        let (width, height) = (self.program.width(), self.program.height());
        if self.packed {
            let codes: Vec<f64> = crate::pass::combiner::packed_codes(image.rgba()).collect();
            return Ok(Slice {
                width,
                height,
                values: codes.iter().map(|&c| (c / 255.0) as f32).collect(),
                grey: codes.iter().map(|&c| c.round().min(255.0) as u8).collect(),
            });
        }
        let grey = image.channel(0)?;
        let values = grey.iter().map(|&b| f32::from(b) / 255.0).collect();
        Ok(Slice {
            width,
            height,
            values,
            grey,
        })
    }
}

/// The pass program of a slice (`None` for a reference method). Its inputs and
/// expected values count against [`MAX_BYTES`](crate::limits::MAX_BYTES) before they
/// are made.
pub fn slice_program(spec: &SliceSpec, programs: &ProgramOptions) -> Result<Option<SliceProgram>> {
    stack_program(spec, &[spec.r], programs, &|_| Some(0), true)
}

/// The host bytes a machine takes to run a program ([`Machine::host_bytes`]).
pub type MachineBytes<'a> = dyn Fn(&crate::pass::Program) -> Option<u64> + 'a;

/// The codes of a stack of slices `height` rows tall, slice `k` at the r code `rs[k]`:
/// texel `(x, y)` of slice `k` holds `(x, y, rs[k])`, each wrapping at 256.
fn slice_rows(rs: &[u8], height: u32) -> impl Fn(usize, &mut [[u8; 3]]) + '_ {
    let h = height as usize;
    move |y, row| {
        let (t, r) = ((y % h) as u8, rs[y / h]);
        for (x, c) in row.iter_mut().enumerate() {
            *c = [x as u8, t, r];
        }
    }
}

/// The pass program of a stack of slices of `spec`'s method, format and size, one
/// at each r of `rs` (`spec.r` is not read), with the model's expected values where
/// `judged`: slice `k` is
/// rows `k h` to `(k + 1) h` of a program `h` times `rs.len()` rows tall. Each texel of
/// a program reads only its own inputs, so a slice of the stack has the bytes it has
/// rendered alone; `None` for a reference method.
pub(crate) fn stack_program(
    spec: &SliceSpec,
    rs: &[f64],
    programs: &ProgramOptions,
    machine_bytes: &MachineBytes<'_>,
    judged: bool,
) -> Result<Option<SliceProgram>> {
    spec.validate()?;
    if !spec.method.is_program() {
        return Ok(None);
    }
    let codes: Vec<u8> = rs
        .iter()
        .map(|&r| {
            SliceSpec { r, ..*spec }.validate()?;
            spec.format.encode_wrapping(r)
        })
        .collect::<Result<_>>()?;
    // Too tall a stack is refused as too tall a program is, by its side.
    let height = u32::try_from(spec.height as usize * rs.len()).unwrap_or(u32::MAX);
    let rows = slice_rows(&codes, spec.height);
    let program = program_with(
        spec.method,
        spec.format,
        programs,
        (spec.width, height),
        (&rows, machine_bytes, judged),
    )?;
    Ok(Some(program))
}

/// The model's value at each texel of `spec`'s slice, as a slice program built with
/// `programs` expects it.
pub(crate) fn expected_of(spec: &SliceSpec, programs: &ProgramOptions) -> Result<Vec<f64>> {
    spec.validate()?;
    let r = spec.format.encode_wrapping(spec.r)?;
    let program = spec.method.program(spec.format, programs)?;
    let model = program.model();
    let r = [r];
    let rows = slice_rows(&r, spec.height);
    Ok(expected_values(&*model, &rows, (spec.width, spec.height)))
}

/// The pass program of `method` over any solid coordinates: texel `i` of the
/// `width` x `height` inputs holds the s, t, r codes `codes[i]` (an atlas of a mesh's
/// surface, or a slice). The expected values are the f64 model's at those codes.
pub fn program_over(
    method: Method,
    format: FixedPoint,
    programs: &ProgramOptions,
    width: u32,
    height: u32,
    codes: &[[u8; 3]],
) -> Result<SliceProgram> {
    crate::limits::check_side(width, height)?;
    let n = width as usize * height as usize;
    if codes.len() != n {
        return Err(ProgramError::LengthMismatch {
            what: "solid coordinate codes against texels",
            a: codes.len(),
            b: n,
        }
        .into());
    }
    program_with(
        method,
        format,
        programs,
        (width, height),
        (
            &|y, row| row.copy_from_slice(&codes[y * row.len()..(y + 1) * row.len()]),
            &|_| Some(0),
            true,
        ),
    )
}

/// [`program_over`] with the codes as a function of the texel, so a slice's are never
/// stored. Refuses a program whose run would take more than
/// [`MAX_BYTES`](crate::limits::MAX_BYTES) (the machine's `machine_bytes`, the inputs
/// and the expected values) before allocating its inputs.
fn program_with(
    method: Method,
    format: FixedPoint,
    programs: &ProgramOptions,
    (width, height): (u32, u32),
    (rows, machine_bytes, judged): (&RowCodes<'_>, &MachineBytes<'_>, bool),
) -> Result<SliceProgram> {
    crate::limits::check_side(width, height)?;
    let n = width as usize * height as usize;
    let noise_program = method.program(format, programs)?;
    let Built {
        program,
        noise,
        packed,
    } = noise_program.build(width, height)?;
    let inputs_kind = noise_program.inputs();
    // The run's host memory, before any of it is made: the machine's, the inputs and
    // the expected values.
    let machine = machine_bytes(&program);
    let rest = crate::limits::rgba_bytes(width, height, inputs_kind.count())
        .and_then(|b| b.checked_add(8 * n as u64));
    crate::limits::check_bytes(machine.zip(rest).and_then(|(a, b)| a.checked_add(b)))?;
    let model = noise_program.model();
    let expected = match judged {
        true => expected_values(&*model, rows, (width, height)),
        false => Vec::new(),
    };
    let inputs = inputs_kind.images_by_row(width, height, rows)?;
    Ok(SliceProgram {
        program,
        inputs,
        noise,
        expected,
        packed,
    })
}

/// The model's value at each texel of `width` x `height` whose row `y` has the codes
/// `rows(y)`. Where every texel has one r code (a slice) there are at most 65 536
/// distinct codes, each evaluated once: a 1024² slice repeats each 16 times.
fn expected_values(
    model: &dyn Fn([u8; 3]) -> f64,
    rows: &RowCodes<'_>,
    (width, height): (u32, u32),
) -> Vec<f64> {
    let (w, h) = (width as usize, height as usize);
    let mut codes = vec![[0u8; 3]; w * h];
    for (y, row) in codes.chunks_exact_mut(w.max(1)).enumerate() {
        rows(y, row);
    }
    let r = codes.first().map_or(0, |c| c[2]);
    if codes.len() <= 1 << 16 || codes.iter().any(|c| c[2] != r) {
        return codes.into_iter().map(model).collect();
    }
    let mut seen: Vec<Option<f64>> = vec![None; 1 << 16];
    codes
        .into_iter()
        .map(|[s, t, r]| {
            *seen[usize::from(s) << 8 | usize::from(t)].get_or_insert_with(|| model([s, t, r]))
        })
        .collect()
}

/// How a method's program is made from the options, at a fixed-point split.
type Registration = fn(FixedPoint, &ProgramOptions) -> Box<dyn NoiseProgram>;

impl Method {
    /// The registration of every [`NoiseProgram`]: how each method's program is made
    /// from the options; `None` for a reference.
    fn registration(self) -> Option<Registration> {
        Some(match self {
            Method::Sgi => |format, p| {
                Box::new(SgiOptions {
                    format,
                    ..p.sgi.clone()
                })
            },
            Method::General => |format, p| {
                Box::new(GeneralOptions {
                    format,
                    ..GeneralOptions::from(&p.sgi)
                })
            },
            Method::Combiner => |format, p| {
                Box::new(CombinerOptions {
                    format,
                    ..p.combiner.clone()
                })
            },
            Method::Plane => |format, p| {
                Box::new(PlaneOptions {
                    format,
                    ..PlaneOptions::from(&p.sgi)
                })
            },
            Method::Rayshade | Method::ValueLinear | Method::ValueCubic | Method::Model => {
                return None
            }
        })
    }

    /// The pass program of this method with `programs`' options at `format`: the
    /// registration of every [`NoiseProgram`]. With more than one octave, the
    /// program's 1/f sum ([`OctaveSum`]) of any program. The exclusive-or hash is the
    /// SGI and plane programs' ([`ProgramError::XorHashUnsupported`] names why the
    /// others have none).
    pub fn program(
        self,
        format: FixedPoint,
        programs: &ProgramOptions,
    ) -> Result<Box<dyn NoiseProgram>> {
        programs.octaves.validate()?;
        if programs.sgi.hash == crate::lattice::Hash::Xor
            && matches!(self, Method::General | Method::Combiner)
        {
            return Err(ProgramError::XorHashUnsupported {
                method: self.name(),
            }
            .into());
        }
        let Some(make) = self.registration() else {
            return Err(ProgramError::NotAProgram {
                method: self.name(),
            }
            .into());
        };
        let noise = make(format, programs);
        Ok(if programs.octaves.is_plain() {
            noise
        } else {
            Box::new(OctaveSum {
                noise,
                octaves: programs.octaves,
                band_limit: programs.band_limit,
            })
        })
    }
}

/// A pass-program slice on a GPU machine of any [`Precision`](crate::rules::Precision),
/// the noise read as values (floats for the float formats), with the error of those
/// values against the f64 model.
#[cfg(feature = "gpu")]
pub fn render_values(
    spec: &SliceSpec,
    gpu: &mut crate::gpu::GpuMachine,
    programs: &ProgramOptions,
) -> Result<(Slice, ProgramStats)> {
    let sp = slice_program(spec, programs)?.ok_or(ProgramError::NotAProgram {
        method: spec.method.name(),
    })?;
    gpu.run(&sp.program, &sp.input_refs())?;
    let values: Vec<f32> = gpu
        .read_values(Target::Texture(sp.noise))?
        .iter()
        .map(|t| t[0])
        .collect();
    let stats = ProgramStats {
        passes: sp.program.passes(),
        copies: sp.program.copies(),
        error: LsbError::measure_values(&values, &sp.expected)?,
    };
    Ok((Slice::of_values(spec, values), stats))
}

/// Where [`render_float`] runs Fused32.
#[derive(Debug)]
pub enum FloatBackend<'a> {
    /// The CPU, on this many threads.
    Cpu(usize),
    /// A GPU.
    #[cfg(feature = "gpu")]
    Gpu(&'a mut crate::gpu::Fused32Gpu),
    /// Without the `gpu` feature: no value (it holds the borrow's lifetime).
    #[cfg(not(feature = "gpu"))]
    #[doc(hidden)]
    NoGpu(
        std::convert::Infallible,
        std::marker::PhantomData<&'a mut ()>,
    ),
}

/// What [`render_float`] runs for `spec`: the slice's program (for its inputs and
/// model values, accumulating in 8-bit blends, since the algorithm is the same however
/// a program accumulates) and the program's algorithm in f32.
pub fn float_program(
    spec: &SliceSpec,
    programs: &ProgramOptions,
) -> Result<(SliceProgram, crate::float::Fused32)> {
    if !spec.method.is_program() {
        return Err(ProgramError::NoFused32 {
            method: spec.method.name(),
        }
        .into());
    }
    if !programs.octaves.is_plain() {
        return Err(ProgramError::NoFused32 {
            method: "an octave sum",
        }
        .into());
    }
    // The algorithm is the same however a program accumulates: judged against the
    // paper's (or the combiner's) model.
    let mut programs = programs.clone();
    programs.sgi.accumulate = Accumulate::Blend8;
    programs.combiner.accumulate = Accumulate::Blend8;
    let sp = slice_program(spec, &programs)?.ok_or(ProgramError::NotAProgram {
        method: spec.method.name(),
    })?;
    let algorithm = spec
        .method
        .program(spec.format, &programs)?
        .float32()
        .map(|f| crate::float::Fused32::of(&f))
        .ok_or(ProgramError::NoFused32 {
            method: spec.method.name(),
        })?;
    Ok((sp, algorithm))
}

/// A slice of a pass program by Fused32 ([`crate::float`]): the algorithm in f32
/// with no 8-bit quantization, and its error against the f64 model (same tables,
/// weights and interpolation; the combiner program's own model). [`ProgramError::NoFused32`]
/// for the references and octave sums.
pub fn render_float(
    spec: &SliceSpec,
    programs: &ProgramOptions,
    backend: FloatBackend<'_>,
) -> Result<(Slice, LsbError)> {
    let (sp, algorithm) = float_program(spec, programs)?;
    let values = match backend {
        FloatBackend::Cpu(threads) => algorithm.run(&sp.input_refs(), threads)?,
        #[cfg(feature = "gpu")]
        FloatBackend::Gpu(gpu) => gpu.run(&algorithm, &sp.input_refs())?,
        #[cfg(not(feature = "gpu"))]
        FloatBackend::NoGpu(never, _) => match never {},
    };
    let error = LsbError::measure_values(&values, &sp.expected)?;
    Ok((Slice::of_values(spec, values), error))
}

/// A reference method's value at a solid point; `None` for a pass program.
type Eval = Box<dyn Fn(DVec3) -> f64>;

fn reference(spec: &SliceSpec) -> Result<Option<Eval>> {
    Ok(Some(match spec.method {
        Method::Rayshade => {
            let n = Rayshade::new();
            Box::new(move |p| n.noise3(p))
        }
        Method::ValueLinear | Method::ValueCubic => {
            let interp = if spec.method == Method::ValueLinear {
                crate::lattice::Interp::Linear
            } else {
                crate::lattice::Interp::Cubic
            };
            let n = ValueNoise::new(interp);
            Box::new(move |p| n.noise3(p))
        }
        Method::Model => {
            let m = PaperModel::new(
                spec.format,
                LatticeTables::default(),
                WeightScale::Fracshift,
            );
            let f = spec.format;
            let r = f.encode_wrapping(spec.r)?;
            // Pixel x is the code x (mod 256) by construction of the domain.
            Box::new(move |p| {
                let s = (p.x * f64::from(f.shift())) as u32 as u8;
                let t = (p.y * f64::from(f.shift())) as u32 as u8;
                m.eval_codes([s, t, r])
            })
        }
        Method::Sgi | Method::Combiner | Method::General | Method::Plane => return Ok(None),
    }))
}

fn sample(spec: &SliceSpec, eval: Eval) -> Slice {
    let map = spec.method.unit_map();
    let n = (spec.width * spec.height) as usize;
    let mut values = Vec::with_capacity(n);
    let mut grey = Vec::with_capacity(n);
    for y in 0..spec.height {
        for x in 0..spec.width {
            let v = eval(spec.point(x, y));
            values.push(v as f32);
            grey.push(to_grey(v, map));
        }
    }
    Slice {
        width: spec.width,
        height: spec.height,
        values,
        grey,
    }
}
