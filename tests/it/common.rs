//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The variable naming the crate's source folder (the one holding `tests/data` and
/// `shaders`), for a test binary run away from the tree it was built in: on a machine
/// without the source, copy those two folders and set it (`docs/gpu-check.md`).
pub const SOURCE_VAR: &str = "MPNOISE_SOURCE_DIR";

/// The crate's source folder: `MPNOISE_SOURCE_DIR` where set, else the folder the
/// tests were built from, else the working directory.
pub fn source_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(SOURCE_VAR).filter(|d| !d.is_empty()) {
        return PathBuf::from(dir);
    }
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    match built.join("tests/data").is_dir() {
        true => built,
        false => PathBuf::from("."),
    }
}

/// `tests/data/<name>`, under [`source_dir`].
pub fn data(name: &str) -> PathBuf {
    source_dir().join("tests/data").join(name)
}

/// Rayshade's tables parsed from `tests/data/tables.txt`: (hashTable, RTable).
pub fn rayshade_tables() -> (Vec<u16>, Vec<f64>) {
    let text = std::fs::read_to_string(data("tables.txt")).expect("tests/data/tables.txt");
    let mut hash = Vec::new();
    let mut r = Vec::new();
    let mut section = "";
    for line in text.lines() {
        if line.starts_with("# hashTable") {
            section = "hash";
        } else if line.starts_with("# RTable") {
            section = "r";
        } else if line.starts_with('#') || line.trim().is_empty() {
            continue;
        } else if section == "hash" {
            hash.extend(line.split_whitespace().map(|v| v.parse::<u16>().unwrap()));
        } else if section == "r" {
            r.push(line.trim().parse::<f64>().unwrap());
        }
    }
    (hash, r)
}

fn require_gpu() -> bool {
    std::env::var("MPNOISE_REQUIRE_GPU").as_deref() == Ok("1")
}

/// Every adapter's context (only those `MPNOISE_ADAPTER` names, if set), made once
/// per test binary; empty, with a notice, when there is none. With
/// `MPNOISE_REQUIRE_GPU=1` no adapter is a test failure, and every name in
/// `MPNOISE_REQUIRE_ADAPTERS` (comma separated parts of adapter names) must be found.
pub fn gpus() -> Vec<mpnoise::gpu::Context> {
    static ALL: std::sync::OnceLock<Vec<mpnoise::gpu::Context>> = std::sync::OnceLock::new();
    let all = ALL
        .get_or_init(|| {
            let all = match mpnoise::gpu::Context::all_headless() {
                Ok(v) => v,
                Err(e) if require_gpu() => panic!("MPNOISE_REQUIRE_GPU=1 but {e}"),
                Err(e) => {
                    eprintln!("skipping GPU tests: {e}");
                    Vec::new()
                }
            };
            if all.is_empty() && require_gpu() {
                panic!("MPNOISE_REQUIRE_GPU=1 but no GPU adapter was found");
            }
            if all.is_empty() {
                eprintln!("no GPU adapter: the GPU cases of this test binary are skipped");
            }
            let names: Vec<String> = all
                .iter()
                .map(|c| format!("{}: {}", c.backend(), c.adapter_name()))
                .collect();
            for wanted in std::env::var("MPNOISE_REQUIRE_ADAPTERS")
                .unwrap_or_default()
                .split(',')
                .filter(|w| !w.is_empty())
            {
                assert!(
                    names.iter().any(|n| n.contains(wanted)),
                    "MPNOISE_REQUIRE_ADAPTERS names {wanted:?} but the adapters are {names:?}"
                );
            }
            all
        })
        .clone();
    if all.is_empty() {
        // The harness names each test's thread after the test.
        let test = std::thread::current().name().unwrap_or("?").to_owned();
        eprintln!("no GPU adapter: {test} runs no GPU case");
    }
    all
}

