//! Where a [`Noise`] runs: every machine of the crate named by one [`Backend`], and a
//! [`Runner`] that holds it between renders (its pipelines, tables and plans) and
//! times it.

use super::{Noise, Rendered, RenderedAtlas, Volume, VolumeCost};
use crate::machine::{FusedMachine, Machine, SoftMachine, Target};
use crate::pass::planner::Cost;
use crate::rules::{Precision, Rules};
use crate::scene::{Coordinates, Scene};
use crate::slice;
use crate::Result;
use std::time::Instant;

#[cfg(feature = "gpu")]
use super::GpuTarget;
#[cfg(feature = "gpu")]
use crate::gpu::{Context, Fused32Gpu, FusedGpu, GpuMachine, GpuOptions};

/// Every way the crate runs a noise program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Backend {
    /// The soft machine: the program op by op on the CPU, the byte-exact twin of a
    /// rule set.
    Soft,
    /// The fused CPU machine ([`FusedMachine`]): the whole program per texel, the same
    /// bytes, on `threads` threads (0: every core).
    FusedCpu {
        /// Threads (0: every core).
        threads: usize,
    },
    /// The program's algorithm in f32 with no 8-bit quantization
    /// ([`crate::float::Fused32`]), on `threads` CPU threads (0: every core).
    Fused32Cpu {
        /// Threads (0: every core).
        threads: usize,
    },
    /// The multipass GPU machine ([`GpuMachine`](crate::gpu::GpuMachine)), its
    /// framebuffers of `precision`, every save a texture copy or rendered to texture.
    Gpu {
        /// The framebuffer format: 8 bits (the paper's), or a float format whose
        /// values the precision sweep reads.
        precision: Precision,
        /// Render to texture (section 6.2): the same bytes with fewer copies.
        render_to_texture: bool,
    },
    /// The fused GPU machine ([`FusedGpu`](crate::gpu::FusedGpu)).
    FusedGpu,
    /// Fused32 on the GPU ([`Fused32Gpu`](crate::gpu::Fused32Gpu)).
    Fused32Gpu,
}

impl Backend {
    /// The multipass GPU machine on 8-bit framebuffers, every save a copy.
    pub const GPU: Backend = Backend::Gpu {
        precision: Precision::Unorm8,
        render_to_texture: false,
    };

    /// Whether it runs on a GPU.
    pub fn is_gpu(self) -> bool {
        matches!(
            self,
            Backend::Gpu { .. } | Backend::FusedGpu | Backend::Fused32Gpu
        )
    }

    /// The CPU backend that gives the same result: itself, or the soft machine, the
    /// fused CPU machine and Fused32 on every core for the GPU's three.
    pub fn cpu_twin(self) -> Backend {
        match self {
            Backend::Gpu { .. } => Backend::Soft,
            Backend::FusedGpu => Backend::FusedCpu { threads: 0 },
            Backend::Fused32Gpu => Backend::Fused32Cpu { threads: 0 },
            cpu => cpu,
        }
    }

    /// Whether it computes in f32 (no 8-bit bytes, judged by its values).
    pub fn is_float(self) -> bool {
        match self {
            Backend::Fused32Cpu { .. } | Backend::Fused32Gpu => true,
            Backend::Gpu { precision, .. } => precision != Precision::Unorm8,
            _ => false,
        }
    }

    /// Its name in reports: `soft multipass`, `fused8 cpu (2 threads)`, `gpu
    /// multipass`, `gpu multipass, render to texture`, `gpu multipass rgba16f`,
    /// `fused8 gpu`, `fused32 cpu (1 thread)`, `fused32 gpu`.
    pub fn name(self) -> String {
        let threads = |t: usize| {
            let t = resolve(t);
            format!("{t} thread{}", if t == 1 { "" } else { "s" })
        };
        match self {
            Backend::Soft => "soft multipass".into(),
            Backend::FusedCpu { threads: t } => format!("fused8 cpu ({})", threads(t)),
            Backend::Fused32Cpu { threads: t } => format!("fused32 cpu ({})", threads(t)),
            Backend::Gpu {
                precision: Precision::Unorm8,
                render_to_texture,
            } => match render_to_texture {
                false => "gpu multipass".into(),
                true => "gpu multipass, render to texture".into(),
            },
            Backend::Gpu { precision, .. } => format!("gpu multipass {}", precision.name()),
            Backend::FusedGpu => "fused8 gpu".into(),
            Backend::Fused32Gpu => "fused32 gpu".into(),
        }
    }
}

/// Threads asked for, 0 meaning every core.
fn resolve(threads: usize) -> usize {
    match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    }
}

