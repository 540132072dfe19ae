use crate::util::{json, simbench, temp_dir};

#[test]
fn joint_1_bandwidth_at_the_stroke_amplitude_is_the_papers_2_3_hz() {
    let dir = temp_dir("bode");
    let out = simbench(&[
        "bode",
        "--joint",
        "1",
        "--json",
        "--out",
        dir.to_str().expect("utf8"),
    ]);
    let v = json(&out);
    let bw = v["bandwidth_hz"].as_f64().expect("bandwidth_hz");
    assert!(
        (2.1..=2.5).contains(&bw),
        "bandwidth {bw} Hz, paper ≈ 2.3 Hz"
    );
    let points = v["points"].as_array().expect("points");
    assert!(points.len() >= 10);
    // Well below the bandwidth the joint follows its command: |gain| < 1 dB, small lag.
    let first = &points[0];
    assert!(first["freq_hz"].as_f64().expect("f") <= 0.6);
    assert!(first["gain_db"].as_f64().expect("g").abs() < 1.0, "{first}");
    assert!(first["phase_deg"].as_f64().expect("p") > -10.0, "{first}");
    // Far above it the response has rolled off by more than 10 dB and lags by > 60°.
    let last = points.last().expect("last");
    assert!(last["gain_db"].as_f64().expect("g") < -10.0, "{last}");
    assert!(last["phase_deg"].as_f64().expect("p") < -60.0, "{last}");
    for f in ["bode.png", "bode.svg", "bode.json"] {
        let meta = std::fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} written"));
        assert!(meta.len() > 1000, "{f} is {} bytes", meta.len());
    }
}

#[test]
fn the_bandwidth_falls_with_the_stroke_amplitude_because_the_torque_saturates() {
    let bw = |amp: &str| {
        let dir = temp_dir(&format!("bode-amp-{amp}"));
        let out = simbench(&[
            "bode",
            "--amplitude-rad",
            amp,
            "--f-min-hz",
            "1",
            "--f-max-hz",
            "6",
            "--points",
            "16",
            "--json",
            "--out",
            dir.to_str().expect("utf8"),
        ]);
        json(&out)["bandwidth_hz"].as_f64().expect("bandwidth")
    };
    let (small, large) = (bw("0.05"), bw("0.3"));
    assert!(
        small > large + 0.5,
        "0.05 rad: {small} Hz, 0.3 rad: {large} Hz"
    );
}

#[test]
fn same_seed_gives_the_same_response() {
    let run = || {
        let dir = temp_dir("bode-seed");
        let out = simbench(&[
            "bode",
            "--points",
            "3",
            "--f-min-hz",
            "1",
            "--f-max-hz",
            "3",
            "--seed",
            "5",
            "--json",
            "--out",
            dir.to_str().expect("utf8"),
        ]);
        json(&out)["points"].clone()
    };
    assert_eq!(run(), run());
}
