//! Where a [`Noise`] runs: every machine of the crate named by one [`Backend`], and a
//! [`Runner`] that holds it between renders (its pipelines, tables and plans) and
//! times it.

use super::{Noise, Rendered, RenderedAtlas, Volume, VolumeCost};
use crate::fb::{Precision, Rules};
use crate::machine::{FusedMachine, Machine, SoftMachine, Target};
use crate::pass::optimize::Cost;
use crate::scene::{Coordinates, Scene};
use crate::slice;
use crate::Result;
use std::time::Instant;

#[cfg(feature = "gpu")]
use crate::gpu::{Context, Float32Gpu, FusedGpu, GpuMachine, GpuOptions};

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
    /// ([`crate::float::Float32`]), on `threads` CPU threads (0: every core).
    Float32Cpu {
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
    /// Fused32 on the GPU ([`Float32Gpu`](crate::gpu::Float32Gpu)).
    Float32Gpu,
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
            Backend::Gpu { .. } | Backend::FusedGpu | Backend::Float32Gpu
        )
    }

    /// The CPU backend that gives the same result: itself, or the soft machine, the
    /// fused CPU machine and Fused32 on every core for the GPU's three.
    pub fn cpu_twin(self) -> Backend {
        match self {
            Backend::Gpu { .. } => Backend::Soft,
            Backend::FusedGpu => Backend::FusedCpu { threads: 0 },
            Backend::Float32Gpu => Backend::Float32Cpu { threads: 0 },
            cpu => cpu,
        }
    }

    /// Whether it computes in f32 (no 8-bit bytes, judged by its values).
    pub fn is_float(self) -> bool {
        match self {
            Backend::Float32Cpu { .. } | Backend::Float32Gpu => true,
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
            Backend::Float32Cpu { threads: t } => format!("fused32 cpu ({})", threads(t)),
            Backend::Gpu {
                precision: Precision::Unorm8,
                render_to_texture,
            } => match render_to_texture {
                false => "gpu multipass".into(),
                true => "gpu multipass, render to texture".into(),
            },
            Backend::Gpu { precision, .. } => format!("gpu multipass {}", precision.name()),
            Backend::FusedGpu => "fused8 gpu".into(),
            Backend::Float32Gpu => "fused32 gpu".into(),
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

enum Engine {
    Machine(Box<dyn Machine>),
    #[cfg(feature = "gpu")]
    Gpu(Box<GpuMachine>),
    #[cfg(feature = "gpu")]
    FusedGpu(Box<FusedGpu>),
    Float32Cpu(usize),
    #[cfg(feature = "gpu")]
    Float32Gpu(Box<Float32Gpu>),
}

/// A [`Backend`] made, kept between renders: a machine keeps its pipelines, tables
/// and plans, so a second render of a program costs only its run.
pub struct Runner {
    backend: Backend,
    engine: Engine,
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
        let engine = match backend {
            Backend::Soft => Engine::Machine(Box::new(SoftMachine::with_rules(rules))),
            Backend::FusedCpu { threads } => Engine::Machine(Box::new(
                FusedMachine::with_rules(rules).threads(resolve(threads)),
            )),
            Backend::Float32Cpu { threads } => Engine::Float32Cpu(resolve(threads)),
            _ => {
                return Err(crate::GpuError::NeedsGpu {
                    backend: backend.name(),
                }
                .into())
            }
        };
        Ok(Runner {
            backend,
            engine,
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
        let (engine, rules) = match backend {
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
                (Engine::Gpu(Box::new(machine)), probed)
            }
            Backend::FusedGpu => {
                let machine = super::gpu::fused(ctx, rules)?;
                let rules = Some(*machine.rules());
                (Engine::FusedGpu(Box::new(machine)), rules)
            }
            Backend::Float32Gpu => (Engine::Float32Gpu(Box::new(Float32Gpu::new(ctx)?)), probed),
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
            engine,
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
            // A reference: sampled on the CPU, no program, no error of its own.
            return Ok(Rendered {
                slice: slice::render(&noise.spec(width, height, r))?,
                before: Cost::default(),
                after: Cost::default(),
                band_limit: None,
                error: crate::accuracy::LsbError::default(),
            });
        }
        let rules = self.rules;
        match &mut self.engine {
            Engine::Machine(m) => noise.render_on(m.as_mut(), rules.as_ref(), width, height, r),
            #[cfg(feature = "gpu")]
            Engine::FusedGpu(m) => noise.render_on(m.as_mut(), rules.as_ref(), width, height, r),
            #[cfg(feature = "gpu")]
            Engine::Gpu(m) if !self.backend.is_float() => {
                noise.render_on(m.as_mut(), rules.as_ref(), width, height, r)
            }
            #[cfg(feature = "gpu")]
            Engine::Gpu(m) => {
                let spec = noise.spec(width, height, r);
                let (slice, stats) = slice::render_values(&spec, m, &noise.programs)?;
                let before = Cost::of(&noise.plan(width, height, r, None)?.slice.program);
                Ok(Rendered {
                    slice,
                    before,
                    after: before,
                    band_limit: None,
                    error: stats.error,
                })
            }
            engine => {
                let spec = noise.spec(width, height, r);
                let backend = match engine {
                    Engine::Float32Cpu(t) => slice::FloatBackend::Cpu(*t),
                    #[cfg(feature = "gpu")]
                    Engine::Float32Gpu(g) => slice::FloatBackend::Gpu(g),
                    _ => unreachable!("the machines are matched above"),
                };
                let (slice, error) = slice::render_float(&spec, &noise.programs, backend)?;
                Ok(Rendered {
                    slice,
                    before: Cost::default(),
                    after: Cost::default(),
                    band_limit: None,
                    error,
                })
            }
        }
    }

    /// Renders `noise` over an atlas's solid coordinates ([`Noise::render_atlas`]); an
    /// f32 backend has no atlas ([`ProgramError::NoFloat32`](crate::ProgramError::NoFloat32)).
    pub fn render_atlas(&mut self, noise: &Noise, coords: &Coordinates) -> Result<RenderedAtlas> {
        let rules = self.rules;
        match &mut self.engine {
            Engine::Machine(m) => noise.render_atlas(m.as_mut(), rules.as_ref(), coords),
            #[cfg(feature = "gpu")]
            Engine::FusedGpu(m) => noise.render_atlas(m.as_mut(), rules.as_ref(), coords),
            #[cfg(feature = "gpu")]
            Engine::Gpu(m) if !self.backend.is_float() => {
                noise.render_atlas(m.as_mut(), rules.as_ref(), coords)
            }
            _ => Err(crate::ProgramError::NoFloat32 { method: "an atlas" }.into()),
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
        match &mut self.engine {
            // A CPU machine: stacks of slices, each stack one program.
            Engine::Machine(m) if noise.method.is_program() => {
                let per = super::stack_depth(width, height);
                let mut k = 0;
                while k < depth {
                    let n = per.min(depth - k);
                    let rs: Vec<f64> = (k..k + n).map(|j| noise.slice_r(r0, j)).collect();
                    let (slices, plan) =
                        noise.render_stack_on(m.as_mut(), rules.as_ref(), (width, height), &rs)?;
                    volume.cost.add(n, &plan);
                    volume.slices.extend(slices);
                    (k..k + n).for_each(&mut *on_slice);
                    k += n;
                }
            }
            _ => {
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
        let ctx = self.ctx.clone();
        match (&mut self.engine, ctx) {
            (Engine::Gpu(m), Some(ctx)) => {
                noise.render_volume_into_on(m.as_mut(), &ctx, texture, r0)
            }
            (Engine::FusedGpu(m), Some(ctx)) => {
                noise.render_volume_into_on(m.as_mut(), &ctx, texture, r0)
            }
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
        let mut on = |m: &mut dyn Machine| -> Result<(u64, Option<usize>)> {
            let sp = noise.plan(width, height, r, rules.as_ref())?.slice;
            timed(&mut || {
                m.run(&sp.program, &sp.input_refs())?;
                m.read(Target::Texture(sp.noise)).map(drop)
            })?;
            Ok((m.memory_bytes(), None))
        };
        let (memory_bytes, texture_copies) = match &mut self.engine {
            Engine::Machine(m) => on(m.as_mut())?,
            #[cfg(feature = "gpu")]
            Engine::FusedGpu(m) => on(m.as_mut())?,
            #[cfg(feature = "gpu")]
            Engine::Gpu(m) => {
                let float = self.backend.is_float();
                let sp = noise
                    .plan(width, height, r, rules.as_ref().filter(|_| !float))?
                    .slice;
                timed(&mut || {
                    m.run(&sp.program, &sp.input_refs())?;
                    match float {
                        true => m.read_values(Target::Texture(sp.noise)).map(drop),
                        false => m.read(Target::Texture(sp.noise)).map(drop),
                    }
                })?;
                (m.memory_bytes(), Some(m.texture_copies()))
            }
            Engine::Float32Cpu(t) => {
                let (sp, algorithm) =
                    slice::float_program(&noise.spec(width, height, r), &noise.programs)?;
                let t = *t;
                timed(&mut || algorithm.run(&sp.input_refs(), t).map(drop))?;
                let texels = width as usize * height as usize;
                (crate::float::Float32::memory_bytes(texels), None)
            }
            #[cfg(feature = "gpu")]
            Engine::Float32Gpu(g) => {
                let (sp, algorithm) =
                    slice::float_program(&noise.spec(width, height, r), &noise.programs)?;
                timed(&mut || g.run(&algorithm, &sp.input_refs()).map(drop))?;
                (g.memory_bytes(), None)
            }
        };
        Ok(timing(fastest, width, height, memory_bytes, texture_copies))
    }
}