/// The closure [`Runner::time`] times a run with: the fastest of its runs.
type Timed<'a> = dyn FnMut(&mut dyn FnMut() -> Result<()>) -> Result<()> + 'a;

/// A made [`Backend`]: its machine where it computes bytes (every call of a runner
/// then goes through [`Machine`]), else its own f32 render and timing.
trait Made: Send {
    /// The machine, where its results are bytes.
    fn bytes(&mut self) -> Option<&mut dyn Machine>;

    /// The machine as a render target on its device.
    #[cfg(feature = "gpu")]
    fn gpu(&mut self) -> Option<&mut dyn GpuTarget> {
        None
    }

    /// Texture copies per run (the multipass GPU machine's).
    fn texture_copies(&self) -> Option<usize> {
        None
    }

    /// An f32 backend's slice, judged by its values ([`Made::bytes`] is `None`).
    fn render_values(&mut self, _noise: &Noise, _size: (u32, u32, f64)) -> Result<Rendered> {
        Err(crate::ProgramError::NoFused32 {
            method: "a byte machine",
        }
        .into())
    }

    /// Times an f32 backend's run and readback; its memory in bytes.
    fn time_values(
        &mut self,
        _noise: &Noise,
        _size: (u32, u32, f64),
        _timed: &mut Timed<'_>,
    ) -> Result<u64> {
        Err(crate::ProgramError::NoFused32 {
            method: "a byte machine",
        }
        .into())
    }
}

impl Made for SoftMachine {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        Some(self)
    }
}

impl Made for FusedMachine {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        Some(self)
    }
}

/// Fused32 on the CPU, on this many threads.
struct Fused32Cpu(usize);

/// Fused32's slice on `backend`, judged by its values against the model.
fn render_fused32(
    noise: &Noise,
    (w, h, r): (u32, u32, f64),
    backend: slice::FloatBackend<'_>,
) -> Result<Rendered> {
    let (slice, error) = slice::render_float(&noise.spec(w, h, r), &noise.programs, backend)?;
    Ok(Rendered {
        slice,
        before: Cost::default(),
        after: Cost::default(),
        band_limit: None,
        error,
    })
}

/// A Fused32 run of `noise`'s slice by `run` (the algorithm, the inputs), timed.
fn time_fused32(
    noise: &Noise,
    (w, h, r): (u32, u32, f64),
    timed: &mut Timed<'_>,
    run: &mut dyn FnMut(&crate::float::Fused32, &[&crate::pass::Image]) -> Result<()>,
) -> Result<()> {
    let (sp, algorithm) = slice::float_program(&noise.spec(w, h, r), &noise.programs)?;
    timed(&mut || run(&algorithm, &sp.input_refs()))
}

impl Made for Fused32Cpu {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        None
    }

    fn render_values(&mut self, noise: &Noise, size: (u32, u32, f64)) -> Result<Rendered> {
        render_fused32(noise, size, slice::FloatBackend::Cpu(self.0))
    }

    fn time_values(
        &mut self,
        noise: &Noise,
        (w, h, r): (u32, u32, f64),
        timed: &mut Timed<'_>,
    ) -> Result<u64> {
        let threads = self.0;
        time_fused32(noise, (w, h, r), timed, &mut |f, inputs| {
            f.run(inputs, threads).map(drop)
        })?;
        Ok(crate::float::Fused32::memory_bytes(w as usize * h as usize))
    }
}

#[cfg(feature = "gpu")]
impl Made for GpuMachine {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        (self.options().precision == Precision::Unorm8).then_some(self as &mut dyn Machine)
    }

    fn gpu(&mut self) -> Option<&mut dyn GpuTarget> {
        Some(self)
    }

    fn texture_copies(&self) -> Option<usize> {
        Some(GpuMachine::texture_copies(self))
    }

    /// A float framebuffer's slice, judged by its values.
    fn render_values(&mut self, noise: &Noise, (w, h, r): (u32, u32, f64)) -> Result<Rendered> {
        let (slice, stats) = slice::render_values(&noise.spec(w, h, r), self, &noise.programs)?;
        let before = Cost::of(&noise.plan(w, h, r, None)?.slice.program);
        Ok(Rendered {
            slice,
            before,
            after: before,
            band_limit: None,
            error: stats.error,
        })
    }

    fn time_values(
        &mut self,
        noise: &Noise,
        (w, h, r): (u32, u32, f64),
        timed: &mut Timed<'_>,
    ) -> Result<u64> {
        let sp = noise.plan(w, h, r, None)?.slice;
        timed(&mut || {
            self.run(&sp.program, &sp.input_refs())?;
            self.read_values(Target::Texture(sp.noise)).map(drop)
        })?;
        Ok(self.memory_bytes())
    }
}

