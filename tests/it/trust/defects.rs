//! The defects a read of the code found, each with the test that failed before its fix.

use crate::common;
use mpnoise::lattice::LatticeTables;
use mpnoise::machine::{FusedMachine, Machine, SoftMachine, Target};
use mpnoise::pass::combiner::Combiner;
use mpnoise::pass::combiner::{FinalCombiner, Input, Portion, Reg, Stage};
use mpnoise::pass::{Blend, ColorMask, Image, Op, Program};
use mpnoise::Error;
use mpnoise::{GpuError, IoError, ProgramError};

/// A two-texture draw of white on white through a product stage: 1 x 1 = 1 on every
/// channel, so 255 everywhere. The combiner caches once took the key of two all-0xFF
/// texels (u64::MAX) for an empty slot and gave 0.
#[test]
fn white_on_white_through_a_product_stage_is_white_on_every_machine() {
    let mut p = Program::new(8, 4);
    let a = p.input("a");
    let b = p.input("b");
    let product = p.combiner(Combiner {
        stages: vec![Stage {
            rgb: Portion::product(
                Input::rgb(Reg::Texture0),
                Input::rgb(Reg::Texture1),
                Reg::Spare0,
            ),
            alpha: Portion::product(
                Input::alpha(Reg::Texture0),
                Input::alpha(Reg::Texture1),
                Reg::Spare0,
            ),
            constants: None,
        }],
        final_combiner: FinalCombiner::default(),
        ..Combiner::default()
    });
    p.push(Op::Combine {
        tex0: a,
        tex1: Some(b),
        combiner: product,
        blend: Blend::Replace,
        mask: ColorMask::ALL,
    });
    let white = Image::new(8, 4, vec![255; 128]).unwrap();
    let inputs = [&white, &white];
    let mut machines: Vec<Box<dyn Machine>> = vec![
        Box::new(SoftMachine::new().tabulate_combiners_from(0)),
        Box::new(SoftMachine::new().per_texel(true)),
        Box::new(FusedMachine::new()),
    ];
    for ctx in common::gpus() {
        machines.push(Box::new(mpnoise::gpu::GpuMachine::new(&ctx).unwrap()));
        machines.push(Box::new(mpnoise::gpu::FusedGpu::new(&ctx).unwrap()));
    }
    for m in &mut machines {
        m.run(&p, &inputs).unwrap();
        let fb = m.read(Target::Framebuffer).unwrap();
        assert!(
            fb.rgba().iter().all(|&v| v == 255),
            "{}: {:?}",
            m.describe(),
            &fb.rgba()[..8]
        );
    }
}

