//! The solid-texture atlas of Figure 13: meshes, charts, the rasterization of the
//! solid coordinates on the CPU and the GPU, the noise over the covered texels
//! (pruned or not, the same bytes), and the final render.

use crate::common;
use mpnoise::{ProgramError, SceneError};

use mpnoise::gpu::GpuMachine;
use mpnoise::machine::{FusedMachine, SoftMachine};
use mpnoise::rules::Rules;
use mpnoise::scene::{self, Atlas, Camera, Mesh};
use mpnoise::{Error, FixedPoint, Noise};

#[test]
fn meshes_have_the_triangles_they_should() {
    let s = Mesh::uv_sphere(16, 32).unwrap();
    assert_eq!(s.positions.len(), 2 + 15 * 32);
    assert_eq!(s.triangles.len(), 2 * 32 + 2 * 32 * 14);
    assert!(s.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-5));
    let t = Mesh::torus(32, 16, 1.0, 0.4).unwrap();
    assert_eq!(t.triangles.len(), 2 * 32 * 16);
    for p in &t.positions {
        let ring = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
        assert!(((ring * ring + p.y * p.y).sqrt() - 0.4).abs() < 1e-5);
    }
    // Every triangle is a real one.
    for m in [&s, &t] {
        for tri in &m.triangles {
            let [a, b, c] = tri.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).length() > 1e-6);
        }
    }
    assert!(matches!(
        Mesh::uv_sphere(1, 8),
        Err(Error::Scene(SceneError::MeshResolution { .. }))
    ));
    assert!(matches!(
        Mesh::torus(8, 8, 0.2, 0.4),
        Err(Error::Scene(SceneError::TorusRadii { .. }))
    ));
    let bad = Mesh {
        positions: vec![],
        triangles: vec![[0, 1, 2]],
    };
    assert!(matches!(
        Atlas::new(&bad, 16),
        Err(Error::Scene(SceneError::MeshIndex { .. }))
    ));
    assert!(matches!(
        Atlas::new(&s, 4),
        Err(Error::Scene(SceneError::AtlasCell { .. }))
    ));
}

#[test]
fn charts_do_not_overlap_and_cover_every_texel_the_render_samples() {
    let mesh = Mesh::uv_sphere(8, 12).unwrap();
    let format = FixedPoint::default();
    let codes = scene::vertex_codes(&mesh, format, 8.0).unwrap();
    let atlas = Atlas::new(&mesh, 12).unwrap();
    let cell = atlas.cell as f32;
    for (i, chart) in atlas.charts.iter().enumerate() {
        // Each raster triangle stays inside its own cell: no texel is shared.
        let origin = chart.corners[0] - glam::Vec2::splat(1.0 + Atlas::MARGIN);
        for v in chart.raster {
            let d = v - origin;
            assert!(
                d.x >= 0.0 && d.y >= 0.0 && d.x <= cell && d.y <= cell,
                "chart {i}: {v}"
            );
        }
    }
    let c = scene::rasterize(&mesh, &atlas, &codes).unwrap();
    // The texel holding any point of a chart's triangle is covered.
    for chart in &atlas.charts {
        let [a, b, d] = chart.corners;
        for k in 0..=20 {
            for j in 0..=(20 - k) {
                let p = a + (b - a) * (k as f32 / 20.0) + (d - a) * (j as f32 / 20.0);
                let i = p.y.floor() as usize * atlas.width as usize + p.x.floor() as usize;
                assert!(c.coverage[i], "{p} uncovered");
            }
        }
    }
    // The vertex codes span the cells asked for along the largest side.
    let max = codes.iter().flat_map(|c| c.iter().copied()).max().unwrap();
    assert_eq!(u32::from(max), 8 * format.shift());
    assert!(matches!(
        scene::vertex_codes(&mesh, format, 17.0),
        Err(Error::Scene(SceneError::SceneCells { .. }))
    ));
    // Inside a chart's triangle the codes interpolate the vertices': each lies
    // between the smallest and largest of its three vertices' codes.
    for (t, chart) in atlas.charts.iter().enumerate() {
        let v = mesh.triangles[t].map(|i| codes[i as usize]);
        let [a, b, d] = chart.corners;
        let area = (b - a).perp_dot(d - a);
        for y in 0..atlas.height {
            for x in 0..atlas.width {
                let p = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let (u, w) = (
                    (p - a).perp_dot(d - a) / area,
                    (b - a).perp_dot(p - a) / area,
                );
                if u < 0.0 || w < 0.0 || u + w > 1.0 {
                    continue;
                }
                let got = c.codes[(y * atlas.width + x) as usize];
                for k in 0..3 {
                    let lo = v.iter().map(|c| c[k]).min().unwrap();
                    let hi = v.iter().map(|c| c[k]).max().unwrap();
                    assert!((lo..=hi).contains(&got[k]), "chart {t} texel ({x}, {y})");
                }
            }
        }
    }
}

