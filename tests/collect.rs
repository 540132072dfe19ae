use policies::dataset::{Episode, Manifest};

use crate::util::{assert_clean_error, json, simbench, temp_dir};

fn collect(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["collect", "--out", dir.to_str().expect("utf8")];
    args.extend_from_slice(extra);
    simbench(&args)
}

/// One statistic of `simbench plot dataset DIR --json` for the episodes at `height_m`,
/// in the manifest's order (ascending frequency). `collect` drew DIR/plots already:
/// drawing them again takes `--force`.
fn dataset_stat(dir: &std::path::Path, height_m: f64, key: &str) -> Vec<f64> {
    let stats = json(&simbench(&[
        "plot",
        "dataset",
        dir.to_str().expect("utf8"),
        "--json",
        "--force",
    ]));
    stats
        .as_array()
        .expect("array")
        .iter()
        .filter(|s| (s["height_m"].as_f64().expect("h") - height_m).abs() < 1e-6)
        .map(|s| s[key].as_f64().unwrap_or_else(|| panic!("{key}")))
        .collect()
}

#[test]
fn a_small_collection_writes_readable_labelled_episodes_deterministically() {
    let root = temp_dir("collect-small");
    let (a, b) = (root.join("a"), root.join("b"));
    let spec = [
        "--freqs",
        "0.85,1.47",
        "--heights",
        "4.7",
        "--duration-s",
        "6",
        "--seed",
        "3",
    ];
    for dir in [&a, &b] {
        let out = collect(dir, &spec);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let m = Manifest::load(&a).expect("manifest");
    assert_eq!(m.episodes.len(), 2);
    assert_eq!(m.sample_rate_hz, 1000.0);
    assert!(m
        .schema
        .iter()
        .any(|c| c.name == "slave_theta1_rad" && c.unit == "rad"));
    for e in &m.episodes {
        let ep = Episode::read(&a.join(&e.file)).expect("episode");
        assert_eq!(ep.rows(), 6000);
        assert_eq!(ep.names.len(), m.schema.len());
        // the label is the FFT peak of θ_s1: the person kept the metronome's beat
        assert!(
            (e.label_freq_hz / e.freq_cmd_hz - 1.0).abs() < 0.03,
            "{} Hz labelled {}",
            e.freq_cmd_hz,
            e.label_freq_hz
        );
        assert_eq!((e.height_m * 1000.0).round(), 47.0);
        // same seed, same data, bit for bit
        assert_eq!(Episode::read(&b.join(&e.file)).expect("episode b"), ep);
    }
    // an existing dataset is kept unless --force
    let before = std::fs::read(a.join("episode_000.parquet")).expect("file");
    assert_clean_error(&collect(&a, &spec), "--force");
    assert_eq!(
        std::fs::read(a.join("episode_000.parquet")).expect("file"),
        before
    );
    let forced = collect(
        &a,
        &[
            "--freqs",
            "1.1",
            "--heights",
            "5.6",
            "--duration-s",
            "3",
            "--force",
        ],
    );
    assert!(forced.status.success());
    assert_eq!(Manifest::load(&a).expect("manifest").episodes.len(), 1);
}

#[test]
fn pandas_reads_the_dataset_without_our_code() {
    let have_pyarrow = std::process::Command::new("python3")
        .args(["-c", "import pyarrow, pandas"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_pyarrow {
        assert!(
            std::env::var_os("SIMBENCH_REQUIRE_PYARROW").is_none(),
            "pyarrow is required here (.ci/run installs it)"
        );
        eprintln!("skipped: python3 with pyarrow and pandas is not installed");
        return;
    }
    let dir = temp_dir("collect-pandas").join("d");
    assert!(collect(
        &dir,
        &["--freqs", "1.22", "--heights", "5.6", "--duration-s", "3"]
    )
    .status
    .success());
    let script = format!(
        "import json, pandas as pd\nm = json.load(open('{d}/manifest.json'))\ne = m['episodes'][0]\n\
         df = pd.read_parquet('{d}/' + e['file'])\nassert len(df) == e['rows'] == 3000, len(df)\n\
         assert list(df.columns) == [c['name'] for c in m['schema']]\n\
         print(round(float(df['time_s'].iloc[-1]), 3), round(float(df['slave_theta1_rad'].abs().max()), 3))\n",
        d = dir.display()
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let mut it = text
        .split_whitespace()
        .map(|x| x.parse::<f64>().expect("number"));
    assert_eq!(it.next(), Some(3.0));
    assert!(it.next().expect("amplitude") > 0.1, "the slave stroked");
}

#[test]
fn the_default_demonstrations_keep_the_stroke_and_the_beat_and_show_figs_4_and_5() {
    // the paper's set: 7 frequencies × 3 heights × 15 s (about 2 s of wall time)
    let dir = temp_dir("collect-default").join("d");
    let out = collect(&dir, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = Manifest::load(&dir).expect("manifest");
    assert_eq!(m.episodes.len(), 21);
    for e in &m.episodes {
        assert!(
            (e.label_freq_hz / e.freq_cmd_hz - 1.0).abs() < 0.03,
            "{} Hz labelled {}",
            e.freq_cmd_hz,
            e.label_freq_hz
        );
        assert_eq!(
            e.extra["success"], true,
            "demonstration {} failed: {:?}",
            e.file, e.extra
        );
    }
    // the person presses harder at the slowest strokes than at the fastest (§I: "the
    // eraser is actively pressed against the paper surface during low-speed operation")
    for h in [0.035, 0.056, 0.066] {
        let press = |f: f64| {
            m.episodes
                .iter()
                .find(|e| (e.height_m - h).abs() < 1e-6 && (e.freq_cmd_hz - f).abs() < 1e-9)
                .and_then(|e| e.extra["mean_normal_force_n"].as_f64())
                .expect("mean normal force")
        };
        assert!(
            press(0.61) > press(1.83),
            "at {h} m: {} N at 0.61 Hz, {} N at 1.83 Hz",
            press(0.61),
            press(1.83)
        );
    }
    // Fig. 4: the slave's stroke amplitude is almost the same at every frequency
    let amps = dataset_stat(&dir, 0.056, "theta1_amplitude_rad");
    let (lo, hi) = amps
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &a| (l.min(a), h.max(a)));
    assert!(hi / lo < 1.15, "θs1 amplitudes at 5.6 cm: {amps:?}");
    // Fig. 5: the torque at the stroke frequency is greatest at the fastest strokes
    // (inertia) and falls towards the slower ones, but the slowest need somewhat more
    // than the next (the person presses harder and the Stribeck rise of friction)
    let tau = dataset_stat(&dir, 0.056, "tau1_fundamental_nm");
    assert_eq!(tau.len(), 7);
    let fastest = tau[tau.len() - 1];
    assert!(
        tau[..tau.len() - 1].iter().all(|&t| t < fastest),
        "τs1 fundamentals at 5.6 cm, 0.61–1.83 Hz: {tau:?}: the fastest is not the greatest"
    );
    assert!(
        tau[0] > tau[1],
        "τs1 fundamental at 0.61 Hz {} vs 0.85 Hz {}",
        tau[0],
        tau[1]
    );
    for plot in ["theta_s1", "tau_s1", "tau_s1_amplitude"] {
        assert!(dir.join(format!("plots/{plot}.png")).exists(), "{plot}.png");
    }
    // the paper's training set: 15 000 ms / 20 ms × 21 trials × 20 augmentations ≈ 315 000
    let seqs = policies::training_data::augmented_sequences(&dir).expect("training data");
    assert_eq!(seqs.len(), 21 * 20);
    let samples: usize = seqs.iter().map(|s| s.inputs.len()).sum();
    assert_eq!(samples, 21 * 20 * 749);
}

#[test]
fn the_shipped_models_demonstrations_are_collected_again_byte_for_byte() {
    // the default plan (scenarios/collect.toml), whose demonstrations the shipped model
    // learned from
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("collect-shipped").join("d");
    let out = collect(&dir, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let config = policies::model::load_config(&root.join("assets/model")).expect("config");
    assert_eq!(
        policies::dataset::fingerprint(&dir).expect("fingerprint"),
        config.dataset.fingerprint,
        "the default plan no longer writes the shipped model's training data (its manifest \
         names the software version: a version bump changes it too)"
    );
}

#[test]
fn the_person_who_presses_for_the_count_overshoots_and_eases_off() {
    // scenarios/collect-erased-cells.toml: the default plan with the person who presses
    // for the count of erased cells
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("collect-erased-cells").join("d");
    let plan = root.join("scenarios/collect-erased-cells.toml");
    let out = collect(&dir, &["--scenario", plan.to_str().expect("utf8")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // this person overshoots the press for the count (0.6–0.8 N) and eases off once the
    // line is gone, so their torque does not grow towards the fastest strokes (docs/demonstrations.md)
    let tau = dataset_stat(&dir, 0.056, "tau1_fundamental_nm");
    assert!(
        tau[2] > tau[6],
        "τs1 fundamentals at 5.6 cm: {tau:?}: the 1.10 Hz overshoot is gone"
    );
    // their peak torque is greater at the slowest strokes than at the next
    let peak = dataset_stat(&dir, 0.056, "tau1_amplitude_nm");
    assert!(
        peak[0] > peak[1],
        "τs1 half range at 0.61 Hz {} vs 0.85 Hz {}",
        peak[0],
        peak[1]
    );
}

#[test]
fn collect_rejects_bad_input_with_one_line() {
    let dir = temp_dir("collect-bad").join("d");
    assert_clean_error(&collect(&dir, &["--freqs", "1.2,0"]), "--freqs");
    assert_clean_error(&collect(&dir, &["--freqs", "-1"]), "-1");
    assert_clean_error(&collect(&dir, &["--heights", "12"]), "12 cm");
    assert_clean_error(
        &collect(
            std::path::Path::new("/proc/simbench-cannot-write"),
            &["--duration-s", "1"],
        ),
        "/proc/simbench-cannot-write",
    );
    assert!(!dir.exists(), "nothing written for rejected input");
}

#[test]
fn replaying_master_responses_reproduces_the_demonstration_and_slave_responses_fall_short() {
    let out = temp_dir("replay");
    let v = json(&simbench(&[
        "replay",
        "--json",
        "--out",
        out.to_str().expect("utf8"),
    ]));
    let a = &v["master_replay"];
    let b = &v["slave_replay"];
    let (ra, la) = (
        a["amplitude_ratio"].as_f64().expect("ratio"),
        a["phase_lag_deg"].as_f64().expect("lag"),
    );
    let (rb, lb) = (
        b["amplitude_ratio"].as_f64().expect("ratio"),
        b["phase_lag_deg"].as_f64().expect("lag"),
    );
    assert!(
        (ra - 1.0).abs() < 0.03 && la.abs() < 3.0,
        "(a) ×{ra}, {la}°"
    );
    assert!(rb < 0.9 && lb > 20.0, "(b) ×{rb}, {lb}°");
    assert!(out.join("replay_theta_s1.png").exists() && out.join("replay_tau_s1.png").exists());
}

/// `augment` replays the demonstrations on the slave faster: the replays keep the
/// master's rescaled strokes as their master columns, the slave's real response (with
/// the loop's roll-off) as their slave columns, and the measured frequency as the label;
/// the person's episodes are copied byte for byte.
#[test]
fn augment_adds_replays_labelled_by_the_frequency_the_slave_ran_at() {
    let root = temp_dir("augment");
    let (demos, aug) = (root.join("demos"), root.join("aug"));
    let out = collect(
        &demos,
        &[
            "--freqs",
            "1.22,1.83",
            "--heights",
            "5.6",
            "--duration-s",
            "8",
            "--seed",
            "4",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = |p: &std::path::Path| p.to_str().expect("utf8").to_owned();
    let augment = |extra: &[&str]| {
        let (d, o) = (path(&demos), path(&aug));
        let mut args = vec!["augment", "--data", &d, "--out", &o];
        args.extend_from_slice(extra);
        simbench(&args)
    };
    let out = augment(&["--targets-hz", "2.3", "--jobs", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("1 of 1 replays kept"), "{stdout}");

    let (m0, m) = (
        Manifest::load(&demos).expect("demos"),
        Manifest::load(&aug).expect("augmented"),
    );
    assert_eq!(m.episodes.len(), 3);
    assert_eq!(m.episodes[..2], m0.episodes[..]);
    for e in &m0.episodes {
        assert_eq!(
            std::fs::read(demos.join(&e.file)).expect("demo"),
            std::fs::read(aug.join(&e.file)).expect("copy"),
            "{}",
            e.file
        );
        assert!(!e.is_replay());
    }
    let r = &m.episodes[2];
    assert!(r.is_replay());
    // the nearest demonstration to 2.3 Hz is the 1.83 Hz one
    let src = &m0.episodes[1];
    assert_eq!(r.extra["replay_of"], serde_json::json!(src.file));
    assert_eq!(r.freq_cmd_hz, 2.3);
    assert!(
        (r.label_freq_hz / 2.3 - 1.0).abs() < 0.03,
        "label {}",
        r.label_freq_hz
    );
    assert_eq!(r.extra["success"], serde_json::json!(true));
    assert_eq!(
        m.demonstrated_label_range_hz(),
        m0.demonstrated_label_range_hz()
    );

    let rep = Manifest::read_episode(&aug, r).expect("replay");
    let demo = Manifest::read_episode(&demos, src).expect("source");
    assert!(rep.column("master_torque_ref1_nm").is_none());
    assert!(rep.column("hand_force_x_n").is_none());
    let col = |ep: &Episode, c: &str| ep.column(c).expect(c).to_vec();
    // the master columns: the source's master, its time axis scaled by 2.3 / label (within
    // the first pass, before playback loops), its velocities scaled alike
    let scale = 2.3 / src.label_freq_hz;
    let (t, th, om) = (
        col(&rep, "time_s"),
        col(&rep, "master_theta1_rad"),
        col(&rep, "master_omega1_rad_s"),
    );
    let (th0, om0) = (
        col(&demo, "master_theta1_rad"),
        col(&demo, "master_omega1_rad_s"),
    );
    let lerp = |c: &[f64], s: f64| {
        let x = s * 1000.0;
        let k = x.floor() as usize;
        c[k] + (x - k as f64) * (c[k + 1] - c[k])
    };
    for k in (0..4000).step_by(97) {
        let s = t[k] * scale;
        assert!((th[k] - lerp(&th0, s)).abs() < 1e-9, "θ at row {k}");
        assert!((om[k] - scale * lerp(&om0, s)).abs() < 1e-9, "θ̇ at row {k}");
    }
    // the slave's response is the loop's at 2.3 Hz: a smaller stroke than it made at
    // 1.83 Hz for the same master stroke (the roll-off toward the bandwidth)
    let ratio = |ep: &Episode| {
        let pp = |c: &str| {
            let v = &col(ep, c)[3000..];
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        pp("slave_theta1_rad") / pp("master_theta1_rad")
    };
    assert!(
        ratio(&rep) < 0.95 * ratio(&demo),
        "{} {}",
        ratio(&rep),
        ratio(&demo)
    );

    // a dataset that holds replays already is refused, and so are bad targets
    let again = simbench(&[
        "augment",
        "--data",
        &path(&aug),
        "--out",
        &path(&root.join("x")),
    ]);
    assert_clean_error(&again, "already holds replays");
    assert!(!root.join("x").exists(), "a refused run claimed its --out");
    assert_clean_error(&augment(&["--targets-hz", "0", "--force"]), "--targets-hz");
    assert_clean_error(&augment(&["--nearest", "0", "--force"]), "--nearest 0");
}
