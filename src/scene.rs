//! The scene the paper was built for (Figure 13): noise on the surface of a mesh
//! through a solid-texture atlas.
//!
//! 1. A [`Mesh`] (a built-in UV sphere or torus, or an OBJ file) gets an [`Atlas`]: a square cell of
//!    texels per triangle, holding the triangle as a right triangle (its *chart*), so
//!    no two triangles share a texel.
//! 2. The solid texture coordinates of the vertices, as 8-bit fixed-point codes
//!    ([`vertex_codes`]), are rasterized into the atlas as vertex colours: on the GPU by
//!    a render pass ([`rasterize_gpu`](crate::gpu::scene::rasterize_gpu), `shaders/scene.wgsl`), on the CPU by the same
//!    interpolation ([`rasterize`]). Each chart is drawn [`Atlas::MARGIN`] texels
//!    larger than the triangle it maps, its colours extended affinely, so every texel
//!    the final render samples is covered.
//! 3. A noise program runs over the atlas ([`Noise::render_atlas`](crate::Noise::render_atlas)),
//!    pruned to the covered texels.
//! 4. The mesh is rendered in perspective textured with the result ([`render`] on the
//!    CPU, [`render_gpu`](crate::gpu::scene::render_gpu)), nearest texel.

use crate::fixed::FixedPoint;
use crate::Result;
use crate::{ProgramError, SceneError};
use glam::{DVec2, Mat4, Vec2, Vec3, Vec4Swizzles};

/// A triangle mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles, as three vertex indices each.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The unit sphere: `rings` bands from pole to pole (at least 2), `segments` around
    /// (at least 3); fans at the poles, two triangles per other quad.
    pub fn uv_sphere(rings: u32, segments: u32) -> Result<Mesh> {
        if rings < 2 || segments < 3 {
            return Err(SceneError::MeshResolution {
                rings,
                segments,
                min_rings: 2,
                min_segments: 3,
            }
            .into());
        }
        let mut positions = vec![Vec3::Y];
        for i in 1..rings {
            let theta = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segments {
                let phi = std::f32::consts::TAU * j as f32 / segments as f32;
                positions.push(Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                ));
            }
        }
        positions.push(-Vec3::Y);
        let south = positions.len() as u32 - 1;
        let at = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
        let mut triangles = Vec::new();
        for j in 0..segments {
            triangles.push([0, at(1, j + 1), at(1, j)]);
            triangles.push([south, at(rings - 1, j), at(rings - 1, j + 1)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segments {
                let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
                triangles.push([a, b, c]);
                triangles.push([b, d, c]);
            }
        }
        Ok(Mesh {
            positions,
            triangles,
        })
    }

    /// A torus around the y axis: tube radius `minor`, centre circle radius `major`
    /// (`major > minor > 0`), `rings` segments around the centre circle and
    /// `segments` around the tube (at least 3 each).
    pub fn torus(rings: u32, segments: u32, major: f32, minor: f32) -> Result<Mesh> {
        if rings < 3 || segments < 3 {
            return Err(SceneError::MeshResolution {
                rings,
                segments,
                min_rings: 3,
                min_segments: 3,
            }
            .into());
        }
        if !(major.is_finite() && minor > 0.0 && major > minor) {
            return Err(SceneError::TorusRadii { major, minor }.into());
        }
        let mut positions = Vec::new();
        for i in 0..rings {
            let u = std::f32::consts::TAU * i as f32 / rings as f32;
            for j in 0..segments {
                let v = std::f32::consts::TAU * j as f32 / segments as f32;
                let r = major + minor * v.cos();
                positions.push(Vec3::new(r * u.cos(), minor * v.sin(), r * u.sin()));
            }
        }
        let at = |i: u32, j: u32| (i % rings) * segments + j % segments;
        let mut triangles = Vec::new();
        for i in 0..rings {
            for j in 0..segments {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
                triangles.push([a, b, c]);
                triangles.push([b, d, c]);
            }
        }
        Ok(Mesh {
            positions,
            triangles,
        })
    }

    /// Every triangle of a Wavefront OBJ file (all its objects; polygons triangulated,
    /// points and lines left out), through the `tobj` crate. [`SceneError::Obj`] where the
    /// file cannot be read or holds no triangle.
    #[cfg(feature = "obj")]
    pub fn load_obj(path: &std::path::Path) -> Result<Mesh> {
        let fail = |message: String| SceneError::Obj {
            path: path.display().to_string(),
            message,
        };
        let (models, _materials) =
            tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS).map_err(|e| fail(e.to_string()))?;
        let mut mesh = Mesh {
            positions: Vec::new(),
            triangles: Vec::new(),
        };
        for m in &models {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(
                m.mesh
                    .positions
                    .chunks_exact(3)
                    .map(|p| Vec3::new(p[0], p[1], p[2])),
            );
            mesh.triangles.extend(
                m.mesh
                    .indices
                    .chunks_exact(3)
                    .map(|t| [base + t[0], base + t[1], base + t[2]]),
            );
        }
        if mesh.triangles.is_empty() {
            return Err(fail("no triangles in it".into()).into());
        }
        mesh.validate().map_err(|e| fail(e.to_string()))?;
        Ok(mesh)
    }

    /// The smallest and largest coordinates of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
    }

    /// Checks that the mesh has triangles, finite positions and indices in range.
    pub fn validate(&self) -> Result<()> {
        if self.triangles.is_empty() {
            return Err(SceneError::EmptyMesh.into());
        }
        if let Some(p) = self.positions.iter().find(|p| !p.is_finite()) {
            return Err(ProgramError::NonFinite {
                what: "mesh vertex coordinate",
                value: f64::from(if p.x.is_finite() { p.y } else { p.x }),
            }
            .into());
        }
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(SceneError::MeshIndex {
                    triangle: t,
                    index: i,
                    vertices: n,
                }
                .into());
            }
        }
        Ok(())
    }
}

