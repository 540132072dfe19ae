//! Synthetic datasets for the crate's tests.

use crate::dataset::{
    ColumnSpec, DatasetWriter, Episode, EpisodeEntry, Manifest, FORMAT, FORMAT_VERSION,
};
use crate::training_data::{MASTER, SLAVE};

fn names() -> Vec<String> {
    std::iter::once("time_s")
        .chain(SLAVE.iter().copied())
        .chain(MASTER.iter().copied())
        .map(str::to_owned)
        .collect()
}

/// An empty dataset directory named after the test, with the policy's columns.
pub fn writer(name: &str) -> (std::path::PathBuf, DatasetWriter) {
    let names = names();
    writer_with(name, &names.iter().map(String::as_str).collect::<Vec<_>>())
}

/// An empty dataset directory named after the test, with these columns.
pub fn writer_with(name: &str, columns: &[&str]) -> (std::path::PathBuf, DatasetWriter) {
    let dir = std::env::temp_dir().join(format!("simbench-td-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let manifest = Manifest {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        software_version: "test".into(),
        sample_rate_hz: 1000.0,
        schema: columns
            .iter()
            .map(|n| ColumnSpec {
                name: (*n).to_owned(),
                unit: "-".into(),
                description: String::new(),
            })
            .collect(),
        scenario: serde_json::Value::Null,
        episodes: vec![],
    };
    let w = DatasetWriter::create(&dir, manifest, false).expect("create");
    (dir.clone(), w)
}

/// Adds an episode of `rows` ticks whose slave swings at `freq_hz` and whose master
/// leads the slave by 60 ms (learnable from the slave's phase and the label).
pub fn add_swing(w: &mut DatasetWriter, index: usize, freq_hz: f64, rows: usize) {
    let mut ep = Episode::with_columns(&names());
    let w0 = std::f64::consts::TAU * freq_hz;
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let mut row = vec![t];
        let slave = |t: f64| -> Vec<f64> {
            (0..9)
                .map(|i| 0.3 * (w0 * t + 0.4 * i as f64).sin() + 0.05 * i as f64)
                .collect()
        };
        row.extend(slave(t));
        row.extend(slave(t + 0.06));
        ep.push_row(&row);
    }
    let entry = EpisodeEntry {
        file: format!("episode_{index:03}.parquet"),
        rows,
        freq_cmd_hz: freq_hz,
        height_m: 0.056,
        seed: index as u64,
        label_freq_hz: freq_hz,
        extra: Default::default(),
    };
    w.add(&ep, entry).expect("add");
}

/// A synthetic dataset whose master θ1 is the time itself, so "one step later" is
/// checkable exactly.
pub fn dataset(name: &str, rows: usize) -> std::path::PathBuf {
    let (dir, mut w) = writer(name);
    let mut ep = Episode::with_columns(&names());
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let mut row = vec![t];
        row.extend((0..9).map(|i| (t * (i + 1) as f64).sin()));
        row.extend((0..9).map(|i| if i == 0 { t } else { -(i as f64) }));
        ep.push_row(&row);
    }
    let entry = EpisodeEntry {
        file: "episode_000.parquet".into(),
        rows,
        freq_cmd_hz: 1.2,
        height_m: 0.056,
        seed: 0,
        label_freq_hz: 1.21,
        extra: Default::default(),
    };
    w.add(&ep, entry).expect("add");
    dir
}
