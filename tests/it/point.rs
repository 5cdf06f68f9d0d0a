//! Noise in an application's own shader: the WGSL module (`Noise::wgsl`) and its CPU
//! twin (`Noise::sample_code`, `Noise::sample`), held to the soft machine's slices, to
//! each other on both adapters in shaders written here, and to f64 arithmetic.

use crate::common;
use mpnoise::lattice::{Hash, Sum};
use mpnoise::point::{floor_code, WgslOptions, POINT_CODE_LIMIT};
use mpnoise::{Error, FixedPoint, Noise, ProgramError};

/// Every program, splits, sums and hashes a module supports.
pub fn noises() -> Vec<(&'static str, Noise)> {
    let split = |b| FixedPoint::new(b).unwrap();
    let mut folded = mpnoise::slice::ProgramOptions::default();
    (folded.sgi.fold_transfers, folded.sgi.share_lookups) = (true, true);
    vec![
        ("sgi", Noise::sgi()),
        ("sgi at 0 fraction bits", Noise::sgi().split(split(0))),
        ("sgi at 2 fraction bits", Noise::sgi().split(split(2))),
        ("sgi at 7 fraction bits", Noise::sgi().split(split(7))),
        ("general", Noise::general()),
        (
            "general at 6 fraction bits",
            Noise::general().split(split(6)),
        ),
        ("combiner, 2 stages", Noise::combiner().stages(2)),
        ("combiner, 8 stages", Noise::combiner().stages(8)),
        ("plane", Noise::plane()),
        ("plane at 3 fraction bits", Noise::plane().split(split(3))),
        ("fbm, 4 octaves", Noise::sgi().octaves(4)),
        (
            "turbulence, 3 octaves",
            Noise::general().octaves(3).sum(Sum::Turbulence),
        ),
        ("sgi, exclusive-or hash", Noise::sgi().hash(Hash::Xor)),
        (
            "general, cubic weights",
            Noise::general().interp(mpnoise::lattice::Interp::Cubic),
        ),
        ("sgi folded and shared", Noise::sgi().programs(folded)),
        (
            "plane, exclusive-or hash, 2 octaves",
            Noise::plane().hash(Hash::Xor).octaves(2),
        ),
    ]
}

/// The code of `r` on the r axis at `noise`'s split (what a slice at `r` holds).
fn r_code(noise: &Noise, r: f64) -> i32 {
    let f = noise.sampler().unwrap().format();
    f.encode_wrapping(r).unwrap().into()
}

/// The sampler gives the soft machine's slices (the multipass program, pruned: no
/// part of the sampler's plan) at every texel, and the same bytes 256 codes on in
/// any direction, on negative and on large codes.
#[test]
fn the_sampler_gives_every_programs_slices() {
    let (w, h) = (24, 20);
    for (name, noise) in noises() {
        for r in [0.0, 1.3, 9.7] {
            let slice = noise.render(w, h, r).unwrap().slice;
            let rc = r_code(&noise, r);
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    let want = slice.grey[(y * w as i32 + x) as usize];
                    assert_eq!(
                        noise.sample_code([x, y, rc]).unwrap(),
                        want,
                        "{name} r {r} ({x}, {y})"
                    );
                    let far = [x - 256, y + (1 << 20), rc - (1 << 20) + 256 * 3];
                    assert_eq!(noise.sample_code(far).unwrap(), want, "{name} {far:?}");
                }
            }
        }
    }
}

/// A point on a slice gives its texel: `sample` at `(x + 1/2, y + 1/2, r)` codes
/// apart, and the batch call gives `sample` point for point.
#[test]
fn points_on_a_slice_give_its_texels_and_the_batch_call_its_points() {
    let noise = Noise::general().octaves(2);
    let (w, h, r) = (16, 16, 2.6);
    let slice = noise.render(w, h, r).unwrap().slice;
    let scale = 16.0f32;
    let mut points = Vec::new();
    for y in 0..h {
        for x in 0..w {
            points.push([(x as f32 + 0.5) / scale, (y as f32 + 0.5) / scale, r as f32]);
        }
    }
    let mut out = vec![0u8; points.len()];
    noise.sample_points(&points, &mut out).unwrap();
    assert_eq!(out, slice.grey);
    for (p, &b) in points.iter().zip(&out) {
        assert_eq!(noise.sample(*p).unwrap(), b);
    }
}