/// Whether there is a GPU adapter to test on ([`gpus`]).
pub fn have_gpu() -> bool {
    !gpus().is_empty()
}

/// The first adapter, as `Context::new_headless` picks it, or `None` (see [`gpus`]).
pub fn gpu() -> Option<mpnoise::gpu::Context> {
    match mpnoise::gpu::Context::new_headless() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if require_gpu() {
                panic!("MPNOISE_REQUIRE_GPU=1 but no GPU context: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// The soft machine with the rules probed on `ctx`: its exact twin. An adapter whose
/// rules match no candidate fails here, with what differed.
pub fn twin(ctx: &mpnoise::gpu::Context) -> mpnoise::machine::SoftMachine {
    ctx.twin()
        .unwrap_or_else(|e| panic!("{} ({}): {e}", ctx.adapter_name(), ctx.backend()))
}

/// `backend: adapter`, for messages.
pub fn name(ctx: &mpnoise::gpu::Context) -> String {
    format!("{}: {}", ctx.backend(), ctx.adapter_name())
}

/// RGBA bytes of a `width` x `height` image in which every channel runs through all
/// 256 values, the channels offset from each other so a channel mix-up shows.
pub fn all_bytes(width: u32, height: u32) -> Vec<u8> {
    (0..width * height)
        .flat_map(|i| [0u32, 85, 170, 37].map(|o| ((i + o) % 256) as u8))
        .collect()
}

/// Asserts that machines `a` and `b`, each having just run `program`, hold the same
/// bytes in every texture of it; `what` opens the message, which names the texture
/// and the first byte that differs.
pub fn assert_same_textures(
    program: &mpnoise::pass::Program,
    a: &mut dyn mpnoise::machine::Machine,
    b: &mut dyn mpnoise::machine::Machine,
    what: &str,
) {
    use mpnoise::machine::Target;
    for (i, t) in program.textures().iter().enumerate() {
        let target = Target::Texture(mpnoise::pass::TexId(i as u16));
        let (x, y) = (a.read(target).unwrap(), b.read(target).unwrap());
        let first = x.rgba().iter().zip(y.rgba()).position(|(p, q)| p != q);
        assert!(
            first.is_none(),
            "{what}, texture {}: byte {first:?} differs",
            t.name
        );
    }
}

use mpnoise::lattice::{Interp, Octaves, Sum};
use mpnoise::pass::Image;
use mpnoise::programs::combiner::{self, CombinerOptions};
use mpnoise::programs::general::{self, GeneralOptions};
use mpnoise::programs::sgi::{self, SgiOptions};
use mpnoise::programs::turbulence::{self, TurbulenceOptions};
use mpnoise::programs::Accumulate;
use mpnoise::FixedPoint;

/// A program, its inputs for slice `r`, and a name for messages.
pub struct Case {
    pub name: String,
    pub program: mpnoise::pass::Program,
    pub inputs: Vec<Image>,
}

/// Every program of the crate at a `w` x `h` slice: SGI as written, folded and
/// shared, general, combiner with 2 and 8 stages, fBm and turbulence, and SGI (and
/// general at b_f = 4) with packed 16.8 accumulation; every split each takes; linear
/// and cubic (cubic at two splits per program, to bound the run time).
pub fn cases(w: u32, h: u32, r: u8) -> Vec<Case> {
    cases_at(w, h, r, &[0, 1, 2, 3, 4, 5, 6, 7, 8])
}

/// The splits at the ends and the default one: where a case's hardness is not the
/// split's (one texel, uniform inputs), the programs at these stand for the rest,
/// whose splits the suites of every split run.
pub const EDGE_SPLITS: [u32; 3] = [0, 4, 8];

/// [`cases`] at the splits `splits` only.
pub fn cases_at(w: u32, h: u32, r: u8, splits: &[u32]) -> Vec<Case> {
    let mut out = Vec::new();
    for &bf in splits {
        let format = FixedPoint::new(bf).unwrap();
        let interps: &[Interp] = if bf == 2 || bf == 4 {
            &[Interp::Linear, Interp::Cubic]
        } else {
            &[Interp::Linear]
        };
        for &interp in interps {
            let slice = sgi::slice_inputs(w, h, r).unwrap().to_vec();
            for (label, fold, share) in [
                ("as written", false, false),
                ("folded", true, false),
                ("folded+shared", true, true),
            ] {
                let o = SgiOptions {
                    format,
                    interp,
                    fold_transfers: fold,
                    share_lookups: share,
                    ..SgiOptions::default()
                };
                out.push(Case {
                    name: format!("sgi {label} b_f={bf} {interp:?} r={r}"),
                    program: sgi::program(w, h, &o).unwrap().program,
                    inputs: slice.clone(),
                });
            }
            let o = GeneralOptions {
                format,
                interp,
                ..GeneralOptions::default()
            };
            out.push(Case {
                name: format!("general b_f={bf} {interp:?} r={r}"),
                program: general::program(w, h, &o).unwrap().program,
                inputs: vec![general::slice_input(w, h, r).unwrap()],
            });
            // Section 6.1's packed accumulation: SGI at every split, general at one.
            let o = SgiOptions {
                format,
                interp,
                accumulate: Accumulate::Packed24,
                ..SgiOptions::default()
            };
            out.push(Case {
                name: format!("sgi packed24 b_f={bf} {interp:?} r={r}"),
                program: sgi::program(w, h, &o).unwrap().program,
                inputs: slice.clone(),
            });
            if bf == 4 {
                let o = GeneralOptions {
                    format,
                    interp,
                    accumulate: Accumulate::Packed24,
                    ..GeneralOptions::default()
                };
                out.push(Case {
                    name: format!("general packed24 b_f={bf} {interp:?} r={r}"),
                    program: general::program(w, h, &o).unwrap().program,
                    inputs: vec![general::slice_input(w, h, r).unwrap()],
                });
            }
            if interp == Interp::Linear {
                for (sum, beta) in [(Sum::Fbm, 1.0), (Sum::Turbulence, 2.0)] {
                    let o = TurbulenceOptions {
                        noise: SgiOptions {
                            format,
                            ..SgiOptions::default()
                        },
                        octaves: Octaves {
                            count: 3,
                            beta,
                            sum,
                        },
                        band_limit: None,
                    };
                    out.push(Case {
                        name: format!("{} 3 octaves beta {beta} b_f={bf} r={r}", sum.name()),
                        program: turbulence::program(w, h, &o).unwrap().program,
                        inputs: slice.clone(),
                    });
                }
            }
            if (1..=7).contains(&bf) {
                for stages in [2, 8] {
                    let o = CombinerOptions {
                        format,
                        interp,
                        stages,
                        ..CombinerOptions::default()
                    };
                    out.push(Case {
                        name: format!("combiner {stages} stages b_f={bf} {interp:?} r={r}"),
                        program: combiner::program(w, h, &o).unwrap().program,
                        inputs: slice.clone(),
                    });
                }
            }
        }
    }
    out
}

/// For every adapter of [`gpus`], a device of the application's own, made with wgpu
/// alone, as an application makes one: no error handler installed (wgpu's default
/// handler panics), the adapter's resolution limits changed by `limits`. With the
/// crate's context on the same adapter (for its twin and name).
pub fn raw_devices(
    limits: impl Fn(&mut wgpu::Limits),
) -> Vec<(mpnoise::gpu::Context, wgpu::Device, wgpu::Queue)> {
    let mut desc = wgpu::InstanceDescriptor {
        backends: mpnoise::gpu::BACKENDS,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    }
    .with_env();
    desc.flags
        .remove(wgpu::InstanceFlags::VALIDATION_INDIRECT_CALL);
    let instance = wgpu::Instance::new(desc);
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    gpus()
        .into_iter()
        .map(|ctx| {
            let adapter = adapters
                .iter()
                .find(|a| {
                    let info = a.get_info();
                    info.name == ctx.adapter_name() && info.backend.to_string() == ctx.backend()
                })
                .unwrap_or_else(|| panic!("no raw adapter for {}", name(&ctx)));
            let supported = adapter.limits();
            let mut wanted = wgpu::Limits::downlevel_webgl2_defaults()
                .using_resolution(supported.clone())
                .using_alignment(supported);
            limits(&mut wanted);
            let (device, queue) =
                pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                    label: Some("application device"),
                    required_limits: wanted,
                    ..Default::default()
                }))
                .unwrap_or_else(|e| panic!("{}: {e}", name(&ctx)));
            (ctx, device, queue)
        })
        .collect()
}

