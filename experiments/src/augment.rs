//! Demonstrations replayed at other speeds on the slave, kept as new teacher data where
//! they succeed, labelled by the frequency the slave actually ran at.
//!
//! The paper closes with this idea: an autonomous run whose measured frequency is taken
//! as its frequency command "can be regarded as new teacher data". Here the autonomous
//! run is a demonstration's master responses replayed on the slave alone with its time
//! axis rescaled to a target frequency, its velocities scaled alike (the consistent
//! rescaling, [`Velocities::Rescaled`]) and its torques as recorded. Unlike a rescaling
//! of the recorded data ([`policies::training_data::TimeScale`]), the slave's response
//! in such an episode is the one the loop really gives at that speed, with its phase lag
//! and its amplitude. A replay that does not succeed at its task (erased too little,
//! left the paper) is not kept. The episode's master columns are the replayed commands
//! (what the network learns to predict), its slave columns the slave's responses and
//! motor torques; the columns a replay does not have (the master's motor torques, the
//! operator's hand and privileged readings) are absent from its file.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use control::JointState;
use policies::baselines::{Replay, ReplaySource, Velocities};
use policies::dataset::{
    DatasetWriter, Episode, EpisodeEntry, Manifest, REPLAY_SOURCE, SOURCE_KEY,
};
use sim::{tasks, DeviceParams, EraseParams};

use crate::collect::{erase_extra, label_hz, on_threads, push_state};
use crate::observe::{Progress, TickObserver};
use crate::rigloop::{SlaveLoop, Tick};

/// Replays loop over whole cycles of the demonstration after this much of it \[s\].
const STEADY_FROM_S: f64 = 3.0;

/// Which replays to make.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayPlan {
    /// Frequencies to replay at \[Hz\].
    pub targets_hz: Vec<f64>,
    /// At each paper height and target, how many demonstrations to replay: those whose
    /// labels lie nearest the target.
    pub nearest: usize,
}

/// One replay to run: a demonstration and its target.
#[derive(Debug, Clone)]
struct Job {
    source: EpisodeEntry,
    target_hz: f64,
    file: String,
}

/// A replay that ran, kept or not.
#[derive(Debug, Clone)]
pub struct ReplayResult {
    /// Its manifest entry (`extra` holds `replay_of`, the target, the task's metrics).
    pub entry: EpisodeEntry,
    /// Whether it succeeded and was added to the dataset.
    pub kept: bool,
}

/// The replays of `plan` over the demonstrations in `data`: per height and target, the
/// `nearest` demonstrations by label, each target at least 2 % from the source's label
/// (a replay at its own speed adds nothing).
fn jobs(manifest: &Manifest, plan: &ReplayPlan) -> Vec<Job> {
    let person: Vec<&EpisodeEntry> = manifest
        .episodes
        .iter()
        .filter(|e| !e.is_replay())
        .collect();
    let mut heights: Vec<f64> = person.iter().map(|e| e.height_m).collect();
    heights.sort_by(f64::total_cmp);
    heights.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let mut out = Vec::new();
    for &h in &heights {
        for &target in &plan.targets_hz {
            let mut near: Vec<&&EpisodeEntry> = person
                .iter()
                .filter(|e| (e.height_m - h).abs() < 1e-9)
                .filter(|e| (target / e.label_freq_hz - 1.0).abs() >= 0.02)
                .collect();
            near.sort_by(|a, b| {
                (a.label_freq_hz - target)
                    .abs()
                    .total_cmp(&(b.label_freq_hz - target).abs())
                    .then_with(|| a.file.cmp(&b.file))
            });
            for e in near.into_iter().take(plan.nearest) {
                out.push(Job {
                    source: (*e).clone(),
                    target_hz: target,
                    file: String::new(),
                });
            }
        }
    }
    out
}

/// Records the slave's motor torques per tick (the rig's applied torques).
#[derive(Debug, Default)]
struct TorqueLog(Vec<[f64; 3]>);

