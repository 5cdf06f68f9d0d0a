//! A device destroyed in the middle of a sequence: every call after it is a typed
//! error at once, with no hang and no panic, on the crate's own context and on an
//! application's device with no error handler installed (wgpu's default handler
//! panics on any error that escapes a scope). A new context works afterwards.

use crate::common;
use mpnoise::gpu::{Context, FusedGpu, GpuMachine};
use mpnoise::machine::{Machine, Target};
use mpnoise::pass::Image;
use mpnoise::{Error, Noise};
use mpnoise::{GpuError, ProgramError};
use std::time::Duration;

/// Runs `f` on a thread of its own and fails if it takes more than a minute: a hang is
/// a failure, not a stuck test run.
fn within_a_minute(what: &str, f: impl FnOnce() + Send + 'static) {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::spawn(move || {
        f();
        let _ = tx.send(());
    });
    match rx.recv_timeout(Duration::from_secs(60)) {
        Ok(()) => handle.join().unwrap(),
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            if let Err(e) = handle.join() {
                std::panic::resume_unwind(e)
            }
        }
        Err(_) => panic!("{what}: no answer within a minute"),
    }
}

fn texture(ctx: &Context, w: u32, h: u32) -> wgpu::Texture {
    common::app_texture(
        ctx.device(),
        (w, h),
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING,
    )
}

fn lost<T: std::fmt::Debug>(what: &str, r: mpnoise::Result<T>) {
    assert!(
        matches!(
            r,
            Err(Error::Gpu(GpuError::DeviceLost { .. }))
                | Err(Error::Program(ProgramError::NotRun))
        ),
        "{what}: {r:?}"
    );
}

/// The sequence: machines made and run, the device destroyed, then every entry.
fn sequence(ctx: Context, destroy: impl FnOnce()) {
    let p = mpnoise::programs::sgi::program(32, 32, &Default::default()).unwrap();
    let inputs = mpnoise::programs::sgi::slice_inputs(32, 32, 7).unwrap();
    let refs: Vec<&Image> = inputs.iter().collect();
    let noise = Target::Texture(p.textures.noise);
    let mut program = p.program.clone();
    program.output(p.textures.noise);
    let mut gpu = GpuMachine::new(&ctx).unwrap();
    let mut fused = FusedGpu::new(&ctx).unwrap();
    gpu.run(&program, &refs).unwrap();
    fused.run(&program, &refs).unwrap();
    let target = texture(&ctx, 32, 32);
    let sgi = Noise::sgi();
    let mut kept = sgi.gpu_machine(&ctx).unwrap();
    sgi.render_into_on(kept.as_mut(), &ctx, &target, 0.5)
        .unwrap();

    destroy();

    // A read of the run before the loss, then new runs, probes and renders.
    lost("read", gpu.read(noise));
    lost("fused read", fused.read(noise));
    lost("run", gpu.run(&program, &refs));
    lost("read after the failed run", gpu.read(noise));
    lost("fused run", fused.run(&program, &refs));
    lost("finish", gpu.finish());
    lost("probe", ctx.probe());
    lost("render_into", sgi.render_into(&ctx, &target, 0.5));
    lost(
        "render_into_on",
        sgi.render_into_on(kept.as_mut(), &ctx, &target, 0.5),
    );
    lost(
        "render_gpu",
        Noise::sgi().fused(true).render_gpu(&ctx, 16, 16, 0.5),
    );
    lost("a new machine", GpuMachine::new(&ctx));
    lost("a new fused machine", FusedGpu::new(&ctx));
    lost("read_texture", ctx.read_texture(&target));
    lost("wait", ctx.wait());
}

/// After the loss, a new context on the same adapter gives the twin's bytes.
fn works_afresh(name: &str) {
    let ctx = Context::named(name).unwrap();
    let p = mpnoise::programs::sgi::program(16, 16, &Default::default()).unwrap();
    let inputs = mpnoise::programs::sgi::slice_inputs(16, 16, 7).unwrap();
    let refs: Vec<&Image> = inputs.iter().collect();
    let mut gpu = GpuMachine::new(&ctx).unwrap();
    gpu.run(&p.program, &refs).unwrap();
    let mut twin = common::twin(&ctx);
    twin.run(&p.program, &refs).unwrap();
    let noise = Target::Texture(p.textures.noise);
    assert_eq!(
        gpu.read(noise).unwrap(),
        twin.read(noise).unwrap(),
        "{name}"
    );
}

#[test]
fn a_lost_device_is_an_error_on_the_crates_own_context() {
    // Fresh devices: the shared contexts of the other tests must stay alive.
    for shared in common::gpus() {
        let name = common::name(&shared);
        let ctx = Context::named(&name).unwrap();
        let device = ctx.device().clone();
        within_a_minute(&name, move || sequence(ctx, move || device.destroy()));
        works_afresh(&name);
    }
}

#[test]
fn a_lost_device_is_an_error_on_an_applications_device_without_a_handler() {
    for (shared, device, queue) in common::raw_devices(|_| {}) {
        let name = common::name(&shared);
        let ctx = Context::from_device(&device, &queue, shared.adapter_name());
        within_a_minute(&name, move || sequence(ctx, move || device.destroy()));
        works_afresh(&name);
    }
}

/// Bad calls on an application's device with no handler: typed errors, and nothing
/// reaches wgpu's default handler (which would panic).
#[test]
fn errors_on_an_applications_device_stay_in_the_crate() {
    for (shared, device, queue) in common::raw_devices(|_| {}) {
        let ctx = Context::from_device(&device, &queue, shared.adapter_name());
        let sgi = Noise::sgi();
        // A texture of the wrong format and usage.
        let wrong = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("wrong texture"),
            size: wgpu::Extent3d {
                width: 8,
                height: 8,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        assert!(matches!(
            sgi.render_into(&ctx, &wrong, 0.5),
            Err(Error::Gpu(GpuError::TargetTexture { .. }))
        ));
        let image = Image::new(4, 4, vec![0; 64]).unwrap();
        let small = ctx.create_texture("small", 4, 4).unwrap();
        assert!(ctx.upload(&small, &image.rgba()[..60]).is_err());
        let mut gpu = GpuMachine::new(&ctx).unwrap();
        let p = mpnoise::programs::sgi::program(4, 4, &Default::default()).unwrap();
        assert!(gpu.run(&p.program, &[&image]).is_err());
        // Still usable: the bytes of the twin.
        let inputs = mpnoise::programs::sgi::slice_inputs(4, 4, 1).unwrap();
        let refs: Vec<&Image> = inputs.iter().collect();
        gpu.run(&p.program, &refs).unwrap();
        let mut twin = common::twin(&shared);
        twin.run(&p.program, &refs).unwrap();
        let noise = Target::Texture(p.textures.noise);
        assert_eq!(gpu.read(noise).unwrap(), twin.read(noise).unwrap());
        let t = texture(&ctx, 8, 8);
        sgi.render_into(&ctx, &t, 0.25).unwrap();
    }
}