#[cfg(feature = "gpu")]
impl Made for FusedGpu {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        Some(self)
    }

    fn gpu(&mut self) -> Option<&mut dyn GpuTarget> {
        Some(self)
    }
}

#[cfg(feature = "gpu")]
impl Made for Fused32Gpu {
    fn bytes(&mut self) -> Option<&mut dyn Machine> {
        None
    }

    fn render_values(&mut self, noise: &Noise, size: (u32, u32, f64)) -> Result<Rendered> {
        render_fused32(noise, size, slice::FloatBackend::Gpu(self))
    }

    fn time_values(
        &mut self,
        noise: &Noise,
        (w, h, r): (u32, u32, f64),
        timed: &mut Timed<'_>,
    ) -> Result<u64> {
        time_fused32(noise, (w, h, r), timed, &mut |f, inputs| {
            self.run(f, inputs).map(drop)
        })?;
        Ok(self.memory_bytes())
    }
}

/// A [`Backend`] made, kept between renders: a machine keeps its pipelines, tables
/// and plans, so a second render of a program costs only its run.
pub struct Runner {
    backend: Backend,
    made: Box<dyn Made>,
    rules: Option<Rules>,
    adapter: String,
    /// The device of a GPU backend (the scene's raster runs on it too).
    #[cfg(feature = "gpu")]
    ctx: Option<Context>,
}

impl std::fmt::Debug for Runner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runner")
            .field("backend", &self.backend)
            .field("rules", &self.rules)
            .field("adapter", &self.adapter)
            .finish()
    }
}

/// A [`Timing`] of the fastest run, `seconds`, over `width` x `height` samples.
fn timing(
    seconds: f64,
    width: u32,
    height: u32,
    memory_bytes: u64,
    texture_copies: Option<usize>,
) -> Timing {
    Timing {
        seconds,
        msamples_per_s: f64::from(width) * f64::from(height) / seconds / 1e6,
        memory_bytes,
        texture_copies,
    }
}

/// Grey bytes as RGBA texels (alpha 255).
pub(crate) fn grey_rgba(grey: &[u8]) -> Vec<u8> {
    grey.iter().flat_map(|&g| [g, g, g, 255]).collect()
}

/// What [`Runner::render_scene`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRender {
    /// The atlas's solid coordinates.
    pub coords: Coordinates,
    /// The noise over the atlas.
    pub noise: RenderedAtlas,
    /// The mesh with its solid coordinates as colours (Figure 13a), RGBA.
    pub solid: Vec<u8>,
    /// The mesh textured with the noise (Figure 13b), RGBA.
    pub textured: Vec<u8>,
}

/// What [`Runner::time`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// The fastest run, render and readback, in seconds.
    pub seconds: f64,
    /// Samples (texels) per second of that run, in millions.
    pub msamples_per_s: f64,
    /// The bytes the backend held for the program ([`Machine::memory_bytes`]).
    pub memory_bytes: u64,
    /// Texture copies per run, on the multipass GPU machine (fewer when it renders
    /// to texture).
    pub texture_copies: Option<usize>,
}

impl Runner {
    /// A CPU backend following `rules` (a rule set of [`Rules`], or an adapter's
    /// probed ones); [`GpuError::NeedsGpu`](crate::GpuError::NeedsGpu) for a GPU
    /// backend.
    pub fn cpu(backend: Backend, rules: Rules) -> Result<Runner> {
        let made = match backend {
            Backend::Soft => Box::new(SoftMachine::with_rules(rules)) as Box<dyn Made>,
            Backend::FusedCpu { threads } => {
                Box::new(FusedMachine::with_rules(rules).threads(resolve(threads)))
            }
            Backend::Fused32Cpu { threads } => Box::new(Fused32Cpu(resolve(threads))),
            _ => {
                return Err(crate::GpuError::NeedsGpu {
                    backend: backend.name(),
                }
                .into())
            }
        };
        Ok(Runner {
            backend,
            made,
            rules: Some(rules),
            adapter: "cpu".into(),
            #[cfg(feature = "gpu")]
            ctx: None,
        })
    }

    /// Any backend on `ctx`'s adapter: the GPU ones on its device, the CPU ones as
    /// its twins (its probed rules; [`GpuError::RulesUnknown`](crate::GpuError::RulesUnknown)
    /// where the probe found none).
    #[cfg(feature = "gpu")]
    pub fn gpu(backend: Backend, ctx: &Context) -> Result<Runner> {
        Self::gpu_with(backend, ctx, None, false)
    }

