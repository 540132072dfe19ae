use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `simbench` with `args`.
pub fn simbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_simbench"))
        .args(args)
        .output()
        .expect("simbench runs")
}

/// Runs `simbench` with `args` and these environment variables set.
#[allow(
    dead_code,
    reason = "the touch test binary's; the integration binary has no use"
)]
pub fn simbench_env(args: &[&str], env: &[(&str, &std::ffi::OsStr)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_simbench"));
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.args(args).output().expect("simbench runs")
}

/// A fresh, empty temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("simbench-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Parses stdout as JSON, failing with stderr shown.
pub fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "simbench failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Asserts a clean user-facing failure: non-zero exit, one `error:` line naming `needle`, no panic.
pub fn assert_clean_error(out: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got success; stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line, got: {stderr}");
    assert!(lines[0].starts_with("error:"), "{stderr}");
    assert!(
        lines[0].contains(needle),
        "`{needle}` not named in: {stderr}"
    );
}

/// Runs `scripts/NAME` with `args`, the built `simbench` as `SIMBENCH`, the
/// environment `env`, and, for `Some(k)`, as SLURM array task `k`.
#[allow(
    dead_code,
    reason = "the integration binary's; the touch test binary has no use"
)]
pub fn script(
    name: &str,
    env: &[(&str, &std::ffi::OsStr)],
    task: Option<&str>,
    args: &[&str],
) -> Output {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cmd = Command::new(root.join("scripts").join(name));
    cmd.args(args)
        .env("SIMBENCH", env!("CARGO_BIN_EXE_simbench"))
        .env_remove("SLURM_ARRAY_TASK_ID");
    for (k, v) in env {
        cmd.env(k, v);
    }
    if let Some(k) = task {
        cmd.env("SLURM_ARRAY_TASK_ID", k);
    }
    cmd.output()
        .unwrap_or_else(|e| panic!("scripts/{name} does not run: {e}"))
}

/// A sweep grid of two erasing trials of 4 s (the scripts' tests).
#[allow(
    dead_code,
    reason = "the integration binary's; the touch test binary has no use"
)]
pub const TINY_ERASE_GRID: &str = "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.22]\nheights_cm = [5.6, 6.9]\ntrials = 1\nseed = 7\nduration_s = 4.0\n";
