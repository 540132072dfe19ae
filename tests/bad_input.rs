use crate::util::{assert_clean_error, simbench, temp_dir};

#[test]
fn bode_rejects_bad_arguments_with_one_clear_line() {
    assert_clean_error(&simbench(&["bode", "--joint", "4"]), "--joint 4");
    assert_clean_error(&simbench(&["bode", "--joint", "0"]), "--joint 0");
    assert_clean_error(&simbench(&["bode", "--amplitude-rad", "-0.1"]), "-0.1");
    assert_clean_error(
        &simbench(&["bode", "--amplitude-rad", "0"]),
        "--amplitude-rad 0",
    );
    assert_clean_error(
        &simbench(&["bode", "--f-min-hz", "5", "--f-max-hz", "2"]),
        "inverted",
    );
    assert_clean_error(
        &simbench(&["bode", "--f-min-hz", "2", "--f-max-hz", "2"]),
        "empty",
    );
    assert_clean_error(&simbench(&["bode", "--f-min-hz", "0"]), "--f-min-hz 0");
}

#[test]
fn a_malformed_device_file_or_urdf_is_named() {
    let dir = temp_dir("bad-device");
    let shipped =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/touch.toml"))
            .expect("toml");
    let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/touch.urdf"))
        .expect("urdf");
    let device = dir.join("touch.toml");
    let out_dir = dir.join("out");
    let run = |device: &std::path::Path| {
        simbench(&[
            "bode",
            "--device",
            device.to_str().expect("utf8"),
            "--out",
            out_dir.to_str().expect("utf8"),
        ])
    };

    std::fs::write(&device, "this is [not toml").expect("write");
    assert_clean_error(&run(&device), "malformed device file");

    std::fs::write(
        &device,
        shipped.replace("actuation_delay_ticks = 2", "actuation_delay_ticks = 2000"),
    )
    .expect("write");
    assert_clean_error(&run(&device), "motor.actuation_delay_ticks");

    std::fs::write(&device, &shipped).expect("write");
    std::fs::write(dir.join("touch.urdf"), "<robot name=\"x\"><link name=").expect("write");
    assert_clean_error(&run(&device), "bad URDF");

    std::fs::write(
        dir.join("touch.urdf"),
        urdf.replace("name=\"joint3\"", "name=\"elbow\""),
    )
    .expect("write");
    assert_clean_error(&run(&device), "joint3");

    assert_clean_error(&run(&dir.join("missing.toml")), "missing.toml");
}

#[test]
fn teleop_rejects_an_impossible_force() {
    assert_clean_error(
        &simbench(&["teleop", "--press-force-n", "10"]),
        "--press-force-n 10",
    );
}

#[test]
fn a_usage_error_is_one_line_too() {
    let out = simbench(&["bode", "--amplitude-rad", "abc"]);
    assert_clean_error(&out, "abc");
    assert_eq!(out.status.code(), Some(2));
    assert_clean_error(&simbench(&["erase-everything"]), "erase-everything");
}
