use crate::util::{assert_clean_error, json, simbench, temp_dir};

/// A trial driven by the scripted stroke (the environment tests: the learned policy and
/// the baselines are tested in `policy.rs` and `sweep.rs`).
fn run(args: &[&str]) -> serde_json::Value {
    let mut all = args.to_vec();
    if !all.contains(&"--policy") {
        all.extend(["--policy", "scripted"]);
    }
    all.push("--json");
    json(&simbench(&all))
}

#[test]
fn every_shipped_scenario_loads_and_runs_briefly() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let mut ran = 0;
    for entry in std::fs::read_dir(dir).expect("scenarios/") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("read");
        let scenario = path.to_str().expect("utf8");
        if text.contains("methods =") {
            // a sweep grid: a few of its trials, by the scripted stroke
            let out = temp_dir("scenario-sweep");
            let o = simbench(&[
                "sweep",
                "--grid",
                scenario,
                "--methods",
                "scripted",
                "--trials",
                "1",
                "--shard",
                "1/15",
                "--out",
                out.to_str().expect("utf8"),
            ]);
            assert!(
                o.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(out.join("results.csv").is_file());
        } else if text.contains("task = \"collect\"") {
            let dir = temp_dir("scenario-collect").join("d");
            let o = simbench(&[
                "collect",
                "--scenario",
                scenario,
                "--duration-s",
                "2.5",
                "--freqs",
                "1.22",
                "--heights",
                "5.6",
                "--out",
                dir.to_str().expect("utf8"),
            ]);
            assert!(
                o.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            let manifest: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join("manifest.json")).expect("manifest"),
            )
            .expect("json");
            assert_eq!(manifest["episodes"].as_array().map(Vec::len), Some(1));
        } else {
            let task = if text.contains("task = \"slice\"") {
                "slice"
            } else {
                "erase"
            };
            let v = run(&[task, "--scenario", scenario, "--duration-s", "1.5"]);
            assert_eq!(v["task"], task, "{}", path.display());
            assert!(v["success"].is_boolean(), "{}: {v}", path.display());
        }
        ran += 1;
    }
    assert!(ran >= 3, "erase.toml, slice.toml and collect.toml at least");
}

#[test]
fn the_same_script_meets_a_higher_paper_with_more_force_and_a_different_erasure() {
    let low = run(&["erase", "--height", "3.5"]);
    let high = run(&["erase", "--height", "5.6"]);
    let (fl, fh) = (
        low["mean_normal_force_n"].as_f64().expect("f"),
        high["mean_normal_force_n"].as_f64().expect("f"),
    );
    assert!(
        fh > fl + 0.05,
        "mean normal force {fl} N at 4.7 cm vs {fh} N at 6.6 cm"
    );
    let (el, eh) = (
        low["erased_fraction"].as_f64().expect("e"),
        high["erased_fraction"].as_f64().expect("e"),
    );
    assert!(
        (el - eh).abs() > 0.05,
        "erased {el} at 4.7 cm vs {eh} at 6.6 cm"
    );
    assert_eq!(low["height_cm"], 3.5);
}

#[test]
fn the_scripted_stroke_erases_the_working_area_at_the_nominal_height() {
    let v = run(&["erase", "--freq", "1.22"]);
    assert_eq!(v["left_work_area"], false);
    let e = v["erased_fraction"].as_f64().expect("erased");
    assert!(e > 0.9, "erased {e}");
    assert_eq!(v["success"], true);
    let f = v["peak_freq_hz"].as_f64().expect("freq");
    assert!((f - 1.22).abs() < 0.05, "measured {f} Hz");
}

#[test]
fn a_large_slow_stroke_leaves_the_paper() {
    let v = run(&["erase", "--freq", "0.49", "--script-amplitude-rad", "0.5"]);
    assert_eq!(v["left_work_area"], true, "{v}");
    assert_eq!(v["success"], false);
}

#[test]
fn a_slow_stroke_stalls_on_the_cucumber_and_a_fast_one_slices_it() {
    let slow = run(&["slice", "--freq", "0.49"]);
    assert_eq!(slow["slices"], 0, "{slow}");
    assert!(slow["stalls"].as_u64().expect("stalls") >= 3, "{slow}");
    assert_eq!(slow["success"], false);
    let fast = run(&["slice", "--freq", "1.83"]);
    assert!(fast["slices"].as_u64().expect("slices") >= 10, "{fast}");
    assert_eq!(fast["success"], true, "{fast}");
}

