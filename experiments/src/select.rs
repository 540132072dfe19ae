//! Choose among a training run's snapshots by how they behave in
//! closed loop, not by their loss.
//!
//! A lower validation loss does not mean a better controller: an autonomous run feeds
//! the network its own consequences, and small errors compound (the shipped run's
//! epoch-550 model erased at 4.7 cm where its final model, with a lower loss, did
//! not). Every snapshot runs the trials of a *validation* grid
//! (`scenarios/select-erase.toml`: heights, frequencies and seeds disjoint from the
//! evaluation grid `sweep-erase.toml`, so choosing on it does not tune to the test).
//! A trial counts when it succeeds *at the commanded speed*: erased and within
//! [`ON_BEAT_TOLERANCE`] of the frequency command — a model that erases at a pace of its
//! own is not the variable-speed policy the method is for (an early snapshot can erase
//! 14 of 14 validation trials at 1.1–1.7 Hz whatever it is told). The best has the most
//! such trials, then the most successes, then the highest mean erased fraction, then
//! the lower validation loss.
//!
//! Even so, one snapshot's closed-loop behaviour changes from snapshot to snapshot far
//! more than its loss does; `select --ensemble K` joins the K best into one model whose
//! policy averages their predictions ([`policies::model::save_ensemble`]), which is
//! steadier on average (docs/evaluation.md: over seven runs the five best erased
//! 57–100 % of the evaluation sweep, 85.2 % on average, their best single snapshots
//! 56–88 %, 78.0 % on average; in one run of the seven the ensemble did worse).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde::Serialize;
use sim::DeviceParams;

use crate::sweep::{self, SweepGrid, TrialRow};

/// A trial runs at the commanded speed when its measured frequency is within this
/// fraction of the command (the criterion for the demonstrations' range).
pub const ON_BEAT_TOLERANCE: f64 = 0.10;

/// One candidate's closed-loop record on the validation grid.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// The model directory.
    pub model: PathBuf,
    /// Epochs it was trained for.
    pub epoch: usize,
    /// Its final training loss (normalised MSE).
    pub train_loss: f64,
    /// Its validation loss, if the run held data out.
    pub val_loss: Option<f64>,
    /// Successful trials at the commanded speed (within [`ON_BEAT_TOLERANCE`]).
    pub on_beat: usize,
    /// Successful trials.
    pub successes: usize,
    /// Trials run.
    pub trials: usize,
    /// Mean erased fraction over the trials.
    pub mean_erased_fraction: f64,
}

/// The model directories to choose from: `dir/snapshots/*` for a training run's
/// directory (and the run's final model), or every model directory directly in `dir`.
pub fn candidates(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let snaps = dir.join("snapshots");
    let root = if snaps.is_dir() {
        snaps
    } else {
        dir.to_path_buf()
    };
    let mut out: Vec<PathBuf> = std::fs::read_dir(&root)
        .with_context(|| format!("cannot read {}", root.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(policies::model::CONFIG_FILE).is_file())
        .collect();
    out.sort();
    if out.is_empty() {
        bail!(
            "{}: no model directories (with {}) found; expected a training run's output (with snapshots/) or a directory of models",
            dir.display(),
            policies::model::CONFIG_FILE
        );
    }
    Ok(out)
}

/// Runs `grid` (its methods replaced by the candidates) and ranks the candidates, best
/// first. Results go to `out` (`results.csv` and `sweep.json`, as a sweep's).
pub fn run(
    grid: &SweepGrid,
    models: &[PathBuf],
    device: &DeviceParams,
    jobs: usize,
    out: &Path,
    progress: &dyn crate::observe::Progress,
) -> anyhow::Result<Vec<Candidate>> {
    let mut methods = Vec::with_capacity(models.len());
    for m in models {
        let s = m
            .to_str()
            .with_context(|| format!("{}: the path is not UTF-8", m.display()))?;
        if s.contains(',') {
            bail!("{s}: a model path may not contain a comma");
        }
        methods.push(s.to_string());
    }
    let grid = SweepGrid {
        methods,
        ..grid.clone()
    };
    grid.validate()?;
    let rows = sweep::run(&grid, device, None, jobs, out, progress)?;
    let mut ranked = Vec::with_capacity(models.len());
    for (m, name) in models.iter().zip(&grid.methods) {
        let (_, cfg) = policies::model::load_members(m)
            .with_context(|| format!("{}: loading the model", m.display()))?;
        let mine: Vec<&TrialRow> = rows.iter().filter(|r| &r.method == name).collect();
        let n = mine.len();
        ranked.push(Candidate {
            model: m.clone(),
            epoch: cfg.training.epochs,
            train_loss: cfg.training.final_train_loss,
            val_loss: cfg.training.final_val_loss,
            on_beat: mine
                .iter()
                .filter(|r| {
                    r.success && (r.peak_freq_hz / r.freq_cmd_hz - 1.0).abs() <= ON_BEAT_TOLERANCE
                })
                .count(),
            successes: mine.iter().filter(|r| r.success).count(),
            trials: n,
            mean_erased_fraction: mine.iter().map(|r| r.erased_fraction).sum::<f64>()
                / n.max(1) as f64,
        });
    }
    ranked.sort_by(|a, b| {
        b.on_beat
            .cmp(&a.on_beat)
            .then(b.successes.cmp(&a.successes))
            .then(b.mean_erased_fraction.total_cmp(&a.mean_erased_fraction))
            .then(
                a.val_loss
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&b.val_loss.unwrap_or(f64::INFINITY)),
            )
    });
    write_csv(&out.join("select.csv"), &ranked)?;
    Ok(ranked)
}

