//! The GPU half of [`Noise`] (the `gpu` feature): slices read back, rendered into the
//! application's texture, and atlases written into its texture.

use super::{Backend, Noise, Planned, Rendered, RenderedAtlas, VolumeCost};
use crate::gpu::{Context, FusedGpu, GpuMachine, GpuOptions};
use crate::machine::{Machine, Target};
use crate::rules::Precision;
use crate::scene::Coordinates;
use crate::Result;
use crate::{GpuError, ProgramError};

impl Noise {
    /// Renders a slice on `ctx`'s GPU and reads it back, pruned for the adapter's
    /// probed rules (unpruned where the probe matched none).
    pub fn render_gpu(&self, ctx: &Context, width: u32, height: u32, r: f64) -> Result<Rendered> {
        let backend = match self.fused {
            true => Backend::FusedGpu,
            false => Backend::Gpu {
                precision: self.precision,
                render_to_texture: false,
            },
        };
        super::Runner::gpu_with(backend, ctx, self.rules, self.unverified)?
            .render(self, width, height, r)
    }

    /// The GPU machine these settings run on (the fused or the multipass one, at the
    /// framebuffer format asked for), to keep between calls of
    /// [`Noise::render_into_on`]: it makes its pipelines and tables once per program.
    pub fn gpu_machine(&self, ctx: &Context) -> Result<Box<dyn GpuTarget>> {
        Ok(if self.fused {
            Box::new(fused(ctx, self.rules)?)
        } else {
            let options = GpuOptions {
                precision: self.precision,
                unverified: self.unverified,
                ..GpuOptions::default()
            };
            Box::new(multipass(ctx, options, self.rules)?)
        })
    }

    /// Renders the slice at `r` the size of `texture` into it, on `ctx`'s device: an
    /// `Rgba8Unorm` texture of one sample and one layer with `COPY_DST` usage that the
    /// application made on the device it lent ([`Context::from_device`]); of a
    /// mipmapped texture, level 0 is written. Every channel holds the noise byte but
    /// alpha, which holds what the program leaves there. Returns the cost.
    ///
    /// Each call makes a new machine (its pipelines and tables); an application that
    /// renders every frame keeps one from [`Noise::gpu_machine`] and calls
    /// [`Noise::render_into_on`].
    pub fn render_into(&self, ctx: &Context, texture: &wgpu::Texture, r: f64) -> Result<Planned> {
        let mut machine = self.gpu_machine(ctx)?;
        self.render_into_on(machine.as_mut(), ctx, texture, r)
    }

    /// [`Noise::render_into`] on a machine made by [`Noise::gpu_machine`] on `ctx`.
    pub fn render_into_on(
        &self,
        machine: &mut dyn GpuTarget,
        ctx: &Context,
        texture: &wgpu::Texture,
        r: f64,
    ) -> Result<Planned> {
        check_target(texture, self.precision, wgpu::TextureDimension::D2)?;
        let plan = self.slice_into(machine, ctx, texture, (r, 0), true)?;
        ctx.wait()?;
        Ok(plan)
    }

    /// Renders the volume the size of `texture` into it, on `ctx`'s device: slice `k`
    /// (at `r0 + k 2^-b_f`, as [`Noise::render_volume`] steps) into its layer `k`.
    /// `texture` is a 3D `Rgba8Unorm` texture with `COPY_DST` usage on the device `ctx`
    /// lends ([`Context::create_volume_texture`] makes one). Nothing is read back: one
    /// machine (its pipelines and tables) serves every slice, and each slice runs the
    /// plan pruned for it.
    pub fn render_volume_into(
        &self,
        ctx: &Context,
        texture: &wgpu::Texture,
        r0: f64,
    ) -> Result<VolumeCost> {
        let mut machine = self.gpu_machine(ctx)?;
        self.render_volume_into_on(machine.as_mut(), ctx, texture, r0)
    }

    /// [`Noise::render_volume_into`] on a machine made by [`Noise::gpu_machine`] on
    /// `ctx`.
    pub fn render_volume_into_on(
        &self,
        machine: &mut dyn GpuTarget,
        ctx: &Context,
        texture: &wgpu::Texture,
        r0: f64,
    ) -> Result<VolumeCost> {
        check_target(texture, self.precision, wgpu::TextureDimension::D3)?;
        let mut cost = VolumeCost::default();
        for z in 0..texture.depth_or_array_layers() {
            let plan = self.slice_into(machine, ctx, texture, (self.slice_r(r0, z), z), false)?;
            cost.add(1, &plan);
        }
        ctx.wait()?;
        Ok(cost)
    }

    /// Runs the slice at `r` on `machine` and copies its noise into layer `z` of
    /// `texture` (submitted, not waited for: the queue keeps the copy before the next
    /// run's writes). The plan holds the model's expected values where `judged` (the
    /// caller may measure the error: `render_into_on`); a volume's slices are not.
    fn slice_into(
        &self,
        machine: &mut dyn GpuTarget,
        ctx: &Context,
        texture: &wgpu::Texture,
        (r, z): (f64, u32),
        judged: bool,
    ) -> Result<Planned> {
        let (width, height) = (texture.width(), texture.height());
        // Pruned for the rules of the machine that runs.
        let rules = machine.rules();
        let plan = self.plan_for((width, height, r), rules.as_ref(), &|_| Some(0), judged)?;
        let sp = &plan.slice;
        machine.run(&sp.program, &sp.input_refs())?;
        let target = Target::Texture(sp.noise);
        let source = machine
            .gpu_texture(target)
            .ok_or_else(|| crate::machine::not_an_output(target))?;
        ctx.scoped("copying the noise into the application's texture", || {
            let mut encoder =
                ctx.device()
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("mpnoise render_into"),
                    });
            encoder.copy_texture_to_texture(
                source.as_image_copy(),
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 0, z },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
            ctx.queue().submit([encoder.finish()]);
        })?;
        Ok(plan)
    }
}