/// One triangle's place in the atlas, in atlas texel coordinates (x right, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chart {
    /// Where the triangle's three vertices map: the final render samples inside.
    pub corners: [Vec2; 3],
    /// The triangle rasterized: `corners` with every edge moved out by
    /// [`Atlas::MARGIN`] texels.
    pub raster: [Vec2; 3],
}

/// A texture atlas with one non-overlapping chart per triangle of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The side of each triangle's square cell.
    pub cell: u32,
    /// The charts, one per triangle in mesh order.
    pub charts: Vec<Chart>,
}

impl Atlas {
    /// How far each rasterized edge lies outside its chart's triangle: more than the
    /// half diagonal of a texel, so the texel holding any point of the triangle has
    /// its centre inside the rasterized one.
    pub const MARGIN: f32 = 1.5;

    /// The smallest cell side.
    pub const MIN_CELL: u32 = 8;

    /// The atlas of `mesh` with square cells of `cell` texels, as near square as the
    /// count allows.
    pub fn new(mesh: &Mesh, cell: u32) -> Result<Atlas> {
        mesh.validate()?;
        if cell < Self::MIN_CELL {
            return Err(SceneError::AtlasCell {
                cell,
                min: Self::MIN_CELL,
            }
            .into());
        }
        let max = crate::limits::MAX_SIDE;
        let too_large = |width: u64, height: u64| ProgramError::InvalidSize {
            width: u32::try_from(width).unwrap_or(u32::MAX),
            height: u32::try_from(height).unwrap_or(u32::MAX),
            max,
        };
        // In u64, so no cell size or triangle count overflows before the check.
        let n = mesh.triangles.len() as u64;
        let columns = ((n as f64).sqrt().ceil() as u64).max(1);
        let rows = n.div_ceil(columns);
        let (w, h) = (columns * u64::from(cell), rows * u64::from(cell));
        if w > u64::from(max) || h > u64::from(max) {
            return Err(too_large(w, h).into());
        }
        let (n, columns, width, height) = (n as u32, columns as u32, w as u32, h as u32);
        let c = cell as f32;
        // The legs leave room for the margin on every side: 1 texel and the margin at
        // the legs, the margin times sqrt 2 beyond the hypotenuse, and a quarter texel
        // more there, so that no rasterized edge passes through a texel centre (where
        // the GPU's fill rule and the CPU's would have to agree on a tie): the legs'
        // lines lie at x, y = 1, the hypotenuse's at x + y = cell - 1/4.
        let lo = 1.0 + Self::MARGIN;
        let hi = c - 1.25 - Self::MARGIN * (1.0 + std::f32::consts::SQRT_2);
        let charts = (0..n)
            .map(|i| {
                let o = Vec2::new((i % columns * cell) as f32, (i / columns * cell) as f32);
                let corners = [
                    o + Vec2::new(lo, lo),
                    o + Vec2::new(hi, lo),
                    o + Vec2::new(lo, hi),
                ];
                Chart {
                    corners,
                    raster: dilate(corners, Self::MARGIN),
                }
            })
            .collect();
        Ok(Atlas {
            width,
            height,
            cell,
            charts,
        })
    }

