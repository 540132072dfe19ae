//! `--backend touch` end to end over the workspace's stand-in HD library
//! (`touch-standin`: the simulated arms behind the HD API — a stand-in, not the device),
//! which the binary opens through `SIMBENCH_LIBHD`. The stand-in runs at wall-clock
//! 1 kHz, so a loaded machine can delay the binary's control thread past a servo tick;
//! the device's watchdog would then command zero, which changes what a run measures,
//! or stop the run (seen under the full suite's load: 50 missed ticks within 200). The
//! runs use the stand-in's relaxed watchdog (`SIMBENCH_STANDIN_RELAXED_WATCHDOG`, which
//! the binary honours only over the stand-in: the last torque held for up to 20 missed
//! ticks, no stop on misses), and a run whose stderr still shows missed ticks and that
//! failed is run again (up to four times); any other failure fails the test.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::{Mutex, MutexGuard};

use crate::util::{assert_clean_error, json, simbench, simbench_env, temp_dir};

/// One run over the stand-in at a time: two 1 kHz loops on a 2-core machine would
/// delay each other.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

/// The stand-in library cargo built for this test (a dev-dependency of the root package).
fn standin() -> PathBuf {
    hardware::standin::locate().unwrap_or_else(|| {
        panic!(
            "{} not found beside the test executable: build with cargo test --workspace",
            hardware::standin::FILE_NAME
        )
    })
}

/// Whether a run's stderr shows that the machine delayed the control thread (the
/// watchdog's log lines and the faults it leads to).
fn stalled_by_the_machine(out: &Output) -> bool {
    let e = String::from_utf8_lossy(&out.stderr);
    e.contains("missed its tick")
        || e.contains("stalled")
        || e.contains("keeps missing")
        || e.contains("the servo loop stopped running")
}

/// Missed ticks the run reported on stderr (`touch: N servo ticks, M missed, …`).
fn missed_ticks(out: &Output) -> Option<u64> {
    let e = String::from_utf8_lossy(&out.stderr);
    let line = e.lines().find(|l| l.contains(" servo ticks, "))?;
    let after = line.split(" servo ticks, ").nth(1)?;
    after.split(' ').next()?.parse().ok()
}