/// Checks that `texture` is one [`Noise::render_into`] and
/// [`Noise::render_atlas_into`] can write.
fn check_target(
    texture: &wgpu::Texture,
    precision: Precision,
    dimension: wgpu::TextureDimension,
) -> Result<()> {
    let name = match dimension {
        wgpu::TextureDimension::D3 => "3D",
        _ => "2D",
    };
    // A 2D texture of several layers (an array) is no slice's target: only layer 0
    // would be written; nor is a multisampled one, which no copy can write.
    let layered = dimension == wgpu::TextureDimension::D2 && texture.depth_or_array_layers() != 1;
    if texture.format() != crate::gpu::FORMAT
        || !texture.usage().contains(wgpu::TextureUsages::COPY_DST)
        || texture.dimension() != dimension
        || layered
        || texture.sample_count() != 1
    {
        return Err(GpuError::TargetTexture {
            dimension: name,
            format: format!(
                "{:?} {:?} of {} layers and {} samples",
                texture.dimension(),
                texture.format(),
                texture.depth_or_array_layers(),
                texture.sample_count()
            ),
            usage: format!("{:?}", texture.usage()),
        }
        .into());
    }
    if dimension == wgpu::TextureDimension::D3
        && texture.depth_or_array_layers() > crate::limits::MAX_DEPTH
    {
        return Err(ProgramError::InvalidVolume {
            width: texture.width(),
            height: texture.height(),
            depth: texture.depth_or_array_layers(),
            max: crate::limits::MAX_DEPTH,
        }
        .into());
    }
    if precision != Precision::Unorm8 {
        return Err(GpuError::TargetTexture {
            dimension: name,
            format: format!(
                "{:?} framebuffers",
                crate::gpu::machine::precision_format(precision)
            ),
            usage: format!("{:?}", texture.usage()),
        }
        .into());
    }
    Ok(())
}

impl Noise {
    /// Runs the noise over an atlas on `ctx`'s GPU ([`Noise::render_atlas`], pruned for
    /// the adapter's probed rules) and writes it into `texture`, an `Rgba8Unorm`
    /// texture of the atlas's size with `COPY_DST` usage on the device `ctx` lends:
    /// the noise byte in R, G and B, alpha 255 on the charts and 0 elsewhere.
    pub fn render_atlas_into(
        &self,
        ctx: &Context,
        coords: &Coordinates,
        texture: &wgpu::Texture,
    ) -> Result<RenderedAtlas> {
        check_target(texture, self.precision, wgpu::TextureDimension::D2)?;
        if (texture.width(), texture.height()) != (coords.width, coords.height) {
            return Err(ProgramError::SizeMismatch {
                a_width: texture.width(),
                a_height: texture.height(),
                b_width: coords.width,
                b_height: coords.height,
            }
            .into());
        }
        let mut machine = self.gpu_machine(ctx)?;
        let rules = machine.rules();
        let out = self.render_atlas(machine.as_mut(), rules.as_ref(), coords)?;
        ctx.upload(texture, out.image(coords)?.rgba())?;
        ctx.wait()?;
        Ok(out)
    }
}

/// The fused GPU machine under `rules`, else under the adapter's probed rules
/// ([`FusedGpu::new`]).
pub(crate) fn fused(ctx: &Context, rules: Option<crate::rules::Rules>) -> Result<FusedGpu> {
    match rules {
        Some(rules) => FusedGpu::checked(ctx, rules),
        None => FusedGpu::new(ctx),
    }
}

/// The multipass GPU machine with `options`, where `rules` (if named) are the
/// adapter's own.
pub(crate) fn multipass(
    ctx: &Context,
    options: GpuOptions,
    rules: Option<crate::rules::Rules>,
) -> Result<GpuMachine> {
    if let (Some(named), Precision::Unorm8) = (rules, options.precision) {
        let probed = ctx.probe()?.rules;
        if probed != Some(named) {
            return Err(GpuError::MultipassRules {
                adapter: ctx.adapter_name().to_owned(),
                probed: probed.map_or_else(|| "none found".to_owned(), |r| r.to_string()),
                named: named.to_string(),
            }
            .into());
        }
    }
    GpuMachine::with_options(ctx, options)
}

/// A GPU machine whose results stay on the GPU as textures ([`GpuMachine`],
/// [`FusedGpu`]).
pub trait GpuTarget: Machine {
    /// The texture of a target of the last run, if the machine computed it.
    fn gpu_texture(&self, target: Target) -> Option<&wgpu::Texture>;

    /// The rules its bytes follow, where known: the fused machine's own, the
    /// multipass machine's adapter's (probed; `None` on an unverified adapter or a
    /// float framebuffer). Plans are pruned for these.
    fn rules(&self) -> Option<crate::rules::Rules>;
}

impl GpuTarget for GpuMachine {
    fn gpu_texture(&self, target: Target) -> Option<&wgpu::Texture> {
        self.texture(target)
    }

    fn rules(&self) -> Option<crate::rules::Rules> {
        if self.options().precision != Precision::Unorm8 {
            return None;
        }
        self.context().probe().ok().and_then(|p| p.rules)
    }
}

impl GpuTarget for FusedGpu {
    fn gpu_texture(&self, target: Target) -> Option<&wgpu::Texture> {
        self.texture(target)
    }

    fn rules(&self) -> Option<crate::rules::Rules> {
        Some(*FusedGpu::rules(self))
    }
}
