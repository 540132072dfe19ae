//! Headless success-rate sweeps over frequency commands, heights and methods (the
//! paper's §IV-C to IV-E; `simbench sweep` and `simbench merge`), in parallel,
//! shardable across machines, with a CSV of every trial.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use sim::{limits, DeviceParams, Perturbation, Scenario};

use crate::observe::{Progress, Unobserved};
use crate::task::{self, DriverCache, PolicyChoice, ScriptParams, TaskReport};

/// A sweep grid (`scenarios/sweep-erase.toml`, `scenarios/sweep-slice.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepGrid {
    /// `erase` or `slice`.
    pub task: String,
    /// Methods: `nn`, `motion-copy`, `motion-copy-scaled`, `slave-replay`, `scripted` or a
    /// model directory.
    pub methods: Vec<String>,
    /// Frequency commands \[Hz\].
    pub freqs_hz: Vec<f64>,
    /// Heights of the paper or the slicer \[cm\]; empty for the scenario's own height
    /// (a slicing grid's usual choice).
    #[serde(default)]
    pub heights_cm: Vec<f64>,
    /// Trials per condition.
    pub trials: usize,
    /// Seed of trial 0; trial k uses `seed + k` (the same for every method).
    pub seed: u64,
    /// Trial length \[s\].
    pub duration_s: f64,
    /// Extra commands above the demonstrations, at one height (the frequency study).
    #[serde(default)]
    pub extrapolation: Option<Extrapolation>,
    /// Factors on the world's physics for a robustness study (`[perturb]`, e.g.
    /// `eraser-friction = 1.2`); none by default.
    #[serde(default, skip_serializing_if = "Perturbation::is_none")]
    pub perturb: Perturbation,
}

/// Frequency commands beyond the demonstrations, at one height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extrapolation {
    /// Frequency commands \[Hz\].
    pub freqs_hz: Vec<f64>,
    /// Paper height \[cm\].
    pub height_cm: f64,
}

impl SweepGrid {
    /// Reads and checks a grid file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
        let g: Self = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.message()))?;
        g.validate()
            .with_context(|| format!("{}", path.display()))?;
        Ok(g)
    }

    /// Checks every field.
    pub fn validate(&self) -> anyhow::Result<()> {
        if self.task != "erase" && self.task != "slice" {
            bail!("task = {:?}: expected \"erase\" or \"slice\"", self.task);
        }
        if self.methods.is_empty() {
            bail!("methods is empty: expected at least one of nn, motion-copy, motion-copy-scaled, slave-replay, scripted");
        }
        for m in &self.methods {
            m.parse::<PolicyChoice>().context("methods")?;
        }
        let freqs = self
            .freqs_hz
            .iter()
            .chain(self.extrapolation.iter().flat_map(|e| &e.freqs_hz));
        for &f in freqs {
            limits::FREQ_HZ.check("frequency", f)?;
        }
        if self.freqs_hz.is_empty() {
            bail!("freqs_hz is empty");
        }
        let heights = self
            .heights_cm
            .iter()
            .chain(self.extrapolation.iter().map(|e| &e.height_cm));
        for &h in heights {
            limits::SURFACE_HEIGHT_CM.check("height", h)?;
        }
        if self.task == "erase" && self.heights_cm.is_empty() {
            bail!("heights_cm is empty: an erase sweep needs at least one paper height");
        }
        self.perturb
            .validate()
            .map_err(|e| anyhow::anyhow!("perturb: {e}"))?;
        if self.trials == 0 || self.trials > 1000 {
            bail!("trials = {}: expected 1–1000", self.trials);
        }
        // A trial's frequency is measured by FFT over at least two seconds.
        limits::DURATION_S.check("duration_s", self.duration_s)?;
        if self.duration_s <= 2.0 {
            bail!(
                "duration_s = {}: a sweep's trials need more than 2 s",
                self.duration_s
            );
        }
        Ok(())
    }

    /// Every trial, in a fixed order (the index names it across shards).
    pub fn trials(&self) -> Vec<TrialSpec> {
        let heights: Vec<Option<f64>> = if self.heights_cm.is_empty() {
            vec![None]
        } else {
            self.heights_cm.iter().map(|h| Some(*h)).collect()
        };
        let mut out = Vec::new();
        for method in &self.methods {
            let mut push = |height_cm: Option<f64>, freq: f64, extrapolation: bool| {
                for trial in 0..self.trials {
                    out.push(TrialSpec {
                        index: 0,
                        method: method.clone(),
                        height_cm,
                        freq_cmd_hz: freq,
                        trial,
                        seed: self.seed + trial as u64,
                        extrapolation,
                    });
                }
            };
            for h in &heights {
                for f in &self.freqs_hz {
                    push(*h, *f, false);
                }
            }
            if let Some(e) = &self.extrapolation {
                for f in &e.freqs_hz {
                    push(Some(e.height_cm), *f, true);
                }
            }
        }
        for (i, t) in out.iter_mut().enumerate() {
            t.index = i;
        }
        out
    }
}