/// Runs `simbench args` over the stand-in until `accept` takes its output, again (with
/// `--force`, over the stalled attempt's `--out`) when the machine stalled the run;
/// panics with the last output otherwise.
fn over_standin<T>(
    what: &str,
    args: &[&str],
    mut accept: impl FnMut(&Output) -> Result<T, String>,
) -> T {
    let lib = standin();
    let env = [
        ("SIMBENCH_LIBHD", lib.as_os_str()),
        ("SIMBENCH_STANDIN_RELAXED_WATCHDOG", OsStr::new("1")),
    ];
    for attempt in 1..=4 {
        // A retry writes over the stalled attempt's own output directory.
        let mut argv = args.to_vec();
        if attempt > 1 && argv.contains(&"--out") && !argv.contains(&"--force") {
            argv.push("--force");
        }
        let out = simbench_env(&argv, &env);
        let verdict = if out.status.success() {
            accept(&out)
        } else {
            Err(format!(
                "failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        };
        match verdict {
            Ok(v) => return v,
            Err(e) if attempt < 4 && stalled_by_the_machine(&out) => {
                eprintln!("{what}: attempt {attempt} stalled by this machine, again ({e})");
            }
            Err(e) => panic!(
                "{what}: {e}\nstderr: {}",
                String::from_utf8_lossy(&out.stderr)
            ),
        }
    }
    unreachable!("the fourth attempt returns or panics")
}

/// Three frequencies that bracket joint 1's −3 dB point (2.3 Hz), a reduced set of the
/// full 25 so that a run at wall-clock 1 kHz takes about 14 s.
const BRACKET: [&str; 6] = ["--f-min-hz", "1.8", "--f-max-hz", "3", "--points", "3"];

#[test]
fn bode_over_the_standin_gives_the_simulations_bandwidth() {
    let _g = serial();
    let dir = temp_dir("touch-bode");
    let sim_dir = dir.join("sim");
    let mut args = vec!["bode", "--json", "--out", sim_dir.to_str().expect("utf8")];
    args.extend(BRACKET);
    let sim = json(&simbench(&args));
    let sim_bw = sim["bandwidth_hz"].as_f64().expect("sim bandwidth");
    assert_eq!(sim["backend"], "sim");

    let touch_dir = dir.join("touch");
    let mut args = vec![
        "bode",
        "--backend",
        "touch",
        "--json",
        "--out",
        touch_dir.to_str().expect("utf8"),
    ];
    args.extend(BRACKET);
    let (touch, missed) = over_standin("bode --backend touch", &args, |out| {
        let v: serde_json::Value =
            serde_json::from_slice(&out.stdout).map_err(|e| format!("stdout: {e}"))?;
        let bw = v["bandwidth_hz"]
            .as_f64()
            .ok_or_else(|| format!("no bandwidth: {v}"))?;
        if (bw - sim_bw).abs() > 0.1 {
            return Err(format!(
                "bandwidth {bw} Hz against the simulation's {sim_bw} Hz"
            ));
        }
        Ok((v, missed_ticks(out)))
    });
    eprintln!(
        "bandwidth: sim {sim_bw:.3} Hz, touch over the stand-in {:.3} Hz ({missed:?} missed ticks)",
        touch["bandwidth_hz"]
    );
    assert_eq!(touch["backend"], "touch");
    assert_eq!(touch["points"].as_array().map(Vec::len), Some(3));
    let t = &touch["touch"];
    assert_eq!(t["backend"], "touch");
    assert!(
        t["devices"][0]
            .as_str()
            .is_some_and(|d| d.starts_with("slave:") && d.contains("stand-in")),
        "the slave alone, the stand-in's: {t}"
    );
    assert_eq!(t["devices"].as_array().map(Vec::len), Some(1), "{t}");
    // three frequencies of at least 4 s each, at 1 kHz
    assert!(t["servo_ticks"].as_u64().expect("ticks") >= 12_000, "{t}");
    for f in ["bode.png", "bode.svg", "bode.json"] {
        assert!(touch_dir.join(f).is_file(), "{f} written");
    }
}

#[test]
fn erase_over_the_standin_drives_the_slave_and_writes_its_unjudged_report() {
    let _g = serial();
    let dir = temp_dir("touch-erase");
    let out_dir = dir.join("trial");
    let trace = dir.join("trace.csv");
    let args = [
        "erase",
        "--backend",
        "touch",
        "--judge",
        "later",
        "--duration-s",
        "2",
        "--json",
        "--out",
        out_dir.to_str().expect("utf8"),
        "--trace",
        trace.to_str().expect("utf8"),
    ];
    let report = over_standin("erase --backend touch", &args, |out| {
        let v: serde_json::Value =
            serde_json::from_slice(&out.stdout).map_err(|e| format!("stdout: {e}"))?;
        Ok(v)
    });
    let file: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("report.json")).expect("report.json written"),
    )
    .expect("report.json is JSON");
    assert_eq!(file, report, "the report on stdout is the one written");
    assert_eq!(report["task"], "erase");
    assert_eq!(report["backend"], "touch");
    assert_eq!(report["judgement"], "unjudged");
    assert_eq!(report["policy"], "nn");
    // no erased-fraction sensor on a device: the simulation's metrics are absent
    assert!(report.get("success").is_none() && report.get("erased_fraction").is_none());
    let m = &report["measured"];
    assert_eq!(m["ticks"], 2000, "two seconds at 1 kHz: {m}");
    // the policy drove the slave: torques on its motors and a stroke of joint 1
    let peak: Vec<f64> = (0..3)
        .map(|j| m["peak_slave_torque_nm"][j].as_f64().expect("torque"))
        .collect();
    assert!(peak.iter().any(|t| *t > 0.01), "torques {peak:?}");
    let limit = sim::DeviceParams::shipped()
        .expect("shipped device")
        .motor
        .torque_limit_nm;
    for j in 0..3 {
        assert!(
            peak[j] <= limit[j] + 1e-9,
            "joint {} commanded {} N·m over its limit",
            j + 1,
            peak[j]
        );
    }
    let stroke = report["theta1_amplitude_rad"].as_f64().expect("stroke");
    assert!(stroke > 0.01, "joint 1 moved {stroke} rad");
    assert!(report["rig"]["servo_ticks"].as_u64().expect("ticks") >= 2000);
    // the policy, on its own thread, stepped every 20 ms (a late last step may be out)
    let steps = report["policy_timing"]["steps"].as_u64().expect("steps");
    assert!((95..=100).contains(&steps), "{}", report["policy_timing"]);
    // the trace: one row per tick, no environment force (a device does not know it)
    let csv = std::fs::read_to_string(&trace).expect("trace written");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("time_s,slave_theta1_rad"), "{header}");
    assert!(!header.contains("env_force"), "{header}");
    assert_eq!(lines.count(), 2000);
}