fn write_csv(path: &Path, ranked: &[Candidate]) -> anyhow::Result<()> {
    let mut text = String::from(
        "rank,model,epoch,train_loss,val_loss,on_beat,successes,trials,mean_erased_fraction\n",
    );
    for (i, c) in ranked.iter().enumerate() {
        text += &format!(
            "{},{},{},{:.6e},{},{},{},{},{:.4}\n",
            i + 1,
            c.model.display(),
            c.epoch,
            c.train_loss,
            c.val_loss.map(|v| format!("{v:.6e}")).unwrap_or_default(),
            c.on_beat,
            c.successes,
            c.trials,
            c.mean_erased_fraction
        );
    }
    let partial = path.with_extension("csv.partial");
    std::fs::write(&partial, text).with_context(|| format!("cannot write {}", path.display()))?;
    std::fs::rename(&partial, path).with_context(|| format!("cannot write {}", path.display()))
}

/// The ranking as a table, best first.
pub fn table(ranked: &[Candidate]) -> String {
    let mut s = format!(
        "{:>4} {:>6} {:>11} {:>11} {:>9} {:>9} {:>8}  model\n",
        "rank", "epoch", "train loss", "val loss", "on beat", "success", "erased"
    );
    for (i, c) in ranked.iter().enumerate() {
        s += &format!(
            "{:>4} {:>6} {:>11.3e} {:>11} {:>4}/{:<4} {:>4}/{:<4} {:>8.3}  {}\n",
            i + 1,
            c.epoch,
            c.train_loss,
            c.val_loss.map(|v| format!("{v:.3e}")).unwrap_or("-".into()),
            c.on_beat,
            c.trials,
            c.successes,
            c.trials,
            c.mean_erased_fraction,
            c.model.display()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::scenarios_dir;

    /// A validation grid: loaded, with its commands, heights and trial seeds checked
    /// against the evaluation grid's (so choosing on it does not tune to the test).
    fn disjoint_from_the_evaluation(file: &str) -> SweepGrid {
        let val = SweepGrid::load(&scenarios_dir().join(file)).expect("a shipped scenario");
        let eval =
            SweepGrid::load(&scenarios_dir().join("sweep-erase.toml")).expect("a shipped scenario");
        let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
        let mut eval_freqs = eval.freqs_hz.clone();
        let mut eval_heights = eval.heights_cm.clone();
        if let Some(x) = &eval.extrapolation {
            eval_freqs.extend(&x.freqs_hz);
            eval_heights.push(x.height_cm);
        }
        for f in &val.freqs_hz {
            assert!(
                !eval_freqs.iter().any(|&e| same(e, *f)),
                "{file}: {f} Hz is an evaluation command"
            );
        }
        for h in &val.heights_cm {
            assert!(
                !eval_heights.iter().any(|&e| same(e, *h)),
                "{file}: {h} cm is an evaluation height"
            );
        }
        let seeds = |g: &SweepGrid| g.seed..g.seed + g.trials as u64;
        let (v, e) = (seeds(&val), seeds(&eval));
        assert!(
            v.end <= e.start || e.end <= v.start,
            "{file}: trial seeds {v:?} and {e:?} overlap"
        );
        val
    }

    #[test]
    fn the_validation_grids_are_disjoint_from_the_evaluation() {
        disjoint_from_the_evaluation("select-erase.toml");
        // the wide one also reaches beyond the demonstrations on both sides, as the
        // evaluation's commands do
        let wide = disjoint_from_the_evaluation("select-erase-wide.toml");
        let plan = sim::CollectPlan::load(&scenarios_dir().join("collect.toml"))
            .expect("a shipped scenario");
        let range = |f: &[f64]| {
            let lo = f.iter().copied().fold(f64::INFINITY, f64::min);
            (lo, f.iter().copied().fold(lo, f64::max))
        };
        let ((lo, hi), (vmin, vmax)) = (range(&plan.freqs_hz), range(&wide.freqs_hz));
        assert!(
            vmin < lo && vmax > hi,
            "validation {vmin}-{vmax} Hz, demonstrations {lo}-{hi} Hz"
        );
    }
}