/// `floor_code` is `floor(x 2^b_f)` modulo 2^32, as f64 computes it, on every kind of
/// f32: zeros, subnormals, ties at every split, large and huge values, both signs.
#[test]
fn floor_code_is_exact_on_every_kind_of_f32() {
    let mut values: Vec<f32> = vec![0.0, -0.0, f32::MIN_POSITIVE, f32::MAX, f32::MIN];
    for bits in [1u32, 2, 0x7f_ffff, 0x40_0000] {
        values.push(f32::from_bits(bits));
    }
    let mut state = 0x9e37_79b9u32;
    for _ in 0..20_000 {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        values.push(f32::from_bits(
            state & !0x7f80_0000 | (state % 200 + 27) << 23,
        ));
        values.push(f32::from_bits(state));
    }
    for k in -40..40 {
        let x = k as f32 / 16.0;
        values.extend([x, x + 1.0 / 4096.0, x - 1.0 / 4096.0, 1048576.0 + x]);
    }
    for &x in values.iter().filter(|x| x.is_finite()) {
        for f in 0..=8u32 {
            let exact = (f64::from(x) * f64::from(1u32 << f)).floor();
            let want = if exact.abs() < 1e38 {
                exact as i128 as i32
            } else {
                // A multiple of 2^104: 0 modulo 2^32.
                0
            };
            assert_eq!(floor_code(x, f), want, "{x:e} ({:#x}) at {f}", x.to_bits());
        }
    }
    assert_eq!(floor_code(f32::NAN, 4), 0);
    assert_eq!(floor_code(f32::INFINITY, 4), 0);
}