#[test]
fn bad_task_input_gets_one_clear_line() {
    assert_clean_error(&simbench(&["erase", "--height", "12"]), "--height 12");
    assert_clean_error(&simbench(&["erase", "--height", "-1"]), "--height -1");
    assert_clean_error(&simbench(&["erase", "--freq", "0"]), "--freq 0");
    assert_clean_error(&simbench(&["slice", "--freq", "7"]), "--freq 7");
    assert_clean_error(&simbench(&["erase", "--policy", "telepathy"]), "telepathy");

    let dir = temp_dir("bad-scenario");
    let erase =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/erase.toml"))
            .expect("erase");
    let path = dir.join("s.toml");
    let check = |text: String, needle: &str| {
        std::fs::write(&path, text).expect("write");
        assert_clean_error(
            &simbench(&["erase", "--scenario", path.to_str().expect("utf8")]),
            needle,
        );
    };
    check(
        erase.replace("paper_height_m = 0.056", "paper_height_m = 0.5"),
        "erase.paper_height_m",
    );
    check(
        erase.replace(
            "footprint_m = [0.012, 0.010]",
            "footprint_m = [-0.012, 0.010]",
        ),
        "erase.footprint_m",
    );
    check(
        erase.replace(
            "success_erased_fraction = 0.9",
            "success_erased_fraction = 1.5",
        ),
        "success_erased_fraction",
    );
    check(
        erase.replace("erased_below = 0.2", "erased_below = -0.2"),
        "erased_below",
    );
    check(
        erase.replace("task = \"erase\"", "task = \"juggle\""),
        "juggle",
    );
    check(erase.replace("width_m = 0.006", ""), "width_m");
    check(
        erase.replace("cell_m = 0.001", "cell_m = \"1 mm\""),
        "cell_m",
    );
    assert_clean_error(
        &simbench(&[
            "slice",
            "--scenario",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/erase.toml"),
        ]),
        "`erase` scenario",
    );
}

#[test]
fn a_trace_holds_every_millisecond_of_the_trial_and_a_bad_path_fails_first() {
    let dir = temp_dir("trace");
    let path = dir.join("trial.csv");
    let p = path.to_str().expect("utf8");
    let r = run(&["erase", "--duration-s", "2", "--trace", p]);
    assert!(r["success"].is_boolean(), "{r}");
    let text = std::fs::read_to_string(&path).expect("trace written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 1 + 2 * 9 + 3, "{header:?}");
    assert_eq!(header[1], "slave_theta1_rad");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 2000, "one row per 1 ms tick");
    assert!(rows
        .iter()
        .all(|r| r.len() == header.len() && r.iter().all(|v| v.is_finite())));
    // the slave moved and its command was logged beside it
    let theta1 = |k: usize| rows.iter().map(move |r| r[k]);
    let swing = theta1(1).fold(f64::MIN, f64::max) - theta1(1).fold(f64::MAX, f64::min);
    assert!(swing > 0.05, "θs1 swung {swing} rad");
    assert_clean_error(
        &simbench(&["erase", "--trace", "/nonexistent-dir/trial.csv"]),
        "does not exist",
    );
}

#[test]
fn a_perturbed_trial_says_so_and_runs_in_another_world() {
    let base = ["erase", "--duration-s", "3", "--freq", "1.22"];
    let plain = run(&base);
    assert!(plain.get("perturb").is_none(), "{plain}");
    let mut args = base.to_vec();
    args.extend(["--perturb", "eraser-friction=1.5,joint-friction=2"]);
    let perturbed = run(&args);
    assert_eq!(perturbed["perturb"]["eraser-friction"].as_f64(), Some(1.5));
    assert_eq!(perturbed["perturb"]["joint-friction"].as_f64(), Some(2.0));
    assert_ne!(
        perturbed["theta1_amplitude_rad"], plain["theta1_amplitude_rad"],
        "more friction, the same stroke"
    );
    let mut text = args.clone();
    text.extend(["--policy", "scripted"]);
    let o = simbench(&text);
    let head = String::from_utf8_lossy(&o.stdout);
    assert!(
        head.lines()
            .next()
            .is_some_and(|l| l.ends_with("| perturbed: eraser-friction=1.5,joint-friction=2")),
        "{head}"
    );
    assert_clean_error(
        &simbench(&["erase", "--perturb", "rotor-inertia=10"]),
        "rotor-inertia=10: expected a factor in 0.25–4",
    );
}