/// One trial of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSpec {
    /// Position in the grid's trial list.
    pub index: usize,
    /// Method.
    pub method: String,
    /// Paper height \[cm\], or the scenario's.
    pub height_cm: Option<f64>,
    /// Frequency command \[Hz\].
    pub freq_cmd_hz: f64,
    /// Repetition.
    pub trial: usize,
    /// Seed.
    pub seed: u64,
    /// Beyond the demonstrations (the frequency study).
    pub extrapolation: bool,
}

/// A shard `K/N`: trials with `index % N == K − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard.
    pub k: usize,
    /// Shards in all.
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<Self> {
        let parsed = s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((k, n)) if n >= 1 && (1..=n).contains(&k) => Ok(Self { k, n }),
            _ => bail!("--shard {s}: expected K/N with 1 ≤ K ≤ N, e.g. 1/4"),
        }
    }
}

/// One row of `results.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialRow {
    /// Position in the grid.
    pub index: usize,
    /// Method.
    pub method: String,
    /// `erase` or `slice`.
    pub task: String,
    /// Paper (or slicer) height \[cm\].
    pub height_cm: f64,
    /// Frequency command \[Hz\].
    pub freq_cmd_hz: f64,
    /// Repetition.
    pub trial: usize,
    /// Seed.
    pub seed: u64,
    /// Beyond the demonstrations.
    pub extrapolation: bool,
    /// The task's success criterion.
    pub success: bool,
    /// Erased fraction of the working area (erase).
    pub erased_fraction: f64,
    /// The eraser left the paper (erase).
    pub left_work_area: bool,
    /// Measured operating frequency: FFT peak of θ_s1 \[Hz\] (NaN when none).
    pub peak_freq_hz: f64,
    /// Amplitude of θ_s1 \[rad\].
    pub theta1_amplitude_rad: f64,
    /// Mean normal force on the paper \[N\] (erase).
    pub mean_normal_force_n: f64,
    /// Complete slices (slice).
    pub slices: u32,
    /// Stalls of the blade (slice).
    pub stalls: u32,
    /// Peak |τ_s1| [N·m].
    pub peak_tau1_nm: f64,
    /// Peak |τ_s2| [N·m].
    pub peak_tau2_nm: f64,
    /// Peak |τ_s3| [N·m].
    pub peak_tau3_nm: f64,
}

const HEADER: &str = "index,method,task,height_cm,freq_cmd_hz,trial,seed,extrapolation,success,erased_fraction,left_work_area,peak_freq_hz,theta1_amplitude_rad,mean_normal_force_n,slices,stalls,peak_tau1_nm,peak_tau2_nm,peak_tau3_nm";

