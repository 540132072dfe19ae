//! Success-rate sweeps: the reduced sweep CI runs, and the paper's qualitative findings
//! on it; shards and their merge; bad input.

use crate::util::{assert_clean_error, json, simbench, temp_dir};

#[test]
fn the_reduced_sweep_shows_the_papers_findings_and_repeats_exactly() {
    let dir = temp_dir("sweep");
    let out = dir.join("a");
    let o = out.to_str().expect("utf8");
    // 15 commands × 5 heights × 1 trial × {nn, motion-copy}, plus the extrapolation
    let s = json(&simbench(&["sweep", "--trials", "1", "--out", o, "--json"]));
    let nn = &s["methods"]["nn"];
    let mc = &s["methods"]["motion-copy"];
    let rate = |v: &serde_json::Value| v["rate"].as_f64().expect("rate");
    let heights = nn["by_height"].as_object().expect("heights");
    assert_eq!(heights.len(), 5);
    for (h, r) in heights {
        let m = &mc["by_height"][h];
        assert!(
            rate(r) >= rate(m),
            "at {h} cm the NN succeeded {} vs motion copying {}",
            rate(r),
            rate(m)
        );
    }
    let overall = rate(&nn["overall"]);
    assert!(overall >= 0.9, "NN overall success {overall}");
    let err = nn["max_rel_freq_error_in_range"]
        .as_f64()
        .expect("freq error");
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
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // same seed, same results
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("csv");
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
    // one shard alone is not a whole sweep
    assert_clean_error(
        &simbench(&["merge", "--out", merged.to_str().expect("utf8"), &shards[0]]),
        "missing",
    );
}

#[test]
fn bad_sweep_input_gets_one_clear_line() {
    assert_clean_error(&simbench(&["sweep", "--shard", "3/2"]), "--shard 3/2");
    assert_clean_error(&simbench(&["sweep", "--shard", "x"]), "--shard x");
    assert_clean_error(&simbench(&["sweep", "--methods", "telepathy"]), "telepathy");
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