/// Bad input is a typed error that says what to do; a bad point in a batch leaves
/// the output as it was.
#[test]
fn bad_points_and_noises_without_a_point_function_are_typed_errors() {
    let noise = Noise::sgi();
    for p in [[f32::NAN, 0.0, 0.0], [0.0, f32::INFINITY, 0.0]] {
        let e = noise.sample(p).unwrap_err();
        assert!(
            matches!(e, Error::Program(ProgramError::NonFinite { .. })),
            "{e}"
        );
    }
    // At 4 fraction bits an f32 holds every code below 2^24 / 16.
    let limit = POINT_CODE_LIMIT / 16.0;
    assert!(noise.sample([limit.next_down(), 0.0, 0.0]).is_ok());
    let e = noise.sample([0.0, 0.0, -limit]).unwrap_err();
    assert!(
        matches!(e, Error::Program(ProgramError::PointTooLarge { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("sample_code"), "{e}");
    let mut out = vec![7u8; 3];
    let points = [[0.5, 0.5, 0.5], [0.25, 0.0, 0.0], [f32::NAN, 0.0, 0.0]];
    assert!(noise.sample_points(&points, &mut out).is_err());
    assert_eq!(out, [7, 7, 7]);
    let e = noise.sample_points(&points, &mut out[..2]).unwrap_err();
    assert!(
        matches!(e, Error::Program(ProgramError::LengthMismatch { .. })),
        "{e}"
    );
    for (what, bad) in [
        (
            "rayshade",
            Noise::of_method(mpnoise::slice::Method::Rayshade),
        ),
        (
            "packed",
            Noise::sgi().accumulate(mpnoise::programs::Accumulate::Packed24),
        ),
        (
            "float",
            Noise::sgi().precision(mpnoise::rules::Precision::Float16),
        ),
    ] {
        let e = bad.wgsl().unwrap_err();
        assert!(
            matches!(e, Error::Program(ProgramError::NoPointFunction { .. })),
            "{what}: {e}"
        );
        assert!(bad.sample_code([0, 0, 0]).is_err(), "{what}");
    }
}

/// naga validates the module of every noise, alone, with a prefix, and two prefixed
/// modules in one shader; the prefix reaches every name the module defines.
#[test]
fn naga_validates_the_module_for_every_option() {
    let mut all = String::new();
    for (k, (name, noise)) in noises().into_iter().enumerate() {
        let plain = noise.wgsl().unwrap();
        mpnoise::gpu::validate_wgsl(&plain).unwrap_or_else(|e| panic!("{name}: {e}"));
        let options = WgslOptions {
            prefix: format!("n{k}_"),
            ..WgslOptions::default()
        };
        let prefixed = noise.wgsl_with(&options).unwrap();
        mpnoise::gpu::validate_wgsl(&prefixed).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(prefixed.contains(&format!("fn n{k}_noise_code(")), "{name}");
        assert!(prefixed.contains(&format!("fn n{k}_noise(")), "{name}");
        assert!(!prefixed.contains("fn noise"), "{name}");
        all.push_str(&prefixed);
        let import = noise.wgsl_import("mpnoise::demo").unwrap();
        assert!(
            import.starts_with("#define_import_path mpnoise::demo\n"),
            "{name}"
        );
    }
    mpnoise::gpu::validate_wgsl(&all).unwrap();
}

/// A shader of the test's own around a module: each input texel (or element) holds
/// three codes (`w = 0`) or the bits of a point (`w = 1`); the output is
/// `noise_code` of the codes or the bits of `noise` of the point.
fn user_shader(module: &str) -> String {
    format!(
        "{module}
fn evaluate(t: vec4<u32>) -> u32 {{
    if t.w == 0u {{
        return noise_code(bitcast<vec3<i32>>(t.xyz));
    }}
    return bitcast<u32>(noise(bitcast<vec3<f32>>(t.xyz)));
}}

@group(0) @binding(0) var input: texture_2d<u32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {{
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<u32> {{
    return vec4<u32>(evaluate(textureLoad(input, vec2<i32>(pos.xy), 0)), 0u, 0u, 0u);
}}
"
    )
}

/// The compute twin of [`user_shader`], over storage buffers.
fn user_compute(module: &str) -> String {
    let shader = user_shader(module);
    let common = &shader[..shader.find("@group(0)").unwrap()];
    format!(
        "{common}
@group(0) @binding(0) var<storage, read> points: array<vec4<u32>>;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(64)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {{
    if id.x < arrayLength(&out) {{
        out[id.x] = evaluate(points[id.x]);
    }}
}}
"
    )
}

/// Texels a row of the fragment test's textures (a 256-byte row of u32).
const ROW: usize = 64;

/// [`user_shader`] drawn over `inputs` (padded to whole rows) on `ctx`.
fn run_fragment(ctx: &mpnoise::gpu::Context, module: &str, inputs: &[[u32; 4]]) -> Vec<u32> {
    run_shader(ctx, &user_shader(module), inputs)
}

/// A shader of [`user_shader`]'s entry points and binding drawn over `inputs`.
fn run_shader(ctx: &mpnoise::gpu::Context, shader: &str, inputs: &[[u32; 4]]) -> Vec<u32> {
    use wgpu::TextureFormat as F;
    let rows = inputs.len().div_ceil(ROW);
    let mut texels = inputs.to_vec();
    texels.resize(rows * ROW, [0; 4]);
    let (w, h) = (ROW as u32, rows as u32);
    let input = ctx
        .create_texture_as("mpnoise test point input", w, h, F::Rgba32Uint)
        .unwrap();
    let output = ctx
        .create_texture_as("mpnoise test point output", w, h, F::R32Uint)
        .unwrap();
    let device = ctx.device();
    ctx.scoped("the test's point draw", || {
        ctx.queue().write_texture(
            input.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(16 * w),
                rows_per_image: Some(h),
            },
            input.size(),
        );
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mpnoise test point shader"),
            source: wgpu::ShaderSource::Wgsl(shader.into()),
        });
        let pipeline = mpnoise::gpu::shaders::fullscreen_pipeline(
            device,
            "mpnoise test point pipeline",
            None,
            &module,
            "fs_main",
            F::R32Uint.into(),
        );
        let view = input.create_view(&Default::default());
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mpnoise test point bind group"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        let target = output.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("mpnoise test point encoder"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("mpnoise test point pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.draw(0..3, 0..1);
        }
        ctx.queue().submit([encoder.finish()]);
    })
    .unwrap();
    let bytes = ctx.read_texture(&output).unwrap();
    let mut out: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes);
    out.truncate(inputs.len());
    out
}