    /// [`ProgramError::InvalidSize`] unless both sides are in `1..=MAX_SIDE`
    /// ([`crate::limits`]): an atlas whose public fields were set by hand is checked
    /// before use.
    pub fn validate(&self) -> Result<()> {
        crate::limits::check_side(self.width, self.height)
    }

    /// Texels in the atlas.
    pub fn texels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// The triangle with every edge moved out by `d`.
pub(crate) fn dilate(t: [Vec2; 3], d: f32) -> [Vec2; 3] {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    let sign = if area >= 0.0 { 1.0 } else { -1.0 };
    // Edge k runs from t[k] to t[k + 1]; its outward normal, and the offset line.
    let lines: [(Vec2, Vec2); 3] = std::array::from_fn(|k| {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let e = (b - a).normalize();
        let out = Vec2::new(e.y, -e.x) * sign;
        (a + out * d, e)
    });
    // Vertex k is where edges k - 1 and k meet.
    std::array::from_fn(|k| {
        let (p, u) = lines[(k + 2) % 3];
        let (q, v) = lines[k];
        let s = (q - p).perp_dot(v) / u.perp_dot(v);
        p + u * s
    })
}

/// Barycentric coordinates of `p` in triangle `t` (negative outside).
fn barycentric(t: [DVec2; 3], p: DVec2) -> [f64; 3] {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    let b1 = (p - t[0]).perp_dot(t[2] - t[0]) / area;
    let b2 = (t[1] - t[0]).perp_dot(p - t[0]) / area;
    [1.0 - b1 - b2, b1, b2]
}

pub(crate) fn dvec(v: Vec2) -> DVec2 {
    DVec2::new(f64::from(v.x), f64::from(v.y))
}

/// The solid texture coordinates of the vertices as 8-bit codes: the mesh's bounding
/// box scaled so its largest side spans `cells` lattice cells from code 0, at split
/// `format`. An error where the codes would not fit in a byte.
pub fn vertex_codes(mesh: &Mesh, format: FixedPoint, cells: f64) -> Result<Vec<[u8; 3]>> {
    mesh.validate()?;
    let max_cells = 255.0 / f64::from(format.shift());
    if !(cells.is_finite() && cells > 0.0 && cells <= max_cells) {
        return Err(SceneError::SceneCells {
            cells,
            max: max_cells,
            frac_bits: format.frac_bits(),
        }
        .into());
    }
    let (lo, hi) = mesh.bounds();
    let extent = f64::from((hi - lo).max_element()).max(f64::MIN_POSITIVE);
    let scale = cells * f64::from(format.shift()) / extent;
    Ok(mesh
        .positions
        .iter()
        .map(|p| {
            let d = *p - lo;
            [d.x, d.y, d.z].map(|v| (f64::from(v) * scale).round().clamp(0.0, 255.0) as u8)
        })
        .collect())
}

/// A rasterized atlas: per texel the s, t, r codes and whether a chart covers it.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinates {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The codes per texel, rows top to bottom (0 where uncovered).
    pub codes: Vec<[u8; 3]>,
    /// Whether a chart covers the texel.
    pub coverage: Vec<bool>,
}

impl Coordinates {
    /// Covered texels.
    pub fn covered(&self) -> usize {
        self.coverage.iter().filter(|&&c| c).count()
    }

    /// The codes as an RGBA image (alpha 255 where covered), each stretched by
    /// `255 / max` so the figure uses the full range.
    pub fn figure(&self) -> Vec<u8> {
        let max = self
            .codes
            .iter()
            .flat_map(|c| c.iter().copied())
            .max()
            .unwrap_or(0)
            .max(1);
        self.codes
            .iter()
            .zip(&self.coverage)
            .flat_map(|(c, &on)| {
                let [r, g, b] = c.map(|v| (u32::from(v) * 255 / u32::from(max)) as u8);
                [r, g, b, if on { 255 } else { 0 }]
            })
            .collect()
    }
}

/// The value of chart `chart`'s affine colour function at `p`: the vertex codes
/// interpolated (and extended beyond the triangle) by barycentric coordinates.
pub(crate) fn colour_at(chart: &Chart, codes: [[u8; 3]; 3], p: DVec2) -> [f64; 3] {
    let b = barycentric(chart.corners.map(dvec), p);
    std::array::from_fn(|a| (0..3).map(|k| b[k] * f64::from(codes[k][a])).sum())
}