/// Component tables above 85 are legal: the sum saturates at 255 in the programs
/// (additive blends, the combiners' clamp) and in every model. At a lattice point
/// (no fraction) the noise is exactly `nran[min(sran + tran + rran, 255)]`, worked out
/// here from the tables alone.
#[test]
fn component_tables_above_85_saturate_in_programs_and_models() {
    use mpnoise::programs::{general, sgi};
    use mpnoise::reference::PaperModel;
    let mut tables = LatticeTables::default();
    for (i, v) in tables.sran.iter_mut().enumerate() {
        *v = if i % 3 == 0 {
            255
        } else {
            200 - (i % 50) as u8
        };
    }
    tables
        .tran
        .iter_mut()
        .for_each(|v| *v = v.saturating_mul(3));
    let format = mpnoise::FixedPoint::new(4).unwrap();
    let (w, h) = (64, 64);
    let model = PaperModel::new(format, tables.clone(), Default::default());
    for r in [0u8, 40, 88, 255] {
        let sgi = sgi::program(
            w,
            h,
            &sgi::SgiOptions {
                tables: tables.clone(),
                ..Default::default()
            },
        )
        .unwrap();
        let inputs = sgi::slice_inputs(w, h, r).unwrap();
        let refs: Vec<&Image> = inputs.iter().collect();
        let mut soft = SoftMachine::new();
        soft.run(&sgi.program, &refs).unwrap();
        let noise = soft
            .read(Target::Texture(sgi.textures.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        let mut fused = FusedMachine::new();
        fused.run(&sgi.program, &refs).unwrap();
        let fused_noise = fused
            .read(Target::Texture(sgi.textures.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        assert_eq!(noise, fused_noise, "r {r}");
        let mut sq = 0.0;
        for (i, &byte) in noise.iter().enumerate() {
            let codes = [(i % w as usize) as u8, (i / w as usize) as u8, r];
            let m = model.eval_codes(codes) * 255.0;
            sq += (f64::from(byte) - m).powi(2);
            if codes.iter().all(|c| c % 16 == 0) {
                let [s, t, rr] = codes.map(|c| usize::from(c >> 4));
                let sum = u16::from(tables.sran[s])
                    + u16::from(tables.tran[t])
                    + u16::from(tables.rran[rr]);
                let want = tables.nran[usize::from(sum.min(255))];
                assert_eq!(byte, want, "lattice point {codes:?}");
                assert_eq!(m, f64::from(want), "the model at {codes:?}");
            }
        }
        let rms = (sq / noise.len() as f64).sqrt();
        assert!(rms < 1.5, "r {r}: {rms} LSB RMS against the model");
        // The general program sums through a combiner dot product, which clamps.
        let g = general::program(
            w,
            h,
            &general::GeneralOptions {
                tables: tables.clone(),
                ..Default::default()
            },
        )
        .unwrap();
        let input = general::slice_input(w, h, r).unwrap();
        soft.run(&g.program, &[&input]).unwrap();
        let gnoise = soft
            .read(Target::Texture(g.textures.noise))
            .unwrap()
            .channel(0)
            .unwrap();
        for (i, &byte) in gnoise.iter().enumerate() {
            let codes = [(i % w as usize) as u8, (i / w as usize) as u8, r];
            if codes.iter().all(|c| c % 16 == 0) {
                assert_eq!(byte, noise[i], "general at lattice point {codes:?}");
            }
        }
        // Fused32 sums the same way.
        let f32s = mpnoise::float::Fused32::new(
            format,
            tables.clone(),
            Default::default(),
            Default::default(),
        )
        .run(&refs, 2)
        .unwrap();
        for (i, v) in f32s.iter().enumerate() {
            let codes = [(i % w as usize) as u8, (i / w as usize) as u8, r];
            let m = model.eval_codes(codes);
            assert!(
                (f64::from(*v) - m).abs() < 1e-5,
                "Fused32 at {codes:?}: {v} vs {m}"
            );
        }
    }
}

/// A writer that takes `room` bytes, then fails; and fails every flush.
struct Failing {
    room: usize,
    flush_fails: bool,
}

impl std::io::Write for Failing {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.room == 0 {
            return Err(std::io::Error::other("no space left"));
        }
        let n = buf.len().min(self.room);
        self.room -= n;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        if self.flush_fails {
            Err(std::io::Error::other("flush failed"))
        } else {
            Ok(())
        }
    }
}

#[test]
fn png_writes_surface_every_error() {
    let grey: Vec<u8> = (0..64 * 64).map(|i| (i * 7 % 251) as u8).collect();
    let ok = |room, flush_fails| {
        let mut w = Failing { room, flush_fails };
        mpnoise::io::write_png_to(&mut w, "test", 64, 64, &grey)
    };
    assert!(ok(usize::MAX, false).is_ok());
    assert!(
        matches!(ok(usize::MAX, true), Err(Error::Io(IoError::Write { .. }))),
        "a failed flush"
    );
    assert!(
        matches!(ok(100, false), Err(Error::Io(IoError::Write { .. }))),
        "a failed write"
    );
    // The bytes are a PNG that decodes to the image.
    let path = std::env::temp_dir().join(format!("mpnoise-png-{}.png", std::process::id()));
    mpnoise::io::write_png(&path, 64, 64, &grey).unwrap();
    let back = image::open(&path).unwrap().to_luma8();
    assert_eq!(back.as_raw(), &grey);
    std::fs::remove_file(&path).unwrap();
}

/// On a full disk no file is left, neither the target nor a temporary one. Needs a
/// small tmpfs, which only root can mount; elsewhere it says so and checks nothing.
#[test]
fn a_full_disk_leaves_no_file() {
    let dir = std::env::temp_dir().join(format!("mpnoise-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(&dir)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("a_full_disk_leaves_no_file: cannot mount a tmpfs here (not root?); not run");
        let _ = std::fs::remove_dir(&dir);
        return;
    }
    // Incompressible bytes: the PNG is far larger than the 64 KiB disk.
    let mut r = 1u32;
    let grey: Vec<u8> = (0..512 * 512)
        .map(|_| {
            r ^= r << 13;
            r ^= r >> 17;
            r ^= r << 5;
            r as u8
        })
        .collect();
    let png = mpnoise::io::write_png(&dir.join("noise.png"), 512, 512, &grey);
    let values: Vec<f32> = grey.iter().map(|&g| f32::from(g) / 255.0 + 1e-3).collect();
    let exr = mpnoise::io::write_exr(&dir.join("noise.exr"), 512, 512, &values);
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let _ = std::process::Command::new("umount").arg(&dir).status();
    let _ = std::fs::remove_dir(&dir);
    assert!(
        matches!(png, Err(Error::Io(IoError::Write { .. }))),
        "{png:?}"
    );
    assert!(
        matches!(exr, Err(Error::Io(IoError::Write { .. }))),
        "{exr:?}"
    );
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// The references at coordinates far outside the lattice, and at NaN and infinities:
/// no panic, a typed error from the checked forms, and value noise's 4096-cell period
/// at every magnitude (a multiple of 4096 shifts nothing).
#[test]
fn references_keep_their_domain() {
    use glam::DVec3;
    use mpnoise::lattice::Interp;
    use mpnoise::reference::rayshade::Rayshade;
    use mpnoise::reference::ValueNoise;
    let ray = Rayshade::new();
    let value = ValueNoise::new(Interp::Cubic);
    let far = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        2f64.powi(31),
        -(2f64.powi(31)),
        1e300,
        -1e300,
        f64::MAX,
    ];
    for x in far {
        let p = DVec3::new(x, 0.3, 0.7);
        // The unchecked forms return (what the original gives); the checked ones refuse.
        let _ = ray.noise3(p);
        let _ = ray.dnoise3(p);
        let _ = ray.chaos(p, 6);
        let _ = ray.marble(p);
        if Rayshade::DOMAIN.contains(&x) {
            assert!(ray.try_noise3(p).unwrap().is_finite(), "{x}");
        } else {
            assert!(
                matches!(
                    ray.try_noise3(p),
                    Err(Error::Program(ProgramError::OutOfDomain { .. }))
                ),
                "{x}"
            );
        }
        let v = value.noise3(p);
        if x.is_finite() {
            // Any finite x is an integer cell here (|x| >= 2^31 > 2^52 is not needed:
            // these are integers), so its value is that of cell x mod 4096.
            let cell = x.rem_euclid(4096.0);
            let q = DVec3::new(cell, 0.3, 0.7);
            assert_eq!(v, value.noise3(q), "{x}");
            assert_eq!(value.try_noise3(p).unwrap(), v);
            assert!((0.0..1.0).contains(&v));
        } else {
            assert!(v.is_nan(), "{x}: {v}");
            assert!(matches!(
                value.try_noise3(p),
                Err(Error::Program(ProgramError::NonFinite { .. }))
            ));
        }
    }
    // Inside the domain the checked form is the function.
    let edge = *Rayshade::DOMAIN.end();
    for x in [0.5, -12.25, edge, *Rayshade::DOMAIN.start()] {
        let p = DVec3::new(x, 1.5, -2.5);
        assert_eq!(
            ray.try_noise3(p).unwrap().to_bits(),
            ray.noise3(p).to_bits()
        );
        assert!(ray.noise3(p).is_finite(), "{x}");
    }
    // -2^31 is a multiple of 4096: the same noise as at 0, fractions and all.
    let a = value.noise3(DVec3::new(-(2f64.powi(31)) + 0.25, 7.5, 1.0));
    let b = value.noise3(DVec3::new(0.25, 7.5, 1.0));
    assert_eq!(a, b);
}

/// A render too large for the memory limit on its machine is refused before anything
/// is allocated: the process's peak memory does not grow by a fraction of the run's
/// size. (The fused CPU machine keeps only its outputs: it would run this size.) Run
/// in a process of its own, where no other test moves the peak.
#[test]
fn sizes_are_checked_before_the_allocation() {
    if !common::alone("trust::defects::sizes_are_checked_before_the_allocation") {
        return;
    }
    let before = common::peak_rss();
    for noise in [mpnoise::Noise::sgi(), mpnoise::Noise::general()] {
        let e = noise.render(16384, 16384, 0.5);
        assert!(
            matches!(e, Err(Error::Program(ProgramError::OutOfMemory { .. }))),
            "{e:?}"
        );
    }
    let after = common::peak_rss();
    if before > 0 {
        assert!(
            after - before < 512 << 20,
            "peak memory grew by {} MiB",
            (after - before) >> 20
        );
    }
    // One limit for every side: slices, machines, atlases.
    let big = mpnoise::limits::MAX_SIDE + 1;
    assert!(matches!(
        mpnoise::Noise::sgi().render(big, 1, 0.0),
        Err(Error::Program(ProgramError::InvalidSize { max, .. })) if max == mpnoise::limits::MAX_SIDE
    ));
}

/// Programs past the id width, the op limit or the memory limit are refused before a
/// run, never aliased or allocated.
#[test]
fn huge_programs_are_refused() {
    use mpnoise::limits::{MAX_IDS, MAX_OPS};
    let mut many = Program::new(2, 2);
    let first = many.input("in");
    for i in 0..MAX_IDS {
        many.texture(&format!("t{i}"));
    }
    many.push(Op::plain(first));
    assert!(matches!(
        many.validate(),
        Err(Error::Program(ProgramError::TooMany {
            what: "textures",
            ..
        }))
    ));
    let img = Image::new(2, 2, vec![7; 16]).unwrap();
    for m in [
        &mut SoftMachine::new() as &mut dyn Machine,
        &mut FusedMachine::new(),
    ] {
        assert!(matches!(
            m.run(&many, &[&img]),
            Err(Error::Program(ProgramError::TooMany { .. }))
        ));
    }
    let mut long = Program::new(2, 2);
    let input = long.input("in");
    for _ in 0..=MAX_OPS {
        long.push(Op::plain(input));
    }
    assert!(matches!(
        long.validate(),
        Err(Error::Program(ProgramError::TooMany { what: "ops", .. }))
    ));
    // 20 000 distinct setups: their tables would take more than the memory limit.
    let mut setups = Program::new(2, 2);
    let input = setups.input("in");
    for i in 0..20_000u32 {
        let c = Combiner {
            constants: [[i as u8, (i >> 8) as u8, 0, 0], [0; 4]],
            stages: vec![Stage {
                rgb: Portion::product(
                    Input::rgb(Reg::Texture0),
                    Input::rgb(Reg::Constant0),
                    Reg::Spare0,
                ),
                ..Stage::default()
            }],
            ..Combiner::default()
        };
        let id = setups.combiner(c);
        setups.push(Op::Combine {
            tex0: input,
            tex1: None,
            combiner: id,
            blend: Blend::Add,
            mask: ColorMask::ALL,
        });
    }
    let e = SoftMachine::new().run(&setups, &[&img]);
    assert!(
        matches!(e, Err(Error::Program(ProgramError::OutOfMemory { .. }))),
        "{e:?}"
    );
}

/// Sizes whose products overflow are errors, not wrapped arithmetic.
#[test]
fn size_products_do_not_overflow() {
    use mpnoise::scene::{Atlas, Mesh};
    assert!(Image::new(u32::MAX, u32::MAX, Vec::new()).is_err());
    assert!(Image::new(u32::MAX, 2, vec![0; 8]).is_err());
    assert!(Image::luminance(u32::MAX, u32::MAX, &[]).is_err());
    assert!(Image::zeroed(u32::MAX, u32::MAX).is_err());
    let mesh = Mesh::uv_sphere(4, 6).unwrap();
    for cell in [u32::MAX, u32::MAX / 2, 1 << 20] {
        assert!(matches!(
            Atlas::new(&mesh, cell),
            Err(Error::Program(ProgramError::InvalidSize { .. }))
        ));
    }
    let mut atlas = Atlas::new(&mesh, 16).unwrap();
    atlas.width = 0;
    let codes = vec![[0u8; 3]; mesh.positions.len()];
    assert!(mpnoise::scene::rasterize(&mesh, &atlas, &codes).is_err());
    let camera = mpnoise::scene::Camera::framing(&mesh);
    assert!(mpnoise::scene::render(&mesh, &atlas, &[], 16, &camera).is_err());
}

/// A rejected run leaves nothing to read: not the bytes of the run before it.
#[test]
fn a_read_after_a_rejected_run_is_an_error() {
    let p = mpnoise::programs::sgi::program(8, 8, &Default::default()).unwrap();
    let inputs = mpnoise::programs::sgi::slice_inputs(8, 8, 3).unwrap();
    let good: Vec<&Image> = inputs.iter().collect();
    let bad: Vec<&Image> = inputs[..2].iter().collect();
    let noise = Target::Texture(p.textures.noise);
    let mut machines: Vec<Box<dyn Machine>> =
        vec![Box::new(SoftMachine::new()), Box::new(FusedMachine::new())];
    let gpus = common::gpus();
    for ctx in &gpus {
        machines.push(Box::new(mpnoise::gpu::GpuMachine::new(ctx).unwrap()));
        machines.push(Box::new(mpnoise::gpu::FusedGpu::new(ctx).unwrap()));
    }
    let mut p = p.program;
    p.output(mpnoise::pass::TexId(noise_id(&p)));
    for m in &mut machines {
        m.run(&p, &good).unwrap();
        assert!(m.read(noise).is_ok());
        assert!(m.run(&p, &bad).is_err());
        assert!(
            matches!(m.read(noise), Err(Error::Program(ProgramError::NotRun))),
            "{}",
            m.describe()
        );
    }
    for ctx in &gpus {
        let mut g = mpnoise::gpu::GpuMachine::new(ctx).unwrap();
        let mut f = mpnoise::gpu::FusedGpu::new(ctx).unwrap();
        g.run(&p, &good).unwrap();
        f.run(&p, &good).unwrap();
        assert!(g.texture(noise).is_some() && f.texture(noise).is_some());
        assert!(g.run(&p, &bad).is_err() && f.run(&p, &bad).is_err());
        assert!(
            g.texture(noise).is_none(),
            "GpuMachine::texture after a rejected run"
        );
        assert!(
            f.texture(noise).is_none(),
            "FusedGpu::texture after a rejected run"
        );
    }
}

fn noise_id(p: &Program) -> u16 {
    p.find("tex_noise").map_or(0, |t| t.0)
}

/// Any thread count runs, with the bytes of one thread.
#[test]
fn any_thread_count_runs() {
    let p = mpnoise::programs::sgi::program(48, 40, &Default::default()).unwrap();
    let inputs = mpnoise::programs::sgi::slice_inputs(48, 40, 9).unwrap();
    let refs: Vec<&Image> = inputs.iter().collect();
    let noise = Target::Texture(p.textures.noise);
    let mut one = SoftMachine::new().threads(1);
    one.run(&p.program, &refs).unwrap();
    let want = one.read(noise).unwrap();
    for n in [0, 3, 1000, 100_000, usize::MAX] {
        let mut soft = SoftMachine::new().threads(n);
        soft.run(&p.program, &refs).unwrap();
        assert_eq!(soft.read(noise).unwrap(), want, "soft, {n} threads");
        assert!(soft.memory_bytes() > 0);
        let mut fused = FusedMachine::new().threads(n);
        let mut q = p.program.clone();
        q.output(p.textures.noise);
        fused.run(&q, &refs).unwrap();
        assert_eq!(fused.read(noise).unwrap(), want, "fused, {n} threads");
        let f = mpnoise::float::Fused32::new(
            Default::default(),
            Default::default(),
            Default::default(),
            Default::default(),
        );
        assert!(f.run(&refs, n).is_ok());
    }
}

/// A texture whose readback exceeds the device's `max_buffer_size` is read in bands:
/// on a device lent with a 192 KiB buffer limit, a 256 x 256 texture (256 KiB) reads
/// back the bytes the soft twin gives.
#[test]
fn a_readback_above_the_buffer_limit_reads_in_bands() {
    for (ctx, device, queue) in common::raw_devices(|l| l.max_buffer_size = 192 << 10) {
        let lent = mpnoise::gpu::Context::from_device(&device, &queue, ctx.adapter_name());
        let p = mpnoise::programs::sgi::program(256, 256, &Default::default()).unwrap();
        let inputs = mpnoise::programs::sgi::slice_inputs(256, 256, 5).unwrap();
        let refs: Vec<&Image> = inputs.iter().collect();
        let mut gpu = mpnoise::gpu::GpuMachine::new(&lent).unwrap();
        gpu.run(&p.program, &refs).unwrap();
        let mut twin = common::twin(&ctx);
        twin.run(&p.program, &refs).unwrap();
        let noise = Target::Texture(p.textures.noise);
        assert_eq!(
            gpu.read(noise).unwrap(),
            twin.read(noise).unwrap(),
            "{}",
            common::name(&ctx)
        );
    }
}

/// A wait past the context's timeout is [`Error::Gpu(GpuError::Timeout)`], not a wait forever: a
/// 1024 x 1024 run of 131 passes cannot finish in a microsecond on lavapipe, whose
/// queue runs on its own thread.
#[test]
fn a_wait_past_the_timeout_is_an_error() {
    for ctx in common::gpus()
        .into_iter()
        .filter(|c| c.backend() == "vulkan")
    {
        let short = ctx
            .clone()
            .with_timeout(std::time::Duration::from_micros(1));
        let p = mpnoise::programs::sgi::program(1024, 1024, &Default::default()).unwrap();
        let inputs = mpnoise::programs::sgi::slice_inputs(1024, 1024, 5).unwrap();
        let refs: Vec<&Image> = inputs.iter().collect();
        let mut gpu = mpnoise::gpu::GpuMachine::new(&short).unwrap();
        gpu.run(&p.program, &refs).unwrap();
        let e = gpu.finish();
        assert!(
            matches!(e, Err(Error::Gpu(GpuError::Timeout { .. }))),
            "{e:?}"
        );
        // The work finishes; the context with the default timeout waits for it.
        ctx.wait().unwrap();
    }
}

/// A long-lived GPU machine's caches stay bounded however many combiner shapes it
/// meets.
#[test]
fn gpu_caches_are_bounded() {
    for ctx in common::gpus() {
        let mut gpu = mpnoise::gpu::GpuMachine::new(&ctx)
            .unwrap()
            .with_cache_limit(6);
        let img = Image::new(4, 4, (0..64).map(|i| (i * 5) as u8).collect()).unwrap();
        for k in 0..24u8 {
            let mut p = Program::new(4, 4);
            let input = p.input("in");
            let scale = [
                mpnoise::pass::combiner::Scale::One,
                mpnoise::pass::combiner::Scale::Two,
                mpnoise::pass::combiner::Scale::Four,
                mpnoise::pass::combiner::Scale::Half,
            ][usize::from(k % 4)];
            // 24 shapes: scale by mapping by register.
            let mapping = [
                mpnoise::pass::combiner::Mapping::UnsignedIdentity,
                mpnoise::pass::combiner::Mapping::UnsignedInvert,
                mpnoise::pass::combiner::Mapping::ExpandNormal,
            ][usize::from(k / 4 % 3)];
            let reg = [Reg::Texture0, Reg::Constant0][usize::from(k / 12)];
            let c = p.combiner(Combiner {
                constants: [[200, 100, 50, 25], [0; 4]],
                stages: vec![Stage {
                    rgb: Portion::product(Input::rgb(reg).map(mapping), Input::ONE, Reg::Spare0)
                        .with(false, scale),
                    ..Stage::default()
                }],
                ..Combiner::default()
            });
            p.push(Op::Combine {
                tex0: input,
                tex1: None,
                combiner: c,
                blend: Blend::Replace,
                mask: ColorMask::ALL,
            });
            gpu.run(&p, &[&img]).unwrap();
            assert!(
                gpu.combiner_module_count() <= 7,
                "{}",
                gpu.combiner_module_count()
            );
            assert!(gpu.pipeline_count() <= 7, "{}", gpu.pipeline_count());
            let mut twin = common::twin(&ctx);
            twin.run(&p, &[&img]).unwrap();
            assert_eq!(
                gpu.read(Target::Framebuffer).unwrap(),
                twin.read(Target::Framebuffer).unwrap()
            );
        }
    }
}

/// Found by the fuzzer: on f32 blend sources the modulate blends multiply floats and
/// round at the store, whatever `Rules::modulate` says, so a table path that used the
/// rules' truncating byte product disagreed with the per-texel meaning. The shrunk
/// case: a framebuffer of 1 (CopyPixels of black through scale 1/16, bias 1/255),
/// then `d * (1 - s)` with `s = 23`: `(232 / 255) * (1 / 255)` stores as 1 (0.91 LSB
/// rounded), where a truncating product gives 0.
#[test]
fn a_float_blend_source_modulates_by_the_nearest_product() {
    use mpnoise::pass::Transfer;
    use mpnoise::rules::{BlendSource, Modulate, Read, Round, Rules, Store};
    let mut p = Program::new(1, 1);
    let input = p.input("in0");
    p.push(Op::CopyPixels {
        transfer: Transfer::uniform(0.0625, 1.0 / 255.0),
        map: None,
    });
    p.push(Op::Draw {
        src: input,
        transfer: Transfer::IDENTITY,
        map: None,
        blend: Blend::ModulateInverse,
        mask: ColorMask::RGB,
    });
    let image = Image::new(1, 1, vec![23, 0, 0, 110]).unwrap();
    for (store, want) in [
        (Store::HalfEven, [1, 1, 1, 1]),
        (Store::HalfUp, [1, 1, 1, 1]),
    ] {
        let rules = Rules {
            read: Read::Reciprocal,
            store,
            map_index: Round::HalfEven,
            blend_source: BlendSource::Float,
            modulate: Modulate::Floor,
            fused: true,
            merge_draws: true,
        };
        for m in [
            &mut SoftMachine::with_rules(rules) as &mut dyn Machine,
            &mut SoftMachine::with_rules(rules).per_texel(true),
            &mut FusedMachine::with_rules(rules),
        ] {
            m.run(&p, &[&image]).unwrap();
            let fb = m.read(Target::Framebuffer).unwrap();
            assert_eq!(fb.rgba(), want, "{}", m.describe());
        }
    }
}