/// Whether `ctx` runs compute shaders (softpipe through OpenGL here does not).
fn has_compute(ctx: &mpnoise::gpu::Context) -> bool {
    ctx.device().limits().max_compute_invocations_per_workgroup >= 64
}

/// [`user_compute`] over `inputs` on `ctx`.
fn run_compute(ctx: &mpnoise::gpu::Context, module: &str, inputs: &[[u32; 4]]) -> Vec<u32> {
    use wgpu::BufferUsages as U;
    let device = ctx.device();
    let size = 4 * inputs.len() as u64;
    let (points, out, staging) = ctx
        .scoped("the test's point dispatch", || {
            let buffer = |label, size, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage,
                    mapped_at_creation: false,
                })
            };
            let points = buffer("mpnoise test points", 4 * size, U::STORAGE | U::COPY_DST);
            let out = buffer("mpnoise test point out", size, U::STORAGE | U::COPY_SRC);
            let staging = buffer(
                "mpnoise test point staging",
                size,
                U::MAP_READ | U::COPY_DST,
            );
            ctx.queue()
                .write_buffer(&points, 0, bytemuck::cast_slice(inputs));
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("mpnoise test point compute shader"),
                source: wgpu::ShaderSource::Wgsl(user_compute(module).into()),
            });
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("mpnoise test point compute pipeline"),
                layout: None,
                module: &module,
                entry_point: Some("cs_main"),
                compilation_options: Default::default(),
                cache: None,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("mpnoise test point compute bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: points.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: out.as_entire_binding(),
                    },
                ],
            });
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("mpnoise test point compute encoder"),
            });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("mpnoise test point compute pass"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups((inputs.len() as u32).div_ceil(64), 1, 1);
            }
            encoder.copy_buffer_to_buffer(&out, 0, &staging, 0, size);
            ctx.queue().submit([encoder.finish()]);
            (points, out, staging)
        })
        .unwrap();
    let slice = staging.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.unwrap());
    ctx.wait().unwrap();
    let values = bytemuck::pod_collect_to_vec(&slice.get_mapped_range().unwrap());
    drop((points, out));
    values
}

/// Grids of codes: around 0 (negative and positive), across the wrap at 256, near
/// ±2^20, and strided over the whole byte range on every axis.
fn code_grid() -> Vec<[i32; 3]> {
    let mut codes = Vec::new();
    let grids: [([i32; 3], [i32; 3]); 4] = [
        ([-16, -16, -3], [1, 1, 1]),
        ([240, 250, 255], [1, 1, 1]),
        ([(1 << 20) - 8, -(1 << 20) - 8, 1 << 20], [1, 1, 1]),
        ([3, -1000, 77], [37, 101, 7]),
    ];
    for (o, s) in grids {
        for y in 0..16 {
            for x in 0..16 {
                codes.push([o[0] + x * s[0], o[1] + y * s[1], o[2] + (x + y) * s[2]]);
            }
        }
    }
    codes
}