/// `collect --backend touch` over the stand-in, a person at the keyboard: answers come
/// on stdin with a person's pauses; the stand-in's hand holds the master's stylus
/// (`SIMBENCH_STANDIN_HAND=hold`), as a person's would.
fn collect_over_standin(out: &Path, answers: &[&str]) -> Output {
    use std::io::Write;
    let lib = standin();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_simbench"))
        .args([
            "collect",
            "--backend",
            "touch",
            "--master-device",
            "master",
            "--slave-device",
            "slave",
            "--freqs",
            "1.0,1.5",
            "--heights",
            "5.6",
            "--duration-s",
            "4",
            "--force",
            "--out",
            out.to_str().expect("utf8"),
        ])
        .env("SIMBENCH_LIBHD", &lib)
        .env("SIMBENCH_STANDIN_RELAXED_WATCHDOG", "1")
        .env("SIMBENCH_STANDIN_HAND", "hold")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("simbench runs");
    let mut stdin = child.stdin.take().expect("stdin");
    for a in answers {
        std::thread::sleep(std::time::Duration::from_millis(700));
        // an episode lasts 4 s (its label skips the first 2): answer its keep/redo
        // question after it
        if !a.is_empty() {
            std::thread::sleep(std::time::Duration::from_millis(4500));
        }
        if writeln!(stdin, "{a}").is_err() {
            break;
        }
    }
    drop(stdin);
    child.wait_with_output().expect("simbench ends")
}

/// A person collects two demonstrations, discarding one and redoing it. The hand on
/// the stand-in's master anchors the bilateral pair; without it (eq. (3) controls only
/// the difference of the positions) gravity let both arms fall together until the
/// safety layer's speed limit stopped the run, in about one run in three.
#[test]
fn collect_over_the_standin_prompts_redoes_a_discarded_episode_and_writes_no_privileged_columns() {
    let _g = serial();
    let dir = temp_dir("touch-collect");
    let out_dir = dir.join("demos");
    // Enter, discard, Enter (again), keep, Enter, keep
    let answers = ["", "n", "", "y", "", "y"];
    let mut last = None;
    for attempt in 1..=3 {
        let out = collect_over_standin(&out_dir, &answers);
        if out.status.success() {
            last = Some(out);
            break;
        }
        assert!(
            attempt < 3 && stalled_by_the_machine(&out),
            "collect failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = last.expect("a run succeeded");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("Set the paper to 5.6 cm"), "{stderr}");
    assert!(stderr.contains("discarded, again"), "{stderr}");
    assert!(stderr.contains("metronome 1.00 Hz"), "{stderr}");
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("manifest.json")).expect("manifest"),
    )
    .expect("manifest is JSON");
    assert_eq!(manifest["scenario"]["backend"], "touch");
    let names: Vec<&str> = manifest["schema"]
        .as_array()
        .expect("schema")
        .iter()
        .map(|c| c["name"].as_str().expect("name"))
        .collect();
    // the arms' columns only, as a simulated dataset has them first
    assert_eq!(names.len(), 25, "{names:?}");
    assert_eq!(names[0], "time_s");
    assert!(names
        .iter()
        .all(|n| !n.contains("hand_force") && !n.contains("paper_force") && !n.contains("erased")));
    let episodes = manifest["episodes"].as_array().expect("episodes");
    assert_eq!(episodes.len(), 2, "the discarded one redone: {episodes:?}");
    for (e, f) in episodes.iter().zip([1.0, 1.5]) {
        assert_eq!(e["freq_cmd_hz"], f);
        assert_eq!(e["rows"], 4000);
        assert_eq!(e["extra"]["backend"], "touch", "{e}");
        assert!(e.get("success").is_none() && e.get("erased_fraction").is_none());
        let file = out_dir.join(e["file"].as_str().expect("file"));
        assert!(std::fs::metadata(&file).expect("parquet").len() > 1000);
    }
}

