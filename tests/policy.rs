//! The learned policy and the baselines through the CLI: training, autonomous trials,
//! bad input.

use crate::util::{assert_clean_error, json, simbench, temp_dir};

fn erase(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["erase"];
    all.extend_from_slice(args);
    all.push("--json");
    json(&simbench(&all))
}

#[test]
fn the_shipped_model_runs_the_issue_example_and_reports_every_field() {
    let v = erase(&["--height", "7.6", "--freq", "1.95"]);
    for k in ["success", "left_work_area"] {
        assert!(v[k].is_boolean(), "{k}: {v}");
    }
    for k in [
        "erased_fraction",
        "peak_freq_hz",
        "freq_cmd_hz",
        "height_cm",
    ] {
        assert!(v[k].is_number(), "{k}: {v}");
    }
    assert_eq!(v["policy"], "nn");
    assert_eq!(v["height_cm"], 7.6);
    // the same seed gives the same trial, bit for bit
    assert_eq!(v, erase(&["--height", "7.6", "--freq", "1.95"]));
    let s = json(&simbench(&["slice", "--freq", "1.2", "--json"]));
    for k in ["success", "slices", "stalls", "peak_freq_hz"] {
        assert!(!s[k].is_null(), "{k}: {s}");
    }
}

#[test]
fn motion_copying_replays_the_demonstration_at_the_commanded_frequency() {
    for f in [0.85, 1.59] {
        let v = erase(&["--policy", "motion-copy", "--freq", &f.to_string()]);
        let m = v["peak_freq_hz"].as_f64().expect("freq");
        assert!(
            (m - f).abs() < 0.05 * f,
            "motion copy at {f} Hz ran at {m} Hz"
        );
        assert_eq!(v["policy"], "motion-copy");
    }
    // recorded at 5.6 cm, it misses paper 2.1 cm lower
    let low = erase(&[
        "--policy",
        "motion-copy",
        "--height",
        "3.5",
        "--freq",
        "1.22",
    ]);
    assert_eq!(low["success"], false, "{low}");
    let v = erase(&["--policy", "slave-replay", "--freq", "1.22"]);
    assert_eq!(v["policy"], "slave-replay");
}

/// The paper's §IV-D: rescaled in time only, the demonstration's recorded velocities
/// become a brake when played faster and a push when played slower, through the
/// controller's D term — the stroke is too small to reach the red lines when fast and too
/// large to stay on the paper when slow. Scaling the velocities with the time axis
/// removes the fast failure, which shows the mechanism.
#[test]
fn motion_copying_is_too_small_when_fast_and_leaves_the_paper_when_slow() {
    let at = |policy: &str, f: &str| erase(&["--policy", policy, "--height", "5.6", "--freq", f]);
    let fast = at("motion-copy", "2.69");
    assert_eq!(fast["success"], false, "{fast}");
    assert_eq!(fast["left_work_area"], false, "{fast}");
    let erased = fast["erased_fraction"].as_f64().expect("erased");
    assert!(erased < 0.9, "fast motion copying erased {erased}");
    let scaled = at("motion-copy-scaled", "2.69");
    assert_eq!(scaled["policy"], "motion-copy-scaled");
    let reach = |v: &serde_json::Value| v["theta1_amplitude_rad"].as_f64().expect("amplitude");
    assert!(
        reach(&scaled) > reach(&fast) + 0.03,
        "scaled {scaled} against recorded velocities {fast}"
    );
    assert_eq!(scaled["success"], true, "{scaled}");
    let slow = at("motion-copy", "0.49");
    assert_eq!(slow["left_work_area"], true, "{slow}");
    assert_eq!(slow["success"], false, "{slow}");
}

