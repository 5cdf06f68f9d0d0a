//! The soak, CI-sized: the `soak` example's runs (2 000 on each CPU machine, 100 on
//! each GPU machine and through `render_into_on`), asserting what it prints. The
//! bound: after warm-up the resident memory grows by less than [`RSS_BOUND`] over the
//! whole soak, `memory_bytes` never exceeds its warm-up maximum, and the pipeline
//! count stays what warm-up left.

use std::process::Command;

/// The resident-memory growth allowed after warm-up, over the whole soak.
const RSS_BOUND: u64 = 16 << 20;

#[test]
fn a_soak_keeps_bytes_and_memory_flat() {
    let out = Command::new(crate::common::example("soak"))
        .args(["--cpu-runs", "2000", "--gpu-runs", "100"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let gpus = crate::common::gpus().len();
    assert_eq!(lines.len(), 2 + 3 * gpus, "{stdout}");
    for l in &lines {
        let num = |k: &str| l[k].as_u64().unwrap_or_else(|| panic!("{k} in {l}"));
        assert_eq!(num("mismatches"), 0, "{l}");
        assert!(num("runs") >= 100, "{l}");
        let growth = num("rss_end").saturating_sub(num("rss_warm"));
        assert!(
            growth < RSS_BOUND,
            "resident memory grew by {growth} bytes: {l}"
        );
        assert!(num("rss_warm") > 0, "{l}");
        assert_eq!(num("memory_bytes_max"), num("memory_bytes_warm"), "{l}");
        assert_eq!(num("pipelines_max"), num("pipelines_warm"), "{l}");
    }
}
