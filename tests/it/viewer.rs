//! The viewer tested as a person would use it: started under Xvfb (lavapipe presents
//! to the window), settings as flags, its own window captured after some frames
//! (`--screenshot`), and the pixels checked:
//! - the noise region is the slices tool's PNG at the same settings, texel for texel;
//! - the scrubber at pass k shows what `Program::prefix(k)` leaves on the soft machine.
//!
//! With `MPNOISE_REQUIRE_GPU=1` (CI) a missing `xvfb-run` is a failure; elsewhere
//! each test says it skipped in one line.

use crate::common;
use mpnoise::machine::{Machine, SoftMachine, Target};
use mpnoise::rules::Rules;
use mpnoise::FixedPoint;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Whether a display can be made (`xvfb-run` is there), failing under CI if not.
fn xvfb() -> bool {
    let found = Command::new("xvfb-run").arg("--help").output().is_ok();
    if !found {
        assert!(
            std::env::var("MPNOISE_REQUIRE_GPU").as_deref() != Ok("1"),
            "MPNOISE_REQUIRE_GPU=1 but xvfb-run is missing: install xvfb (see .ci/run)"
        );
        eprintln!("skipped: no xvfb-run to make a display for the viewer");
    }
    found
}

fn scratch(name: &str) -> PathBuf {
    let dir = common::fresh_dir(&format!("viewer-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The window captured: its RGB pixels, width, and the viewer's JSON beside it.
struct Shot {
    rgb: Vec<u8>,
    width: usize,
    meta: serde_json::Value,
    stderr: String,
}

impl Shot {
    /// The RGB texels of a region the viewer painted (`noise`, `pass` or `scene`), at
    /// 1:1 zoom, with its side.
    fn region(&self, name: &str) -> (u32, u32, Vec<[u8; 3]>) {
        let r = &self.meta["regions"][name];
        let get = |k: &str| {
            r[k].as_u64()
                .unwrap_or_else(|| panic!("region {name} {k}: {r}")) as usize
        };
        let (x0, y0, w, h) = (get("x"), get("y"), get("width"), get("height"));
        assert_eq!(get("zoom"), 1, "the test reads 1:1 regions");
        let height = self.rgb.len() / 3 / self.width;
        assert!(
            x0 + w <= self.width && y0 + h <= height,
            "region {name} {r} outside the window"
        );
        let mut out = Vec::with_capacity(w * h);
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                let i = 3 * (y * self.width + x);
                out.push([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]);
            }
        }
        (w as u32, h as u32, out)
    }
}

/// One viewer at a time: `xvfb-run -a` picks a free display number, and two started
/// at once can pick the same.
static DISPLAY: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs the viewer under Xvfb with `args`, capturing the window after 6 frames.
fn viewer(dir: &Path, args: &[&str]) -> Shot {
    let _one = DISPLAY.lock().unwrap_or_else(|e| e.into_inner());
    let png = dir.join("window.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1600x1000x24"])
        .arg(common::example("viewer"))
        .arg("--screenshot")
        .arg(&png)
        .args(["--frames", "6"])
        .args(args)
        .output()
        .expect("xvfb-run runs");
    assert!(
        out.status.success(),
        "viewer {args:?}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let image = image::open(&png).expect("the screenshot reads").to_rgb8();
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(png.with_extension("json")).unwrap()).unwrap();
    assert_eq!(meta["width"].as_u64(), Some(u64::from(image.width())));
    Shot {
        width: image.width() as usize,
        rgb: image.into_raw(),
        meta,
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

#[test]
fn the_noise_region_is_the_slices_png_texel_for_texel() {
    if !xvfb() {
        return;
    }
    // The viewer's backend, the slices tool's flags for the same machine kind, and the
    // settings both take: each backend of the viewer once.
    let cases: [(&str, &str, &str); 4] = [
        ("fused-gpu", "--backend gpu --fused 8", "--method sgi --size 256 --r 0.5"),
        (
            "multipass-gpu",
            "--backend gpu",
            "--method combiner --size 128 --r 2.25 --frac-bits 3",
        ),
        (
            "soft",
            "--backend soft",
            "--method general --rules lavapipe --size 128 --r 1.5 --interp cubic",
        ),
        (
            "fused-cpu",
            "--backend soft --fused 8",
            "--method sgi --rules exact --size 192 --r 0.75 --octaves 3 --sum turbulence --hash xor",
        ),
    ];
    for (k, (backend, machine, both)) in cases.into_iter().enumerate() {
        let mut v = vec!["--backend", backend];
        v.extend(both.split(' '));
        let s: Vec<&str> = machine.split(' ').chain(both.split(' ')).collect();
        let (v, s) = (&v, &s);
        let dir = scratch(&format!("noise{k}"));
        let shot = viewer(&dir, v);
        let (w, h, texels) = shot.region("noise");
        let (sw, sh, grey, _) = common::slices_png(&dir, s);
        assert_eq!((w, h), (sw, sh), "{v:?}");
        let wrong = texels
            .iter()
            .zip(&grey)
            .filter(|(t, &g)| **t != [g, g, g])
            .count();
        assert_eq!(
            wrong,
            0,
            "{v:?}: {wrong} of {} texels differ from the slices PNG (frames {}, regions {}, settings {})",
            grey.len(),
            shot.meta["frames"],
            shot.meta["regions"],
            shot.meta["settings"]
        );
        // Not a blank region: the noise varies.
        let distinct: std::collections::BTreeSet<u8> = grey.iter().copied().collect();
        assert!(distinct.len() > 16, "{v:?}: {} grey levels", distinct.len());
        let stats = &shot.meta["stats"];
        assert!(stats["passes"].as_u64().unwrap() <= stats["passes_built"].as_u64().unwrap());
        assert!(
            stats["rms_lsb"].as_f64().is_some(),
            "{v:?}: no error figure: {stats}"
        );
    }
}

#[test]
fn the_scrubber_shows_the_soft_machines_prefix() {
    if !xvfb() {
        return;
    }
    let rules = Rules::named("lavapipe").unwrap();
    // (method flags, pass, texture): the SGI program as written and the combiner's.
    let cases: [(&[&str], mpnoise::Noise, usize, &str); 4] = [
        (
            &["--method", "sgi"],
            mpnoise::Noise::sgi(),
            1,
            "framebuffer",
        ),
        (&["--method", "sgi"], mpnoise::Noise::sgi(), 61, "tex_noise"),
        (
            &["--method", "sgi"],
            mpnoise::Noise::sgi(),
            170,
            "framebuffer",
        ),
        (
            &["--method", "combiner"],
            mpnoise::Noise::combiner(),
            200,
            "tex_corran",
        ),
    ];
    for (k, (method, noise, pass, texture)) in cases.into_iter().enumerate() {
        let dir = scratch(&format!("pass{k}"));
        let pass_flag = pass.to_string();
        let mut args = vec![
            "--tab", "passes", "--rules", "lavapipe", "--size", "64", "--r", "0.5",
        ];
        args.extend(method);
        args.extend([
            "--pass",
            &pass_flag,
            "--texture",
            texture,
            "--channel",
            "rgb",
        ]);
        let shot = viewer(&dir, &args);
        let (w, h, texels) = shot.region("pass");
        assert_eq!((w, h), (64, 64));

        let plan = noise
            .split(FixedPoint::new(4).unwrap())
            .prune(false)
            .plan(64, 64, 0.5, None)
            .unwrap();
        let program = &plan.slice.program;
        assert_eq!(shot.meta["ops"].as_u64(), Some(program.ops().len() as u64));
        let mut soft = SoftMachine::with_rules(rules);
        soft.run(&program.prefix(pass), &plan.slice.input_refs())
            .unwrap();
        let target = match texture {
            "framebuffer" => Target::Framebuffer,
            name => Target::Texture(program.find(name).unwrap()),
        };
        let image = soft.read(target).unwrap();
        let expected: Vec<[u8; 3]> = image
            .rgba()
            .chunks_exact(4)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        let wrong = texels.iter().zip(&expected).filter(|(a, b)| a != b).count();
        assert_eq!(
            wrong, 0,
            "{method:?} pass {pass} {texture}: {wrong} texels differ"
        );
        // The window names the op that made the pass and its section of the paper.
        let line = program
            .listing()
            .lines()
            .nth(pass - 1)
            .unwrap()
            .trim()
            .to_owned();
        assert_eq!(
            shot.meta["op_line"].as_str().map(str::trim),
            Some(line.as_str())
        );
        assert_eq!(shot.meta["section"].as_str(), program.section_at(pass - 1));
        assert!(program
            .section_at(pass - 1)
            .is_some_and(|s| s.starts_with('§')));
    }
}

#[test]
fn without_a_display_the_viewer_says_so_in_one_line() {
    let out = Command::new(common::example("viewer"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("the viewer runs");
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("no window could be made"), "{stderr}");
}

#[test]
fn bad_settings_are_refused_before_a_window_opens() {
    let out = Command::new(common::example("viewer"))
        .args([
            "--rules",
            "nonsense",
            "--settings",
            "/nonexistent/viewer.json",
        ])
        .env_remove("DISPLAY")
        .output()
        .expect("the viewer runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rules nonsense"));
}

#[test]
fn settings_are_kept_between_runs() {
    if !xvfb() {
        return;
    }
    let dir = scratch("settings");
    let saved = dir.join("viewer.json");
    let set = [
        "--method",
        "combiner",
        "--backend",
        "soft",
        "--rules",
        "softpipe",
        "--frac-bits",
        "3",
        "--r",
        "1.25",
        "--size",
        "64",
        "--stages",
        "8",
        "--tab",
        "passes",
        "--pass",
        "12",
    ];
    let mut args = vec!["--settings", saved.to_str().unwrap()];
    args.extend(set);
    let first = viewer(&dir, &args);
    assert!(saved.exists(), "closing the window saves the settings");
    // A second run with no setting flags starts where the first left off.
    let second = viewer(&dir, &["--settings", saved.to_str().unwrap()]);
    assert_eq!(first.meta["settings"], second.meta["settings"]);
    let s = &second.meta["settings"];
    assert_eq!(s["method"], "Combiner");
    assert_eq!(s["stages"], 8);
    assert_eq!(s["r"], 1.25);
    assert_eq!(s["pass"], 12);
    // A flag overrides what was saved.
    let third = viewer(&dir, &["--settings", saved.to_str().unwrap(), "--r", "2.5"]);
    assert_eq!(third.meta["settings"]["r"], 2.5);
    assert_eq!(third.meta["settings"]["stages"], 8);
}

/// A settings file that does not parse, holds a value the viewer does not know, or
/// one past the flags' bounds is not used: one line says so, the file is kept as
/// `.bad`, and the viewer starts from the defaults (it once took the defaults
/// silently, then saved them over the user's file; and took `"size": 16384` and
/// `"speed": 1e300` as they were).
#[test]
fn a_bad_settings_file_is_kept_and_the_viewer_starts_from_the_defaults() {
    if !xvfb() {
        return;
    }
    let dir = scratch("bad-settings");
    let defaults = {
        let s = viewer(&dir, &["--size", "64"]);
        s.meta["settings"].clone()
    };
    for (name, text) in [
        ("garbage", "{ not json".to_owned()),
        ("unknown", r#"{"size": 64, "colour": "red"}"#.to_owned()),
        ("size", r#"{"size": 16384}"#.to_owned()),
        ("speed", r#"{"size": 64, "speed": 1e300}"#.to_owned()),
    ] {
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, &text).unwrap();
        let shot = viewer(
            &dir,
            &["--settings", path.to_str().unwrap(), "--size", "64"],
        );
        let notice: Vec<&str> = shot
            .stderr
            .lines()
            .filter(|l| l.contains("are not used"))
            .collect();
        assert_eq!(notice.len(), 1, "{name}: {}", shot.stderr);
        assert!(
            notice[0].contains("starting from the defaults"),
            "{name}: {}",
            notice[0]
        );
        let bad = dir.join(format!("{name}.json.bad"));
        assert_eq!(std::fs::read_to_string(&bad).unwrap(), text, "{name}");
        assert_eq!(shot.meta["settings"], defaults, "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
