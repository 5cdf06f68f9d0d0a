//! The `Noise` builder: the same bytes as assembling the program by hand, pruned or
//! not, on the CPU, on every adapter and into an application's own texture.

use crate::common;
use mpnoise::{GpuError, ProgramError};

use mpnoise::gpu::Context;
use mpnoise::machine::SoftMachine;
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::rules::Rules;
use mpnoise::slice::Method;
use mpnoise::{Backend, Error, Noise, Runner};

#[test]
fn the_builder_renders_the_hand_assembled_program() {
    let (w, h) = (64, 32);
    for (r, code) in [(0.0, 0u8), (0.3125, 5)] {
        let p = sgi::program(w, h, &SgiOptions::default()).unwrap();
        let inputs = sgi::slice_inputs(w, h, code).unwrap();
        let want = common::soft_sgi_noise(&p, &inputs, Rules::default());
        let unpruned = Noise::sgi().prune(false).render(w, h, r).unwrap();
        let pruned = Noise::sgi().render(w, h, r).unwrap();
        let fused = Noise::sgi().fused(true).render(w, h, r).unwrap();
        assert_eq!(unpruned.slice.grey, want);
        assert_eq!(pruned.slice.grey, want);
        assert_eq!(fused.slice.grey, want);
        assert_eq!(unpruned.before, unpruned.after);
        assert!(pruned.after.passes < pruned.before.passes);
        assert_eq!(pruned.error, unpruned.error);
    }
    // A reference has no program to plan; a runner samples it.
    for m in [Method::Rayshade, Method::Model] {
        assert!(matches!(
            Noise::of_method(m).plan(8, 8, 0.0, None),
            Err(Error::Program(ProgramError::NotAProgram { .. }))
        ));
        let spec = mpnoise::slice::SliceSpec {
            method: m,
            width: 16,
            height: 8,
            r: 0.25,
            format: mpnoise::FixedPoint::default(),
        };
        let want = mpnoise::slice::render(&spec).unwrap();
        let got = Noise::of_method(m).render(16, 8, 0.25).unwrap();
        assert_eq!((got.slice.grey, got.slice.values), (want.grey, want.values));
    }
}

#[test]
fn on_every_adapter_and_into_the_applications_texture() {
    let (w, h) = (64, 16);
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let rules: Rules = *twin.rules();
        for noise in [Noise::sgi(), Noise::sgi().octaves(2), Noise::general()] {
            let want = noise.render_on(&mut twin, Some(&rules), w, h, 0.5).unwrap();
            let got = noise.render_gpu(&ctx, w, h, 0.5).unwrap();
            assert_eq!(got.slice.grey, want.slice.grey, "{}", common::name(&ctx));
            assert_eq!(got.after, want.after);
        }
        // The application's device and queue, lent to the crate.
        let app = Context::from_device(ctx.device(), ctx.queue(), ctx.adapter_name());
        let texture = |format, usage| common::app_texture(ctx.device(), (w, h), format, usage);
        let usage = wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC;
        let mine = texture(wgpu::TextureFormat::Rgba8Unorm, usage);
        let noise = Noise::sgi().fused(true);
        let plan = noise.render_into(&app, &mine, 0.5).unwrap();
        assert!(plan.after.passes <= plan.before.passes);
        let bytes = ctx.read_texture(&mine).unwrap();
        let red: Vec<u8> = bytes.chunks_exact(4).map(|t| t[0]).collect();
        // The soft twin's bytes: another machine, not the fused one read back.
        let mut twin = common::twin(&ctx);
        let rules = *twin.rules();
        let mut on_twin = |r| {
            noise
                .render_on(&mut twin, Some(&rules), w, h, r)
                .unwrap()
                .slice
                .grey
        };
        assert_eq!(red, on_twin(0.5), "{}", common::name(&ctx));
        // A machine kept between frames gives each frame's bytes.
        let mut kept = noise.gpu_machine(&app).unwrap();
        for r in [0.25, 0.5] {
            noise.render_into_on(kept.as_mut(), &app, &mine, r).unwrap();
            let red: Vec<u8> = ctx
                .read_texture(&mine)
                .unwrap()
                .chunks_exact(4)
                .map(|t| t[0])
                .collect();
            assert_eq!(red, on_twin(r));
        }
        for bad in [
            texture(wgpu::TextureFormat::Rgba16Float, usage),
            texture(
                wgpu::TextureFormat::Rgba8Unorm,
                wgpu::TextureUsages::COPY_SRC,
            ),
        ] {
            let e = noise.render_into(&app, &bad, 0.5).unwrap_err();
            assert!(
                matches!(e, Error::Gpu(GpuError::TargetTexture { .. })),
                "{e}"
            );
        }
    }
}