impl TrialRow {
    /// Whether this row is the grid's trial `spec` (its method, task, condition and
    /// seed) with outcomes a trial can have; why not, otherwise. A trial judged by a
    /// person on the devices (`erasure_measured` false) has no erased fraction (NaN).
    pub fn matches(
        &self,
        grid: &SweepGrid,
        spec: &TrialSpec,
        erasure_measured: bool,
    ) -> Result<(), String> {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        if self.method != spec.method || self.task != grid.task {
            return Err(format!(
                "{} {} where the grid runs {} {}",
                self.task, self.method, grid.task, spec.method
            ));
        }
        let height_ok = match spec.height_cm {
            Some(h) => close(self.height_cm, h),
            None => self.height_cm.is_nan(),
        };
        if !height_ok || !close(self.freq_cmd_hz, spec.freq_cmd_hz) {
            return Err(format!(
                "{} cm, {} Hz where the grid runs {} cm, {} Hz",
                self.height_cm,
                self.freq_cmd_hz,
                spec.height_cm.unwrap_or(f64::NAN),
                spec.freq_cmd_hz
            ));
        }
        if (self.trial, self.seed, self.extrapolation)
            != (spec.trial, spec.seed, spec.extrapolation)
        {
            return Err(format!(
                "repetition {} seed {} where the grid runs repetition {} seed {}",
                self.trial, self.seed, spec.trial, spec.seed
            ));
        }
        let unmeasured = !erasure_measured && self.erased_fraction.is_nan();
        if self.task == "erase" && !unmeasured && !(0.0..=1.0).contains(&self.erased_fraction) {
            return Err(format!(
                "erased fraction {}: expected 0 to 1",
                self.erased_fraction
            ));
        }
        Ok(())
    }

    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{:.6},{},{:.6},{:.6},{:.6},{},{},{:.6},{:.6},{:.6}",
            self.index,
            self.method,
            self.task,
            self.height_cm,
            self.freq_cmd_hz,
            self.trial,
            self.seed,
            self.extrapolation,
            self.success,
            self.erased_fraction,
            self.left_work_area,
            self.peak_freq_hz,
            self.theta1_amplitude_rad,
            self.mean_normal_force_n,
            self.slices,
            self.stalls,
            self.peak_tau1_nm,
            self.peak_tau2_nm,
            self.peak_tau3_nm
        )
    }

    fn parse(line: &str, file: &Path, lineno: usize) -> anyhow::Result<Self> {
        let f: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| {
            anyhow::anyhow!(
                "{}:{lineno}: {what} (expected a simbench results.csv row)",
                file.display()
            )
        };
        if f.len() != HEADER.split(',').count() {
            return Err(bad(&format!("{} fields", f.len())));
        }
        let num = |i: usize| {
            f[i].parse::<f64>()
                .map_err(|_| bad(&format!("field {i} is {:?}", f[i])))
        };
        let int = |i: usize| {
            f[i].parse::<u64>()
                .map_err(|_| bad(&format!("field {i} is {:?}", f[i])))
        };
        let flag = |i: usize| {
            f[i].parse::<bool>()
                .map_err(|_| bad(&format!("field {i} is {:?}", f[i])))
        };
        Ok(Self {
            index: int(0)? as usize,
            method: f[1].to_owned(),
            task: f[2].to_owned(),
            height_cm: num(3)?,
            freq_cmd_hz: num(4)?,
            trial: int(5)? as usize,
            seed: int(6)?,
            extrapolation: flag(7)?,
            success: flag(8)?,
            erased_fraction: num(9)?,
            left_work_area: flag(10)?,
            peak_freq_hz: num(11)?,
            theta1_amplitude_rad: num(12)?,
            mean_normal_force_n: num(13)?,
            slices: int(14)? as u32,
            stalls: int(15)? as u32,
            peak_tau1_nm: num(16)?,
            peak_tau2_nm: num(17)?,
            peak_tau3_nm: num(18)?,
        })
    }

    fn from_report(spec: &TrialSpec, report: &TaskReport) -> Self {
        let mut row = Self {
            index: spec.index,
            method: spec.method.clone(),
            task: String::new(),
            height_cm: f64::NAN,
            freq_cmd_hz: spec.freq_cmd_hz,
            trial: spec.trial,
            seed: spec.seed,
            extrapolation: spec.extrapolation,
            success: false,
            erased_fraction: f64::NAN,
            left_work_area: false,
            peak_freq_hz: f64::NAN,
            theta1_amplitude_rad: f64::NAN,
            mean_normal_force_n: f64::NAN,
            slices: 0,
            stalls: 0,
            peak_tau1_nm: f64::NAN,
            peak_tau2_nm: f64::NAN,
            peak_tau3_nm: f64::NAN,
        };
        let motion = match report {
            TaskReport::Erase(r) => {
                row.task = "erase".into();
                row.height_cm = r.height_cm;
                row.success = r.metrics.success;
                row.erased_fraction = r.metrics.erased_fraction;
                row.left_work_area = r.metrics.left_work_area;
                row.mean_normal_force_n = r.metrics.mean_normal_force_n;
                &r.motion
            }
            TaskReport::Slice(r) => {
                row.task = "slice".into();
                row.height_cm = spec.height_cm.unwrap_or(f64::NAN);
                row.success = r.metrics.success;
                row.slices = r.metrics.slices;
                row.stalls = r.metrics.stalls;
                &r.motion
            }
        };
        row.peak_freq_hz = motion.peak_freq_hz.unwrap_or(f64::NAN);
        row.theta1_amplitude_rad = motion.theta1_amplitude_rad;
        [row.peak_tau1_nm, row.peak_tau2_nm, row.peak_tau3_nm] = motion.peak_torque_nm;
        row
    }
}

/// The scenario of one trial.
fn scenario_for(grid: &SweepGrid, base: &Scenario, spec: &TrialSpec) -> Scenario {
    let mut s = base.clone();
    s.set_freq_hz(spec.freq_cmd_hz);
    s.set_duration_s(grid.duration_s);
    if let Some(h) = spec.height_cm {
        s.set_surface_height_m(h / 100.0);
    }
    s
}