pub(crate) fn triangle_codes(mesh: &Mesh, codes: &[[u8; 3]], t: usize) -> [[u8; 3]; 3] {
    mesh.triangles[t].map(|i| codes[i as usize])
}

/// The CPU rasterization of the solid coordinates into the atlas: a texel is covered
/// where its centre lies inside (or on an edge of) a chart's rasterized triangle, and
/// holds the chart's colour function there, rounded to the nearest code (half to
/// even) and clamped to a byte.
pub fn rasterize(mesh: &Mesh, atlas: &Atlas, codes: &[[u8; 3]]) -> Result<Coordinates> {
    check_codes(mesh, codes)?;
    atlas.validate()?;
    if atlas.charts.len() != mesh.triangles.len() {
        return Err(ProgramError::LengthMismatch {
            what: "atlas charts against mesh triangles",
            a: atlas.charts.len(),
            b: mesh.triangles.len(),
        }
        .into());
    }
    let n = atlas.texels();
    let mut out = Coordinates {
        width: atlas.width,
        height: atlas.height,
        codes: vec![[0; 3]; n],
        coverage: vec![false; n],
    };
    for (t, chart) in atlas.charts.iter().enumerate() {
        let tri = chart.raster.map(dvec);
        let vc = triangle_codes(mesh, codes, t);
        for_each_texel(tri, atlas.width, atlas.height, |x, y, _| {
            let i = y as usize * atlas.width as usize + x as usize;
            let p = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
            out.coverage[i] = true;
            out.codes[i] =
                colour_at(chart, vc, p).map(|v| v.round_ties_even().clamp(0.0, 255.0) as u8);
        });
    }
    Ok(out)
}

/// Calls `f(x, y, barycentric)` for every texel of a `width` x `height` image whose
/// centre lies inside (or on an edge of) triangle `tri`.
fn for_each_texel(tri: [DVec2; 3], width: u32, height: u32, mut f: impl FnMut(u32, u32, [f64; 3])) {
    let lo = tri
        .iter()
        .fold(DVec2::splat(f64::INFINITY), |a, b| a.min(*b));
    let hi = tri
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, b| a.max(*b));
    let clamp = |v: f64, max: u32| (v.max(0.0) as u32).min(max);
    let (x0, y0) = (clamp(lo.x.floor(), width), clamp(lo.y.floor(), height));
    let (x1, y1) = (clamp(hi.x.ceil(), width), clamp(hi.y.ceil(), height));
    for y in y0..y1 {
        for x in x0..x1 {
            let b = barycentric(tri, DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5));
            if b.iter().all(|&v| v >= 0.0) {
                f(x, y, b);
            }
        }
    }
}

pub(crate) fn check_codes(mesh: &Mesh, codes: &[[u8; 3]]) -> Result<()> {
    mesh.validate()?;
    if codes.len() != mesh.positions.len() {
        return Err(ProgramError::LengthMismatch {
            what: "vertex codes against mesh vertices",
            a: codes.len(),
            b: mesh.positions.len(),
        }
        .into());
    }
    Ok(())
}

/// A camera looking at a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The eye.
    pub eye: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A camera that frames `mesh` from above and to the side.
    pub fn framing(mesh: &Mesh) -> Camera {
        let (lo, hi) = mesh.bounds();
        let centre = (lo + hi) * 0.5;
        let radius = (hi - lo).length() * 0.5;
        let fov_y = 40f32.to_radians();
        let distance = radius / (fov_y * 0.5).sin() * 1.05;
        Camera {
            eye: centre + Vec3::new(0.35, 0.55, 1.0).normalize() * distance,
            target: centre,
            fov_y,
        }
    }

    /// Projection times view, square image, right-handed, depth in [0, 1] (wgpu's).
    pub fn view_projection(&self) -> Mat4 {
        let distance = (self.eye - self.target).length();
        let (near, far) = (distance * 0.05, distance * 4.0);
        let f = 1.0 / (self.fov_y * 0.5).tan();
        let projection = Mat4::from_cols_array(&[
            f,
            0.0,
            0.0,
            0.0,
            0.0,
            f,
            0.0,
            0.0,
            0.0,
            0.0,
            far / (near - far),
            -1.0,
            0.0,
            0.0,
            near * far / (near - far),
            0.0,
        ]);
        let back = (self.eye - self.target).normalize();
        let right = Vec3::Y.cross(back).normalize();
        let up = back.cross(right);
        let view = Mat4::from_cols(
            right.extend(0.0),
            up.extend(0.0),
            back.extend(0.0),
            self.eye.extend(1.0),
        )
        .inverse();
        projection * view
    }
}

