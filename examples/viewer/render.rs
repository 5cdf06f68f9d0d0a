//! The noise tab's rendering: the settings' noise run into one `Rgba8Unorm` texture
//! on eframe's device, which egui shows with no readback. The GPU machines are kept
//! between frames (`Noise::render_into_on`); the CPU machines' bytes are uploaded.

use crate::settings::{BackendSel, Settings};
use eframe::egui;
use mpnoise::accuracy::LsbError;
use mpnoise::gpu::Context;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine};
use mpnoise::pass::planner::Cost;
use mpnoise::rules::Rules;
use mpnoise::{GpuTarget, Planned};
use std::time::{Duration, Instant};

/// eframe's device as the crate borrows it, and what the probe found there.
pub struct Gpu {
    pub ctx: Context,
    pub probed: Option<Rules>,
    pub renderer: std::sync::Arc<eframe::epaint::mutex::RwLock<eframe::egui_wgpu::Renderer>>,
}

/// The figures of the last render.
#[derive(Debug, Clone)]
pub struct Stats {
    /// Seconds the render call took (the program's run, and the upload or copy).
    pub seconds: f64,
    pub before: Cost,
    pub after: Cost,
    pub samples: u64,
    /// Against the model, at the settings it was measured at.
    pub error: Option<LsbError>,
}

/// The noise texture and the machines that fill it.
#[derive(Default)]
pub struct NoiseView {
    texture: Option<(wgpu::Texture, egui::TextureId)>,
    gpu_machine: Option<(bool, Box<dyn GpuTarget>)>,
    cpu: Option<(BackendSel, Rules, Box<dyn Machine>)>,
    last: Option<Settings>,
    plan: Option<Planned>,
    measured: Option<(Settings, Instant)>,
    pub stats: Option<Stats>,
    /// Why the last render failed.
    pub failure: Option<String>,
    /// The bytes last read back or computed (R of each texel), for the cursor.
    pub grey: Option<(u32, Vec<u8>)>,
}

/// The most often the GPU error figure reads the noise back.
const MEASURE_EVERY: Duration = Duration::from_millis(400);

impl NoiseView {
    /// The texture egui shows and its side, once one render made it.
    pub fn shown(&self) -> Option<(egui::TextureId, u32)> {
        self.texture.as_ref().map(|(t, id)| (*id, t.width()))
    }

    /// Whether these settings render every frame (the fused backends) rather than
    /// when a setting changes.
    pub fn every_frame(s: &Settings) -> bool {
        s.backend.fused()
    }

    /// Renders the settings' noise if it is due: every frame for a fused backend,
    /// when the settings changed otherwise. Returns whether it rendered.
    pub fn update(&mut self, gpu: &Gpu, s: &Settings) -> bool {
        let key = s.render_key();
        if !Self::every_frame(s) && self.last.as_ref() == Some(&key) {
            return false;
        }
        self.last = Some(key.clone());
        match self.render(gpu, s, &key) {
            Ok(()) => self.failure = None,
            Err(e) => {
                self.failure = Some(e);
                self.stats = None;
            }
        }
        true
    }

    fn target(&mut self, gpu: &Gpu, size: u32) -> Result<&wgpu::Texture, String> {
        if self.texture.as_ref().map(|(t, _)| t.width()) != Some(size) {
            let texture = gpu
                .ctx
                .create_texture("viewer noise", size, size)
                .map_err(|e| e.to_string())?;
            let view = texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("viewer noise view"),
                ..Default::default()
            });
            let mut renderer = gpu.renderer.write();
            let id = match self.texture.take() {
                Some((_, id)) => {
                    renderer.update_egui_texture_from_wgpu_texture(
                        gpu.ctx.device(),
                        &view,
                        wgpu::FilterMode::Nearest,
                        id,
                    );
                    id
                }
                None => renderer.register_native_texture(
                    gpu.ctx.device(),
                    &view,
                    wgpu::FilterMode::Nearest,
                ),
            };
            self.texture = Some((texture, id));
        }
        Ok(&self.texture.as_ref().expect("made above").0)
    }

    fn render(&mut self, gpu: &Gpu, s: &Settings, key: &Settings) -> Result<(), String> {
        let noise = s.noise()?;
        let size = s.size;
        let texture = self.target(gpu, size)?.clone();
        let e = |e: mpnoise::Error| e.to_string();
        let start = Instant::now();
        let (before, after, error) = if s.backend.gpu() {
            let fused = s.backend.fused();
            if self.gpu_machine.as_ref().map(|(f, _)| *f) != Some(fused) {
                self.gpu_machine = Some((fused, noise.gpu_machine(&gpu.ctx).map_err(e)?));
            }
            let (_, machine) = self.gpu_machine.as_mut().expect("made above");
            let plan = noise
                .render_into_on(machine.as_mut(), &gpu.ctx, &texture, s.r)
                .map_err(e)?;
            let costs = (plan.before, plan.after);
            self.plan = Some(plan);
            (costs.0, costs.1, None)
        } else {
            let rules = s.cpu_rules(gpu.probed)?;
            let fresh = !matches!(&self.cpu, Some((b, r, _)) if *b == s.backend && *r == rules);
            if fresh {
                let machine: Box<dyn Machine> = match s.backend {
                    BackendSel::Soft => Box::new(SoftMachine::with_rules(rules)),
                    _ => Box::new(FusedMachine::with_rules(rules)),
                };
                self.cpu = Some((s.backend, rules, machine));
            }
            let (_, rules, machine) = self.cpu.as_mut().expect("made above");
            let out = noise
                .render_on(machine.as_mut(), Some(rules), size, size, s.r)
                .map_err(e)?;
            let rgba: Vec<u8> = out
                .slice
                .grey
                .iter()
                .flat_map(|&g| [g, g, g, 255])
                .collect();
            gpu.ctx.upload(&texture, &rgba).map_err(e)?;
            gpu.ctx.wait().map_err(e)?;
            self.grey = Some((size, out.slice.grey));
            self.measured = Some((key.clone(), Instant::now()));
            (out.before, out.after, Some(out.error))
        };
        let seconds = start.elapsed().as_secs_f64();
        let error = match error {
            Some(e) => Some(e),
            None => self.measure(key)?,
        };
        self.stats = Some(Stats {
            seconds,
            before,
            after,
            samples: u64::from(size) * u64::from(size),
            error,
        });
        Ok(())
    }

    /// The GPU render's error against the model: the noise read back from the kept
    /// machine, when the settings changed and at most every [`MEASURE_EVERY`] (the
    /// figure shown says at which `r`). The render itself reads nothing back.
    fn measure(&mut self, key: &Settings) -> Result<Option<LsbError>, String> {
        let last = self.stats.as_ref().and_then(|s| s.error.clone());
        if let Some((k, at)) = &self.measured {
            if k == key || at.elapsed() < MEASURE_EVERY {
                return Ok(last);
            }
        }
        let (Some(plan), Some((_, machine))) = (&self.plan, self.gpu_machine.as_mut()) else {
            return Ok(last);
        };
        let (slice, error) = plan
            .slice
            .read_from(machine.as_mut())
            .map_err(|e| e.to_string())?;
        self.grey = Some((slice.width, slice.grey));
        self.measured = Some((key.clone(), Instant::now()));
        Ok(Some(error))
    }
}
