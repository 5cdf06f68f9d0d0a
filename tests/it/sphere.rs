//! The sphere example (Figure 13), run as a user runs it.

use std::path::PathBuf;
use std::process::Command;

use crate::common;

fn tool() -> PathBuf {
    common::example("sphere")
}

fn field(line: &str, name: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    v[name]
        .as_f64()
        .unwrap_or_else(|| panic!("{name} in {line}"))
}

#[test]
fn writes_figure_13_with_the_atlas_pruned_to_its_charts() {
    let backends: &[&str] = if common::have_gpu() {
        &["soft", "gpu"]
    } else {
        &["soft"]
    };
    for backend in backends {
        let obj = std::env::temp_dir().join(format!("mpnoise-sphere-{}.obj", std::process::id()));
        // An octahedron.
        std::fs::write(
            &obj,
            "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
             f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
        )
        .unwrap();
        for mesh in ["sphere", "torus", obj.to_str().unwrap()] {
            let dir = std::env::temp_dir().join(format!(
                "mpnoise-sphere-{backend}-{mesh}-{}",
                std::process::id()
            ));
            let _ = std::fs::remove_dir_all(&dir);
            let out = Command::new(tool())
                .args([
                    "--out",
                    dir.to_str().unwrap(),
                    "--mesh",
                    mesh,
                    "--size",
                    "128",
                    "--backend",
                    backend,
                ])
                .output()
                .unwrap();
            let stdout = String::from_utf8(out.stdout).unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            for name in [
                "figure13a.png",
                "figure13b.png",
                "atlas_coordinates.png",
                "atlas_noise.png",
            ] {
                let img = image::open(dir.join(name)).unwrap().to_rgb8();
                // Something is drawn, and not everything.
                let lit = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
                assert!(lit > 0 && lit < img.pixels().count(), "{name}: {lit}");
            }
            let covered = field(&stdout, "covered_texels");
            let atlas = field(&stdout, "atlas_width") * field(&stdout, "atlas_height");
            assert!(covered < atlas);
            // The program ran over the covered texels only (in full rows).
            let per_pass =
                field(&stdout, "texels") / (field(&stdout, "passes") + field(&stdout, "copies"));
            assert!(per_pass >= covered && per_pass < covered + field(&stdout, "atlas_width"));
            assert!(field(&stdout, "texels") < field(&stdout, "texels_before"));
            assert!(field(&stdout, "rms_lsb") < 1.5, "{stdout}");
            assert_eq!(v(&stdout)["mesh"], mesh);
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::remove_file(obj).unwrap();
    }
}

fn v(line: &str) -> serde_json::Value {
    serde_json::from_str(line).unwrap()
}

#[test]
fn bad_arguments_exit_2_and_write_nothing() {
    let dir = std::env::temp_dir().join(format!("mpnoise-sphere-bad-{}", std::process::id()));
    for args in [
        &["--cells", "100"][..],
        &["--mesh", "cube"],
        &["--size", "0"],
        &["--beta", "nan"],
        &["--cell", "4"],
        &["--mesh", "/no/such/file.obj"],
    ] {
        let out = Command::new(tool())
            .args(args)
            .args(["--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: "), "{stderr}");
        assert!(!dir.exists(), "{args:?} wrote {}", dir.display());
    }
}