/// Every backend through one `Runner`: the 8-bit ones give the soft machine's bytes
/// under the rules they follow, the f32 ones their model's values within 1e-5; a
/// timing's speed is its samples over its seconds.
#[test]
fn every_backend_runs_through_one_runner() {
    use mpnoise::{Backend, Runner};
    let (w, h, r) = (48, 20, 0.5);
    let noise = Noise::combiner().octaves(2);
    let float = Noise::sgi();
    let check = |runner: &mut Runner, rules: Rules| {
        let b = runner.backend();
        let n = if b.is_float() { &float } else { &noise };
        let out = runner.render(n, w, h, r).unwrap();
        if b.is_float() {
            assert!(
                out.error.max < 1e-5 * 255.0,
                "{}: {}",
                b.name(),
                out.error.max
            );
        } else {
            let want = n
                .render_on(&mut SoftMachine::with_rules(rules), Some(&rules), w, h, r)
                .unwrap();
            assert_eq!(out.slice.grey, want.slice.grey, "{}", b.name());
        }
        let t = runner.time(n, (w, h, r), 2).unwrap();
        assert!(t.seconds > 0.0, "{}", b.name());
        let want = f64::from(w * h) / t.seconds / 1e6;
        assert!((t.msamples_per_s - want).abs() <= 1e-9 * want);
        assert!(t.memory_bytes > 0, "{}", b.name());
        assert_eq!(t.texture_copies.is_some(), matches!(b, Backend::Gpu { .. }));
    };
    let cpu = [
        Backend::Soft,
        Backend::FusedCpu { threads: 1 },
        Backend::FusedCpu { threads: 0 },
        Backend::Fused32Cpu { threads: 2 },
    ];
    for b in cpu {
        assert!(!b.is_gpu() && b.cpu_twin() == b);
        check(
            &mut Runner::cpu(b, Rules::LAVAPIPE).unwrap(),
            Rules::LAVAPIPE,
        );
    }
    for b in [Backend::GPU, Backend::FusedGpu, Backend::Fused32Gpu] {
        assert!(b.is_gpu() && !b.cpu_twin().is_gpu());
        assert!(matches!(
            Runner::cpu(b, Rules::default()),
            Err(Error::Gpu(GpuError::NeedsGpu { .. }))
        ));
    }
    for ctx in common::gpus() {
        let rules = ctx.probe().unwrap().rules.unwrap();
        let gpu = [
            Backend::GPU,
            Backend::Gpu {
                precision: mpnoise::rules::Precision::Unorm8,
                render_to_texture: true,
            },
            Backend::FusedGpu,
            Backend::Fused32Gpu,
            Backend::Soft,
        ];
        for b in gpu {
            let mut runner = Runner::gpu(b, &ctx).unwrap();
            assert_eq!(runner.rules(), Some(rules), "{}", common::name(&ctx));
            check(&mut runner, rules);
        }
    }
}

/// A CPU volume taller than one run is rendered in stacks of slices: each slice is
/// still the slice rendered alone, at the stacks' edges, where its rows wrap the t
/// code and where the r codes wrap past 255, multipass and fused.
#[test]
fn a_volume_in_several_stacks_is_its_slices_rendered_alone() {
    // 8192 rows a slice: two slices a run (16384 rows at most), three runs for five.
    let (w, h, d) = (1, 8192, 5);
    // r codes 254, 255, 0, 1, 2 at 4 fraction bits.
    let r0 = 15.875;
    let fused = Backend::FusedCpu { threads: 2 };
    for (noise, backend) in [(Noise::sgi(), Backend::Soft), (Noise::general(), fused)] {
        let vol = Runner::cpu(backend, Rules::LAVAPIPE)
            .unwrap()
            .render_volume(&noise, (w, h, d), r0, &mut |_| {})
            .unwrap();
        assert_eq!((vol.cost.slices, vol.cost.runs), (d, 3));
        let mut soft = SoftMachine::with_rules(Rules::LAVAPIPE);
        for (k, s) in (0..).zip(&vol.slices) {
            let r = r0 + f64::from(k) / 16.0;
            let alone = noise
                .render_on(&mut soft, Some(&Rules::LAVAPIPE), w, h, r)
                .unwrap();
            assert_eq!(s.grey, alone.slice.grey, "slice {k}");
        }
    }
}