/// Points for `noise(p)`: on and beside code boundaries, negative, subnormal, past
/// the CPU's limit (the module takes the exact code there too), and not finite (the
/// module reads code 0 on that axis).
fn point_grid(frac_bits: u32) -> Vec<[f32; 3]> {
    let step = 1.0 / (1u32 << frac_bits) as f32;
    let mut points = Vec::new();
    for k in -20..20 {
        let x = k as f32 * step;
        points.push([x, -x, x * 3.0]);
        points.push([x.next_up(), x.next_down(), -x]);
    }
    let tiny = f32::from_bits(5);
    points.extend([
        [tiny, -tiny, 0.0],
        [-f32::MIN_POSITIVE, f32::MIN_POSITIVE, -0.0],
        [1.0e9, -3.0e12, 7.5e30],
        [POINT_CODE_LIMIT, -POINT_CODE_LIMIT, f32::MAX],
        [f32::NAN, f32::INFINITY, 0.5],
        [f32::NEG_INFINITY, 0.25, f32::NAN],
    ]);
    points
}

/// What the module gives at each input, from the CPU twin: `sample_code` of the
/// codes, and of `floor_code` of a point's coordinates times the f32 nearest 1/255.
fn expected(noise: &Noise, codes: &[[i32; 3]], points: &[[f32; 3]]) -> Vec<u32> {
    let sampler = noise.sampler().unwrap();
    let f = sampler.format().frac_bits();
    let mut want: Vec<u32> = codes.iter().map(|&c| sampler.code(c).into()).collect();
    for p in points {
        let byte = sampler.code(p.map(|x| floor_code(x, f)));
        if let Ok(b) = noise.sample(*p) {
            assert_eq!(b, byte, "{p:?}");
        }
        want.push((f32::from(byte) * (1.0f32 / 255.0)).to_bits());
    }
    want
}

/// The inputs of [`user_shader`] for `codes` then `points`.
fn shader_inputs(codes: &[[i32; 3]], points: &[[f32; 3]]) -> Vec<[u32; 4]> {
    let mut inputs: Vec<[u32; 4]> = codes
        .iter()
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32, 0])
        .collect();
    inputs.extend(
        points
            .iter()
            .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits(), 1]),
    );
    inputs
}

/// A fragment shader and a compute shader written here call the module on both
/// adapters: `noise_code` over the grids equals `sample_code`, `noise` over the points
/// equals the CPU's bytes over 255, bit for bit, for every program, split, sum and
/// hash.
#[test]
fn a_users_shaders_give_the_cpus_bytes_on_every_adapter() {
    let codes = code_grid();
    // Each module compiles once per adapter and stage (seconds on lavapipe): the
    // programs at several splits, not every variant of `noises`.
    let on_gpu = [0, 1, 4, 7, 8, 10, 11, 13];
    // The compute stage for the SGI, the 8-stage combiner and the fBm programs.
    let compute = [0, 7, 10];
    for (k, (name, noise)) in on_gpu.map(|k| (k, noises().swap_remove(k))) {
        let module = noise.wgsl().unwrap();
        let points = point_grid(noise.sampler().unwrap().format().frac_bits());
        let want = expected(&noise, &codes, &points);
        let inputs = shader_inputs(&codes, &points);
        for ctx in common::gpus() {
            let adapter = common::name(&ctx);
            let got = run_fragment(&ctx, &module, &inputs);
            let first = got.iter().zip(&want).position(|(a, b)| a != b);
            assert!(
                first.is_none(),
                "{name} on {adapter}, fragment: input {:?}: {} against {}",
                inputs[first.unwrap()],
                got[first.unwrap()],
                want[first.unwrap()]
            );
            if !compute.contains(&k) {
                continue;
            }
            if has_compute(&ctx) {
                assert_eq!(
                    run_compute(&ctx, &module, &inputs),
                    want,
                    "{name} on {adapter}, compute"
                );
            } else {
                eprintln!("{adapter} runs no compute shaders: the fragment shader alone");
            }
        }
    }
}