impl<R: control::Rig> TickObserver<R> for TorqueLog {
    fn on_tick(&mut self, _: &R, tick: &Tick, _: Option<&JointState>) -> anyhow::Result<()> {
        self.0.push(tick.torque_nm.slave);
        Ok(())
    }
}

/// Runs one replay; returns its episode and entry.
fn replay(
    data: &Path,
    device: &DeviceParams,
    erase: &EraseParams,
    job: &Job,
) -> anyhow::Result<(Episode, EpisodeEntry)> {
    let src = &job.source;
    let ep = Manifest::read_episode(data, src)?;
    let master = crate::collect::arm_states(&ep, "master")?;
    let duration_s = ep.rows() as f64 * control::CONTROL_PERIOD_S;
    let mut driver = Replay::new(
        &master,
        ReplaySource::Master,
        Velocities::Rescaled,
        1.0 / control::CONTROL_PERIOD_S,
        src.label_freq_hz,
        job.target_hz,
        STEADY_FROM_S,
    )?;
    let mut params = erase.clone();
    params.paper_height_m = src.height_m;
    let rig = tasks::eraser_rig(device.clone(), &params, src.seed)?.without_master();
    let mut lp = SlaveLoop::new(rig)?;
    let mut torques = TorqueLog::default();
    let log = crate::trial::run(
        &mut lp,
        &mut driver,
        job.target_hz,
        duration_s,
        &mut torques,
    )?;
    let metrics = lp.rig.env().metrics();

    // the demonstrations' arm columns without the master's motor torques (no master)
    let names: Vec<String> = crate::collect::arm_columns()
        .into_iter()
        .map(|c| c.name)
        .filter(|n| !n.starts_with("master_torque_ref"))
        .collect();
    let mut out = Episode::with_columns(&names);
    let mut row = Vec::with_capacity(names.len());
    for (k, &t) in log.time_s.iter().enumerate() {
        row.clear();
        row.push(t);
        let m = driver.state_at_trial_time(t);
        push_state(&mut row, &m);
        push_state(&mut row, &log.slave[k]);
        row.extend_from_slice(&torques.0[k]);
        out.push_row(&row);
    }
    let theta_s1: Vec<f64> = log.slave.iter().map(|s| s.theta_rad[0]).collect();
    let label = label_hz(&theta_s1)?;
    let mut extra = erase_extra(&metrics);
    extra.insert(SOURCE_KEY.to_owned(), serde_json::json!(REPLAY_SOURCE));
    extra.insert("replay_of".to_owned(), serde_json::json!(src.file));
    extra.insert(
        "replay_of_label_hz".to_owned(),
        serde_json::json!(src.label_freq_hz),
    );
    Ok((
        out,
        EpisodeEntry {
            file: job.file.clone(),
            rows: log.time_s.len(),
            freq_cmd_hz: job.target_hz,
            height_m: src.height_m,
            seed: src.seed,
            label_freq_hz: label,
            extra,
        },
    ))
}

/// The manifest of the dataset in `data`, refused if it holds replays already (augment
/// the person's demonstrations, not a dataset made of them).
pub fn demonstrations(data: &Path) -> anyhow::Result<Manifest> {
    let manifest = Manifest::load(data)?;
    if manifest.episodes.iter().any(EpisodeEntry::is_replay) {
        anyhow::bail!(
            "{}: already holds replays; augment the person's demonstrations",
            data.display()
        );
    }
    Ok(manifest)
}