pub use crate::trust::gen::LEGAL;

/// A texture of the application's on `device`: `width` x `height`, 2D, one level.
pub fn app_texture(
    device: &wgpu::Device,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("application texture"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// Runs the calling test alone in a process of its own, for what measures the whole
/// process (its peak memory): `true` in that child, where the test's body runs; in the
/// harness's process it starts the child, asserts that the test passed there, and
/// gives `false`. `name` is the test's path, as `cargo test -- --exact` takes it.
pub fn alone(name: &str) -> bool {
    const CHILD: &str = "MPNOISE_TEST_ALONE";
    if std::env::var(CHILD).as_deref() == Ok(name) {
        return true;
    }
    let exe = std::env::current_exe().expect("the test binary");
    let out = std::process::Command::new(exe)
        .args([name, "--exact", "--test-threads=1", "--nocapture"])
        .env(CHILD, name)
        .output()
        .expect("the test binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "{name} alone: {stdout}\n{stderr}"
    );
    false
}

/// An example binary, built by `cargo test` next to the test binary.
pub fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    let bin = dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} missing: run the tests with `cargo test` (which builds examples)",
        bin.display()
    );
    bin
}

/// Every (source, destination) byte pair in R: texel (x, y) of a 256x256 image has
/// source x and destination y; G, B and A hold other permutations of the bytes, so
/// channels cannot mix unseen.
pub fn byte_pairs() -> (mpnoise::pass::Image, mpnoise::pass::Image) {
    let (mut s, mut d) = (Vec::new(), Vec::new());
    for y in 0..256u32 {
        for x in 0..256u32 {
            s.extend([x, (x * 5 + 3) % 256, 255 - x, (x + 101) % 256].map(|v| v as u8));
            d.extend([y, 255 - y, (y * 11 + 7) % 256, (y + 64) % 256].map(|v| v as u8));
        }
    }
    (
        mpnoise::pass::Image::new(256, 256, s).unwrap(),
        mpnoise::pass::Image::new(256, 256, d).unwrap(),
    )
}

