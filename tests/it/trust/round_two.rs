//! Trust under any input, round two: the defects a second read of the code found,
//! each with the test that failed before its fix.

use crate::common;
use mpnoise::lattice::{Octaves, Sum};
use mpnoise::{Error, GpuError, Noise, ProgramError};

/// Eight threads writing one path fifty times each, with contents of other lengths,
/// leave one writer's whole content and no temporary file (each writer had its own
/// temporary file; they once shared one name per process and truncated each other's).
#[test]
fn writers_of_one_path_at_once_leave_one_whole_content_and_no_temporary_file() {
    let dir = common::fresh_dir("writers");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.bin");
    let content = |t: usize, i: usize| vec![t as u8 + 1; 1000 + 4099 * t + 13 * i];
    std::thread::scope(|s| {
        for t in 0..8 {
            let path = &path;
            s.spawn(move || {
                for i in 0..50 {
                    mpnoise::io::write_atomic(path, |w| w.write_all(&content(t, i))).unwrap();
                }
            });
        }
    });
    let got = std::fs::read(&path).unwrap();
    let t = usize::from(got[0]) - 1;
    assert!(
        got.iter().all(|&b| b == got[0]),
        "bytes of two writers mixed"
    );
    assert!(
        (0..50).any(|i| content(t, i).len() == got.len()),
        "{} bytes are no whole content of writer {t}",
        got.len()
    );
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["out.bin"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A link planted where the temporary file once was named is not followed: the file
/// it points at keeps its bytes.
#[cfg(unix)]
#[test]
fn a_link_planted_at_the_old_temporary_name_is_not_followed() {
    let dir = common::fresh_dir("planted");
    std::fs::create_dir_all(&dir).unwrap();
    let victim = dir.join("victim");
    std::fs::write(&victim, b"keep").unwrap();
    let planted = dir.join(format!(".out.png.{}.tmp", std::process::id()));
    std::os::unix::fs::symlink(&victim, &planted).unwrap();
    mpnoise::io::write_atomic(&dir.join("out.png"), |w| w.write_all(b"new")).unwrap();
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
    assert_eq!(std::fs::read(dir.join("out.png")).unwrap(), b"new");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An octave count past the limit is an error before its weights are allocated (it
/// once asked for 34 GB).
#[test]
fn octave_weights_refuse_a_count_past_the_limit() {
    for count in [0, Octaves::MAX + 1, u32::MAX] {
        let o = Octaves {
            count,
            beta: 1.0,
            sum: Sum::Fbm,
        };
        assert!(matches!(
            o.weights(),
            Err(Error::Program(ProgramError::InvalidOctaves { .. }))
        ));
    }
    let w = Octaves {
        count: 3,
        ..Octaves::default()
    }
    .weights()
    .unwrap();
    assert_eq!(w.len(), 3);
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

/// A volume made by the caller is checked before the model's expected values are
/// made for it: a slice whose values do not fill it, a side past the limit, and too
/// many slices are typed errors.
#[test]
fn volume_error_checks_the_volume_before_it_models_it() {
    let noise = Noise::sgi();
    let mut v = noise.render_volume(8, 8, 2, 0.5).unwrap();
    assert!(noise.volume_error(&v, 0.5).is_ok());
    v.slices[1].values.truncate(3);
    assert!(matches!(
        noise.volume_error(&v, 0.5),
        Err(Error::Program(ProgramError::DataLength { got: 3, .. }))
    ));
    v.slices[1].width = 1 << 20;
    assert!(matches!(
        noise.volume_error(&v, 0.5),
        Err(Error::Program(ProgramError::InvalidSize { .. }))
    ));
    let Err(Error::Program(ProgramError::InvalidVolume { max, .. })) =
        noise.render_volume(1, 1, u32::MAX, 0.0)
    else {
        panic!("a volume of u32::MAX slices was not refused");
    };
    let one = v.slices[0].clone();
    v.slices = vec![one; max as usize + 1];
    assert!(matches!(
        noise.volume_error(&v, 0.5),
        Err(Error::Program(ProgramError::InvalidVolume { .. }))
    ));
}

/// Textures of the wrong kind are refused, naming what was expected: a 2D array as a
/// slice's or a volume's target (only layer 0 was written), and formats `upload`
/// cannot lay its bytes out in.
#[test]
fn textures_of_the_wrong_kind_are_refused() {
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        let device = ctx.device();
        let usage = wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC;
        let array = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("mpnoise test array"),
            size: wgpu::Extent3d {
                width: 8,
                height: 8,
                depth_or_array_layers: 3,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: mpnoise::gpu::FORMAT,
            usage,
            view_formats: &[],
        });
        let noise = Noise::sgi().fused(true);
        for e in [
            noise.render_into(&ctx, &array, 0.5).unwrap_err(),
            noise.render_volume_into(&ctx, &array, 0.5).unwrap_err(),
        ] {
            assert!(
                matches!(e, Error::Gpu(GpuError::TargetTexture { .. })),
                "{name}: {e}"
            );
            assert!(e.to_string().contains("3 layers"), "{name}: {e}");
        }
        for format in [
            wgpu::TextureFormat::R8Unorm,
            wgpu::TextureFormat::Bgra8Unorm,
        ] {
            let t = common::app_texture(device, (8, 8), format, usage);
            let e = ctx.upload(&t, &[0; 8 * 8 * 4]).unwrap_err();
            assert!(
                matches!(e, Error::Gpu(GpuError::UploadTexture { .. })),
                "{name}: {format:?}: {e}"
            );
        }
        let e = ctx.upload(&array, &[0; 8 * 8 * 4]).unwrap_err();
        assert!(
            matches!(e, Error::Gpu(GpuError::UploadTexture { .. })),
            "{name}: {e}"
        );
    }
}

/// On OpenGL, where the crate's calls take turns on the device, a thread that waits
/// for its turn gives up after its own context's timeout while another holds the turn
/// (it once waited as long as the holder took).
#[test]
fn a_thread_waiting_for_its_turn_honours_its_own_timeout() {
    use std::time::{Duration, Instant};
    let Some(ctx) = common::gpus().into_iter().find(|c| c.backend() == "gl") else {
        // Only OpenGL devices take turns (CI requires softpipe, so it runs there).
        eprintln!("no OpenGL adapter: no device takes turns, nothing to test");
        return;
    };
    let short = ctx.clone().with_timeout(Duration::from_millis(20));
    let (held, hold) = std::sync::mpsc::channel();
    std::thread::scope(|s| {
        // A scoped call holds the turn for as long as its closure runs.
        s.spawn(|| {
            ctx.scoped("holding the turn", || {
                held.send(()).unwrap();
                std::thread::sleep(Duration::from_millis(600));
            })
            .unwrap();
        });
        hold.recv().unwrap();
        let start = Instant::now();
        let e = short.create_texture("mpnoise test turn", 4, 4).unwrap_err();
        let waited = start.elapsed();
        assert!(matches!(e, Error::Gpu(GpuError::Timeout { .. })), "{e}");
        assert!(
            waited >= Duration::from_millis(20) && waited < Duration::from_millis(500),
            "waited {waited:?} for a 20 ms timeout"
        );
    });
    // The context works after it (under its own timeout: other tests share this
    // device and may hold the turn for longer than 20 ms).
    ctx.create_texture("mpnoise test turn", 4, 4).unwrap();
}

/// The scene's buffers on an application's device with no handler (wgpu's default
/// one panics): a buffer past the device's limit is a typed error of the call that
/// made it, not a panic.
#[test]
fn the_scenes_buffers_on_an_applications_device_are_scoped() {
    use mpnoise::scene::{Atlas, Mesh};
    for (shared, device, queue) in common::raw_devices(|l| l.max_buffer_size = 256) {
        let name = common::name(&shared);
        let ctx = mpnoise::gpu::Context::from_device(&device, &queue, shared.adapter_name());
        let mesh = Mesh::uv_sphere(8, 12).unwrap();
        let atlas = Atlas::new(&mesh, 12).unwrap();
        let codes =
            mpnoise::scene::vertex_codes(&mesh, mpnoise::FixedPoint::default(), 8.0).unwrap();
        let e = mpnoise::gpu::scene::rasterize_gpu(&ctx, &mesh, &atlas, &codes).unwrap_err();
        assert!(
            matches!(e, Error::Gpu(GpuError::Wgpu { .. })),
            "{name}: {e}"
        );
        assert!(e.to_string().contains("scene buffer"), "{name}: {e}");
    }
}

/// An error outside every scope on the crate's own device reaches the thread whose
/// call caused it, not another thread's call (the list was once shared, unbounded,
/// and handed to whichever thread asked first).
#[test]
fn an_uncaptured_error_reaches_the_thread_that_caused_it() {
    for ctx in common::gpus() {
        let name = common::name(&ctx);
        let _ = ctx.take_uncaptured();
        let bad = || {
            // Zero-sized: a validation error, outside the crate's scopes.
            let _ = ctx.device().create_texture(&wgpu::TextureDescriptor {
                label: Some("mpnoise test invalid"),
                size: wgpu::Extent3d {
                    width: 0,
                    height: 0,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: mpnoise::gpu::FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
        };
        std::thread::scope(|s| {
            let caused = s.spawn(|| {
                for _ in 0..2 * mpnoise::gpu::UNCAPTURED_KEPT {
                    bad();
                }
            });
            caused.join().unwrap();
            // Another thread's calls see none of it.
            s.spawn(|| {
                assert!(ctx.take_uncaptured().is_none(), "{name}");
                ctx.create_texture("mpnoise test fine", 4, 4).unwrap();
            })
            .join()
            .unwrap();
        });
        // This thread's own error reaches its next scoped call, once.
        bad();
        assert!(ctx.create_texture("mpnoise test", 4, 4).is_err(), "{name}");
        ctx.create_texture("mpnoise test", 4, 4).unwrap();
    }
}

/// A program of half a million draws at 1024² on the fused CPU machine is refused
/// before its registers are allocated (a tile's registers per worker were once not
/// counted, and such a run aborted the process); a program of the crate's size
/// still runs. Alone in a process, where no other test moves the peak.
#[test]
fn the_fused_machine_counts_its_registers_before_it_allocates() {
    use mpnoise::machine::{FusedMachine, Machine};
    use mpnoise::pass::{Blend, ColorMask, Image, Op, Program, Transfer};
    if !common::alone(
        "trust::round_two::the_fused_machine_counts_its_registers_before_it_allocates",
    ) {
        return;
    }
    let mut p = Program::new(1024, 1024);
    let a = p.input("a");
    for k in 0..500_000u32 {
        p.push(Op::Draw {
            src: a,
            transfer: Transfer::uniform(0.5 + (k % 97) as f32 / 256.0, 0.0),
            map: None,
            blend: Blend::Add,
            mask: ColorMask::ALL,
        });
    }
    let input = Image::new(1024, 1024, vec![7; 1024 * 1024 * 4]).unwrap();
    let before = common::peak_rss();
    let mut m = FusedMachine::new();
    assert!(m.host_bytes(&p).unwrap() > mpnoise::limits::MAX_BYTES);
    let e = m.run(&p, &[&input]).unwrap_err();
    assert!(
        matches!(e, Error::Program(ProgramError::OutOfMemory { .. })),
        "{e}"
    );
    let grew = common::peak_rss().saturating_sub(before);
    assert!(grew < 256 << 20, "peak memory grew by {} MiB", grew >> 20);
    // The same machine runs a program of the crate's size afterwards.
    let slice = Noise::sgi().fused(true).render(64, 64, 0.5).unwrap();
    assert_eq!(slice.slice.grey.len(), 64 * 64);
}
