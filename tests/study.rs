//! `scripts/study.sh`, the multi-seed study, run as a SLURM array would run it: one
//! task per seed with `SLURM_ARRAY_TASK_ID` set, then the report.

use std::path::Path;
use std::process::Output;

use crate::util::{script, temp_dir, TINY_ERASE_GRID};

fn study(out: &Path, grid: &Path, task: Option<&str>, args: &[&str]) -> Output {
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    script(
        "study.sh",
        &[
            ("SEEDS", os("3 4")),
            ("OUT", out.as_os_str()),
            ("EPOCHS", os("2")),
            ("CHECKPOINT_EVERY", os("1")),
            ("ENSEMBLE", os("2")),
            ("SELECT_GRID", grid.as_os_str()),
            ("SWEEP_GRID", grid.as_os_str()),
            ("JOBS", os("1")),
        ],
        task,
        args,
    )
}

#[test]
fn the_study_runs_as_array_tasks_one_seed_each_and_reports_them() {
    let dir = temp_dir("study");
    let grid = dir.join("g.toml");
    std::fs::write(&grid, TINY_ERASE_GRID).expect("grid");
    let out = dir.join("out");
    for k in ["0", "1"] {
        let o = study(&out, &grid, Some(k), &[]);
        assert!(
            o.status.success(),
            "task {k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // each task trained its own seed on the one collection
    for s in ["3", "4"] {
        let sweep = out.join(format!("seed-{s}/sweep/summary.json"));
        assert!(sweep.is_file(), "no {}", sweep.display());
        let config: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("seed-{s}/model/config.json")))
                .expect("config"),
        )
        .expect("json");
        assert_eq!(
            config["training"]["seed"].as_u64(),
            s.parse().ok(),
            "{config}"
        );
    }
    assert_ne!(
        std::fs::read(out.join("seed-3/model/model.safetensors")).expect("weights"),
        std::fs::read(out.join("seed-4/model/model.safetensors")).expect("weights"),
        "two seeds, one model"
    );
    let report = study(&out, &grid, None, &["report"]);
    assert!(report.status.success());
    let table = String::from_utf8_lossy(&report.stdout);
    assert!(
        table.contains("| 3 | ") && table.contains("| 4 | "),
        "{table}"
    );
    assert!(table.contains("2 seeds: NN overall mean"), "{table}");
    // a task beyond the seeds is refused
    let beyond = study(&out, &grid, Some("2"), &[]);
    assert_eq!(beyond.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&beyond.stderr).contains("SLURM_ARRAY_TASK_ID=2"));
}