#[test]
fn the_gpu_rasterizes_what_the_cpu_does() {
    let mesh = Mesh::uv_sphere(8, 12).unwrap();
    let codes = scene::vertex_codes(&mesh, FixedPoint::default(), 8.0).unwrap();
    let atlas = Atlas::new(&mesh, 16).unwrap();
    let cpu = scene::rasterize(&mesh, &atlas, &codes).unwrap();
    for ctx in common::gpus() {
        let gpu = mpnoise::gpu::scene::rasterize_gpu(&ctx, &mesh, &atlas, &codes).unwrap();
        assert_eq!(gpu.coverage, cpu.coverage, "{}", common::name(&ctx));
        let mut equal = 0;
        for i in (0..atlas.texels()).filter(|&i| cpu.coverage[i]) {
            for a in 0..3 {
                assert!(
                    gpu.codes[i][a].abs_diff(cpu.codes[i][a]) <= 1,
                    "{}",
                    common::name(&ctx)
                );
            }
            equal += usize::from(gpu.codes[i] == cpu.codes[i]);
        }
        let share = equal as f64 / cpu.covered() as f64;
        assert!(share > 0.99, "{}: {share}", common::name(&ctx));
    }
}

fn small_scene() -> (Mesh, Atlas, Vec<[u8; 3]>) {
    let mesh = Mesh::uv_sphere(4, 6).unwrap();
    let atlas = Atlas::new(&mesh, 8).unwrap();
    (mesh, atlas, Vec::new())
}

/// Every split: the atlas's noise pruned to its covered texels (and the planner's
/// pruning) is the unpruned whole atlas's, on the soft, fused and GPU machines.
#[test]
fn the_atlas_noise_pruned_is_the_unpruned_one_at_every_split() {
    let (mesh, atlas, _) = small_scene();
    let gpus = common::gpus();
    for bf in 0..=8u32 {
        let format = FixedPoint::new(bf).unwrap();
        let cells = (255.0 / f64::from(format.shift())).min(8.0);
        let codes = scene::vertex_codes(&mesh, format, cells).unwrap();
        let coords = scene::rasterize(&mesh, &atlas, &codes).unwrap();
        for noise in [
            Noise::sgi(),
            Noise::sgi()
                .octaves(2)
                .sum(mpnoise::lattice::Sum::Turbulence),
        ] {
            let noise = noise.split(format);
            let rules = Rules::LAVAPIPE;
            let mut soft = SoftMachine::with_rules(rules);
            let full = noise
                .clone()
                .prune(false)
                .render_atlas(&mut soft, Some(&rules), &coords)
                .unwrap();
            let pruned = noise
                .render_atlas(&mut soft, Some(&rules), &coords)
                .unwrap();
            assert_eq!(pruned.noise, full.noise, "b_f={bf}");
            assert!(pruned.after.texels < full.after.texels, "b_f={bf}");
            assert_eq!(pruned.before, full.before);
            let fused = noise
                .render_atlas(&mut FusedMachine::with_rules(rules), Some(&rules), &coords)
                .unwrap();
            assert_eq!(fused.noise, full.noise, "fused b_f={bf}");
            for ctx in &gpus {
                let mut twin = common::twin(ctx);
                let rules = *twin.rules();
                let want = noise
                    .clone()
                    .prune(false)
                    .render_atlas(&mut twin, Some(&rules), &coords)
                    .unwrap();
                let got = noise
                    .render_atlas(&mut GpuMachine::new(ctx).unwrap(), Some(&rules), &coords)
                    .unwrap();
                assert_eq!(got.noise, want.noise, "{} b_f={bf}", common::name(ctx));
            }
        }
    }
}