/// The base scenario of a grid's task, with the grid's perturbation.
pub fn base_scenario(grid: &SweepGrid) -> anyhow::Result<Scenario> {
    let path = task::scenarios_dir().join(format!("{}.toml", grid.task));
    let mut s = Scenario::load(&path)?;
    grid.perturb.apply_to_scenario(&mut s);
    s.validate()
        .with_context(|| format!("the scenario perturbed by {}", grid.perturb))?;
    Ok(s)
}

/// The device the grid's trials run on: `device` with the grid's perturbation.
pub fn perturbed_device(grid: &SweepGrid, device: &DeviceParams) -> anyhow::Result<DeviceParams> {
    let mut d = device.clone();
    grid.perturb.apply_to_device(&mut d);
    d.validate()
        .with_context(|| format!("the device perturbed by {}", grid.perturb))?;
    Ok(d)
}

/// Runs one trial; returns its report.
pub fn run_trial(
    grid: &SweepGrid,
    base: &Scenario,
    device: &DeviceParams,
    cache: &DriverCache,
    spec: &TrialSpec,
) -> anyhow::Result<(TaskReport, crate::trial::TrialLog)> {
    let scenario = scenario_for(grid, base, spec);
    let policy: PolicyChoice = spec.method.parse()?;
    let script = ScriptParams {
        amplitude_rad: crate::STROKE_AMPLITUDE_RAD,
        press_force_n: 0.5,
    };
    task::run(
        &scenario,
        device,
        &policy,
        script,
        spec.seed,
        cache,
        &mut Unobserved,
    )
}

/// The grid as run, saved beside the results so shards can be checked before merging.
pub const GRID_FILE: &str = "sweep.json";
/// One row per trial.
pub const RESULTS_FILE: &str = "results.csv";

/// What the grid's drivers share: the baselines replay a demonstration of the dataset
/// the grid's first learned model learned from (the shipped model's when it has none).
pub fn driver_cache(grid: &SweepGrid) -> anyhow::Result<DriverCache> {
    let policies = grid
        .methods
        .iter()
        .map(|m| m.parse::<PolicyChoice>())
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(DriverCache::for_policies(&policies))
}

/// Runs the grid's trials (of `shard`, if given) on `jobs` threads into `out`:
/// `results.csv` and `sweep.json`; the caller writes the summary and report.
pub fn run(
    grid: &SweepGrid,
    device: &DeviceParams,
    shard: Option<Shard>,
    jobs: usize,
    out: &Path,
    progress: &dyn Progress,
) -> anyhow::Result<Vec<TrialRow>> {
    let base = base_scenario(grid)?;
    let device = &perturbed_device(grid, device)?;
    for m in &grid.methods {
        // a missing or mismatched model fails now, not in the middle of the sweep
        if let PolicyChoice::Nn(dir) = m.parse::<PolicyChoice>()? {
            policies::model::load_members(&dir)
                .with_context(|| format!("method {m}: loading the model"))?;
        }
    }
    let specs: Vec<TrialSpec> = grid
        .trials()
        .into_iter()
        .filter(|t| shard.is_none_or(|s| t.index % s.n == s.k - 1))
        .collect();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let grid_json = serde_json::json!({ "grid": grid, "shard": shard.map(|s| format!("{}/{}", s.k, s.n)), "total_trials": grid.trials().len() });
    std::fs::write(
        out.join(GRID_FILE),
        serde_json::to_string_pretty(&grid_json)? + "\n",
    )
    .with_context(|| format!("writing {}", out.join(GRID_FILE).display()))?;
    progress.start(specs.len() as u64);
    let cache = driver_cache(grid)?;
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    let mut rows: Vec<TrialRow> = Vec::with_capacity(specs.len());
    let result = std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..jobs.max(1).min(specs.len().max(1)) {
            let tx = tx.clone();
            let (next, specs, base, cache) = (&next, &specs, &base, &cache);
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(spec) = specs.get(i) else { break };
                let r = run_trial(grid, base, device, cache, spec)
                    .map(|(rep, _)| TrialRow::from_report(spec, &rep))
                    .with_context(|| {
                        format!(
                            "trial {} ({} at {:.2} Hz)",
                            spec.index, spec.method, spec.freq_cmd_hz
                        )
                    });
                let failed = r.is_err();
                if tx.send(r).is_err() || failed {
                    // stop handing out work after an error
                    next.store(usize::MAX / 2, Ordering::Relaxed);
                    break;
                }
            });
        }
        drop(tx);
        let mut ok = 0usize;
        for r in rx {
            let row = r?;
            ok += row.success as usize;
            rows.push(row);
            progress.advance(&format!("{ok} succeeded"));
        }
        Ok(())
    });
    progress.finish();
    rows.sort_by_key(|r| r.index);
    // what finished is written even when the sweep stopped early
    let path = out.join(RESULTS_FILE);
    write_results(&path, &rows)?;
    result?;
    // the rows as the file holds them, so that statistics of this run and of its shards
    // merged from their files agree to the last digit
    read_results(&path)
}

