//! The scene tab: Figure 13's sphere (or a torus) textured by the noise over its
//! atlas, turning. The atlas noise runs once per setting on the fused CPU machine
//! (`Noise::render_atlas`); each frame draws the mesh with the CPU raster.

use crate::settings::{MeshSel, Settings};
use eframe::egui;
use mpnoise::machine::FusedMachine;
use mpnoise::rules::Rules;
use mpnoise::scene::{self, Atlas, Camera, Mesh};
use mpnoise::FixedPoint;

/// Lattice cells across the mesh, and atlas texels per triangle cell (the sphere
/// example's defaults).
const CELLS: f64 = 8.0;
const CELL: u32 = 16;
/// The side of the drawn image.
pub const SIDE: u32 = 384;

/// The mesh, its atlas and noise, and the last drawing.
#[derive(Default)]
pub struct SceneView {
    built: Option<(Settings, MeshSel, Rules)>,
    mesh: Option<(Mesh, Atlas, Vec<u8>)>,
    pub image: Option<egui::TextureHandle>,
    pub failure: Option<String>,
    /// The turn, radians.
    pub angle: f32,
}

impl SceneView {
    /// Rebuilds the atlas noise where the settings changed, then draws the mesh at
    /// the current angle.
    pub fn update(&mut self, ctx: &egui::Context, s: &Settings, rules: Result<Rules, String>) {
        let result = rules.and_then(|rules| {
            let key = (s.render_key(), s.mesh, rules);
            if self.built.as_ref() != Some(&key) {
                self.built = Some(key);
                self.mesh = None;
                self.mesh = Some(build(s, rules)?);
            }
            let (mesh, atlas, rgba) = self.mesh.as_ref().ok_or("no mesh")?;
            let mut camera = Camera::framing(mesh);
            let (sin, cos) = self.angle.sin_cos();
            let d = camera.eye - camera.target;
            camera.eye =
                camera.target + glam::Vec3::new(d.x * cos + d.z * sin, d.y, d.z * cos - d.x * sin);
            scene::render(mesh, atlas, rgba, SIDE, &camera).map_err(|e| e.to_string())
        });
        match result {
            Ok(rgba) => {
                let image = egui::ColorImage::from_rgba_premultiplied([SIDE as usize; 2], &rgba);
                match &mut self.image {
                    Some(h) => h.set(image, egui::TextureOptions::NEAREST),
                    None => {
                        self.image =
                            Some(ctx.load_texture("scene", image, egui::TextureOptions::NEAREST))
                    }
                }
                self.failure = None;
            }
            Err(e) => self.failure = Some(e),
        }
    }
}

/// The mesh, its atlas and the noise over it as RGBA texels.
fn build(s: &Settings, rules: Rules) -> Result<(Mesh, Atlas, Vec<u8>), String> {
    let e = |e: mpnoise::Error| e.to_string();
    let mesh = match s.mesh {
        MeshSel::Sphere => Mesh::uv_sphere(16, 32),
        MeshSel::Torus => Mesh::torus(32, 16, 1.0, 0.4),
    }
    .map_err(e)?;
    let format = FixedPoint::new(s.frac_bits).map_err(e)?;
    let codes = scene::vertex_codes(&mesh, format, CELLS).map_err(e)?;
    let atlas = Atlas::new(&mesh, CELL).map_err(e)?;
    let coords = scene::rasterize(&mesh, &atlas, &codes).map_err(e)?;
    let noise = s.noise()?.fused(true);
    let out = noise
        .render_atlas(&mut FusedMachine::with_rules(rules), Some(&rules), &coords)
        .map_err(e)?;
    let rgba = out.image(&coords).map_err(e)?.rgba().to_vec();
    Ok((mesh, atlas, rgba))
}