/// A mesh made ready for solid noise: its atlas, each vertex's solid coordinate codes
/// and a camera that frames it ([`Runner::render_scene`](crate::Runner::render_scene)
/// draws it).
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The mesh.
    pub mesh: Mesh,
    /// Its atlas.
    pub atlas: Atlas,
    /// Per vertex, its solid coordinate codes ([`vertex_codes`]).
    pub codes: Vec<[u8; 3]>,
    /// The camera ([`Camera::framing`]).
    pub camera: Camera,
}

impl Scene {
    /// `mesh` with an atlas of `cell` texels a triangle, its largest side `cells`
    /// lattice cells at split `format`.
    pub fn new(mesh: Mesh, format: FixedPoint, cells: f64, cell: u32) -> Result<Scene> {
        let codes = vertex_codes(&mesh, format, cells)?;
        let atlas = Atlas::new(&mesh, cell)?;
        let camera = Camera::framing(&mesh);
        Ok(Scene {
            mesh,
            atlas,
            codes,
            camera,
        })
    }
}

/// The CPU render of `mesh` textured with `texture` (the atlas's RGBA texels) into a
/// `size` x `size` RGBA image on black: perspective-correct chart positions, a depth
/// test, the nearest texel.
pub fn render(
    mesh: &Mesh,
    atlas: &Atlas,
    texture: &[u8],
    size: u32,
    camera: &Camera,
) -> Result<Vec<u8>> {
    check_render(mesh, atlas, texture, size)?;
    let vp = camera.view_projection();
    let s = size as f32;
    let mut image: Vec<u8> = [0, 0, 0, 255].repeat(size as usize * size as usize);
    let mut depth = vec![f32::INFINITY; size as usize * size as usize];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let clip = tri.map(|i| vp * mesh.positions[i as usize].extend(1.0));
        if clip.iter().any(|c| c.w <= 0.0) {
            continue;
        }
        let screen = clip.map(|c| {
            let n = c.xyz() / c.w;
            Vec3::new((n.x + 1.0) * 0.5 * s, (1.0 - n.y) * 0.5 * s, n.z)
        });
        let inv_w = clip.map(|c| 1.0 / c.w);
        let uv = atlas.charts[t].corners;
        let pts = screen.map(|p| DVec2::new(f64::from(p.x), f64::from(p.y)));
        let area = (pts[1] - pts[0]).perp_dot(pts[2] - pts[0]);
        if area == 0.0 {
            continue;
        }
        for_each_texel(pts, size, size, |x, y, b| {
            let b = b.map(|v| v as f32);
            let z = b[0] * screen[0].z + b[1] * screen[1].z + b[2] * screen[2].z;
            let i = y as usize * size as usize + x as usize;
            if !(0.0..=1.0).contains(&z) || z >= depth[i] {
                return;
            }
            depth[i] = z;
            let w = b[0] * inv_w[0] + b[1] * inv_w[1] + b[2] * inv_w[2];
            let texel =
                (uv[0] * b[0] * inv_w[0] + uv[1] * b[1] * inv_w[1] + uv[2] * b[2] * inv_w[2]) / w;
            let tx = (texel.x.floor().max(0.0) as u32).min(atlas.width - 1);
            let ty = (texel.y.floor().max(0.0) as u32).min(atlas.height - 1);
            let j = 4 * (ty as usize * atlas.width as usize + tx as usize);
            image[4 * i..4 * i + 3].copy_from_slice(&texture[j..j + 3]);
        });
    }
    Ok(image)
}

pub(crate) fn check_render(mesh: &Mesh, atlas: &Atlas, texture: &[u8], size: u32) -> Result<()> {
    mesh.validate()?;
    if atlas.charts.len() != mesh.triangles.len() {
        return Err(ProgramError::LengthMismatch {
            what: "atlas charts against mesh triangles",
            a: atlas.charts.len(),
            b: mesh.triangles.len(),
        }
        .into());
    }
    if texture.len() != 4 * atlas.texels() {
        return Err(ProgramError::LengthMismatch {
            what: "texture bytes against 4 per atlas texel",
            a: texture.len(),
            b: 4 * atlas.texels(),
        }
        .into());
    }
    atlas.validate()?;
    crate::limits::check_side(size, size)
}