    /// [`Runner::gpu`] under `rules` where given ([`Noise::rules`]): the CPU backends
    /// and the fused GPU machine compute them on any adapter; the multipass machine
    /// takes only the adapter's own ([`GpuError::MultipassRules`](crate::GpuError::MultipassRules)).
    /// `unverified` lets the multipass machine run where no soft twin vouches for its
    /// bytes ([`GpuOptions::unverified`]).
    #[cfg(feature = "gpu")]
    pub fn gpu_with(
        backend: Backend,
        ctx: &Context,
        rules: Option<Rules>,
        unverified: bool,
    ) -> Result<Runner> {
        let probed = ctx.probe()?.rules;
        let (made, rules): (Box<dyn Made>, _) = match backend {
            Backend::Gpu {
                precision,
                render_to_texture,
            } => {
                let options = GpuOptions {
                    precision,
                    render_to_texture,
                    unverified,
                    ..GpuOptions::default()
                };
                let machine = super::gpu::multipass(ctx, options, rules)?;
                (Box::new(machine), probed)
            }
            Backend::FusedGpu => {
                let machine = super::gpu::fused(ctx, rules)?;
                let rules = Some(*machine.rules());
                (Box::new(machine), rules)
            }
            Backend::Fused32Gpu => (Box::new(Fused32Gpu::new(ctx)?), probed),
            cpu => {
                let rules = rules
                    .or(probed)
                    .ok_or_else(|| crate::GpuError::RulesUnknown {
                        adapter: ctx.adapter_name().to_owned(),
                    })?;
                return Runner::cpu(cpu, rules);
            }
        };
        Ok(Runner {
            backend,
            made,
            rules,
            adapter: format!("{} ({})", ctx.adapter_name(), ctx.backend()),
            ctx: Some(ctx.clone()),
        })
    }

    /// The backend.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The rules its bytes follow, where known (the plans are pruned for them).
    pub fn rules(&self) -> Option<Rules> {
        self.rules
    }

    /// `cpu`, or the adapter and its graphics API.
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// Renders `noise`'s slice: pruned for the rules where pruning is on and the
    /// rules are known; an f32 backend's values judged against the model; a
    /// reference method sampled on the CPU, whatever the backend.
    pub fn render(&mut self, noise: &Noise, width: u32, height: u32, r: f64) -> Result<Rendered> {
        if !noise.method.is_program() {
            return noise.sampled(width, height, r);
        }
        let rules = self.rules;
        match self.made.bytes() {
            Some(m) => noise.render_on(m, rules.as_ref(), width, height, r),
            None => self.made.render_values(noise, (width, height, r)),
        }
    }

    /// Renders `noise` over an atlas's solid coordinates ([`Noise::render_atlas`]); an
    /// f32 backend has no atlas ([`ProgramError::NoFused32`](crate::ProgramError::NoFused32)).
    pub fn render_atlas(&mut self, noise: &Noise, coords: &Coordinates) -> Result<RenderedAtlas> {
        let rules = self.rules;
        match self.made.bytes() {
            Some(m) => noise.render_atlas(m, rules.as_ref(), coords),
            None => Err(crate::ProgramError::NoFused32 { method: "an atlas" }.into()),
        }
    }

    /// Figure 13: `scene`'s atlas rasterized, the noise rendered over it, and the mesh
    /// drawn `size` x `size` with its solid coordinates and with the noise, on the
    /// runner's GPU where it has one (else the CPU raster).
    pub fn render_scene(&mut self, noise: &Noise, scene: &Scene, size: u32) -> Result<SceneRender> {
        let (mesh, atlas, camera) = (&scene.mesh, &scene.atlas, &scene.camera);
        #[cfg(feature = "gpu")]
        if let Some(ctx) = self.ctx.clone() {
            use crate::gpu::scene::{rasterize_gpu, render_gpu};
            let coords = rasterize_gpu(&ctx, mesh, atlas, &scene.codes)?;
            let noise = self.render_atlas(noise, &coords)?;
            let grey = grey_rgba(&noise.noise);
            return Ok(SceneRender {
                solid: render_gpu(&ctx, mesh, atlas, &coords.figure(), size, camera)?,
                textured: render_gpu(&ctx, mesh, atlas, &grey, size, camera)?,
                coords,
                noise,
            });
        }
        let coords = crate::scene::rasterize(mesh, atlas, &scene.codes)?;
        let noise = self.render_atlas(noise, &coords)?;
        let grey = grey_rgba(&noise.noise);
        Ok(SceneRender {
            solid: crate::scene::render(mesh, atlas, &coords.figure(), size, camera)?,
            textured: crate::scene::render(mesh, atlas, &grey, size, camera)?,
            coords,
            noise,
        })
    }

