//! `simbench sweep` and `simbench merge`: a grid of trials, or shards joined, into results, summary and report.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct SweepArgs {
    #[command(flatten)]
    pub(super) backend: BackendArgs,
    /// Sweep grid. Default: scenarios/sweep-erase.toml (the paper's 450 erasing trials).
    #[arg(long)]
    pub(super) grid: Option<PathBuf>,
    /// Output directory (results.csv, summary.json, report.md, figures).
    #[arg(long, default_value = "out/sweep")]
    pub(super) out: PathBuf,
    /// Trials per condition; overrides the grid (1 gives the reduced sweep CI runs).
    #[arg(long)]
    pub(super) trials: Option<usize>,
    /// Methods, comma-separated (nn, motion-copy, motion-copy-scaled, slave-replay, scripted, or a model directory); override the grid.
    #[arg(long, value_delimiter = ',')]
    pub(super) methods: Option<Vec<String>>,
    /// Perturb the simulated world: factors NAME=F, comma-separated, on eraser-friction,
    /// eraser-stiffness, rotor-inertia, joint-friction (e.g. `eraser-friction=1.2,rotor-inertia=1.5`);
    /// overrides the grid's `[perturb]`. Kept in sweep.json and named in the report.
    #[arg(long, value_name = "SPEC")]
    pub(super) perturb: Option<sim::Perturbation>,
    /// Run only shard K of N (trials with index % N = K − 1); merge the shards with `simbench merge`.
    #[arg(long)]
    pub(super) shard: Option<String>,
    #[command(flatten)]
    pub(super) jobs: JobsArg,
    #[command(flatten)]
    pub(super) device: DeviceArg,
    /// Overwrite an existing sweep in --out.
    #[arg(long)]
    pub(super) force: bool,
    /// Continue the sweep in --out where it stopped (--backend touch: the judged trials
    /// in its results.csv are kept, the rest run).
    #[arg(long, conflicts_with = "force")]
    pub(super) resume: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub(super) json: bool,
    /// --backend touch: a Rerun recording of every trial, OUT/recordings/trial_NNNNN.rrd
    /// (NNNNN its index in results.csv). A simulated trial needs none: `simbench erase
    /// --seed S --record FILE` reruns it exactly.
    #[arg(long)]
    pub(super) record_trials: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct MergeArgs {
    /// Shard directories written by `simbench sweep --shard K/N`.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output directory for the merged results and report.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    #[command(flatten)]
    device: DeviceArg,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Overwrite an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
}

pub(super) fn summary_text(s: &experiments::summary::Summary, out: &Path) -> String {
    let mut text = format!(
        "{} trials of {} → {}\n",
        s.trials,
        s.task,
        out.join("report.md").display()
    );
    for (m, r) in &s.methods {
        text += &format!(
            "  {m:<14} success {:5.1} % ({}/{})  freq error in the demonstrations' range ≤ {:.1} %\n",
            100.0 * r.overall.rate,
            r.overall.successes,
            r.overall.trials,
            100.0 * r.max_rel_freq_error_in_range
        );
    }
    text
}

pub(super) fn run_sweep(a: SweepArgs) -> anyhow::Result<()> {
    let path = a
        .grid
        .clone()
        .unwrap_or_else(|| experiments::task::scenarios_dir().join("sweep-erase.toml"));
    let mut grid = experiments::sweep::SweepGrid::load(&path)?;
    if let Some(t) = a.trials {
        grid.trials = t;
    }
    if let Some(m) = &a.methods {
        grid.methods = m.clone();
    }
    if let Some(p) = a.perturb {
        grid.perturb = p;
    }
    grid.validate()?;
    if a.backend.is_touch()? {
        if !grid.perturb.is_none() {
            bail!(
                "perturb = {}: a perturbation changes the simulated world; on --backend touch change the real one",
                grid.perturb
            );
        }
        return super::sweep_touch::run_sweep_touch(&a, &grid);
    }
    if a.record_trials {
        bail!("--record-trials applies to --backend touch: a simulated trial reruns exactly with `simbench erase --seed S --record FILE` (its seed is in results.csv)");
    }
    if a.resume {
        bail!("--resume applies to --backend touch (a simulated sweep reruns in a minute)");
    }
    let shard: Option<experiments::sweep::Shard> =
        a.shard.as_deref().map(str::parse).transpose()?;
    let jobs = a.jobs.get()?;
    let device = a.device.load()?;
    let _lock = claim_out_dir(&a.out, a.force)?;
    let progress = crate::progress::Bar::new(
        "sweep {bar:30} {pos}/{len} trials  {msg}  {elapsed_precise} (eta {eta})",
    );
    let start = std::time::Instant::now();
    let rows = experiments::sweep::run(&grid, &device, shard, jobs, &a.out, &progress)?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(s) = shard {
        return emit(&format!(
            "shard {}/{}: {} trials in {wall:.1} s → {}; merge the shards with `simbench merge`\n",
            s.k,
            s.n,
            rows.len(),
            a.out.join(experiments::sweep::RESULTS_FILE).display()
        ));
    }
    let summary = sweep_report::write(
        &grid,
        &rows,
        &device,
        &a.out,
        Some(wall),
        sweep_report::Source::Simulated,
    )?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&summary)?))
    } else {
        emit(
            &(summary_text(&summary, &a.out)
                + &format!("  wall time {wall:.1} s on {} threads\n", jobs)),
        )
    }
}

pub(super) fn run_merge(a: MergeArgs) -> anyhow::Result<()> {
    // the merged results must not overwrite one of the shards they come from
    if let Some(s) = a.shards.iter().find(|s| same_path(s, &a.out)) {
        bail!(
            "--out {} is one of the shards being merged: choose another --out",
            s.display()
        );
    }
    let (grid, rows) = experiments::sweep::merge(&a.shards)?;
    let _lock = claim_out_dir(&a.out, a.force)?;
    experiments::sweep::write_results(&a.out.join(experiments::sweep::RESULTS_FILE), &rows)?;
    let device = a.device.load()?;
    let summary = sweep_report::write(
        &grid,
        &rows,
        &device,
        &a.out,
        None,
        sweep_report::Source::Simulated,
    )?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&summary)?))
    } else {
        emit(&summary_text(&summary, &a.out))
    }
}