/// The comparison can fail: one table byte changed in the module's source changes
/// what a shader gives.
#[test]
fn one_changed_table_byte_fails_the_comparison() {
    let noise = Noise::sgi();
    let module = noise.wgsl().unwrap();
    let start = module.find("lut0: array<u32").unwrap();
    let word = start + module[start..].find("0x").unwrap();
    let mut wrong = module.clone();
    // The low byte of the first word: entry 0 of the first table.
    let low = &module[word + 8..word + 10];
    let flipped = format!("{:02x}", u8::from_str_radix(low, 16).unwrap() ^ 1);
    wrong.replace_range(word + 8..word + 10, &flipped);
    assert_ne!(wrong, module);
    let codes: Vec<[i32; 3]> = (0..4096).map(|i| [i % 64, i / 64, i % 7 * 37]).collect();
    let want = expected(&noise, &codes, &[]);
    let inputs = shader_inputs(&codes, &[]);
    for ctx in common::gpus() {
        let adapter = common::name(&ctx);
        assert_eq!(run_fragment(&ctx, &module, &inputs), want, "{adapter}");
        assert_ne!(run_fragment(&ctx, &wrong, &inputs), want, "{adapter}");
    }
}

/// Bevy's composer (naga_oil) imports the module by its path: a shader that calls
/// `mpnoise::fbm::noise_code` and `mpnoise::fbm::noise`, composed, written back as
/// WGSL and drawn on every adapter, gives the CPU's bytes.
#[test]
fn a_composed_shader_imports_the_module_and_gives_the_cpus_bytes() {
    use naga_oil::compose::{ComposableModuleDescriptor, Composer, NagaModuleDescriptor};
    let noise = Noise::sgi().octaves(3);
    let module = noise.wgsl_import("mpnoise::fbm").unwrap();
    let mut composer = Composer::default();
    composer
        .add_composable_module(ComposableModuleDescriptor {
            source: &module,
            file_path: "mpnoise_fbm.wgsl",
            ..Default::default()
        })
        .unwrap();
    // The test's shader with the module's functions called through the import.
    let own = user_shader("#import mpnoise::fbm\n")
        .replace("noise_code(", "mpnoise::fbm::noise_code(")
        .replace(
            "return bitcast<u32>(noise(",
            "return bitcast<u32>(mpnoise::fbm::noise(",
        );
    let composed = composer
        .make_naga_module(NagaModuleDescriptor {
            source: &own,
            file_path: "material.wgsl",
            ..Default::default()
        })
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&composer)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&composed)
    .unwrap();
    let wgsl =
        naga::back::wgsl::write_string(&composed, &info, naga::back::wgsl::WriterFlags::empty())
            .unwrap();
    let codes = code_grid();
    let points = point_grid(4);
    let want = expected(&noise, &codes, &points);
    let inputs = shader_inputs(&codes, &points);
    for ctx in common::gpus() {
        assert_eq!(
            run_shader(&ctx, &wgsl, &inputs),
            want,
            "{}",
            common::name(&ctx)
        );
    }
}