#[test]
fn devices_lists_the_standins_devices() {
    let _g = serial();
    let lib = standin();
    let env = [("SIMBENCH_LIBHD", lib.as_os_str())];
    let v = json(&simbench_env(
        &["devices", "--name", "master", "--name", "slave", "--json"],
        &env,
    ));
    let devices = v["devices"].as_array().expect("devices");
    assert_eq!(devices.len(), 2, "{v}");
    for (d, name) in devices.iter().zip(["master", "slave"]) {
        assert_eq!(d["name"], name);
        assert!(
            d["model"].as_str().is_some_and(|m| m.contains("stand-in")),
            "{d}"
        );
        assert_eq!(d["serial"], format!("STANDIN-{}", name.to_uppercase()));
        assert_eq!(d["calibration"], "ok");
        assert!(d["max_force_n"].as_f64().expect("max force") > 3.0, "{d}");
        assert!(d["max_continuous_force_n"].as_f64().expect("continuous") > 0.5);
    }
    assert_eq!(
        v["library"].as_str().map(Path::new),
        Some(lib.as_path()),
        "{v}"
    );
    // without a name, the library's default device (the stand-in's is the slave)
    let v = json(&simbench_env(&["devices", "--json"], &env));
    assert_eq!(v["devices"][0]["serial"], "STANDIN-SLAVE", "{v}");
    // the relaxed watchdog of the tests is refused over anything but the stand-in
    let fake = std::env::temp_dir().join("simbench-not-the-standin.so");
    let out = simbench_env(
        &["bode", "--backend", "touch"],
        &[
            ("SIMBENCH_LIBHD", fake.as_os_str()),
            ("SIMBENCH_STANDIN_RELAXED_WATCHDOG", OsStr::new("1")),
        ],
    );
    assert_clean_error(
        &out,
        "the watchdog is relaxed for the stand-in's tests only",
    );
    // a name that is not there: one line naming it, the driver and the permission
    let out = simbench_env(&["devices", "--name", "nosuch"], &env);
    assert_clean_error(&out, "\"nosuch\"");
    assert!(String::from_utf8_lossy(&out.stderr).contains("dialout"));
}

