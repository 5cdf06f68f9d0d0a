//! The window: controls on the left, live figures on top, and three tabs (the
//! noise, the pass scrubber, the scene).

use crate::passes::Scrubber;
use crate::render::{Gpu, NoiseView};
use crate::scene::SceneView;
use crate::settings::{self, BackendSel, Channel, MeshSel, MethodSel, Settings, Tab};
use eframe::egui::{self, Color32, Rect, Sense, Vec2};
use serde_json::json;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What the run ended with, read by `main` once the window closed.
#[derive(Debug, Clone, Default)]
pub struct Outcome(Arc<Mutex<Option<String>>>);

impl Outcome {
    fn fail(&self, why: String) {
        *self.0.lock().expect("not poisoned") = Some(why);
    }

    pub fn failure(&self) -> Option<String> {
        self.0.lock().expect("not poisoned").clone()
    }
}

/// A screenshot to take after some frames, once the layout holds still.
struct Shot {
    path: PathBuf,
    after: u32,
    /// The regions when the capture was asked for: the image is of that frame or the
    /// next, so it is kept only where the regions are still these.
    requested: Option<Vec<Region>>,
    /// The last frame's regions, and for how many frames in a row they have been so.
    stable: (Vec<Region>, u32),
    image: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
}

/// Frames in a row with the same regions before a capture is asked for (a window
/// that the X server sizes late moves its panels in the first frames).
const STILL_FRAMES: u32 = 3;

/// Where an image was painted, in the window's physical pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Region {
    name: &'static str,
    rect: [u32; 4],
    zoom: u32,
}

pub struct App {
    s: Settings,
    gpu: Gpu,
    noise: NoiseView,
    scrub: Scrubber,
    scene: SceneView,
    path: Option<PathBuf>,
    shot: Option<Shot>,
    outcome: Outcome,
    frame: u32,
    last_frame: Instant,
    frame_seconds: f64,
    regions: Vec<Region>,
    status: String,
    /// The last frames' times, seconds.
    frame_times: std::collections::VecDeque<f64>,
}