/// A volume is its slices rendered alone: on the CPU (`Noise::render_volume`) and into
/// an application's 3D texture on every adapter (`render_volume_into`, read back here
/// only to check it), multipass and fused.
#[test]
fn a_volume_is_its_slices_rendered_alone() {
    let (w, h, d, r0) = (24, 12, 5, 0.375);
    let step = 1.0 / 16.0;
    let noise = Noise::sgi().octaves(2);
    let vol = noise.render_volume(w, h, d, r0).unwrap();
    // The CPU renders the five slices as one program, five slices tall.
    assert_eq!((vol.slices.len(), vol.cost.slices), (d as usize, d));
    assert_eq!(vol.cost.runs, 1);
    let mut error = mpnoise::accuracy::LsbError::default();
    for (k, s) in vol.slices.iter().enumerate() {
        let alone = noise.render(w, h, r0 + k as f64 * step).unwrap();
        assert_eq!(s.grey, alone.slice.grey, "slice {k}");
        assert_eq!((s.width, s.height), (w, h));
        error.merge(&alone.error);
    }
    // The volume's error is its slices' (measured on their f32 values, so within f32's
    // rounding of each byte / 255).
    let judged = noise.volume_error(&vol, r0).unwrap();
    assert_eq!(
        (judged.count, &judged.histogram),
        (error.count, &error.histogram)
    );
    for (a, b) in [
        (judged.rms, error.rms),
        (judged.max, error.max),
        (judged.mean, error.mean),
    ] {
        assert!((a - b).abs() < 1e-4, "{a} against {b}");
    }
    let fused = noise
        .clone()
        .fused(true)
        .render_volume(w, h, d, r0)
        .unwrap();
    assert_eq!(fused.slices, vol.slices);
    assert!(matches!(
        noise.render_volume(w, h, 0, r0),
        Err(Error::Program(ProgramError::InvalidVolume { depth: 0, .. }))
    ));
    for ctx in common::gpus() {
        let mut twin = common::twin(&ctx);
        let rules = ctx.probe().unwrap().rules.unwrap();
        let texture = ctx.create_volume_texture("test volume", (w, h, d)).unwrap();
        for noise in [Noise::combiner(), Noise::sgi().fused(true), Noise::plane()] {
            let cost = noise.render_volume_into(&ctx, &texture, r0).unwrap();
            assert_eq!(cost.slices, d);
            let bytes = ctx.read_texture(&texture).unwrap();
            assert_eq!(bytes.len(), (4 * w * h * d) as usize);
            for k in 0..d {
                let r = r0 + f64::from(k) * step;
                let alone = noise.render_on(&mut twin, Some(&rules), w, h, r).unwrap();
                let layer = &bytes[(4 * w * h * k) as usize..(4 * w * h * (k + 1)) as usize];
                let red: Vec<u8> = layer.chunks_exact(4).map(|t| t[0]).collect();
                assert_eq!(red, alone.slice.grey, "{} slice {k}", common::name(&ctx));
            }
        }
        let flat = ctx.create_texture("test flat", w, h).unwrap();
        assert!(matches!(
            Noise::sgi().render_volume_into(&ctx, &flat, r0),
            Err(Error::Gpu(GpuError::TargetTexture {
                dimension: "3D",
                ..
            }))
        ));
        assert!(matches!(
            ctx.create_volume_texture("test empty", (w, h, 0)),
            Err(Error::Program(ProgramError::InvalidVolume { .. }))
        ));
    }
}