#[test]
fn without_the_library_every_touch_command_fails_in_one_line_and_writes_nothing() {
    let dir = temp_dir("touch-nolib");
    let missing = dir.join("no-such-libHD.so");
    let env = [("SIMBENCH_LIBHD", missing.as_os_str())];
    let d = |name: &str| dir.join(name).to_str().expect("utf8").to_owned();
    let (bode, rrd, trial, trace) = (d("bode"), d("run.rrd"), d("trial"), d("trace.csv"));
    let commands: Vec<Vec<&str>> = vec![
        vec![
            "bode",
            "--backend",
            "touch",
            "--out",
            &bode,
            "--record",
            &rrd,
        ],
        vec![
            "teleop",
            "--backend",
            "touch",
            "--master-device",
            "master",
            "--slave-device",
            "slave",
            "--record",
            &rrd,
        ],
        vec![
            "erase",
            "--backend",
            "touch",
            "--judge",
            "later",
            "--out",
            &trial,
            "--trace",
            &trace,
            "--record",
            &rrd,
        ],
        vec![
            "slice",
            "--backend",
            "touch",
            "--judge",
            "later",
            "--out",
            &trial,
            "--trace",
            &trace,
        ],
        vec![
            "collect",
            "--backend",
            "touch",
            "--master-device",
            "master",
            "--slave-device",
            "slave",
            "--out",
            &trial,
        ],
        vec!["devices"],
    ];
    for args in &commands {
        let out = simbench_env(args, &env);
        assert_clean_error(&out, "OpenHaptics");
        assert!(
            String::from_utf8_lossy(&out.stderr)
                .contains(OsStr::new(&missing).to_str().expect("utf8")),
            "the line names the path tried: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let left: Vec<_> = std::fs::read_dir(&dir)
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert!(left.is_empty(), "{args:?} wrote {left:?}");
    }
}

#[test]
fn touch_flags_are_checked_before_any_device_is_opened() {
    // a replay on the devices needs a demonstration recorded on them
    assert_clean_error(&simbench(&["replay", "--backend", "touch"]), "--data DIR");
    assert_clean_error(
        &simbench(&["replay", "--data", "d"]),
        "--data applies to --backend touch",
    );
    // a sweep on the devices runs learned models only, in one session
    assert_clean_error(
        &simbench(&["sweep", "--backend", "touch", "--methods", "motion-copy"]),
        "methods: motion-copy",
    );
    assert_clean_error(
        &simbench(&["sweep", "--backend", "touch", "--shard", "1/2"]),
        "--shard applies to simulated sweeps",
    );
    assert_clean_error(
        &simbench(&["sweep", "--resume"]),
        "--resume applies to --backend touch",
    );
    assert_clean_error(
        &simbench(&["sweep", "--record-trials"]),
        "--record-trials applies to --backend touch",
    );
    // device names without the touch backend would be ignored: refused
    assert_clean_error(
        &simbench(&["bode", "--slave-device", "slave"]),
        "--slave-device slave",
    );
    // teleoperation needs both devices named
    assert_clean_error(
        &simbench(&["teleop", "--backend", "touch", "--slave-device", "slave"]),
        "--master-device NAME",
    );
    assert_clean_error(
        &simbench(&[
            "teleop",
            "--backend",
            "touch",
            "--master-device",
            "a",
            "--slave-device",
            "a",
        ]),
        "expected two devices",
    );
    assert_clean_error(&simbench(&["bode", "--backend", "robot"]), "robot");
    // a simulated trial measures its own success
    assert_clean_error(
        &simbench(&["erase", "--judge", "later"]),
        "--backend touch only",
    );
}

/// Runs `simbench args` over the stand-in with `input` on its stdin (the person's
/// answers at the prompts).
fn over_standin_answering(args: &[&str], input: &str) -> Output {
    use std::io::Write;
    let lib = standin();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_simbench"))
        .args(args)
        .env("SIMBENCH_LIBHD", &lib)
        .env("SIMBENCH_STANDIN_RELAXED_WATCHDOG", "1")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("answers");
    child.wait_with_output().expect("wait")
}

/// The guided sweep: one prompt per height block, one verdict per trial, every verdict
/// in results.csv at once; stopped at a prompt, it resumes where it stopped and ends
/// with the simulated sweep's summary and report, the erased fraction marked unmeasured.
#[test]
fn a_guided_sweep_over_the_standin_stops_resumes_and_reports_the_verdicts() {
    let _g = serial();
    let dir = temp_dir("touch-sweep");
    let grid = dir.join("grid.toml");
    std::fs::write(
        &grid,
        "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.22]\nheights_cm = [7.6, 5.6]\ntrials = 1\nseed = 0\nduration_s = 2.5\n",
    )
    .expect("grid");
    let out = dir.join("sweep");
    let (g, o) = (grid.to_str().expect("utf8"), out.to_str().expect("utf8"));
    let base = [
        "sweep",
        "--backend",
        "touch",
        "--grid",
        g,
        "--out",
        o,
        "--record-trials",
    ];
    // the lower paper first; a yes for its trial, then stop at the next block's prompt
    let mut first = None;
    for attempt in 1..=3 {
        let mut args = base.to_vec();
        args.push("--force");
        let run = over_standin_answering(&args, "\ny\nq\n");
        let stderr = String::from_utf8_lossy(&run.stderr).to_string();
        if run.status.success() {
            first = Some(run);
            break;
        }
        assert!(
            attempt < 3 && stalled_by_the_machine(&run),
            "first session failed: {stderr}"
        );
    }
    let first = first.expect("a first session");
    let stderr = String::from_utf8_lossy(&first.stderr);
    let prompts: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("set the paper to"))
        .collect();
    assert!(prompts[0].contains("5.6 cm"), "lower paper first: {stderr}");
    assert!(
        String::from_utf8_lossy(&first.stdout).contains("1 of 2 trials judged"),
        "{}",
        String::from_utf8_lossy(&first.stdout)
    );
    let rows = experiments::sweep::read_results(&out.join("results.csv")).expect("results");
    assert_eq!(rows.len(), 1);
    assert!(rows[0].success && (rows[0].height_cm - 5.6).abs() < 1e-9);
    assert!(
        rows[0].erased_fraction.is_nan(),
        "no sensor: NaN, not a made-up fraction"
    );
    assert!(
        rows[0].theta1_amplitude_rad > 0.0,
        "the slave stroked: {:?}",
        rows[0]
    );
    assert!(
        !out.join("summary.json").exists(),
        "no summary of a sweep half done"
    );
    // the judged trial's recording, named by its index in results.csv
    let rrd = std::fs::read(
        out.join("recordings")
            .join(format!("trial_{:05}.rrd", rows[0].index)),
    )
    .expect("the trial's recording");
    assert!(
        rrd.starts_with(b"RRF2") && rrd.len() > 10_000,
        "{} bytes",
        rrd.len()
    );
    assert!(String::from_utf8_lossy(&rrd).contains("plots/slave/theta_rad"));
    // a second run without --resume would overwrite the verdicts: refused
    let again = over_standin_answering(&base, "");
    assert_clean_error(&again, "--resume continues the sweep there");
    // resumed: the 7.6 cm block's prompt, a no
    let mut resumed = base.to_vec();
    resumed.push("--resume");
    resumed.push("--json");
    let done = over_standin_answering(&resumed, "\nn\n");
    assert!(
        done.status.success(),
        "resumed session: {}",
        String::from_utf8_lossy(&done.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&done.stdout).expect("summary JSON");
    let nn = &summary["methods"]["nn"]["overall"];
    assert_eq!(
        (nn["successes"].as_u64(), nn["trials"].as_u64()),
        (Some(1), Some(2)),
        "{nn}"
    );
    let rows = experiments::sweep::read_results(&out.join("results.csv")).expect("results");
    assert_eq!(
        rows.iter()
            .map(|r| (r.height_cm, r.success))
            .collect::<Vec<_>>(),
        [(7.6, false), (5.6, true)]
    );
    let grid_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json"))
            .expect("json");
    assert_eq!(grid_json["backend"], "touch");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(
        report.contains("the erased fraction is not measured"),
        "{report}"
    );
}

/// The preliminary experiment on the devices: a recorded demonstration's master and
/// slave responses replayed on the slave, each compared with the recording; the erased
/// fraction, which no sensor measures, is absent. The stand-in's arms move in free
/// space (no paper under them), so the master replay's force command, which pressed the
/// paper in the demonstration, strokes about 25 % wider here: the test checks that both
/// replays ran and that the position-only slave replay lags, not the paper's contact
/// result (which `tests/collect.rs` checks on the simulated replay).
#[test]
fn replay_over_the_standin_runs_both_replays_and_the_slave_replay_lags() {
    let _g = serial();
    let dir = temp_dir("touch-replay");
    let data = dir.join("data");
    // the demonstration: a simulated one stands in for one recorded on the devices
    let collected = simbench(&[
        "collect",
        "--out",
        data.to_str().expect("utf8"),
        "--freqs",
        "2.17",
        "--heights",
        "5.6",
        "--duration-s",
        "5",
    ]);
    assert!(
        collected.status.success(),
        "{}",
        String::from_utf8_lossy(&collected.stderr)
    );
    let out = dir.join("replay");
    let recording = dir.join("replay.rrd");
    let args = [
        "replay",
        "--backend",
        "touch",
        "--data",
        data.to_str().expect("utf8"),
        "--json",
        "--out",
        out.to_str().expect("utf8"),
        "--record",
        recording.to_str().expect("utf8"),
    ];
    let r = over_standin("replay --backend touch", &args, |o| {
        serde_json::from_slice::<serde_json::Value>(&o.stdout).map_err(|e| format!("stdout: {e}"))
    });
    let (m, s) = (&r["master_replay"], &r["slave_replay"]);
    let ratio = m["amplitude_ratio"].as_f64().expect("ratio");
    let (lag_m, lag_s) = (
        m["phase_lag_deg"].as_f64().expect("lag"),
        s["phase_lag_deg"].as_f64().expect("lag"),
    );
    assert!(
        (0.5..2.0).contains(&ratio),
        "master replay amplitude ×{ratio}"
    );
    assert!(
        lag_m.abs() < 10.0 && lag_s > lag_m + 10.0,
        "lags: master {lag_m}°, slave {lag_s}°"
    );
    assert!(m["erased_fraction"].is_null(), "no sensor of it: {m}");
    let file: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("replay.json")).expect("replay.json"),
    )
    .expect("json");
    assert_eq!(file["backend"], "touch");
    assert!(file["demonstration"]
        .as_str()
        .expect("path")
        .ends_with("episode_000.parquet"));
    // both replays recorded, each its own part: 2 × 5 s of joints at 50 Hz
    let rrd = std::fs::read(&recording).expect("the recording");
    assert!(rrd.starts_with(b"RRF2"), "not a Rerun file");
    assert!(rrd.len() > 50_000, "recording of {} bytes", rrd.len());
    let text = String::from_utf8_lossy(&rrd);
    for part in [
        "replay_master/plots/slave/theta_rad",
        "replay_slave/plots/slave/theta_cmd_rad",
    ] {
        assert!(text.contains(part), "no {part} in the recording");
    }
}