    /// Renders `depth` slices of `width` x `height` from `r0`, one lattice code
    /// (`2^-b_f`) apart, on this runner's machine (its pipelines and tables made once);
    /// `on_slice(k)` after slice `k`. A CPU machine renders stacks of slices, each one
    /// program planned (and pruned) for its slices' `r`s; a GPU one plans each slice
    /// for its own. The same bytes as rendering each slice alone; not judged
    /// ([`Noise::volume_error`] measures the error).
    pub fn render_volume(
        &mut self,
        noise: &Noise,
        (width, height, depth): (u32, u32, u32),
        r0: f64,
        on_slice: &mut dyn FnMut(u32),
    ) -> Result<Volume> {
        if depth == 0 || depth > crate::limits::MAX_DEPTH {
            return Err(crate::ProgramError::InvalidVolume {
                width,
                height,
                depth,
                max: crate::limits::MAX_DEPTH,
            }
            .into());
        }
        // Each texel's f32 value and grey byte, kept for every slice.
        let texels = u64::from(width) * u64::from(height) * u64::from(depth);
        crate::limits::check_bytes(texels.checked_mul(5))?;
        let mut volume = Volume {
            slices: Vec::new(),
            cost: VolumeCost::default(),
        };
        let rules = self.rules;
        let cpu_bytes = !self.backend.is_gpu() && noise.method.is_program();
        match self.made.bytes().filter(|_| cpu_bytes) {
            // A CPU machine: stacks of slices, each stack one program.
            Some(m) => {
                let per = super::stack_depth(width, height);
                let mut k = 0;
                while k < depth {
                    let n = per.min(depth - k);
                    let rs: Vec<f64> = (k..k + n).map(|j| noise.slice_r(r0, j)).collect();
                    let (slices, plan) =
                        noise.render_stack_on(m, rules.as_ref(), (width, height), &rs)?;
                    volume.cost.add(n, &plan);
                    volume.slices.extend(slices);
                    (k..k + n).for_each(&mut *on_slice);
                    k += n;
                }
            }
            None => {
                for k in 0..depth {
                    let out = self.render(noise, width, height, noise.slice_r(r0, k))?;
                    volume
                        .cost
                        .add_costs(1, (&out.before, &out.after), out.band_limit);
                    volume.slices.push(out.slice);
                    on_slice(k);
                }
            }
        }
        Ok(volume)
    }

    /// Renders the volume the size of `texture` into it, on this runner's GPU machine
    /// ([`Noise::render_volume_into`]: a 3D `Rgba8Unorm` texture on the runner's
    /// device, no readback); [`GpuError::NeedsGpu`](crate::GpuError::NeedsGpu) for a
    /// CPU or f32 backend.
    #[cfg(feature = "gpu")]
    pub fn render_volume_into(
        &mut self,
        noise: &Noise,
        texture: &wgpu::Texture,
        r0: f64,
    ) -> Result<VolumeCost> {
        match (self.made.gpu(), &self.ctx) {
            (Some(m), Some(ctx)) => noise.render_volume_into_on(m, ctx, texture, r0),
            _ => Err(crate::GpuError::NeedsGpu {
                backend: self.backend.name(),
            }
            .into()),
        }
    }

    /// The fastest of `runs` renders of `noise`'s slice after one warm-up render
    /// (which makes the pipelines and tables), each its run and readback alone: the
    /// program is planned (and pruned) once, before.
    pub fn time(
        &mut self,
        noise: &Noise,
        (width, height, r): (u32, u32, f64),
        runs: usize,
    ) -> Result<Timing> {
        let mut fastest = f64::INFINITY;
        let mut timed = |once: &mut dyn FnMut() -> Result<()>| -> Result<()> {
            for k in 0..=runs.max(1) {
                let start = Instant::now();
                once()?;
                if k > 0 {
                    fastest = fastest.min(start.elapsed().as_secs_f64());
                }
            }
            Ok(())
        };
        let rules = self.rules;
        let texture_copies = self.made.texture_copies();
        let memory_bytes = match self.made.bytes() {
            Some(m) => {
                let sp = noise.plan(width, height, r, rules.as_ref())?.slice;
                timed(&mut || {
                    m.run(&sp.program, &sp.input_refs())?;
                    m.read(Target::Texture(sp.noise)).map(drop)
                })?;
                m.memory_bytes()
            }
            None => self
                .made
                .time_values(noise, (width, height, r), &mut timed)?,
        };
        Ok(timing(fastest, width, height, memory_bytes, texture_copies))
    }
}
