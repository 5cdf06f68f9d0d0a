//! The slices tool, run as a user runs it, and the slice module it is built on.

use glam::DVec3;
use mpnoise::reference::rayshade::Rayshade;
use mpnoise::slice::{self, Method, SliceSpec};
use mpnoise::FixedPoint;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common;

/// The slices example.
fn tool() -> PathBuf {
    common::example("slices")
}

/// The backends a slices test runs on: the soft machine, and the GPU wherever there is
/// an adapter (required with `MPNOISE_REQUIRE_GPU=1`).
fn backends() -> &'static [&'static str] {
    if common::have_gpu() {
        &["soft", "gpu"]
    } else {
        &["soft"]
    }
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(tool()).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn read_exr(path: &Path) -> (usize, usize, Vec<f32>) {
    let img = exr::prelude::read_first_flat_layer_from_file(path).unwrap();
    let size = img.layer_data.size;
    let ch = &img.layer_data.channel_data.list[0];
    assert_eq!(ch.name.to_string(), "Y");
    (size.0, size.1, ch.sample_data.values_as_f32().collect())
}

#[test]
fn rayshade_slice_files_hold_the_reference() {
    let dir = common::fresh_dir("rayshade");
    let d = dir.to_str().unwrap();
    let (code, stdout, stderr) = run(&[
        "--method",
        "rayshade",
        "--size",
        "40",
        "--r",
        "0.5",
        "--frac-bits",
        "3",
        "--out",
        d,
    ]);
    assert_eq!(code, 0, "{stderr}");
    let line = stdout.trim();
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    for field in [
        "\"method\":\"rayshade\"",
        "\"width\":40",
        "\"height\":40",
        "\"r\":0.5",
        "\"frac_bits\":3",
        "\"backend\":",
        "\"adapter\":",
        "\"files\":[",
        "\"ms\":",
    ] {
        assert!(line.contains(field), "{field} not in {line}");
    }
    assert!(line.starts_with('{') && line.ends_with('}'));
    assert_eq!(files_in(&dir), ["rayshade.exr", "rayshade.png"]);

    let n = Rayshade::new();
    let png = image::open(dir.join("rayshade.png")).unwrap();
    assert_eq!(png.color(), image::ColorType::L8);
    let png = png.to_luma8();
    let (w, h, exr) = read_exr(&dir.join("rayshade.exr"));
    assert_eq!((png.width(), png.height(), w, h), (40, 40, 40, 40));
    for y in 0..40u32 {
        for x in 0..40u32 {
            // s = x 2^-3, t = y 2^-3; the documented map is 0.5 v + 0.5.
            let v = n.noise3(DVec3::new(x as f64 / 8.0, y as f64 / 8.0, 0.5));
            let grey = ((0.5 * v + 0.5).clamp(0.0, 1.0) * 255.0).round_ties_even() as u8;
            assert_eq!(png.get_pixel(x, y).0[0], grey, "({x},{y})");
            assert_eq!(exr[(y * 40 + x) as usize], v as f32, "({x},{y})");
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_method_writes_and_volume_writes_k_slices() {
    for m in Method::ALL {
        let dir = common::fresh_dir(m.name());
        let (code, stdout, stderr) = run(&[
            "--method",
            m.name(),
            "--size",
            "16",
            "--out",
            dir.to_str().unwrap(),
            "--volume",
            "3",
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains(&format!("\"method\":\"{}\"", m.name())));
        let files = files_in(&dir);
        assert_eq!(files.len(), 6, "{files:?}");
        assert!(
            files.contains(&format!("{}_r0002.png", m.name())),
            "{files:?}"
        );
        assert!(stderr.contains("3/3"), "progress: {stderr}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}

/// The value of a numeric field of the JSON line.
fn field(line: &str, name: &str) -> f64 {
    let key = format!("\"{name}\":");
    let start = line
        .find(&key)
        .unwrap_or_else(|| panic!("{name} not in {line}"))
        + key.len();
    let rest = &line[start..];
    let end = rest.find([',', '}']).unwrap();
    rest[..end]
        .parse()
        .unwrap_or_else(|_| panic!("{name}: {}", &rest[..end]))
}

/// `run`, with the wall time of the whole process.
fn run_timed(args: &[&str]) -> (i32, String, String, f64) {
    let start = std::time::Instant::now();
    let (code, stdout, stderr) = run(args);
    (code, stdout, stderr, start.elapsed().as_secs_f64())
}

/// The speed field means what its name says: `samples_per_run` samples (the slice's
/// texels, `size` squared) over `seconds_per_run`, the fastest of `timed_runs` runs,
/// which all fit in the process's wall time.
fn assert_speed_field(stdout: &str, size: u32, wall: f64) {
    let samples = field(stdout, "samples_per_run");
    let seconds = field(stdout, "seconds_per_run");
    let runs = field(stdout, "timed_runs");
    assert_eq!(samples, f64::from(size * size), "{stdout}");
    assert!(runs >= 1.0, "{stdout}");
    assert!(
        seconds > 0.0 && runs * seconds < wall,
        "{stdout}: wall {wall} s"
    );
    let want = samples / seconds / 1e6;
    let got = field(stdout, "msamples_per_s");
    assert!((got - want).abs() <= 1e-9 * want, "{got} {want}: {stdout}");
}

#[test]
fn sgi_on_both_backends_gives_the_same_png_and_reports_its_error() {
    let mut pngs = Vec::new();
    for backend in ["soft", "gpu"] {
        if backend == "gpu" && !common::have_gpu() {
            continue;
        }
        let dir = common::fresh_dir(&format!("sgi-{backend}"));
        // The soft machine with the rules probed on the default adapter: its twin.
        let rules = if backend == "soft" && pngs.is_empty() && common::have_gpu() {
            "probed"
        } else {
            "exact"
        };
        let (code, stdout, stderr) = run(&[
            "--method",
            "sgi",
            "--backend",
            backend,
            "--rules",
            rules,
            "--size",
            "96",
            "--r",
            "0.5",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        let line = stdout.trim();
        assert!(
            line.contains(&format!("\"backend\":\"{backend}\"")),
            "{line}"
        );
        assert!(line.contains("\"rules\":\""), "{line}");
        // The program as written, and pruned for the slice (r = 0.3 is fractional:
        // only the uniform r axis goes).
        assert_eq!(field(line, "passes_before"), 131.0);
        assert_eq!(field(line, "copies_before"), 39.0);
        assert!(field(line, "passes") < 131.0, "{line}");
        let (rms, max) = (field(line, "rms_lsb"), field(line, "max_lsb"));
        assert!(
            rms > 0.0 && rms <= 1.0 && max <= 4.0 && max >= rms,
            "{line}"
        );
        pngs.push(
            image::open(dir.join("sgi.png"))
                .unwrap()
                .to_luma8()
                .into_raw(),
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
    if pngs.len() == 2 {
        assert_eq!(pngs[0], pngs[1], "GPU and soft slices differ");
    }
    // The optimized variants: fewer passes, the same PNG.
    for (variant, passes, copies) in [("folded", 101.0, 39.0), ("shared", 83.0, 21.0)] {
        let dir = common::fresh_dir(&format!("sgi-{variant}"));
        let (code, stdout, stderr) = run(&[
            "--method",
            "sgi",
            "--backend",
            "soft",
            "--variant",
            variant,
            "--size",
            "96",
            "--r",
            "0.5",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert_eq!(
            (
                field(&stdout, "passes_before"),
                field(&stdout, "copies_before")
            ),
            (passes, copies)
        );
        let png = image::open(dir.join("sgi.png"))
            .unwrap()
            .to_luma8()
            .into_raw();
        assert_eq!(png, pngs[0], "{variant}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn no_method_runs_sgi() {
    let dir = common::fresh_dir("default");
    let (code, stdout, stderr) = run(&["--size", "32", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"method\":\"sgi\""), "{stdout}");
    // Either a GPU ran it, or the soft machine did and said so on stderr.
    assert!(
        stdout.contains("\"backend\":\"gpu\"") || stderr.contains("soft machine"),
        "{stdout} {stderr}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_arguments_fail_with_one_line_and_no_file() {
    let blocker = std::env::temp_dir().join(format!("mpnoise-test-blocker-{}", std::process::id()));
    std::fs::write(&blocker, b"a file, not a folder").unwrap();
    let unwritable = blocker.join("out");
    let dir = common::fresh_dir("bad");
    let d = dir.to_str().unwrap().to_string();
    let cases: Vec<Vec<String>> = vec![
        vec!["--size".into(), "0".into(), "--out".into(), d.clone()],
        vec!["--frac-bits".into(), "9".into(), "--out".into(), d.clone()],
        vec![
            "--method".into(),
            "perlin".into(),
            "--out".into(),
            d.clone(),
        ],
        vec!["--size".into(), "abc".into(), "--out".into(), d.clone()],
        vec!["--r".into(), "nan".into(), "--out".into(), d.clone()],
        vec!["--volume".into(), "0".into(), "--out".into(), d.clone()],
        vec!["--bogus".into()],
        vec!["--backend".into(), "cuda".into(), "--out".into(), d.clone()],
        vec!["--variant".into(), "fast".into(), "--out".into(), d.clone()],
        vec!["--rules".into(), "fast".into(), "--out".into(), d.clone()],
        vec!["--r".into(), "1e300".into(), "--out".into(), d.clone()],
        vec![
            "--adapter".into(),
            "no-such-adapter".into(),
            "--out".into(),
            d.clone(),
        ],
        vec!["--out".into(), unwritable.to_str().unwrap().into()],
        vec!["--stages".into(), "3".into(), "--out".into(), d.clone()],
        vec!["--fused".into(), "16".into(), "--out".into(), d.clone()],
        vec!["--copies".into(), "maybe".into(), "--out".into(), d.clone()],
        vec!["--format".into(), "rgba4".into(), "--out".into(), d.clone()],
        vec![
            "--hash".into(),
            "xor".into(),
            "--method".into(),
            "combiner".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--format".into(),
            "rgba16f".into(),
            "--backend".into(),
            "soft".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--copies".into(),
            "off".into(),
            "--backend".into(),
            "soft".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--format".into(),
            "packed24".into(),
            "--fused".into(),
            "32".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--format".into(),
            "packed24".into(),
            "--octaves".into(),
            "3".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--fused".into(),
            "32".into(),
            "--method".into(),
            "rayshade".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--interp".into(),
            "quadratic".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--method".into(),
            "combiner".into(),
            "--frac-bits".into(),
            "0".into(),
            "--out".into(),
            d.clone(),
        ],
        vec!["--octaves".into(), "0".into(), "--out".into(), d.clone()],
        vec!["--octaves".into(), "9".into(), "--out".into(), d.clone()],
        vec!["--beta".into(), "-1".into(), "--out".into(), d.clone()],
        vec!["--sum".into(), "ridged".into(), "--out".into(), d.clone()],
        vec!["--prune".into(), "maybe".into(), "--out".into(), d.clone()],
        vec![
            "--octaves".into(),
            "3".into(),
            "--method".into(),
            "rayshade".into(),
            "--out".into(),
            d.clone(),
        ],
        vec![
            "--sum".into(),
            "turbulence".into(),
            "--fused".into(),
            "32".into(),
            "--out".into(),
            d.clone(),
        ],
    ];
    for args in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, stdout, stderr) = run(&args);
        assert_ne!(code, 0, "{args:?} succeeded");
        assert!(stdout.is_empty(), "{args:?}: {stdout}");
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    assert!(!unwritable.exists());
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::remove_file(blocker).unwrap();
}

#[test]
fn a_failed_write_leaves_no_file() {
    let dir = common::fresh_dir("atomic");
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("x.png");
    let e = mpnoise::io::write_atomic(&target, |w| {
        w.write_all(b"half")?;
        Err(std::io::Error::other("disk full"))
    });
    assert!(matches!(
        e,
        Err(mpnoise::Error::Io(mpnoise::IoError::Write { .. }))
    ));
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    // A wrong data length is refused before anything is written.
    assert!(mpnoise::io::write_png(&target, 4, 4, &[0; 15]).is_err());
    assert!(files_in(&dir).is_empty());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn tiles_match_without_per_image_normalization() {
    for m in Method::ALL {
        let spec = |n| SliceSpec {
            method: m,
            width: n,
            height: n,
            r: 1.25,
            format: FixedPoint::new(4).unwrap(),
        };
        let small = slice::render(&spec(24)).unwrap();
        let large = slice::render(&spec(80)).unwrap();
        for y in 0..24 {
            for x in 0..24 {
                assert_eq!(
                    small.grey[y * 24 + x],
                    large.grey[y * 80 + x],
                    "{m} ({x},{y})"
                );
                assert_eq!(small.values[y * 24 + x], large.values[y * 80 + x]);
            }
        }
    }
}

#[test]
fn slice_spec_validation() {
    let mut s = SliceSpec {
        method: Method::Model,
        width: 0,
        height: 1,
        r: 0.0,
        format: FixedPoint::default(),
    };
    assert!(slice::render(&s).is_err());
    s.width = mpnoise::limits::MAX_SIDE + 1;
    assert!(slice::render(&s).is_err());
    s.width = 2;
    s.r = f64::INFINITY;
    assert!(slice::render(&s).is_err());
    // An r too large for its code to be known exactly is refused, not wrapped to some code.
    s.r = 1e300;
    assert!(matches!(
        slice::render(&s),
        Err(mpnoise::Error::Program(
            mpnoise::ProgramError::CoordinateTooLarge { .. }
        ))
    ));
}

#[test]
fn the_json_line_names_the_interpolation_and_stages() {
    let dir = common::fresh_dir("stages");
    let (code, stdout, stderr) = run(&[
        "--method",
        "combiner",
        "--backend",
        "soft",
        "--interp",
        "cubic",
        "--stages",
        "8",
        "--size",
        "32",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"interp\":\"cubic\""), "{stdout}");
    assert_eq!(field(&stdout, "stages"), 8.0);
    // The eight-stage program with cubic weights: 99 passes and 4 per axis more.
    assert_eq!(field(&stdout, "passes_before"), 111.0);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn fused_slices_are_the_multipass_pngs_and_report_their_speed() {
    let mut pngs = Vec::new();
    let backends = backends();
    for backend in backends {
        for fused in [false, true] {
            let dir = common::fresh_dir(&format!("fused-{backend}-{fused}"));
            let mut args = vec![
                "--backend",
                backend,
                "--rules",
                "lavapipe",
                "--size",
                "64",
                "--r",
                "2.5",
                "--out",
                dir.to_str().unwrap(),
            ];
            if fused {
                args.extend(["--fused", "8"]);
            } else if *backend == "gpu" {
                // The multipass GPU run without copies: the same bytes.
                args.extend(["--copies", "off"]);
            }
            let (code, stdout, stderr, wall) = run_timed(&args);
            assert_eq!(code, 0, "{stderr}");
            if fused {
                assert_eq!(field(&stdout, "fused"), 8.0, "{stdout}");
            } else {
                assert!(stdout.contains("\"fused\":null"), "{stdout}");
            }
            assert_speed_field(&stdout, 64, wall);
            let rtt = !fused && *backend == "gpu";
            assert!(
                stdout.contains(&format!("\"render_to_texture\":{rtt}")),
                "{stdout}"
            );
            pngs.push(std::fs::read(dir.join("sgi.png")).unwrap());
            std::fs::remove_dir_all(dir).unwrap();
        }
    }
    // lavapipe's rules on the soft machines; the GPU runs are lavapipe itself when it
    // is the default adapter, as in CI.
    for p in &pngs[1..] {
        assert!(
            p == &pngs[0],
            "a fused or GPU slice differs from the soft multipass one"
        );
    }
}

#[test]
fn fused32_slices_are_within_1e_5_of_the_model() {
    let backends = backends();
    for backend in backends {
        for method in ["sgi", "general", "combiner"] {
            let dir = common::fresh_dir(&format!("fused32-{backend}-{method}"));
            let (code, stdout, stderr, wall) = run_timed(&[
                "--backend",
                backend,
                "--fused",
                "32",
                "--method",
                method,
                "--size",
                "64",
                "--interp",
                "cubic",
                "--out",
                dir.to_str().unwrap(),
            ]);
            assert_eq!(code, 0, "{stderr}");
            assert_eq!(field(&stdout, "fused"), 32.0, "{stdout}");
            assert!(stdout.contains("\"passes\":null"), "{stdout}");
            // 1e-5 of full scale is 0.00255 LSB.
            assert!(field(&stdout, "max_lsb") <= 255.0 * 1e-5, "{stdout}");
            assert_speed_field(&stdout, 64, wall);
            let (_, _, values) = read_exr(&dir.join(format!("{method}.exr")));
            assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
            std::fs::remove_dir_all(dir).unwrap();
        }
    }
}

#[test]
fn the_format_flag_runs_the_precision_sweep() {
    if !common::have_gpu() {
        eprintln!("the_format_flag_runs_the_precision_sweep: no GPU adapter, not run");
        return;
    }
    let dir = common::fresh_dir("format");
    let (code, stdout, stderr) = run(&[
        "--format",
        "rgba16f",
        "--backend",
        "gpu",
        "--size",
        "64",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"format\":\"rgba16f\""), "{stdout}");
    // The SGI program's integer parts need the 8-bit store (tests/it/precision.rs).
    assert!(field(&stdout, "rms_lsb") > 5.0, "{stdout}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// `--format packed24`: the SGI and general programs weight and sum in packed
/// combiners on every backend, the JSON line says so, and the error against their
/// own model is under 0.02 LSB where the 8-bit program's is over 0.3 on the same slice.
#[test]
fn the_packed_format_reports_its_error_against_its_model() {
    let backends = backends();
    for backend in backends {
        for method in ["sgi", "general"] {
            let mut rms = Vec::new();
            for format in ["rgba8", "packed24"] {
                let dir = common::fresh_dir(&format!("packed-{backend}-{method}-{format}"));
                let (code, stdout, stderr) = run(&[
                    "--method",
                    method,
                    "--format",
                    format,
                    "--backend",
                    backend,
                    "--size",
                    "64",
                    "--r",
                    "0.3",
                    "--out",
                    dir.to_str().unwrap(),
                ]);
                assert_eq!(code, 0, "{stderr}");
                assert!(
                    stdout.contains(&format!("\"format\":\"{format}\"")),
                    "{stdout}"
                );
                rms.push(field(&stdout, "rms_lsb"));
                std::fs::remove_dir_all(dir).unwrap();
            }
            assert!(rms[0] > 0.3 && rms[1] < 0.02, "{backend} {method}: {rms:?}");
        }
    }
}

#[test]
fn the_xor_hash_slice_reports_its_error_against_its_model() {
    let backends = backends();
    for backend in backends {
        let dir = common::fresh_dir(&format!("xor-{backend}"));
        let (code, stdout, stderr) = run(&[
            "--hash",
            "xor",
            "--backend",
            backend,
            "--size",
            "64",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains("\"hash\":\"xor\""), "{stdout}");
        // The same 8-bit error as the summed hash's, against the exclusive-or model.
        assert!(field(&stdout, "rms_lsb") < 1.5, "{stdout}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}

/// `--prune on|off` and the octave flags: the same PNG either way, and the JSON line
/// reports the passes, copies and texels before and after pruning (4 corners of 8 at
/// an integer r).
#[test]
fn pruning_keeps_the_png_and_reports_the_cost_before_and_after() {
    let backends = backends();
    for backend in backends {
        for octaves in [
            &["--r", "3"][..],
            &["--octaves", "3", "--sum", "turbulence", "--beta", "2"],
        ] {
            let mut pngs = Vec::new();
            let mut lines = Vec::new();
            for prune in ["on", "off"] {
                let dir = common::fresh_dir(&format!("prune-{backend}-{prune}-{}", octaves.len()));
                let mut args = vec![
                    "--backend",
                    backend,
                    "--size",
                    "64",
                    "--prune",
                    prune,
                    "--out",
                    dir.to_str().unwrap(),
                ];
                args.extend(octaves);
                let (code, stdout, stderr) = run(&args);
                assert_eq!(code, 0, "{stderr}");
                pngs.push(std::fs::read(dir.join("sgi.png")).unwrap());
                lines.push(stdout);
                std::fs::remove_dir_all(dir).unwrap();
            }
            assert!(
                pngs[0] == pngs[1],
                "{backend} {octaves:?}: pruning changed the slice"
            );
            let (on, off) = (&lines[0], &lines[1]);
            assert!(on.contains("\"prune\":true") && off.contains("\"prune\":false"));
            for f in ["passes", "copies", "texels"] {
                let before = format!("{f}_before");
                assert_eq!(field(on, &before), field(off, &before), "{f}");
                assert_eq!(field(off, f), field(off, &before), "{f}");
                assert!(field(on, f) < field(on, &before), "{f}: {on}");
            }
            assert_eq!(
                field(on, "texels"),
                (field(on, "passes") + field(on, "copies")) * 4096.0
            );
            if octaves.len() > 2 {
                assert_eq!(field(on, "octaves"), 3.0);
                assert!(on.contains("\"sum\":\"turbulence\""));
            } else {
                // An integer r: the corners of the high r weigh nothing.
                assert_eq!(field(off, "passes"), 131.0);
                assert!(field(on, "passes") < 70.0, "{on}");
            }
        }
    }
}

/// The guard on every model bound: each program's noise is nearer its model than half
/// the best constant image (the model's mean) on the same slice, so no bound can pass
/// for a blank or flat result. The SGI, general and combiner programs (two stages and
/// eight), fBm and turbulence over four octaves, packed accumulation and the
/// exclusive-or hash, at three splits and a fractional `r`, on the soft machine.
#[test]
fn every_program_beats_half_the_best_constant_image() {
    use mpnoise::lattice::{Hash, Octaves, Sum};
    use mpnoise::machine::SoftMachine;
    use mpnoise::programs::Accumulate;
    let mut cases: Vec<(&str, Method, slice::ProgramOptions)> = Vec::new();
    let plain = slice::ProgramOptions::default();
    for m in [Method::Sgi, Method::General, Method::Combiner] {
        cases.push((m.name(), m, plain.clone()));
    }
    let mut o = plain.clone();
    o.combiner.stages = 8;
    cases.push(("combiner, eight stages", Method::Combiner, o));
    for (what, sum) in [
        ("fBm, four octaves", Sum::Fbm),
        ("turbulence, four octaves", Sum::Turbulence),
    ] {
        let mut o = plain.clone();
        o.octaves = Octaves {
            count: 4,
            beta: 1.0,
            sum,
        };
        cases.push((what, Method::Sgi, o));
    }
    let mut o = plain.clone();
    o.sgi.accumulate = Accumulate::Packed24;
    cases.push(("packed", Method::Sgi, o));
    let mut o = plain.clone();
    o.sgi.hash = Hash::Xor;
    cases.push(("xor hash", Method::Sgi, o));
    for (what, method, programs) in &cases {
        for bf in [3u32, 4, 5] {
            let spec = SliceSpec {
                method: *method,
                width: 128,
                height: 64,
                r: 2.5,
                format: FixedPoint::new(bf).unwrap(),
            };
            let sp = slice::slice_program(&spec, programs).unwrap().unwrap();
            let (_, error) = sp.run_on(&mut SoftMachine::new()).unwrap();
            let n = sp.expected.len() as f64;
            let mean = sp.expected.iter().sum::<f64>() / n;
            let var = sp.expected.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
            let constant = 255.0 * var.sqrt();
            eprintln!(
                "{what}, b_f {bf}: rms {:.3} LSB, best constant {constant:.2} LSB",
                error.rms
            );
            assert!(constant > 1.0, "{what}, b_f {bf}: a flat model");
            assert!(error.rms < 0.5 * constant, "{what}, b_f {bf}: {error:?}");
        }
    }
}