/// A 256x256 program over [`byte_pairs`]' two inputs (source, destination): the
/// destination drawn plainly, the source blended onto it by `blend`, saved into the
/// declared output `out`, the source through `transfer`.
pub fn blend_program(
    blend: mpnoise::pass::Blend,
    transfer: mpnoise::pass::Transfer,
) -> mpnoise::pass::Program {
    use mpnoise::pass::{ColorMask, Op, Program};
    let mut p = Program::new(256, 256);
    let src = p.input("src");
    let dst = p.input("dst");
    let out = p.texture("out");
    p.push(Op::plain(dst));
    p.push(Op::Draw {
        src,
        transfer,
        map: None,
        blend,
        mask: ColorMask::ALL,
    });
    p.push(Op::Save { dst: out });
    p.output(out);
    p
}

/// An empty scratch folder for test `name` (removed first if a run left one).
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mpnoise-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the slices tool with `args` into `dir` and reads the grey PNG its JSON line
/// names: `(width, height, grey)`, and the JSON line.
pub fn slices_png(dir: &std::path::Path, args: &[&str]) -> (u32, u32, Vec<u8>, serde_json::Value) {
    let out = std::process::Command::new(example("slices"))
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .expect("slices runs");
    assert!(
        out.status.success(),
        "slices {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
    let png = line["files"][0].as_str().expect("the PNG's path");
    let grey = image::open(png).unwrap().to_luma8();
    (grey.width(), grey.height(), grey.into_raw(), line)
}

/// The SGI program's noise (its R channel) run on the soft machine under `rules`.
pub fn soft_sgi_noise(
    p: &mpnoise::programs::sgi::SgiProgram,
    inputs: &[mpnoise::pass::Image],
    rules: mpnoise::rules::Rules,
) -> Vec<u8> {
    use mpnoise::machine::{Machine, SoftMachine, Target};
    let mut soft = SoftMachine::with_rules(rules);
    soft.run(&p.program, &inputs.iter().collect::<Vec<_>>())
        .unwrap();
    soft.read(Target::Texture(p.textures.noise))
        .unwrap()
        .channel(0)
        .unwrap()
}

/// Three `width` x `height` inputs that are neither grey nor uniform anywhere (every
/// channel runs through all bytes, each image rotated from the others): nothing folds.
pub fn noisy_inputs(width: u32, height: u32) -> Vec<mpnoise::pass::Image> {
    (0..3)
        .map(|k| {
            let mut rgba = all_bytes(width, height);
            rgba.rotate_left(4 * 37 * k);
            mpnoise::pass::Image::new(width, height, rgba).unwrap()
        })
        .collect()
}

/// The peak resident memory of this process, in bytes (0 where the system does not
/// say).
pub fn peak_rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// The heap this test binary's threads hold, counted by its allocator while counting
/// is on ([`heap::count`]): a test's peak is its growth above the bytes held when it
/// began ([`heap::measure`]). Only a test alone in its process ([`alone`]) counts, so
/// no other test's allocations are in its peak.
pub mod heap {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::sync::atomic::{AtomicBool, AtomicI64, Ordering::Relaxed};

    static ON: AtomicBool = AtomicBool::new(false);
    static NOW: AtomicI64 = AtomicI64::new(0);
    static PEAK: AtomicI64 = AtomicI64::new(0);

    struct Counting;

    fn grew(by: i64) {
        if ON.load(Relaxed) {
            let now = NOW.fetch_add(by, Relaxed) + by;
            PEAK.fetch_max(now, Relaxed);
        }
    }

    // SAFETY: every call is passed to the system allocator unchanged; the counters
    // only observe the sizes.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            let p = unsafe { System.alloc(layout) };
            if !p.is_null() {
                grew(layout.size() as i64);
            }
            p
        }

        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            let p = unsafe { System.alloc_zeroed(layout) };
            if !p.is_null() {
                grew(layout.size() as i64);
            }
            p
        }

        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            unsafe { System.dealloc(ptr, layout) };
            grew(-(layout.size() as i64));
        }

        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            let p = unsafe { System.realloc(ptr, layout, new_size) };
            if !p.is_null() {
                grew(new_size as i64 - layout.size() as i64);
            }
            p
        }
    }

    #[global_allocator]
    static ALLOCATOR: Counting = Counting;

    /// Starts counting (for the rest of the process).
    pub fn count() {
        ON.store(true, Relaxed);
    }

    /// `f`'s result and the most heap it held at once above what was held before it,
    /// in bytes (counting must be on).
    pub fn measure<T>(f: impl FnOnce() -> T) -> (T, u64) {
        assert!(ON.load(Relaxed), "heap::count() first");
        let before = NOW.load(Relaxed);
        PEAK.store(before, Relaxed);
        let out = f();
        let peak = PEAK.load(Relaxed) - before;
        (out, peak.max(0) as u64)
    }
}