/// Writes `results.csv`.
pub fn write_results(path: &Path, rows: &[TrialRow]) -> anyhow::Result<()> {
    let mut text = String::from(HEADER);
    text.push('\n');
    for r in rows {
        text += &r.csv();
        text.push('\n');
    }
    let partial = path.with_extension("partial");
    std::fs::write(&partial, text).with_context(|| format!("writing {}", partial.display()))?;
    std::fs::rename(&partial, path).with_context(|| format!("writing {}", path.display()))
}

/// Reads `results.csv`.
pub fn read_results(path: &Path) -> anyhow::Result<Vec<TrialRow>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        bail!(
            "{}: not a simbench results.csv (unexpected header)",
            path.display()
        );
    }
    lines
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
        .map(|(i, l)| TrialRow::parse(l, path, i + 2))
        .collect()
}

/// Merges shard directories into one result set, checking that they ran the same grid
/// and that together they hold every trial once.
pub fn merge(dirs: &[PathBuf]) -> anyhow::Result<(SweepGrid, Vec<TrialRow>)> {
    if dirs.is_empty() {
        bail!("merge: no shard directories given");
    }
    let mut grid: Option<SweepGrid> = None;
    let mut rows: BTreeMap<usize, (TrialRow, &Path)> = BTreeMap::new();
    for d in dirs {
        let gpath = d.join(GRID_FILE);
        let text =
            std::fs::read_to_string(&gpath).with_context(|| format!("{}", gpath.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}", gpath.display()))?;
        let g: SweepGrid = serde_json::from_value(v["grid"].clone())
            .with_context(|| format!("{}: no sweep grid", gpath.display()))?;
        match &grid {
            None => grid = Some(g),
            Some(first) if *first != g => bail!(
                "{} ran another grid than {}",
                d.display(),
                dirs[0].display()
            ),
            Some(_) => {}
        }
        for r in read_results(&d.join(RESULTS_FILE))? {
            if let Some((prev, _)) = rows.insert(r.index, (r, d)) {
                bail!(
                    "trial {} appears in more than one shard (last in {})",
                    prev.index,
                    d.display()
                );
            }
        }
    }
    let grid = grid.context("no grid")?;
    let specs = grid.trials();
    let total = specs.len();
    for (row, dir) in rows.values() {
        let file = dir.join(RESULTS_FILE);
        let spec = specs.get(row.index).with_context(|| {
            format!(
                "{}: trial {} is beyond the grid's {total} trials",
                file.display(),
                row.index
            )
        })?;
        row.matches(&grid, spec, true)
            .map_err(|why| anyhow::anyhow!("{}: trial {}: {why}", file.display(), row.index))?;
    }
    let missing = (0..total).filter(|i| !rows.contains_key(i)).count();
    if missing > 0 {
        bail!("the shards hold {} of the grid's {total} trials: {missing} missing (is a shard unfinished or absent?)", rows.len());
    }
    Ok((grid, rows.into_values().map(|(r, _)| r).collect()))
}

/// A success rate with its Wilson 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    /// Successes.
    pub successes: usize,
    /// Trials.
    pub trials: usize,
    /// successes / trials.
    pub rate: f64,
    /// Lower bound of the Wilson 95 % interval.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl Rate {
    /// Of a set of outcomes.
    pub fn of(outcomes: impl IntoIterator<Item = bool>) -> Self {
        let (mut s, mut n) = (0, 0);
        for o in outcomes {
            s += o as usize;
            n += 1;
        }
        let (lo, hi) = wilson(s, n);
        Self {
            successes: s,
            trials: n,
            rate: if n > 0 { s as f64 / n as f64 } else { f64::NAN },
            lo,
            hi,
        }
    }
}

/// Wilson score interval at 95 % for `s` successes in `n` trials.
pub fn wilson(s: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (nf, p) = (n as f64, s as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z / denom * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}
