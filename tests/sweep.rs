//! Success-rate sweeps: the reduced sweep CI runs, and the paper's qualitative findings
//! on it; shards and their merge; bad input.

use crate::util::{assert_clean_error, json, simbench, temp_dir};

fn rate(v: &serde_json::Value) -> f64 {
    v["rate"].as_f64().expect("rate")
}

/// The reduced sweep CI runs: 15 commands × 5 heights × 1 trial × {nn, motion-copy},
/// plus the extrapolation commands.
fn reduced_sweep(out: &std::path::Path) -> serde_json::Value {
    json(&simbench(&[
        "sweep",
        "--trials",
        "1",
        "--out",
        out.to_str().expect("utf8"),
        "--json",
    ]))
}

#[test]
fn the_reduced_sweep_shows_the_papers_findings_repeats_exactly_and_merges_from_shards() {
    let dir = temp_dir("sweep");
    let out = dir.join("a");
    let s = reduced_sweep(&out);
    assert_eq!(s["trials"], 2 * (15 * 5 + 4));
    for m in ["nn", "motion-copy"] {
        let heights = s["methods"][m]["by_height"].as_object().expect("heights");
        assert_eq!(heights.len(), 5, "{m}");
        assert!(
            heights.values().all(|r| r["trials"] == 15),
            "{m}: {heights:?}"
        );
    }
    // motion copying is a time-rescaled replay: it runs at the commanded frequency
    let err = s["methods"]["motion-copy"]["max_rel_freq_error_in_range"]
        .as_f64()
        .expect("error");
    assert!(err < 0.05, "motion copying's frequency error {err}");
    // and it was recorded at 5.6 cm: on the higher papers its posture puts the eraser
    // beside the line, which stays above the same point of the desk (the paper: "less
    // effective at heights of 6.6 and 7.6 cm"), and 2.1 cm lower too
    let mc = &s["methods"]["motion-copy"]["by_height"];
    for h in ["6.90", "7.60", "3.50"] {
        assert!(
            rate(&mc[h]) < 0.5 && rate(&mc[h]) < rate(&mc["5.60"]),
            "motion copying at {h} cm {} vs 5.6 cm {}",
            rate(&mc[h]),
            rate(&mc["5.60"])
        );
    }
    // the paper's qualitative findings (issue 6): the NN succeeds at least as often as
    // motion copying at every height and runs at the commanded frequency within 10 %
    // inside the demonstrations' range. (The paper's 98.2 % overall is not reached:
    // docs/evaluation.md gives the shipped model's rate per height.)
    let (nn, mc) = (&s["methods"]["nn"], &s["methods"]["motion-copy"]);
    for (h, r) in nn["by_height"].as_object().expect("heights") {
        let m = &mc["by_height"][h];
        assert!(
            rate(r) >= rate(m),
            "at {h} cm the NN succeeded {} vs motion copying {}",
            rate(r),
            rate(m)
        );
    }
    // and more than twice as often overall
    let (overall, baseline) = (rate(&nn["overall"]), rate(&mc["overall"]));
    assert!(
        overall > 2.0 * baseline,
        "NN overall success {overall} vs motion copying {baseline}"
    );
    let err = nn["max_rel_freq_error_in_range"].as_f64().expect("error");
    assert!(
        err <= 0.10,
        "NN frequency error {err} inside the demonstrations' range"
    );
    for f in [
        "results.csv",
        "summary.json",
        "report.md",
        "frequency.png",
        "success_nn.png",
        "traces_theta_s1_nn.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("csv");
    // above the demonstrations motion copying's braked stroke no longer reaches the red
    // lines (the paper: "within a high-speed range, the amplitude … was too small"), and
    // it stays on the paper doing so
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).expect(name);
    let fast: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[col("method")] == "motion-copy" && r[col("extrapolation")] == "true")
        .collect();
    assert_eq!(fast.len(), 4);
    for r in &fast {
        assert_eq!(r[col("success")], "false", "{r:?}");
        assert_eq!(r[col("left_work_area")], "false", "{r:?}");
    }
    // shards run separately and merged give the same results, byte for byte
    let shards: Vec<String> = (1..=2)
        .map(|k| {
            let d = dir.join(format!("shard{k}"));
            let o = simbench(&[
                "sweep",
                "--trials",
                "1",
                "--shard",
                &format!("{k}/2"),
                "--jobs",
                "1",
                "--out",
                d.to_str().expect("utf8"),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            d.to_str().expect("utf8").to_owned()
        })
        .collect();
    let merged = dir.join("merged");
    let mut args = vec!["merge", "--out", merged.to_str().expect("utf8"), "--json"];
    args.extend(shards.iter().map(String::as_str));
    let m = json(&simbench(&args));
    assert_eq!(m["trials"], s["trials"]);
    assert_eq!(
        std::fs::read_to_string(merged.join("results.csv")).expect("csv"),
        csv,
        "sharded and merged = one run"
    );
    assert_eq!(
        std::fs::read_to_string(merged.join("summary.json")).expect("merged summary"),
        std::fs::read_to_string(out.join("summary.json")).expect("summary"),
        "the merged shards' statistics are the run's, to the last digit"
    );
    // one shard alone is not a whole sweep
    assert_clean_error(
        &simbench(&["merge", "--out", merged.to_str().expect("utf8"), &shards[0]]),
        "missing",
    );
    // a finished sweep is not overwritten without --force, nor a shard by its merge
    assert_clean_error(
        &simbench(&[
            "sweep",
            "--trials",
            "1",
            "--out",
            out.to_str().expect("utf8"),
        ]),
        "already exists",
    );
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv")).expect("csv"),
        csv,
        "the refused sweep left the results as they were"
    );
    assert_clean_error(
        &simbench(&["merge", "--out", &shards[0], &shards[0], &shards[1]]),
        "is one of the shards",
    );
    // a shard whose rows were edited is not the grid's result
    let shard1 = std::path::Path::new(&shards[0]).join("results.csv");
    let original = std::fs::read_to_string(&shard1).expect("shard csv");
    let row = original.lines().nth(1).expect("a row");
    let fields: Vec<&str> = row.split(',').collect();
    let (method, fraction) = (fields[1], fields[9]);
    let renamed = row.replacen(&format!(",{method},"), ",slave-replay,", 1);
    let nan = {
        let mut f = fields.clone();
        f[9] = "NaN";
        f.join(",")
    };
    assert_ne!(fraction, "NaN");
    for (edited, expected) in [
        (renamed, "where the grid runs"),
        (nan, "erased fraction NaN"),
    ] {
        std::fs::write(&shard1, original.replacen(row, &edited, 1)).expect("edit");
        assert_clean_error(&simbench(&args), expected);
    }
    std::fs::write(&shard1, &original).expect("restore");
    // a merge is not written over another without --force
    assert_clean_error(&simbench(&args), "already exists and is not empty");
    args.push("--force");
    assert_eq!(json(&simbench(&args))["trials"], s["trials"]);
}

