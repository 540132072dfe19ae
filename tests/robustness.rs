//! `scripts/robustness.sh`: the evaluation sweep once per perturbation of the world
//! (`simbench sweep --perturb`), as array tasks and on one machine, and its report.

use std::path::Path;
use std::process::Output;

use crate::util::{script, temp_dir, TINY_ERASE_GRID};

fn robustness(out: &Path, grid: &Path, task: Option<&str>, args: &[&str]) -> Output {
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    script(
        "robustness.sh",
        &[
            (
                "PERTURBATIONS",
                os("none eraser-friction=1.2,rotor-inertia=1.5"),
            ),
            ("OUT", out.as_os_str()),
            ("GRID", grid.as_os_str()),
            ("JOBS", os("1")),
        ],
        task,
        args,
    )
}

#[test]
fn each_perturbation_is_a_sweep_of_its_own_world_and_the_report_lists_them() {
    let dir = temp_dir("robustness");
    let grid = dir.join("g.toml");
    std::fs::write(&grid, TINY_ERASE_GRID).expect("grid");
    let out = dir.join("out");
    for k in ["0", "1"] {
        let o = robustness(&out, &grid, Some(k), &[]);
        assert!(
            o.status.success(),
            "task {k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let json = |k: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("run-{k}/sweep.json"))).expect("sweep.json"),
        )
        .expect("json")
    };
    // the unperturbed run's grid says nothing of a perturbation; the other keeps its factors
    assert!(json("0")["grid"].get("perturb").is_none(), "{}", json("0"));
    let p = &json("1")["grid"]["perturb"];
    assert_eq!(p["eraser-friction"].as_f64(), Some(1.2), "{p}");
    assert_eq!(p["rotor-inertia"].as_f64(), Some(1.5), "{p}");
    assert_eq!(p["joint-friction"].as_f64(), Some(1.0), "{p}");
    let report = std::fs::read_to_string(out.join("run-1/report.md")).expect("report");
    assert!(
        report.contains("**Perturbed world**: eraser-friction=1.2,rotor-inertia=1.5"),
        "{report}"
    );
    // the same trials, seeds and commands in another world move differently
    let results =
        |k: &str| std::fs::read_to_string(out.join(format!("run-{k}/results.csv"))).expect("csv");
    let (a, b) = (results("0"), results("1"));
    assert_eq!(a.lines().count(), b.lines().count());
    assert_ne!(a, b, "the perturbation changed nothing");
    let table = robustness(&out, &grid, None, &["report"]);
    assert!(table.status.success());
    let table = String::from_utf8_lossy(&table.stdout);
    assert!(
        table.contains("| none | ") && table.contains("| eraser-friction=1.2,rotor-inertia=1.5 | "),
        "{table}"
    );
    assert!(table.contains("2 runs: NN overall mean"), "{table}");
    // as sbatch runs it: a copy of the script in a spool directory, the checkout where
    // the job was submitted
    let spool = dir.join("spool");
    std::fs::create_dir_all(&spool).expect("spool");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let copy = spool.join("slurm_script");
    std::fs::copy(root.join("scripts/robustness.sh"), &copy).expect("copy");
    let o = std::process::Command::new("bash")
        .arg(&copy)
        .current_dir(root)
        .env("SIMBENCH", env!("CARGO_BIN_EXE_simbench"))
        .env("SLURM_SUBMIT_DIR", root)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("PERTURBATIONS", "none joint-friction=1.5")
        .env("OUT", dir.join("out-sbatch"))
        .env("GRID", &grid)
        .env("JOBS", "1")
        .output()
        .expect("the spool copy runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("out-sbatch/run-1/summary.json").is_file());
    let beyond = robustness(&out, &grid, Some("2"), &[]);
    assert_eq!(beyond.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&beyond.stderr).contains("SLURM_ARRAY_TASK_ID=2"));
}