/// The example is an application's own pipeline with `noise()` in its fragment
/// shader: its PNG is the CPU's samples at its pixels' points.
#[test]
fn the_shader_example_draws_the_cpus_samples() {
    let dir = common::fresh_dir("shader-example");
    let status = std::process::Command::new(common::example("shader"))
        .args([
            "--out",
            dir.to_str().unwrap(),
            "--size",
            "48",
            "--r",
            "-1.75",
            "--octaves",
            "2",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let png = image::open(dir.join("shader.png")).unwrap().to_luma8();
    let noise = Noise::sgi().octaves(2);
    for (x, y, p) in png.enumerate_pixels() {
        let point = [(x as f32 + 0.5) / 16.0, (y as f32 + 0.5) / 16.0, -1.75];
        assert_eq!(p.0[0], noise.sample(point).unwrap(), "({x}, {y})");
    }
}

/// A batch of many points runs through the fused CPU machine's lanes: its bytes are
/// the one-point evaluation's for every noise, on random codes over the whole `i32`
/// range (a last row shorter than the others included).
#[test]
fn a_large_batch_gives_the_one_point_bytes_for_every_noise() {
    let mut words = xorshift(0x1234_5679);
    let mut next = move || words() as i32;
    let codes: Vec<[i32; 3]> = (0..mpnoise::point::LANES_FROM * 9 + 37)
        .map(|_| [next(), next() >> 11, next() >> 23])
        .collect();
    for (name, noise) in noises() {
        let sampler = noise.sampler().unwrap();
        let mut out = vec![0u8; codes.len()];
        sampler.codes(&codes, &mut out).unwrap();
        for (c, &b) in codes.iter().zip(&out) {
            assert_eq!(b, sampler.code(*c), "{name} at {c:?}");
        }
    }
}

/// A large batch of points gives `Sampler::point`'s bytes for every noise: random
/// points of every magnitude up to the split's limit, both signs, zeros, subnormals
/// and codes' edges, in batches past a tile and (for the combiner programs, whose
/// channels are then tabled) past 2^16 points; a point at or past the limit, or not
/// finite, anywhere in a large batch refuses the batch and leaves its bytes.
#[test]
fn a_large_batch_of_points_gives_the_one_point_bytes_for_every_noise() {
    let mut next = xorshift(0x2468_ace1);
    for (name, noise) in noises() {
        let sampler = noise.sampler().unwrap();
        let f = sampler.format().frac_bits();
        let limit = POINT_CODE_LIMIT / (1u32 << f) as f32;
        let large = name.starts_with("combiner");
        let n = if large {
            70_001
        } else {
            mpnoise::point::LANES_FROM * 9 + 37
        };
        let mut coordinate = |k: usize| -> f32 {
            let bits = next();
            match k % 5 {
                // Any magnitude below the limit: a random exponent and mantissa.
                0 | 1 => {
                    let x = f32::from_bits(bits & 0x807f_ffff | (bits % 151) << 23);
                    if x.abs() < limit {
                        x
                    } else {
                        x / limit
                    }
                }
                // Near the lattice: codes and their neighbours.
                2 => (bits as i16 as f32 / (1u32 << f) as f32).next_up(),
                3 => (bits as i16 as f32 / (1u32 << f) as f32).next_down(),
                _ => [
                    0.0,
                    -0.0,
                    f32::from_bits(1),
                    -f32::from_bits(bits & 0x7f_ffff),
                    limit.next_down(),
                    -limit.next_down(),
                ][bits as usize % 6],
            }
        };
        let points: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                [
                    coordinate(3 * i),
                    coordinate(3 * i + 1),
                    coordinate(3 * i + 2),
                ]
            })
            .collect();
        let mut out = vec![0u8; n];
        sampler.points(&points, &mut out).unwrap();
        for (p, &b) in points.iter().zip(&out) {
            assert_eq!(b, sampler.point(*p).unwrap(), "{name} at {p:?}");
        }
        for bad in [limit, -limit, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut points = points[..mpnoise::point::LANES_FROM * 2].to_vec();
            let at = next() as usize % points.len();
            points[at][at % 3] = bad;
            let mut kept = vec![7u8; points.len()];
            let e = sampler.points(&points, &mut kept).unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::Program(
                        ProgramError::PointTooLarge { .. } | ProgramError::NonFinite { .. }
                    )
                ),
                "{name}: {bad} gave {e}"
            );
            assert!(kept.iter().all(|&b| b == 7), "{name}: {bad} wrote bytes");
        }
    }
}

/// The words of a xorshift generator from `state`.
fn xorshift(mut state: u32) -> impl FnMut() -> u32 {
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state
    }
}