#[test]
fn bad_sweep_input_gets_one_clear_line() {
    assert_clean_error(&simbench(&["sweep", "--shard", "3/2"]), "--shard 3/2");
    assert_clean_error(&simbench(&["sweep", "--shard", "x"]), "--shard x");
    assert_clean_error(
        &simbench(&["sweep", "--methods", "telepathy"]),
        "methods: telepathy",
    );
    assert_clean_error(
        &simbench(&["erase", "--policy", "telepathy"]),
        "--policy: telepathy",
    );
    assert_clean_error(&simbench(&["sweep", "--trials", "0"]), "trials = 0");
    let dir = temp_dir("sweep-bad");
    let grid = dir.join("g.toml");
    std::fs::write(&grid, "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [0.0]\nheights_cm = [5.6]\ntrials = 1\nseed = 0\nduration_s = 5.0\n").expect("write");
    assert_clean_error(
        &simbench(&["sweep", "--grid", grid.to_str().expect("utf8")]),
        "frequency 0 Hz",
    );
    std::fs::write(&grid, "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.0]\nheights_cm = [25]\ntrials = 1\nseed = 0\nduration_s = 5.0\n").expect("write");
    assert_clean_error(
        &simbench(&["sweep", "--grid", grid.to_str().expect("utf8")]),
        "height 25 cm",
    );
    std::fs::write(&grid, "task = \"erase\"\nmethod = [\"nn\"]\n").expect("write");
    assert_clean_error(
        &simbench(&["sweep", "--grid", grid.to_str().expect("utf8")]),
        "g.toml",
    );
}