impl App {
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        s: Settings,
        path: Option<PathBuf>,
        shot: Option<(PathBuf, u32)>,
        outcome: Outcome,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        let rs = cc
            .wgpu_render_state
            .as_ref()
            .ok_or("eframe made no wgpu render state")?;
        let name = rs.adapter.get_info().name;
        let ctx = mpnoise::gpu::Context::from_device(&rs.device, &rs.queue, &name);
        let probed = ctx.probe().map_err(|e| e.to_string())?.rules;
        Ok(Self {
            s,
            gpu: Gpu {
                ctx,
                probed,
                renderer: rs.renderer.clone(),
            },
            noise: NoiseView::default(),
            scrub: Scrubber::default(),
            scene: SceneView::default(),
            path,
            shot: shot.map(|(path, after)| Shot {
                path,
                after,
                requested: None,
                stable: (Vec::new(), 0),
                image: Arc::default(),
            }),
            outcome,
            frame: 0,
            last_frame: Instant::now(),
            frame_seconds: 0.0,
            regions: Vec::new(),
            status: String::new(),
            frame_times: Default::default(),
        })
    }

    /// Keyboard shortcuts: space play, arrows step a pass, +/- zoom, 1 2 3 tabs.
    fn keys(&mut self, ctx: &egui::Context) {
        use egui::Key;
        let s = &mut self.s;
        ctx.input(|i| {
            if i.key_pressed(Key::Space) {
                s.playing = !s.playing;
            }
            let step = |s: &mut Settings, by: isize| {
                s.pass = s.pass.saturating_add_signed(by);
            };
            if i.key_pressed(Key::ArrowRight) {
                step(s, 1);
            }
            if i.key_pressed(Key::ArrowLeft) {
                step(s, -1);
            }
            if i.key_pressed(Key::PageDown) {
                step(s, 10);
            }
            if i.key_pressed(Key::PageUp) {
                step(s, -10);
            }
            if i.key_pressed(Key::Plus) || i.key_pressed(Key::Equals) {
                s.zoom = (s.zoom + 1).min(16);
            }
            if i.key_pressed(Key::Minus) {
                s.zoom = s.zoom.saturating_sub(1).max(1);
            }
            for (key, tab) in [
                (Key::Num1, Tab::Noise),
                (Key::Num2, Tab::Passes),
                (Key::Num3, Tab::Scene),
            ] {
                if i.key_pressed(key) {
                    s.tab = tab;
                }
            }
        });
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let s = &mut self.s;
        ui.heading("Noise");
        egui::ComboBox::from_label("method")
            .selected_text(s.method.method().name())
            .show_ui(ui, |ui| {
                for m in MethodSel::ALL {
                    ui.selectable_value(&mut s.method, m, m.method().name());
                }
            });
        egui::ComboBox::from_label("backend")
            .selected_text(s.backend.label())
            .show_ui(ui, |ui| {
                for b in BackendSel::ALL {
                    ui.selectable_value(&mut s.backend, b, b.label());
                }
            });
        egui::ComboBox::from_label("rule set (CPU)")
            .selected_text(s.rules.clone())
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut s.rules, "probed".to_owned(), "probed");
                for (name, _) in mpnoise::rules::Rules::known() {
                    ui.selectable_value(&mut s.rules, name.to_owned(), name);
                }
            });
        ui.add(egui::Slider::new(&mut s.frac_bits, 0..=8).text("b_f (fraction bits)"));
        ui.add(
            egui::Slider::new(&mut s.r, 0.0..=16.0)
                .text("r")
                .step_by(1.0 / 256.0),
        );
        ui.horizontal(|ui| {
            let label = if s.playing { "pause" } else { "play" };
            if ui.button(label).clicked() {
                s.playing = !s.playing;
            }
            ui.add(
                egui::Slider::new(&mut s.speed, 0.01..=4.0)
                    .logarithmic(true)
                    .text("r/s"),
            );
        });
        egui::ComboBox::from_label("size")
            .selected_text(format!("{0}²", s.size))
            .show_ui(ui, |ui| {
                for n in settings::SIZES {
                    ui.selectable_value(&mut s.size, n, format!("{n}²"));
                }
            });
        ui.separator();
        ui.add(egui::Slider::new(&mut s.octaves, 1..=8).text("octaves"));
        ui.add(egui::Slider::new(&mut s.beta, 0.0..=3.0).text("beta"));
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.turbulence, false, "fBm");
            ui.radio_value(&mut s.turbulence, true, "turbulence");
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.cubic, false, "linear");
            ui.radio_value(&mut s.cubic, true, "cubic SCURVE");
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.xor, false, "sum hash");
            ui.radio_value(&mut s.xor, true, "xor hash (§6.3)");
        });
        ui.horizontal(|ui| {
            ui.label("combiner stages");
            ui.radio_value(&mut s.stages, 2, "2");
            ui.radio_value(&mut s.stages, 8, "8");
        });
        ui.checkbox(&mut s.prune, "prune for the slice (same bytes)");
        ui.checkbox(&mut s.band_limit, "band-limit the octaves");
        ui.separator();
        ui.heading("View");
        ui.add(egui::Slider::new(&mut s.zoom, 1..=16).text("zoom"));
        ui.horizontal(|ui| {
            ui.label("mesh");
            ui.radio_value(&mut s.mesh, MeshSel::Sphere, "sphere");
            ui.radio_value(&mut s.mesh, MeshSel::Torus, "torus");
        });
        ui.separator();
        ui.small("keys: space play, Left/Right a pass, PgUp/PgDn ten, +/- zoom, 1 2 3 tabs");
    }

    fn figures(&self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label(format!("adapter: {}", self.gpu.ctx.adapter_name()));
            ui.separator();
            ui.label(format!(
                "frame {:.1} ms ({:.0} fps)",
                self.frame_seconds * 1e3,
                1.0 / self.frame_seconds.max(1e-6)
            ));
            if let Some(st) = &self.noise.stats {
                ui.separator();
                ui.label(format!(
                    "render {:.2} ms, {:.2} M samples/s",
                    st.seconds * 1e3,
                    st.samples as f64 / st.seconds.max(1e-9) / 1e6
                ));
                ui.separator();
                ui.label(format!(
                    "passes {} of {} built, copies {} of {}",
                    st.after.passes, st.before.passes, st.after.copies, st.before.copies
                ));
                if let Some(e) = &st.error {
                    ui.separator();
                    ui.label(format!(
                        "error vs model: {:.3} LSB RMS, {:.2} max",
                        e.rms, e.max
                    ));
                }
            }
            if !NoiseView::every_frame(&self.s) {
                ui.separator();
                ui.colored_label(
                    Color32::YELLOW,
                    "multipass: renders on demand, when a setting changes",
                );
            }
        });
        if !self.status.is_empty() {
            ui.colored_label(Color32::LIGHT_RED, &self.status);
        }
    }

    /// Paints `id` (`w` x `h` texels) at the zoom on black, on the pixel grid, and
    /// records where. Returns the texel under the cursor.
    fn texels(
        &mut self,
        ui: &mut egui::Ui,
        name: &'static str,
        (id, w, h): (egui::TextureId, u32, u32),
    ) -> Option<(u32, u32)> {
        let ppp = ui.ctx().pixels_per_point();
        let zoom = self.s.zoom;
        let size = Vec2::new((w * zoom) as f32, (h * zoom) as f32) / ppp;
        let (rect, response) = ui.allocate_exact_size(size, Sense::hover());
        let min = (rect.min.to_vec2() * ppp).round() / ppp;
        let rect = Rect::from_min_size(min.to_pos2(), size);
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::BLACK);
        let uv = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
        painter.image(id, rect, uv, Color32::WHITE);
        let px = |v: f32| (v * ppp).round() as u32;
        self.regions.retain(|r| r.name != name);
        self.regions.push(Region {
            name,
            rect: [px(rect.min.x), px(rect.min.y), w * zoom, h * zoom],
            zoom,
        });
        let pos = response.hover_pos()?;
        let t = (pos - rect.min) * ppp / zoom as f32;
        (t.x >= 0.0 && t.y >= 0.0 && (t.x as u32) < w && (t.y as u32) < h)
            .then_some((t.x as u32, t.y as u32))
    }

    fn noise_tab(&mut self, ui: &mut egui::Ui) {
        self.noise.update(&self.gpu, &self.s);
        if let Some(why) = &self.noise.failure {
            ui.colored_label(Color32::LIGHT_RED, why);
            return;
        }
        let Some((id, side)) = self.noise.shown() else {
            return;
        };
        let mut hover = None;
        egui::ScrollArea::both().show(ui, |ui| {
            hover = self.texels(ui, "noise", (id, side, side));
        });
        if let Some((x, y)) = hover {
            let byte = match &self.noise.grey {
                Some((w, g)) if *w == side => g.get((y * side + x) as usize).map(|b| b.to_string()),
                _ => None,
            };
            ui.label(format!(
                "texel ({x}, {y}): noise byte {}",
                byte.unwrap_or_else(|| "(read back with the next error figure)".into())
            ));
        }
    }

    fn passes_tab(&mut self, ui: &mut egui::Ui) {
        let rules = self.s.cpu_rules(self.gpu.probed);
        self.scrub.update(ui.ctx(), &self.s, rules);
        let ops = self.scrub.ops();
        self.s.pass = self.s.pass.min(ops);
        ui.horizontal(|ui| {
            ui.add(
                egui::Slider::new(&mut self.s.pass, 0..=ops)
                    .text(format!("of {ops} ops ({} passes)", self.scrub.passes())),
            );
            egui::ComboBox::from_label("texture")
                .selected_text(self.s.texture.clone())
                .show_ui(ui, |ui| {
                    for name in self.scrub.targets() {
                        ui.selectable_value(&mut self.s.texture, name.clone(), name);
                    }
                });
            egui::ComboBox::from_label("channels")
                .selected_text(format!("{:?}", self.s.channel))
                .show_ui(ui, |ui| {
                    for c in Channel::ALL {
                        ui.selectable_value(&mut self.s.channel, c, format!("{c:?}"));
                    }
                });
        });
        let (line, section) = self.scrub.op_line(self.s.pass);
        ui.monospace(format!(
            "after {} ops; the last: {}",
            self.s.pass,
            line.trim()
        ));
        ui.label(if section.is_empty() {
            "-".into()
        } else {
            section
        });
        ui.small("run on the soft machine, whose bytes every machine gives; the program as built");
        if let Some(why) = &self.scrub.failure {
            ui.colored_label(Color32::LIGHT_RED, why);
        }
        let Some((handle, w, h)) = self
            .scrub
            .image
            .as_ref()
            .map(|(h, w, ht)| (h.id(), *w, *ht))
        else {
            return;
        };
        let mut hover = None;
        egui::ScrollArea::both().show(ui, |ui| {
            hover = self.texels(ui, "pass", (handle, w, h));
        });
        if let Some((x, y)) = hover {
            if let Some(t) = self.scrub.texel(x, y) {
                ui.label(format!("texel ({x}, {y}): RGBA {t:?}"));
            }
        }
    }

    fn scene_tab(&mut self, ui: &mut egui::Ui) {
        let rules = self.s.cpu_rules(self.gpu.probed);
        self.scene.angle += self.frame_seconds as f32 * 0.6;
        self.scene.update(ui.ctx(), &self.s, rules);
        ui.label("Figure 13: the noise over the mesh's atlas (fused8 CPU), turning");
        if let Some(why) = &self.scene.failure {
            ui.colored_label(Color32::LIGHT_RED, why);
        }
        if let Some(h) = self.scene.image.as_ref().map(|h| h.id()) {
            let side = crate::scene::SIDE;
            self.texels(ui, "scene", (h, side, side));
        }
    }

    /// Takes the screenshot when due; writes it and where each image lies, then
    /// closes the window.
    fn screenshot(&mut self, ctx: &egui::Context) {
        let Some(shot) = &mut self.shot else { return };
        ctx.request_repaint();
        if shot.stable.0 == self.regions {
            shot.stable.1 += 1;
        } else {
            shot.stable = (self.regions.clone(), 1);
        }
        if shot.requested.is_none() && self.frame >= shot.after && shot.stable.1 >= STILL_FRAMES {
            shot.requested = Some(self.regions.clone());
            let slot = shot.image.clone();
            ctx.request_screenshot(move |image| {
                *slot.lock().expect("not poisoned") = Some(image);
            });
        }
        let Some(image) = shot.image.lock().expect("not poisoned").take() else {
            return;
        };
        if shot.requested.as_ref() != Some(&self.regions) {
            // The layout moved between the asked-for frame and this one: ask again.
            shot.requested = None;
            return;
        }
        let [w, h] = image.resolution();
        let rgb: Vec<u8> = image
            .pixels()
            .iter()
            .flat_map(|c| [c.r(), c.g(), c.b()])
            .collect();
        let regions: serde_json::Map<String, serde_json::Value> = self
            .regions
            .iter()
            .map(|r| {
                let [x, y, w, h] = r.rect;
                (
                    r.name.to_owned(),
                    json!({"x": x, "y": y, "width": w, "height": h, "zoom": r.zoom}),
                )
            })
            .collect();
        let meta = json!({
            "width": w,
            "height": h,
            "adapter": self.gpu.ctx.adapter_name(),
            "frames": self.frame,
            "pass": self.s.pass,
            "ops": self.scrub.ops(),
            "op_line": self.scrub.op_line(self.s.pass).0,
            "section": self.scrub.op_line(self.s.pass).1,
            "median_frame_ms": median(&self.frame_times) * 1e3,
            "stats": self.noise.stats.as_ref().map(|st| json!({
                "render_ms": st.seconds * 1e3,
                "passes": st.after.passes,
                "passes_built": st.before.passes,
                "copies": st.after.copies,
                "copies_built": st.before.copies,
                "rms_lsb": st.error.as_ref().map(|e| e.rms),
                "max_lsb": st.error.as_ref().map(|e| e.max),
            })),
            "regions": regions,
            "settings": self.s,
        });
        let json_path = shot.path.with_extension("json");
        let written =
            mpnoise::io::write_png_rgb(&shot.path, w as u32, h as u32, &rgb).and_then(|()| {
                mpnoise::io::write_atomic(&json_path, |out| {
                    out.write_all(meta.to_string().as_bytes())
                })
            });
        if let Err(e) = written {
            self.outcome.fail(e.to_string());
        }
        self.shot = None;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frame += 1;
        self.frame_seconds = self.last_frame.elapsed().as_secs_f64();
        self.last_frame = Instant::now();
        if self.frame > 3 {
            self.frame_times.push_back(self.frame_seconds);
            if self.frame_times.len() > 60 {
                self.frame_times.pop_front();
            }
        }
        self.keys(&ctx);
        if self.s.playing {
            self.s.r += self.s.speed * self.frame_seconds.min(0.25);
            if self.s.r > 16.0 {
                self.s.r -= 16.0;
            }
        }
        // The panels paint no fill over the window's clear colour: on a software
        // rasterizer every full-window layer costs a frame's worth of shading.
        let style = ctx.global_style();
        let side = egui::Frame::side_top_panel(&style).fill(Color32::TRANSPARENT);
        let central = egui::Frame::central_panel(&style).fill(Color32::TRANSPARENT);
        egui::Panel::left("controls")
            .frame(side)
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui));
            });
        egui::Panel::top("figures")
            .frame(side)
            .show(ui, |ui| self.figures(ui));
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.s.tab, Tab::Noise, "1 noise");
                ui.selectable_value(&mut self.s.tab, Tab::Passes, "2 passes");
                ui.selectable_value(&mut self.s.tab, Tab::Scene, "3 scene");
            });
            ui.separator();
            match self.s.tab {
                Tab::Noise => self.noise_tab(ui),
                Tab::Passes => self.passes_tab(ui),
                Tab::Scene => self.scene_tab(ui),
            }
        });
        let animate = self.s.playing
            || self.s.tab == Tab::Scene
            || (self.s.tab == Tab::Noise && NoiseView::every_frame(&self.s));
        if animate {
            ctx.request_repaint();
        }
        self.screenshot(&ctx);
    }

    /// The panels' colour, opaque: the panels themselves paint no fill.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn on_exit(&mut self) {
        if let Some(path) = &self.path {
            if let Err(e) = self.s.save(path) {
                self.status.clone_from(&e);
                eprintln!(
                    "viewer: the settings were not saved at {}: {e}",
                    path.display()
                );
            }
        }
        // Everything the viewer writes is written: end the process here, before the
        // window's teardown. Closing the X display while Mesa's Vulkan present thread
        // still uses it aborts a process now and then at exit (a double free or a
        // segfault: gfx-rs/wgpu#515), which a window test under Xvfb met.
        let code = match self.outcome.failure() {
            Some(e) => {
                eprintln!("viewer: {e}");
                1
            }
            None => 0,
        };
        let _ = std::io::Write::flush(&mut std::io::stdout());
        let _ = std::io::Write::flush(&mut std::io::stderr());
        #[cfg(unix)]
        // SAFETY: `_exit` ends the process at once; nothing runs after it.
        unsafe {
            libc::_exit(code)
        }
        #[cfg(not(unix))]
        std::process::exit(code)
    }
}

/// The median of `v` (0 for none).
fn median(v: &std::collections::VecDeque<f64>) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().collect();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(0.0)
}