#[test]
fn training_a_tiny_model_writes_a_model_a_loss_curve_and_refuses_to_overwrite() {
    let dir = temp_dir("train");
    let data = dir.join("demos");
    let d = data.to_str().expect("utf8");
    let o = simbench(&[
        "collect",
        "--out",
        d,
        "--freqs",
        "0.85,1.59",
        "--heights",
        "5.6",
        "--duration-s",
        "8",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let model = dir.join("model");
    let m = model.to_str().expect("utf8");
    let args = [
        "train",
        "--data",
        d,
        "--out",
        m,
        "--epochs",
        "3",
        "--hidden",
        "8",
        "--conv-channels",
        "4",
        "--batch",
        "8",
        "--window",
        "50",
        "--json",
    ];
    let v = json(&simbench(&args));
    assert_eq!(v["training"]["epochs"], 3);
    assert_eq!(v["architecture"]["hidden"], 8);
    // the default output form, recorded in the model
    assert_eq!(v["target"], "posture-residual", "{v}");
    for f in [
        "model.safetensors",
        "config.json",
        "loss.csv",
        "loss.png",
        "loss.svg",
        "checkpoint/state.json",
    ] {
        assert!(model.join(f).is_file(), "{f} missing");
    }
    assert_clean_error(&simbench(&args), "--resume");
    // the trained model drives a trial
    let t = erase(&["--policy", m, "--duration-s", "3"]);
    assert!(t["success"].is_boolean(), "{t}");
    // resume to more epochs
    let mut more = args.to_vec();
    more[6] = "5";
    more.push("--resume");
    let v = json(&simbench(&more));
    assert_eq!(v["training"]["epochs"], 5);
    // resuming with another setting is refused, and the message names it
    let mut other = more.clone();
    other.extend(["--target", "master"]);
    assert_clean_error(
        &simbench(&other),
        "trained with target = posture-residual, this run asks for target = master",
    );

    // the run kept a snapshot at its end; `select` ranks the snapshots in closed loop
    let grid = dir.join("select.toml");
    std::fs::write(
        &grid,
        "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.04]\nheights_cm = [4.2, 6.2]\ntrials = 1\nseed = 100\nduration_s = 3.0\n",
    )
    .expect("grid");
    let sel = dir.join("select");
    let sel_args = [
        "select",
        "--models",
        m,
        "--grid",
        grid.to_str().expect("utf8"),
        "--out",
        sel.to_str().expect("utf8"),
    ];
    let ranked = json(&simbench(&[&sel_args[..], &["--json"]].concat()));
    let ranked = ranked.as_array().expect("a ranking");
    let epochs: std::collections::BTreeSet<u64> = ranked
        .iter()
        .map(|c| c["epoch"].as_u64().expect("epoch"))
        .collect();
    assert_eq!(
        epochs,
        [3, 5].into(),
        "the snapshots of epochs 3 and 5: {ranked:?}"
    );
    for c in ranked {
        assert_eq!(c["trials"], 2, "{c}");
    }
    let csv = std::fs::read_to_string(sel.join("select.csv")).expect("select.csv");
    assert_eq!(csv.lines().count(), 3, "{csv}");

    // the two snapshots as an ensemble, written by `select --ensemble` or `ensemble`,
    // drive a trial like one network
    assert_clean_error(
        &simbench(&[&sel_args[..], &["--ensemble", "2"]].concat()),
        "already exists and is not empty",
    );
    let o = simbench(&[&sel_args[..], &["--ensemble", "2", "--force"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cfg: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(sel.join("ensemble/config.json")).expect("config"),
    )
    .expect("json");
    assert_eq!(cfg["ensemble"].as_array().expect("members").len(), 2);
    let e = sel.join("ensemble");
    let t = erase(&["--policy", e.to_str().expect("utf8"), "--duration-s", "3"]);
    assert!(t["success"].is_boolean(), "{t}");
    assert_clean_error(
        &simbench(&[&sel_args[..], &["--ensemble", "3"]].concat()),
        "--ensemble 3",
    );
    let snaps: Vec<String> = ranked
        .iter()
        .map(|c| c["model"].as_str().expect("path").to_owned())
        .collect();
    let joined = dir.join("joined");
    let j = joined.to_str().expect("utf8");
    let o = simbench(&["ensemble", "--out", j, &snaps[0], &snaps[1]]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_clean_error(
        &simbench(&["ensemble", "--out", j, &snaps[0], &snaps[1]]),
        "--force",
    );
    assert_clean_error(
        &simbench(&["ensemble", "--out", j, "--force", &snaps[0]]),
        "at least two",
    );
    assert_clean_error(
        &simbench(&["select", "--models", d]),
        "no model directories",
    );
}

#[test]
fn bad_training_and_policy_input_gets_one_clear_line() {
    let dir = temp_dir("train-bad");
    let missing = dir.join("nope");
    let m = missing.to_str().expect("utf8");
    assert_clean_error(
        &simbench(&["train", "--data", m, "--out", m]),
        "manifest.json",
    );
    assert_clean_error(&simbench(&["train", "--epochs", "0"]), "epochs = 0");
    assert_clean_error(&simbench(&["train", "--kernel", "5"]), "kernel = 5");
    assert_clean_error(&simbench(&["train", "--lr", "nan"]), "learning rate");
    // a model directory that is damaged
    let bad = dir.join("model");
    std::fs::create_dir_all(&bad).expect("dir");
    std::fs::write(bad.join("config.json"), "{ \"format\": 3 }").expect("write");
    assert_clean_error(
        &simbench(&["erase", "--policy", bad.to_str().expect("utf8")]),
        "config.json",
    );
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/assets/model/config.json"),
        bad.join("config.json"),
    )
    .expect("copy");
    std::fs::write(
        bad.join("model.safetensors"),
        b"\x10\x00\x00\x00\x00\x00\x00\x00{}",
    )
    .expect("write");
    assert_clean_error(
        &simbench(&["erase", "--policy", bad.to_str().expect("utf8")]),
        "model.safetensors",
    );
    // the shipped weights with a normalisation that never varied
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/model/model.safetensors"
        ),
        bad.join("model.safetensors"),
    )
    .expect("copy");
    let mut cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bad.join("config.json")).expect("config"))
            .expect("json");
    cfg["input_norm"]["max"] = cfg["input_norm"]["min"].clone();
    std::fs::write(bad.join("config.json"), cfg.to_string()).expect("write");
    assert_clean_error(
        &simbench(&["erase", "--policy", bad.to_str().expect("utf8")]),
        "input_norm: every channel has min = max",
    );
}

