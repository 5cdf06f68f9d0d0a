//! The pass scrubber: the program as built (unpruned), cut after its first `k` ops
//! (`Program::prefix`) and run on the soft machine, which gives every machine's bytes;
//! the framebuffer or a named texture shown as it stands then.

use crate::settings::{Channel, Settings, FRAMEBUFFER};
use eframe::egui;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::rules::Rules;
use mpnoise::slice::SliceProgram;

/// What the scrubber shows and the program it cuts.
#[derive(Default)]
pub struct Scrubber {
    built: Option<(Settings, Rules)>,
    program: Option<SliceProgram>,
    listing: Vec<String>,
    shown: Option<(usize, String, Channel)>,
    /// The texture shown, its side.
    pub image: Option<(egui::TextureHandle, u32, u32)>,
    /// The RGBA bytes of the target at the pass, as the soft machine read them.
    pub bytes: Vec<u8>,
    pub failure: Option<String>,
}

impl Scrubber {
    /// The number of ops of the program (the slider's end), once built.
    pub fn ops(&self) -> usize {
        self.program.as_ref().map_or(0, |p| p.program.ops().len())
    }

    /// The render passes of the program (its ops less the saves).
    pub fn passes(&self) -> usize {
        self.program.as_ref().map_or(0, |p| p.program.passes())
    }

    /// The names a scrubber can show: the framebuffer, then every texture.
    pub fn targets(&self) -> Vec<String> {
        let mut names = vec![FRAMEBUFFER.to_owned()];
        if let Some(p) = &self.program {
            names.extend(p.program.textures().iter().map(|t| t.name.clone()));
        }
        names
    }

    /// The op that made pass `k` (the `k`-th, 1-based) as `Program::listing` writes
    /// it, and the paper's section it belongs to.
    pub fn op_line(&self, k: usize) -> (String, String) {
        let Some(p) = &self.program else {
            return (String::new(), String::new());
        };
        if k == 0 {
            return ("before the first op".into(), String::new());
        }
        let line = self.listing.get(k - 1).cloned().unwrap_or_default();
        let section = p.program.section_at(k - 1).unwrap_or("").to_owned();
        (line, section)
    }

    /// Builds the program and runs the prefix where the settings changed.
    pub fn update(&mut self, ctx: &egui::Context, s: &Settings, rules: Result<Rules, String>) {
        let rules = match rules {
            Ok(r) => r,
            Err(e) => {
                self.failure = Some(e);
                return;
            }
        };
        let key = (s.render_key(), rules);
        if self.built.as_ref() != Some(&key) {
            self.built = Some(key);
            self.shown = None;
            let built = s.noise().and_then(|n| {
                n.prune(false)
                    .plan(s.size, s.size, s.r, None)
                    .map_err(|e| e.to_string())
            });
            match built {
                Ok(plan) => {
                    self.listing = plan
                        .slice
                        .program
                        .listing()
                        .lines()
                        .map(str::to_owned)
                        .collect();
                    self.program = Some(plan.slice);
                }
                Err(e) => {
                    self.program = None;
                    self.image = None;
                    self.failure = Some(e);
                    return;
                }
            }
        }
        let k = s.pass.min(self.ops());
        let shown = (k, s.texture.clone(), s.channel);
        if self.shown.as_ref() == Some(&shown) {
            return;
        }
        self.shown = Some(shown);
        match self.run(k, &s.texture, rules) {
            Ok((w, h, rgba)) => {
                let display: Vec<u8> = rgba
                    .chunks_exact(4)
                    .flat_map(|t| s.channel.show([t[0], t[1], t[2], t[3]]))
                    .collect();
                let image =
                    egui::ColorImage::from_rgba_premultiplied([w as usize, h as usize], &display);
                let handle = match self.image.take() {
                    Some((mut h, ..)) => {
                        h.set(image, egui::TextureOptions::NEAREST);
                        h
                    }
                    None => ctx.load_texture("scrubber", image, egui::TextureOptions::NEAREST),
                };
                self.image = Some((handle, w, h));
                self.bytes = rgba;
                self.failure = None;
            }
            Err(e) => {
                self.failure = Some(e);
                self.bytes.clear();
            }
        }
    }

    /// The target's RGBA bytes after the first `k` ops on the soft machine.
    fn run(&self, k: usize, target: &str, rules: Rules) -> Result<(u32, u32, Vec<u8>), String> {
        let sp = self.program.as_ref().ok_or("no program")?;
        let target = if target == FRAMEBUFFER {
            Target::Framebuffer
        } else {
            Target::Texture(
                sp.program
                    .find(target)
                    .ok_or_else(|| format!("the program has no texture {target:?}"))?,
            )
        };
        let mut machine = SoftMachine::with_rules(rules);
        let e = |e: mpnoise::Error| e.to_string();
        machine
            .run(&sp.program.prefix(k), &sp.input_refs())
            .map_err(e)?;
        let image = machine.read(target).map_err(e)?;
        Ok((image.width(), image.height(), image.rgba().to_vec()))
    }

    /// The RGBA bytes of texel (x, y) of the target shown.
    pub fn texel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        let (_, w, h) = self.image.as_ref()?;
        if x >= *w || y >= *h {
            return None;
        }
        let i = 4 * (y as usize * *w as usize + x as usize);
        self.bytes.get(i..i + 4).map(|t| [t[0], t[1], t[2], t[3]])
    }
}
