use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::Command;

use crate::util::{assert_clean_error, simbench, temp_dir};

/// The `rerun` CLI of the rerun-sdk Python package at the SDK's version, if installed.
fn rerun_cli() -> Option<Command> {
    let ok = Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("0.36.3"));
    if !ok {
        assert!(
            std::env::var_os("SIMBENCH_REQUIRE_RERUN").is_none(),
            "rerun 0.36.3 is required here (.ci/run installs rerun-sdk)"
        );
        eprintln!("skipped: the rerun 0.36.3 CLI (pip install rerun-sdk==0.36.3) is not installed");
        return None;
    }
    Some(Command::new("rerun"))
}

fn verify(path: &Path) -> String {
    let mut cmd = rerun_cli().expect("checked by the caller");
    let out = cmd
        .args(["rrd", "verify"])
        .arg(path)
        .output()
        .expect("rerun rrd verify");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "verify failed: {text}");
    text
}

#[test]
fn an_erase_trial_records_the_scene_and_the_series_and_rerun_reads_it() {
    let dir = temp_dir("record-erase");
    let path = dir.join("trial.rrd");
    let out = simbench(&[
        "erase",
        "--duration-s",
        "15",
        "--record",
        path.to_str().expect("utf8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let size = std::fs::metadata(&path).expect("recording").len();
    assert!(size > 50_000, "a 15 s trial recorded only {size} bytes");
    assert!(
        size < 20_000_000,
        "a 15 s trial at the default rate takes {size} bytes (budget 20 MB)"
    );
    if rerun_cli().is_none() {
        return;
    }
    assert!(
        verify(&path).contains("1 file verified"),
        "rerun did not verify the file"
    );
    let printed = rerun_cli()
        .expect("cli")
        .args(["rrd", "print", "--verbose"])
        .arg(&path)
        .output()
        .expect("print");
    let text = String::from_utf8_lossy(&printed.stdout);
    for entity in [
        "/world/slave/links",
        "/world/master/world_from_forearm",
        "/world/paper/graphite",
        "/world/slave/contact_force",
        "/plots/slave/theta_rad",
        "/plots/slave/tau_cmd_nm",
        "/plots/erased_fraction",
        "/plots/measured_freq_hz",
        "/run/config",
    ] {
        assert!(text.contains(entity), "no `{entity}` in the recording");
    }
    // the layout travels in the file: a blueprint store with its containers and views
    assert!(
        text.contains("Blueprint") && text.contains("/container/") && text.contains("/view/"),
        "the recording carries no viewer layout"
    );
    // 15 s at the default 50 Hz: 750 rows of each time series
    let rows: usize = text
        .lines()
        .filter(|l| l.contains(" - /plots/slave/theta_rad - "))
        .filter_map(|l| {
            l.split(" with ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<usize>()
                .ok()
        })
        .sum();
    assert!(
        (700..=800).contains(&rows),
        "{rows} rows of /plots/slave/theta_rad"
    );
}

#[test]
fn every_rig_command_takes_record() {
    let dir = temp_dir("record-all");
    let file = |n: &str| dir.join(format!("{n}.rrd"));
    let runs: Vec<(&str, Vec<String>)> = vec![
        (
            "slice",
            vec!["slice".into(), "--duration-s".into(), "2".into()],
        ),
        ("teleop", vec!["teleop".into()]),
        (
            "bode",
            vec![
                "bode".into(),
                "--points".into(),
                "3".into(),
                "--out".into(),
                dir.join("bode").display().to_string(),
            ],
        ),
        (
            "collect",
            vec![
                "collect".into(),
                "--freqs".into(),
                "1.2".into(),
                "--heights".into(),
                "5.6".into(),
                "--duration-s".into(),
                "3".into(),
                "--out".into(),
                dir.join("demos").display().to_string(),
            ],
        ),
        (
            "replay",
            vec![
                "replay".into(),
                "--out".into(),
                dir.join("replay").display().to_string(),
            ],
        ),
    ];
    for (name, mut args) in runs {
        args.push("--record".into());
        args.push(file(name).display().to_string());
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = simbench(&refs);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            std::fs::metadata(file(name)).expect("recording").len() > 1000,
            "{name} wrote an empty recording"
        );
        if rerun_cli().is_some() {
            assert!(verify(&file(name)).contains("1 file verified"), "{name}");
        }
    }
}

#[test]
fn an_unwritable_recording_path_fails_before_the_run() {
    let start = std::time::Instant::now();
    let out = simbench(&[
        "erase",
        "--duration-s",
        "600",
        "--record",
        "/proc/simbench/no.rrd",
    ]);
    assert_clean_error(&out, "/proc/simbench/no.rrd");
    assert!(
        start.elapsed().as_secs() < 30,
        "it must not simulate 600 s first"
    );
    assert_clean_error(&simbench(&["erase", "--record", "trial.txt"]), ".rrd");
    assert_clean_error(
        &simbench(&["erase", "--record", "x.rrd", "--record-hz", "0"]),
        "--record-hz 0",
    );
}

/// Starts a ten-minute erasing trial recording to `path`, sends `signal` (`INT` or
/// `KILL`) three seconds in and returns how it ended.
fn record_then_signal(path: &Path, signal: &str) -> std::process::ExitStatus {
    let start = std::time::Instant::now();
    let args = [
        "erase",
        "--duration-s",
        "600",
        "--record",
        path.to_str().expect("utf8"),
    ];
    crate::interrupt::stop_when(
        &args,
        || start.elapsed() >= std::time::Duration::from_secs(3),
        signal,
    )
}

#[test]
fn an_interrupted_run_leaves_a_readable_recording() {
    let dir = temp_dir("record-kill");
    let path = dir.join("killed.rrd");
    // Ctrl-C
    let status = record_then_signal(&path, "INT");
    assert_eq!(status.code(), Some(130), "SIGINT exits with 128 + 2");
    assert!(
        std::fs::metadata(&path).expect("file").len() > 10_000,
        "nothing was written before the kill"
    );
    if rerun_cli().is_some() {
        verify(&path);
    }
}

/// A run killed outright (SIGKILL: no handler runs) while recording to a path that
/// already holds a recording leaves that recording as it was.
#[test]
fn a_killed_run_leaves_the_recording_already_there() {
    let dir = temp_dir("record-sigkill");
    let path = dir.join("kept.rrd");
    let first = simbench(&[
        "erase",
        "--duration-s",
        "0.5",
        "--record",
        path.to_str().expect("utf8"),
    ]);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = std::fs::read(&path).expect("first recording");
    assert!(!record_then_signal(&path, "KILL").success());
    assert_eq!(
        std::fs::read(&path).expect("recording still there"),
        before,
        "the killed run changed the recording that was at its path"
    );
}

/// An output path that is a device node, a FIFO or a symbolic link is refused, and two
/// outputs of one run naming one file are refused, before anything runs.
#[test]
fn outputs_that_are_not_regular_files_are_refused() {
    let dir = temp_dir("record-nonregular");
    let target = dir.join("target.rrd");
    std::fs::write(&target, b"someone else's file").expect("write");
    let link = dir.join("link.rrd");
    std::os::unix::fs::symlink(&target, &link).expect("symlink");
    assert_clean_error(
        &simbench(&["erase", "--record", link.to_str().expect("utf8")]),
        "symbolic link",
    );
    assert_eq!(
        std::fs::read(&target).expect("target"),
        b"someone else's file"
    );
    assert_clean_error(
        &simbench(&["erase", "--duration-s", "0.2", "--trace", "/dev/null"]),
        "/dev/null",
    );
    assert!(std::fs::symlink_metadata("/dev/null")
        .expect("/dev/null")
        .file_type()
        .is_char_device());
    let both = dir.join("both.rrd");
    assert_clean_error(
        &simbench(&[
            "erase",
            "--trace",
            both.to_str().expect("utf8"),
            "--record",
            both.to_str().expect("utf8"),
        ]),
        "both name",
    );
    assert!(!both.exists(), "nothing written for a refused run");
}