#[test]
fn a_short_sweep_of_a_model_directory_reports_its_findings() {
    let dir = temp_dir("sweep-short");
    let grid = dir.join("g.toml");
    std::fs::write(&grid, "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.22]\nheights_cm = [5.6]\ntrials = 1\nseed = 0\nduration_s = 3.0\n").expect("write");
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/model");
    let out = dir.join("out");
    let s = json(&simbench(&[
        "sweep",
        "--grid",
        grid.to_str().expect("utf8"),
        "--methods",
        &format!("{model},motion-copy"),
        "--out",
        out.to_str().expect("utf8"),
        "--json",
    ]));
    // the findings are about the one network in the sweep, even when it is named by path
    assert_eq!(s["findings"]["network"], model, "{}", s["findings"]);
    assert!(s["findings"]["nn_overall_success"].is_number());
    // a trial shorter than the traces' usual 5–9 s window still gets its traces
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(
        report.contains(&format!("The network: `{model}`")),
        "{report}"
    );
    assert!(out.join("traces_theta_s1_motion-copy.png").is_file());
}

#[test]
fn motion_copying_replays_the_demonstrations_of_the_model_it_is_compared_with() {
    let dir = temp_dir("sweep-demos");
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/model");
    // the shipped model, but learned from another person: one who presses for the
    // count of erased cells (its config records that person's plan)
    let other = dir.join("other-model");
    std::fs::create_dir_all(&other).expect("mkdir");
    std::fs::copy(
        shipped.join("model.safetensors"),
        other.join("model.safetensors"),
    )
    .expect("weights");
    let mut config: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(shipped.join("config.json")).expect("config"),
    )
    .expect("json");
    config["dataset"]["scenario"]["plan"]["operator"]["perceived_progress"] = "erased-cells".into();
    std::fs::write(other.join("config.json"), config.to_string()).expect("write");
    let grid = dir.join("g.toml");
    std::fs::write(&grid, "task = \"erase\"\nmethods = [\"nn\"]\nfreqs_hz = [1.22]\nheights_cm = [5.6]\ntrials = 1\nseed = 0\nduration_s = 6.0\n").expect("write");
    let sweep = |methods: &str, name: &str| {
        let out = dir.join(name);
        let o = simbench(&[
            "sweep",
            "--grid",
            grid.to_str().expect("utf8"),
            "--methods",
            methods,
            "--out",
            out.to_str().expect("utf8"),
        ]);
        (o, out)
    };
    let copying_with = |model: &std::path::Path, name: &str| {
        let (o, out) = sweep(&format!("{},motion-copy", model.display()), name);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report = std::fs::read_to_string(out.join("report.md")).expect("report");
        // the shipped model is named as such, however its directory is written
        let whose = if model == shipped {
            "the shipped model (`nn`)".to_string()
        } else {
            format!("`{}`", model.display())
        };
        assert!(
            report.contains(&format!("of the person {whose} learned from")),
            "{report}"
        );
        let csv = std::fs::read_to_string(out.join("results.csv")).expect("results");
        let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
        let col = header
            .iter()
            .position(|h| *h == "mean_normal_force_n")
            .expect("force column");
        let row = csv
            .lines()
            .find(|l| l.contains(",motion-copy,"))
            .expect("motion-copy row");
        row.split(',')
            .nth(col)
            .expect("force")
            .parse::<f64>()
            .expect("f64")
    };
    let (with_shipped, with_other) = (copying_with(&shipped, "a"), copying_with(&other, "b"));
    // the two people press differently at 1.22 Hz, and so do their replays (0.35 N
    // against 0.50 N in the first 6 s)
    assert!(
        with_other > with_shipped + 0.05,
        "motion copying pressed {with_shipped} N with the shipped model's demonstrations, {with_other} N with the other's"
    );

    // a config whose recorded plan is corrupt is refused in one line
    config["dataset"]["scenario"]["plan"]["freqs_hz"] = "fast".into();
    std::fs::write(other.join("config.json"), config.to_string()).expect("write");
    let (o, _) = sweep("motion-copy", "c");
    // (motion copying alone replays the shipped model's demonstrations: still fine)
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (o, _) = sweep(&format!("{},motion-copy", other.display()), "d");
    assert_clean_error(&o, "dataset.scenario.plan");
}

/// Two runs into one output directory cannot both proceed: while one holds the
/// directory's lock, a second sweep into it fails at once, naming the directory, and
/// writes nothing there.
#[test]
fn a_second_run_into_a_locked_output_fails_at_once() {
    let dir = temp_dir("sweep-lock");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).expect("dir");
    let lock = std::fs::File::open(&out).expect("open the directory");
    lock.try_lock().expect("the test holds the lock");
    let o = out.to_str().expect("utf8");
    assert_clean_error(
        &simbench(&["sweep", "--trials", "1", "--out", o]),
        "another simbench run",
    );
    assert_eq!(std::fs::read_dir(&out).expect("read").count(), 0);
    drop(lock);
}