#[test]
fn the_render_shows_the_mesh_and_the_gpu_agrees() {
    let mesh = Mesh::uv_sphere(8, 12).unwrap();
    let codes = scene::vertex_codes(&mesh, FixedPoint::default(), 8.0).unwrap();
    let atlas = Atlas::new(&mesh, 12).unwrap();
    let coords = scene::rasterize(&mesh, &atlas, &codes).unwrap();
    let rules = Rules::default();
    let out = Noise::sgi()
        .render_atlas(&mut SoftMachine::with_rules(rules), Some(&rules), &coords)
        .unwrap();
    let texture: Vec<u8> = out.noise.iter().flat_map(|&g| [g, g, g, 255]).collect();
    let camera = Camera::framing(&mesh);
    let size = 96;
    let cpu = scene::render(&mesh, &atlas, &texture, size, &camera).unwrap();
    // The sphere fills a disc: its share of the image is pi/4 times the squared ratio
    // of the tangents of its angular radius and of half the field of view.
    let lit = cpu.chunks_exact(4).filter(|t| t[..3] != [0, 0, 0]).count() as f64;
    let share = lit / f64::from(size * size);
    let d = f64::from((camera.eye - camera.target).length());
    let ratio = (1.0 / d).asin().tan() / (f64::from(camera.fov_y) / 2.0).tan();
    let want = std::f64::consts::FRAC_PI_4 * ratio * ratio;
    assert!((share - want).abs() < 0.03, "{share} against {want}");
    for ctx in common::gpus() {
        let gpu =
            mpnoise::gpu::scene::render_gpu(&ctx, &mesh, &atlas, &texture, size, &camera).unwrap();
        // The texels the mesh covers in either render (the background would match
        // anyway): the same texel of the atlas but where an edge falls differently.
        let black = |t: &[u8]| t[..3] == [0, 0, 0];
        let (covered, same) = cpu
            .chunks_exact(4)
            .zip(gpu.chunks_exact(4))
            .filter(|(a, b)| !black(a) || !black(b))
            .fold((0usize, 0usize), |(n, s), (a, b)| {
                (n + 1, s + usize::from(a == b))
            });
        assert!(
            covered as f64 > 0.5 * lit,
            "{}: {covered}",
            common::name(&ctx)
        );
        let share = same as f64 / covered as f64;
        assert!(share > 0.95, "{}: {share}", common::name(&ctx));
    }
    assert!(matches!(
        scene::render(&mesh, &atlas, &texture[4..], size, &camera),
        Err(Error::Program(ProgramError::LengthMismatch { .. }))
    ));
}

/// An OBJ file: two objects, a quad triangulated; a missing or empty file is a typed
/// error.
#[test]
fn obj_meshes_load_through_tobj() {
    let dir = std::env::temp_dir().join(format!("mpnoise-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two.obj");
    std::fs::write(
        &path,
        "o square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n\
         o triangle\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 5 6 7\n",
    )
    .unwrap();
    let mesh = Mesh::load_obj(&path).unwrap();
    assert_eq!(mesh.triangles.len(), 3);
    assert_eq!(mesh.positions.len(), 7);
    let atlas = Atlas::new(&mesh, 16).unwrap();
    let codes = scene::vertex_codes(&mesh, FixedPoint::default(), 4.0).unwrap();
    assert_eq!(codes[6], [0, 64, 64]);
    assert!(scene::rasterize(&mesh, &atlas, &codes).unwrap().covered() > 0);
    let empty = dir.join("empty.obj");
    std::fs::write(&empty, "v 0 0 0\n").unwrap();
    for bad in [empty, dir.join("missing.obj")] {
        assert!(
            matches!(
                Mesh::load_obj(&bad),
                Err(Error::Scene(SceneError::Obj { .. }))
            ),
            "{}",
            bad.display()
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// The atlas noise into a texture the application made, on its lent device: the bytes
/// of `render_atlas` on the adapter's twin, alpha marking the charts.
#[test]
fn the_atlas_noise_goes_into_the_applications_texture() {
    let (mesh, atlas, _) = small_scene();
    let codes = scene::vertex_codes(&mesh, FixedPoint::default(), 8.0).unwrap();
    let coords = scene::rasterize(&mesh, &atlas, &codes).unwrap();
    for ctx in common::gpus() {
        let app = mpnoise::gpu::Context::from_device(ctx.device(), ctx.queue(), "app");
        let texture = ctx.device().create_texture(&wgpu::TextureDescriptor {
            label: Some("application atlas"),
            size: wgpu::Extent3d {
                width: atlas.width,
                height: atlas.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let noise = Noise::sgi().fused(true);
        let out = noise.render_atlas_into(&app, &coords, &texture).unwrap();
        let mut twin = common::twin(&ctx);
        let rules = *twin.rules();
        let want = noise
            .render_atlas(&mut twin, Some(&rules), &coords)
            .unwrap();
        assert_eq!(out.noise, want.noise);
        let bytes = ctx.read_texture(&texture).unwrap();
        assert_eq!(
            bytes,
            want.image(&coords).unwrap().rgba(),
            "{}",
            common::name(&ctx)
        );
        assert!(
            bytes.chunks_exact(4).any(|t| t[3] == 0) && bytes.chunks_exact(4).any(|t| t[3] == 255)
        );
        let wrong = ctx.device().create_texture(&wgpu::TextureDescriptor {
            label: Some("too small"),
            size: wgpu::Extent3d {
                width: 4,
                height: 4,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        assert!(matches!(
            noise.render_atlas_into(&app, &coords, &wrong),
            Err(Error::Program(ProgramError::SizeMismatch { .. }))
        ));
    }
}