/// A policy step makes no system calls: the process reads nothing while the shipped
/// ensemble steps (Candle used to recount the cores from /proc/cpuinfo on every matrix
/// product, 15 times a step).
#[test]
fn a_policy_step_of_the_shipped_model_reads_nothing() {
    let out = simbench(&[
        "bench",
        "--what",
        "policy",
        "--model",
        concat!(env!("CARGO_MANIFEST_DIR"), "/assets/model"),
        "--json",
    ]);
    let v = json(&out);
    let reads = v["read_syscalls_per_step"]
        .as_f64()
        .expect("Linux reports /proc/self/io");
    assert!(reads < 0.01, "{reads} read system calls per policy step");
}

/// `bench --what all` reports every figure with the machine it ran on, and says why an
/// anchor (PyTorch, MuJoCo) is missing when it is.
#[test]
fn bench_all_reports_every_figure_and_the_machine() {
    let v = json(&simbench(&[
        "bench",
        "--what",
        "all",
        "--reps",
        "1",
        "--duration-s",
        "1",
        "--json",
    ]));
    assert!(
        v["machine"]["logical_cores"]
            .as_u64()
            .is_some_and(|n| n >= 1),
        "{v}"
    );
    assert!(v["machine"]["cpu"].is_string());
    assert!(
        v["sim"]["us_per_tick"].as_f64().is_some_and(|t| t > 0.0),
        "{v}"
    );
    for key in ["policy", "policy_model"] {
        assert!(
            v[key]["p99_us"].as_f64().is_some_and(|t| t > 0.0),
            "{key}: {v}"
        );
    }
    assert!(
        v["trial"]["wall_s"].as_f64().is_some_and(|t| t > 0.0),
        "{v}"
    );
    assert_eq!(v["train"]["runs"].as_array().map(Vec::len), Some(2), "{v}");
    let anchor = &v["pytorch"];
    assert!(
        anchor["output"].is_string() || anchor["skipped"].is_string(),
        "{anchor}"
    );
    // MuJoCo's step beside our tick of this run, or why not
    let mj = &v["mujoco"];
    match mj["best_us"].as_f64() {
        Some(step) => {
            assert!(step > 0.0, "{mj}");
            let ratio = mj["tick_over_mujoco_step"].as_f64().expect("ratio");
            let tick = v["sim"]["us_per_tick"].as_f64().expect("tick");
            assert!((ratio - tick / step).abs() < 1e-9, "{mj}");
        }
        None => assert!(mj["skipped"].is_string(), "{mj}"),
    }
}