/// Writes to `out` the dataset in `data` with the replays of `plan` that succeed added
/// after its episodes (those are copied unchanged); `jobs` replays at a time. Returns
/// the new manifest and every replay's result, kept or not, in file order.
pub fn replay_augment(
    data: &Path,
    device: &DeviceParams,
    plan: &ReplayPlan,
    out: &Path,
    force: bool,
    jobs_at_once: usize,
    progress: &dyn Progress,
) -> anyhow::Result<(Manifest, Vec<ReplayResult>)> {
    let manifest = demonstrations(data)?;
    let erase: EraseParams = serde_json::from_value(manifest.scenario["erase"].clone())
        .with_context(|| {
            format!(
                "{}: its manifest's scenario.erase is not an erasing scenario",
                data.display()
            )
        })?;
    let mut jobs = jobs(&manifest, plan);
    let first = manifest.episodes.len();
    for (i, j) in jobs.iter_mut().enumerate() {
        j.file = format!("episode_{:03}.parquet", first + i);
    }
    let mut scenario = manifest.scenario.clone();
    scenario["replay_augment"] = serde_json::json!({
        "targets_hz": plan.targets_hz,
        "nearest": plan.nearest,
        "velocities": "rescaled",
    });
    let mut writer = DatasetWriter::create(
        out,
        Manifest {
            scenario,
            episodes: Vec::new(),
            ..manifest.clone()
        },
        force,
    )?;
    for e in &manifest.episodes {
        writer.add(&Manifest::read_episode(data, e)?, e.clone())?;
    }
    progress.start(jobs.len() as u64);
    let mut results = Vec::new();
    let mut done: BTreeMap<usize, anyhow::Result<(Episode, EpisodeEntry)>> = BTreeMap::new();
    let result = on_threads(
        &jobs,
        jobs_at_once,
        |job| {
            replay(data, device, &erase, job)
                .with_context(|| format!("replaying {} at {} Hz", job.source.file, job.target_hz))
        },
        |i, r| {
            done.insert(i, r);
            // in file order, so the dataset does not depend on the thread count
            while let Some(r) = done.remove(&results.len()) {
                let (ep, entry) = r?;
                let kept = entry.extra.get("success").and_then(|v| v.as_bool()) == Some(true);
                if kept {
                    writer.add(&ep, entry.clone())?;
                }
                results.push(ReplayResult { entry, kept });
            }
            progress.advance("");
            Ok(())
        },
    );
    progress.finish();
    result?;
    Ok((writer.manifest().clone(), results))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(file: &str, height_m: f64, label_freq_hz: f64) -> EpisodeEntry {
        EpisodeEntry {
            file: file.into(),
            rows: 1000,
            freq_cmd_hz: label_freq_hz,
            height_m,
            seed: 0,
            label_freq_hz,
            extra: Default::default(),
        }
    }

    #[test]
    fn each_height_and_target_replays_the_demonstrations_nearest_in_frequency() {
        let manifest = Manifest {
            format: String::new(),
            format_version: 0,
            software_version: String::new(),
            sample_rate_hz: 1000.0,
            schema: vec![],
            scenario: serde_json::Value::Null,
            episodes: vec![
                entry("a.parquet", 0.035, 0.61),
                entry("b.parquet", 0.035, 1.22),
                entry("c.parquet", 0.035, 1.83),
                entry("d.parquet", 0.066, 0.60),
                entry("e.parquet", 0.066, 1.84),
            ],
        };
        let plan = |targets_hz: Vec<f64>, nearest| ReplayPlan {
            targets_hz,
            nearest,
        };
        let picked = |p: &ReplayPlan| -> Vec<(String, f64)> {
            jobs(&manifest, p)
                .into_iter()
                .map(|j| (j.source.file, j.target_hz))
                .collect()
        };
        assert_eq!(
            picked(&plan(vec![0.5, 2.4], 1)),
            [
                ("a.parquet".into(), 0.5),
                ("c.parquet".into(), 2.4),
                ("d.parquet".into(), 0.5),
                ("e.parquet".into(), 2.4)
            ]
        );
        // two per height; a target within 2 % of a label does not replay that episode
        assert_eq!(
            picked(&plan(vec![1.85], 2)),
            [
                ("b.parquet".into(), 1.85),
                ("a.parquet".into(), 1.85),
                ("d.parquet".into(), 1.85)
            ]
        );
    }
}
