//! Command-line arguments (close to the flags) and their conversion into validated
//! configurations (close to the experiments).

// clap prints these doc comments as `--help` verbatim, so their unit brackets (`[Hz]`)
// stay unescaped here, although rustdoc takes them for links.
#![allow(rustdoc::broken_intra_doc_links)]

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};

use crate::{
    bench, bode, collect, dataset_plot, plot, record, replay, select, sweep, sweep_report, task,
    teleop, training,
};

/// Pose of the slave at the centre of the erasing stroke on paper 5.6 cm above the
/// desk [rad] (eraser tip 0.153 m from the elbow, 0.236 m from the yaw axis): the pose
/// around which the Bode response is measured.
pub const TASK_POSE_RAD: [f64; 3] = [0.0, 0.2, 0.76];

/// Amplitude of joint 1 in the erasing strokes [rad] (an arc of ±5.9 cm at the
/// eraser's 0.236 m reach): the amplitude at which the bandwidth is quoted.
pub const STROKE_AMPLITUDE_RAD: f64 = 0.25;

#[derive(Debug, Parser)]
#[command(
    name = "simbench",
    version,
    about = "Variable-speed contact-rich imitation learning testbed (Sakaino et al.) on a simulated Geomagic Touch pair"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Frequency response θ_s^res/θ_s^cmd of a slave joint in free motion (paper Fig. 8).
    Bode(BodeArgs),
    /// Bilateral control with a scripted hand: free-motion tracking and action–reaction at a wall.
    Teleop(TeleopArgs),
    /// Benchmarks: the bilateral loop's real-time factor, a training mini-batch, a policy step.
    Bench(BenchArgs),
    /// One erasing trial: the slave (driven by the shipped model by default) erases a pencil line.
    Erase(TaskArgs),
    /// One slicing trial: the same model and controller push a cucumber across a slicer's blade.
    Slice(TaskArgs),
    /// Demonstrations by the simulated operator under bilateral control, as a Parquet dataset.
    Collect(CollectArgs),
    /// Train the CNN-LSTM on a demonstration dataset (paper §III-B).
    Train(TrainArgs),
    /// Headless success-rate sweep over frequency commands, heights and methods (§IV-C–E).
    Sweep(SweepArgs),
    /// Merge the results of sweep shards (`sweep --shard K/N`) into one report.
    Merge(MergeArgs),
    /// Rank a training run's snapshots by closed-loop success on a validation grid.
    Select(SelectArgs),
    /// Join trained models into an ensemble that averages their predictions.
    Ensemble(EnsembleArgs),
    /// The preliminary experiment (§IV-B): replay a fast demonstration's master vs slave responses.
    Replay(ReplayArgs),
    /// Figures of a dataset or a run.
    Plot {
        #[command(subcommand)]
        what: PlotCommand,
    },
}

#[derive(Debug, Args)]
struct SweepArgs {
    /// Sweep grid. Default: scenarios/sweep-erase.toml (the paper's 450 erasing trials).
    #[arg(long)]
    grid: Option<PathBuf>,
    /// Output directory (results.csv, summary.json, report.md, figures).
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Trials per condition; overrides the grid (1 gives the reduced sweep CI runs).
    #[arg(long)]
    trials: Option<usize>,
    /// Methods, comma-separated (nn, motion-copy, slave-replay, scripted, or a model directory); override the grid.
    #[arg(long, value_delimiter = ',')]
    methods: Option<Vec<String>>,
    /// Run only shard K of N (trials with index % N = K − 1); merge the shards with `simbench merge`.
    #[arg(long)]
    shard: Option<String>,
    /// Trials simulated in parallel.
    #[arg(long, default_value_t = default_jobs())]
    jobs: usize,
    /// Device file.
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct SelectArgs {
    /// A training run's output directory (its snapshots/ are ranked), or a directory of
    /// model directories.
    #[arg(long)]
    models: PathBuf,
    /// Validation grid. Default: scenarios/select-erase.toml (heights, frequencies and
    /// seeds disjoint from the evaluation grid).
    #[arg(long)]
    grid: Option<PathBuf>,
    /// Output directory (results.csv, select.csv).
    #[arg(long, default_value = "out/select")]
    out: PathBuf,
    /// Trials simulated in parallel.
    #[arg(long, default_value_t = default_jobs())]
    jobs: usize,
    /// Device file.
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Also write the ensemble of the K best candidates to OUT/ensemble (see `simbench
    /// ensemble`).
    #[arg(long, value_name = "K")]
    ensemble: Option<usize>,
    /// Print the ranking as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct EnsembleArgs {
    /// Model directories (single networks trained on the same data with the same
    /// architecture, e.g. snapshots of one run), at least two.
    #[arg(required = true, num_args = 1..)]
    models: Vec<PathBuf>,
    /// Output model directory.
    #[arg(long)]
    out: PathBuf,
    /// Overwrite an existing output directory.
    #[arg(long)]
    force: bool,
}

#[derive(Debug, Args)]
struct MergeArgs {
    /// Shard directories written by `simbench sweep --shard K/N`.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output directory for the merged results and report.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Device file (for the report's traces).
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct TrainArgs {
    /// Demonstration dataset (from `simbench collect`).
    #[arg(long, default_value = "data/demos")]
    data: PathBuf,
    /// Model directory to write.
    #[arg(long, default_value = "out/model")]
    out: PathBuf,
    /// Epochs to reach (paper: 1500).
    #[arg(long, default_value_t = 1500)]
    epochs: usize,
    /// Seed of weight initialisation and batch draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Windows per mini-batch.
    #[arg(long, default_value_t = 100)]
    batch: usize,
    /// Steps per window at 50 Hz (300 = 6 s).
    #[arg(long, default_value_t = 300)]
    window: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Trailing fraction of each sequence held out for validation.
    #[arg(long, default_value_t = 0.1)]
    val_fraction: f64,
    /// Epochs between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: usize,
    /// Gaussian noise on the normalised slave inputs of training windows (standard
    /// deviation; 0, the paper's setting, adds none).
    #[arg(long, default_value_t = 0.0)]
    input_noise: f64,
    /// Convolution channels (the paper compared 9 and 16).
    #[arg(long, default_value_t = 16)]
    conv_channels: usize,
    /// Convolution width across the joints (1–3).
    #[arg(long, default_value_t = 3)]
    kernel: usize,
    /// LSTM hidden units.
    #[arg(long, default_value_t = 50)]
    hidden: usize,
    /// LSTM layers.
    #[arg(long, default_value_t = 1)]
    layers: usize,
    /// Continue from --out/checkpoint (the same data and settings; --epochs may grow).
    #[arg(long)]
    resume: bool,
    /// Overwrite a non-empty --out.
    #[arg(long)]
    force: bool,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct ReplayArgs {
    #[command(flatten)]
    rec: RecordArgs,
    /// Demonstration frequency [Hz].
    #[arg(long, visible_alias = "freq-hz", default_value_t = 2.17)]
    freq: f64,
    /// Paper height [cm].
    #[arg(long, default_value_t = 5.6)]
    height: f64,
    /// Collection plan whose operator and environment are used.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Directory for the figures.
    #[arg(long, default_value = "out/replay")]
    out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Device file.
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
}

#[derive(Debug, Subcommand)]
enum PlotCommand {
    /// θ_s1 and τ_s1 of the demonstrations at one height, per frequency (paper Figs. 4–5).
    Dataset(PlotDatasetArgs),
}

#[derive(Debug, Args)]
struct PlotDatasetArgs {
    /// Dataset directory (from `simbench collect`).
    dir: PathBuf,
    /// Paper height to plot [cm].
    #[arg(long, default_value_t = 5.6)]
    height: f64,
    /// Directory for the figures. Default: DIR/plots.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the per-episode statistics as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct CollectArgs {
    #[command(flatten)]
    rec: RecordArgs,
    /// Collection plan. Default: scenarios/collect.toml (7 frequencies × 3 heights × 15 s).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Dataset directory to create.
    #[arg(long, default_value = "data/demos")]
    out: PathBuf,
    /// Overwrite an existing dataset in --out.
    #[arg(long)]
    force: bool,
    /// Metronome frequencies [Hz], comma-separated; override the plan.
    #[arg(long, value_delimiter = ',')]
    freqs: Option<Vec<f64>>,
    /// Paper heights [cm], comma-separated; override the plan.
    #[arg(long, value_delimiter = ',')]
    heights: Option<Vec<f64>>,
    /// Episode length [s]; overrides the plan.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Seed of the first episode; overrides the plan.
    #[arg(long)]
    seed: Option<u64>,
    /// Episodes simulated in parallel.
    #[arg(long, default_value_t = default_jobs())]
    jobs: usize,
    /// Device file.
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct TaskArgs {
    #[command(flatten)]
    rec: RecordArgs,
    /// Scenario file. Default: scenarios/erase.toml or scenarios/slice.toml.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Height of the paper (erase) or slicer surface (slice) above the desk [cm]; overrides the scenario.
    #[arg(long, visible_alias = "height-cm")]
    height: Option<f64>,
    /// Frequency command [Hz]; overrides the scenario.
    #[arg(long, visible_alias = "freq-hz")]
    freq: Option<f64>,
    /// Trial length [s]; overrides the scenario.
    #[arg(long)]
    duration_s: Option<f64>,
    /// What replaces the master: `nn` (the shipped model), a model directory,
    /// `motion-copy` or `slave-replay` (the shipped model's 1.22 Hz, 5.6 cm demonstration
    /// time-rescaled),
    /// or `scripted` (a blind sine stroke with a constant press).
    #[arg(long, default_value = "nn")]
    policy: String,
    /// Amplitude of the scripted stroke's joint 1 [rad].
    #[arg(long, default_value_t = STROKE_AMPLITUDE_RAD)]
    script_amplitude_rad: f64,
    /// Downward force the scripted stroke commands [N].
    #[arg(long, default_value_t = 0.5)]
    script_press_n: f64,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Write the trial's time series to this CSV file: time, the slave's response and
    /// command (θ, θ̇, τ per joint) and the environment's force, every millisecond.
    #[arg(long, value_name = "PATH.csv")]
    trace: Option<PathBuf>,
    /// Device file.
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct BodeArgs {
    #[command(flatten)]
    rec: RecordArgs,
    /// Device file (torque limits, delay, friction, encoder; names the URDF).
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Joint to excite: 1 (base yaw), 2 (shoulder) or 3 (elbow).
    #[arg(long, default_value_t = 1)]
    joint: i64,
    /// Amplitude of the commanded sine [rad]. Default: the erasing stroke's amplitude.
    #[arg(long, default_value_t = STROKE_AMPLITUDE_RAD)]
    amplitude_rad: f64,
    /// Lowest frequency [Hz].
    #[arg(long, default_value_t = 0.5)]
    f_min_hz: f64,
    /// Highest frequency [Hz].
    #[arg(long, default_value_t = 8.0)]
    f_max_hz: f64,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 25)]
    points: usize,
    /// Slave pose θ1,θ2,θ3 [rad] around which the joint oscillates. Default: the erasing pose.
    #[arg(long, value_delimiter = ',', num_args = 1)]
    pose_rad: Option<Vec<f64>>,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads to run frequencies on.
    #[arg(long, default_value_t = default_jobs())]
    jobs: usize,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for bode.png, bode.svg and bode.json.
    #[arg(long, default_value = "out/bode")]
    out: PathBuf,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct TeleopArgs {
    #[command(flatten)]
    rec: RecordArgs,
    /// Device file (torque limits, delay, friction, encoder; names the URDF).
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Amplitude of the hand's sideways motion in free motion [m].
    #[arg(long, default_value_t = 0.03)]
    hand_amplitude_m: f64,
    /// Hand force pressing the slave against the wall [N].
    #[arg(long, default_value_t = 1.0)]
    press_force_n: f64,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
struct BenchArgs {
    /// What to time: the simulated bilateral loop, a training mini-batch, or a policy step.
    #[arg(long, value_enum, default_value = "sim")]
    what: BenchWhat,
    /// Timed mini-batches (--what train).
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Also time Candle's stock LSTM (slow: seconds per mini-batch).
    #[arg(long)]
    stock: bool,
    /// Device file (torque limits, delay, friction, encoder; names the URDF).
    #[arg(long, default_value_os_t = sim::assets_dir().join("touch.toml"))]
    device: PathBuf,
    /// Simulated seconds to run.
    #[arg(long, default_value_t = 20.0)]
    duration_s: f64,
    /// Time this model directory's policy (--what policy; e.g. the shipped ensemble)
    /// instead of a freshly initialised network of the default shape.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BenchWhat {
    /// The two-arm bilateral loop at 1 kHz.
    Sim,
    /// One training mini-batch of 100 × 300 steps (forward, backward, Adam).
    Train,
    /// One 20 ms policy step on one core.
    Policy,
}

/// `--record` and `--record-hz`, shared by every command that runs the rig.
#[derive(Debug, Clone, Args)]
struct RecordArgs {
    /// Write a Rerun recording of the run to this .rrd file (open it with `rerun FILE`).
    #[arg(long, value_name = "PATH.rrd")]
    record: Option<PathBuf>,
    /// Samples per simulated second in the recording.
    #[arg(long, default_value_t = record::DEFAULT_RECORD_HZ)]
    record_hz: f64,
}

impl RecordArgs {
    /// Opens the recording before anything runs, so a bad path fails first.
    fn open(&self, app: &'static str) -> anyhow::Result<Option<record::Recorder>> {
        self.record
            .as_deref()
            .map(|p| record::Recorder::create(p, app, self.record_hz))
            .transpose()
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bode(args) => run_bode(args),
        Command::Teleop(args) => run_teleop(args),
        Command::Bench(args) => run_bench(args),
        Command::Erase(args) => run_task("erase", args),
        Command::Slice(args) => run_task("slice", args),
        Command::Collect(args) => run_collect(args),
        Command::Plot {
            what: PlotCommand::Dataset(args),
        } => run_plot_dataset(args),
        Command::Replay(args) => run_replay(args),
        Command::Train(args) => run_train(args),
        Command::Sweep(args) => run_sweep(args),
        Command::Merge(args) => run_merge(args),
        Command::Select(args) => run_select(args),
        Command::Ensemble(args) => run_ensemble(args),
    }
}

fn summary_text(s: &sweep_report::Summary, out: &Path) -> String {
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

fn run_sweep(a: SweepArgs) -> anyhow::Result<()> {
    let path = a
        .grid
        .clone()
        .unwrap_or_else(|| task::scenarios_dir().join("sweep-erase.toml"));
    let mut grid = sweep::SweepGrid::load(&path)?;
    if let Some(t) = a.trials {
        grid.trials = t;
    }
    if let Some(m) = &a.methods {
        grid.methods = m.clone();
    }
    grid.validate()?;
    let shard: Option<sweep::Shard> = a.shard.as_deref().map(str::parse).transpose()?;
    if a.jobs == 0 {
        bail!("--jobs 0: expected at least one thread");
    }
    let device = sim::DeviceParams::load(&a.device)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let start = std::time::Instant::now();
    let rows = sweep::run(&grid, &device, shard, a.jobs, &a.out, progress)?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(s) = shard {
        return emit(&format!(
            "shard {}/{}: {} trials in {wall:.1} s → {}; merge the shards with `simbench merge`\n",
            s.k,
            s.n,
            rows.len(),
            a.out.join(sweep::RESULTS_FILE).display()
        ));
    }
    let summary = sweep_report::write(&grid, &rows, &device, &a.out, Some(wall))?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&summary)?))
    } else {
        emit(
            &(summary_text(&summary, &a.out)
                + &format!("  wall time {wall:.1} s on {} threads\n", a.jobs)),
        )
    }
}

fn run_select(a: SelectArgs) -> anyhow::Result<()> {
    let path = a
        .grid
        .clone()
        .unwrap_or_else(|| task::scenarios_dir().join("select-erase.toml"));
    let grid = sweep::SweepGrid::load(&path)?;
    if a.jobs == 0 {
        bail!("--jobs 0: expected at least one thread");
    }
    let models = select::candidates(&a.models)?;
    if let Some(k) = a.ensemble {
        if k < 2 || k > models.len() {
            bail!(
                "--ensemble {k}: expected between 2 and the {} candidates in {}",
                models.len(),
                a.models.display()
            );
        }
    }
    let device = sim::DeviceParams::load(&a.device)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let ranked = select::run(&grid, &models, &device, a.jobs, &a.out, progress)?;
    let ensemble = match a.ensemble {
        Some(k) => {
            let dir = a.out.join("ensemble");
            let best: Vec<PathBuf> = ranked.iter().take(k).map(|c| c.model.clone()).collect();
            policies::model::save_ensemble(&dir, &best)?;
            Some(dir)
        }
        None => None,
    };
    if a.json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(&ranked)?));
    }
    let mut text = select::table(&ranked);
    if let Some(best) = ranked.first() {
        text += &format!(
            "best: {} ({}/{} successes at the commanded speed on {}); ranking in {}\n",
            best.model.display(),
            best.on_beat,
            best.trials,
            path.display(),
            a.out.join("select.csv").display()
        );
    }
    if let (Some(dir), Some(k)) = (&ensemble, a.ensemble) {
        text += &format!("ensemble of the {k} best: {}\n", dir.display());
    }
    emit(&text)
}

fn run_ensemble(a: EnsembleArgs) -> anyhow::Result<()> {
    let occupied = std::fs::read_dir(&a.out).is_ok_and(|mut d| d.next().is_some());
    if occupied && !a.force {
        bail!(
            "{} already exists and is not empty: pass --force to overwrite it",
            a.out.display()
        );
    }
    let cfg = policies::model::save_ensemble(&a.out, &a.models)?;
    let mut text = format!(
        "ensemble of {} models → {}\n",
        cfg.ensemble.len(),
        a.out.display()
    );
    for m in &cfg.ensemble {
        text += &format!(
            "  {} (epoch {}, train loss {:.3e})\n",
            m.model, m.epochs, m.final_train_loss
        );
    }
    emit(&text)
}

fn run_merge(a: MergeArgs) -> anyhow::Result<()> {
    let (grid, rows) = sweep::merge(&a.shards)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    sweep::write_results(&a.out.join(sweep::RESULTS_FILE), &rows)?;
    let device = sim::DeviceParams::load(&a.device)?;
    let summary = sweep_report::write(&grid, &rows, &device, &a.out, None)?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&summary)?))
    } else {
        emit(&summary_text(&summary, &a.out))
    }
}

fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    let cfg = policies::train::TrainConfig {
        architecture: policies::cnn_lstm::CnnLstmConfig {
            conv_channels: a.conv_channels,
            kernel: a.kernel,
            hidden: a.hidden,
            layers: a.layers,
        },
        epochs: a.epochs,
        batch: a.batch,
        window: a.window,
        learning_rate: a.lr,
        seed: a.seed,
        val_fraction: a.val_fraction,
        checkpoint_every: a.checkpoint_every,
        input_noise: a.input_noise,
    };
    cfg.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let outcome = training::run(&a.data, &a.out, &cfg, a.resume, a.force, progress)?;
    let t = &outcome.model.training;
    let text = format!(
        "model in {} ({} epochs × {} batches of {}×{} steps, {:.1} s wall)\nfinal loss {:.3e} (validation {})\nloss curve: {}\n",
        a.out.display(),
        t.epochs,
        t.batches_per_epoch,
        t.batch,
        t.window,
        t.wall_s,
        t.final_train_loss,
        t.final_val_loss.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "none held out".into()),
        a.out.join("loss.svg").display()
    );
    if a.json {
        emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(&outcome.model)?
        ))
    } else {
        emit(&text)
    }
}

fn bode_config(a: &BodeArgs) -> anyhow::Result<bode::BodeConfig> {
    if !(1..=3).contains(&a.joint) {
        bail!(
            "--joint {}: no such joint; expected 1 (base yaw), 2 (shoulder) or 3 (elbow)",
            a.joint
        );
    }
    if !(a.amplitude_rad > 0.0 && a.amplitude_rad <= 0.8) {
        bail!(
            "--amplitude-rad {}: expected an amplitude in (0, 0.8] rad",
            a.amplitude_rad
        );
    }
    if !(a.f_min_hz > 0.0 && a.f_min_hz.is_finite()) {
        bail!("--f-min-hz {}: expected a positive frequency", a.f_min_hz);
    }
    if !(a.f_max_hz > a.f_min_hz && a.f_max_hz <= 50.0) {
        bail!(
            "frequency range {}–{} Hz is empty or inverted: expected f-min < f-max ≤ 50 Hz",
            a.f_min_hz,
            a.f_max_hz
        );
    }
    if !(2..=200).contains(&a.points) {
        bail!("--points {}: expected 2 to 200 frequencies", a.points);
    }
    let pose_rad = match &a.pose_rad {
        None => TASK_POSE_RAD,
        Some(v) => {
            let Ok(p) = <[f64; 3]>::try_from(v.as_slice()) else {
                bail!(
                    "--pose-rad: {} angle(s) given, expected three, θ1,θ2,θ3 [rad]",
                    v.len()
                );
            };
            if p.iter().any(|x| !x.is_finite() || x.abs() > 1.5) {
                bail!("--pose-rad {p:?}: expected three finite angles within ±1.5 rad");
            }
            p
        }
    };
    if a.jobs == 0 {
        bail!("--jobs 0: expected at least one thread");
    }
    Ok(bode::BodeConfig {
        joint: (a.joint - 1) as usize,
        amplitude_rad: a.amplitude_rad,
        freqs_hz: bode::log_space(a.f_min_hz, a.f_max_hz, a.points),
        pose_rad,
        settle_s: 2.0,
        periods: 4,
        seed: a.seed,
    })
}

fn run_bode(args: BodeArgs) -> anyhow::Result<()> {
    let cfg = bode_config(&args)?;
    let device = sim::DeviceParams::load(&args.device)?;
    prepare_out_dir(&args.out)?;
    let rec = args.rec.open("simbench_bode")?;
    let result = bode::run_sim(&cfg, &device, args.jobs)?;
    if let Some(r) = &rec {
        bode::record(r, &cfg, &result)?;
        r.finish();
    }
    let title = format!(
        "θs{j}res / θs{j}cmd, free motion, amplitude {:.2} rad",
        cfg.amplitude_rad,
        j = cfg.joint + 1
    );
    let png = args.out.join("bode.png");
    let svg = args.out.join("bode.svg");
    plot::bode_plot(&result.points, result.bandwidth_hz, &title, &png, &svg)?;
    let json = serde_json::to_string_pretty(&result)?;
    std::fs::write(args.out.join("bode.json"), &json)
        .with_context(|| format!("writing {}", args.out.display()))?;
    if args.json {
        return emit(&format!("{json}\n"));
    }
    let mut text = format!(
        "joint {} | amplitude {:.3} rad | pose {:?} rad\n{:>10} {:>10} {:>10}\n",
        result.joint, result.amplitude_rad, result.pose_rad, "freq [Hz]", "gain [dB]", "phase [°]"
    );
    for p in &result.points {
        text += &format!(
            "{:>10.3} {:>10.2} {:>10.1}\n",
            p.freq_hz, p.gain_db, p.phase_deg
        );
    }
    text += &match result.bandwidth_hz {
        Some(bw) => format!("bandwidth (−3 dB): {bw:.2} Hz\n"),
        None => "bandwidth: the gain does not fall below −3 dB in this range\n".to_owned(),
    };
    text += &format!("plot: {} and {}\n", png.display(), svg.display());
    emit(&text)
}

fn run_teleop(args: TeleopArgs) -> anyhow::Result<()> {
    if !(args.hand_amplitude_m > 0.0 && args.hand_amplitude_m <= 0.08) {
        bail!(
            "--hand-amplitude-m {}: expected (0, 0.08] m (the Touch's workspace is 0.16 m wide)",
            args.hand_amplitude_m
        );
    }
    if !(args.press_force_n > 0.0 && args.press_force_n <= 3.3) {
        bail!(
            "--press-force-n {}: expected a force in (0, 3.3] N (the Touch's peak force)",
            args.press_force_n
        );
    }
    let device = sim::DeviceParams::load(&args.device)?;
    let rec = args.rec.open("simbench_teleop")?;
    let report = teleop::run(
        rec.as_ref(),
        &device,
        &teleop::TeleopConfig {
            hand_amplitude_m: args.hand_amplitude_m,
            press_force_n: args.press_force_n,
            seed: args.seed,
        },
    )?;
    if args.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&report)?))
    } else {
        emit(&report.to_string())
    }
}

fn run_bench(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchWhat::Sim => {}
        BenchWhat::Train => return run_bench_train(&args),
        BenchWhat::Policy => return run_bench_policy(&args),
    }
    if !(args.duration_s > 0.0 && args.duration_s <= 3600.0) {
        bail!("--duration-s {}: expected (0, 3600] s", args.duration_s);
    }
    let device = sim::DeviceParams::load(&args.device)?;
    let r = bench::bilateral_loop(&device, args.duration_s)?;
    if args.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&r)?))
    } else {
        emit(&format!(
            "two-arm bilateral loop: {:.1} simulated s in {:.2} wall s on one core = {:.0}× real time ({:.1} µs per 1 ms tick)\n",
            r.simulated_s, r.wall_s, r.real_time_factor, r.us_per_tick
        ))
    }
}

fn run_bench_train(args: &BenchArgs) -> anyhow::Result<()> {
    use policies::cnn_lstm::{CnnLstmConfig, LstmImpl};
    if args.reps == 0 {
        bail!("--reps 0: expected at least one timed mini-batch");
    }
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let shapes = [
        CnnLstmConfig::default(),
        CnnLstmConfig {
            hidden: 64,
            layers: 2,
            ..CnnLstmConfig::default()
        },
    ];
    let mut rows = Vec::new();
    for cfg in shapes {
        rows.push((
            cfg,
            policies::bench::training_batch(cfg, LstmImpl::Fused, 100, 300, args.reps)?,
        ));
        if args.stock {
            rows.push((
                cfg,
                policies::bench::training_batch(cfg, LstmImpl::CandleNn, 100, 300, 1)?,
            ));
        }
    }
    let peak_mib = bench::peak_rss_mib();
    // paper scale: 1500 epochs of ⌈(21 × 20 sequences × 675 training steps) / (100 × 300)⌉ batches
    let batches = 1500.0 * (21.0f64 * 20.0 * 675.0 / 30000.0).ceil();
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|(c, t)| serde_json::json!({ "architecture": c, "timing": t, "paper_scale_min": batches * t.total_ms / 60e3 }))
            .collect();
        return emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(
                &serde_json::json!({ "threads": threads, "peak_rss_mib": peak_mib, "runs": v })
            )?
        ));
    }
    let mut text = format!(
        "training mini-batch 100 × 300 steps, {threads} threads (medians; best: the fastest batch)\n{:<24} {:>10} {:>9} {:>10} {:>8} {:>9} {:>8} {:>11} {:>14}\n",
        "network", "lstm", "fwd ms", "bwd ms", "adam ms", "total ms", "best ms", "samples/s", "1500 epochs"
    );
    for (c, t) in &rows {
        text += &format!(
            "{:<24} {:>10} {:>9.1} {:>10.1} {:>8.1} {:>9.1} {:>8.1} {:>11.0} {:>10.1} min\n",
            format!("CNN({})+LSTM({}×{})", c.conv_channels, c.hidden, c.layers),
            t.lstm,
            t.forward_ms,
            t.backward_ms,
            t.update_ms,
            t.total_ms,
            t.best_ms,
            t.samples_per_s,
            batches * t.total_ms / 60e3
        );
    }
    text += &format!("peak resident memory {peak_mib:.0} MiB\n");
    emit(&text)
}

fn run_bench_policy(args: &BenchArgs) -> anyhow::Result<()> {
    const STEPS: usize = 20_000;
    let (t, what) = match &args.model {
        Some(dir) => {
            let mut p = policies::model::CnnLstmPolicy::load(dir)
                .with_context(|| format!("loading the model in {}", dir.display()))?;
            let what = format!("{}, {} network(s)", dir.display(), p.members());
            (policies::bench::policy_step(&mut p, STEPS), what)
        }
        None => (
            policies::bench::inference_step(policies::cnn_lstm::CnnLstmConfig::default(), STEPS),
            "CNN(16)+LSTM(50)".to_string(),
        ),
    };
    let t = t.map_err(|e| anyhow::anyhow!(e))?;
    if args.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&t)?))
    } else {
        emit(&format!(
            "policy step ({what}, one 20 ms step, {} steps): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs (budget 20 ms, target p99 < 500 µs)\n",
            t.steps, t.p50_us, t.p99_us, t.max_us
        ))
    }
}

fn run_replay(args: ReplayArgs) -> anyhow::Result<()> {
    if !(args.freq > 0.0 && args.freq <= sim::MAX_FREQ_HZ) {
        bail!(
            "--freq {}: expected a frequency in (0, {}] Hz",
            args.freq,
            sim::MAX_FREQ_HZ
        );
    }
    let (lo, hi) = sim::PAPER_HEIGHT_RANGE_M;
    if !(args.height >= 100.0 * lo && args.height <= 100.0 * hi) {
        bail!(
            "--height {}: expected a height of {:.0}–{:.0} cm above the desk",
            args.height,
            100.0 * lo,
            100.0 * hi
        );
    }
    let path = args
        .scenario
        .clone()
        .unwrap_or_else(|| task::scenarios_dir().join("collect.toml"));
    let plan = sim::CollectPlan::load(&path)?;
    let device = sim::DeviceParams::load(&args.device)?;
    prepare_out_dir(&args.out)?;
    let rec = args.rec.open("simbench_replay")?;
    let r = replay::run(
        &plan,
        &device,
        args.freq,
        args.height / 100.0,
        args.seed,
        &args.out,
        rec.as_ref(),
    )?;
    if args.json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(&r)?));
    }
    let row = |name: &str, c: &replay::ReplayComparison| {
        format!(
            "  {name:<38} amplitude ×{:.3}, lag {:+.1}°, erased {:.0} %\n",
            c.amplitude_ratio,
            c.phase_lag_deg,
            100.0 * c.erased_fraction
        )
    };
    let mut text = format!(
        "demonstration: {:.2} Hz command, label {:.3} Hz, {:.1} cm\n",
        r.freq_cmd_hz, r.label_freq_hz, r.height_cm
    );
    text += &format!(
        "  {:<38} amplitude ×{:.3}, lead {:+.1}°\n",
        "master θm1 vs slave θs1 in the demo",
        r.master_vs_slave.amplitude_ratio,
        -r.master_vs_slave.phase_lag_deg
    );
    text += &row("(a) master responses as commands", &r.master_replay);
    text += &row("(b) slave responses as commands", &r.slave_replay);
    text += &format!("plots: {}\n", args.out.display());
    emit(&text)
}

fn run_plot_dataset(args: PlotDatasetArgs) -> anyhow::Result<()> {
    let stats = dataset_plot::stats(&args.dir)?;
    let out = args.out.clone().unwrap_or_else(|| args.dir.join("plots"));
    prepare_out_dir(&out)?;
    let files = dataset_plot::plot(&args.dir, args.height / 100.0, &out)?;
    if args.json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(&stats)?));
    }
    let mut text = format!(
        "{:>8} {:>8} {:>9} {:>12} {:>11} {:>13} {:>13}\n",
        "height", "cmd Hz", "label Hz", "θs1 amp rad", "τs1 rms mNm", "τs1 amp mNm", "τs1 fund mNm"
    );
    for s in &stats {
        text += &format!(
            "{:>6.1}cm {:>8.2} {:>9.3} {:>12.3} {:>11.1} {:>13.1} {:>13.1}\n",
            100.0 * s.height_m,
            s.freq_cmd_hz,
            s.label_freq_hz,
            s.theta1_amplitude_rad,
            1e3 * s.tau1_rms_nm,
            1e3 * s.tau1_amplitude_nm,
            1e3 * s.tau1_fundamental_nm
        );
    }
    for f in files {
        text += &format!("plot: {}\n", f.display());
    }
    emit(&text)
}

fn run_collect(args: CollectArgs) -> anyhow::Result<()> {
    let path = args
        .scenario
        .clone()
        .unwrap_or_else(|| task::scenarios_dir().join("collect.toml"));
    let mut plan = sim::CollectPlan::load(&path)?;
    if let Some(f) = &args.freqs {
        if let Some(bad) = f.iter().find(|x| !(**x > 0.0 && **x <= sim::MAX_FREQ_HZ)) {
            bail!(
                "--freqs: {bad} Hz is not a usable frequency; expected values in (0, {}] Hz",
                sim::MAX_FREQ_HZ
            );
        }
        plan.freqs_hz = f.clone();
    }
    if let Some(h) = &args.heights {
        let (lo, hi) = sim::PAPER_HEIGHT_RANGE_M;
        if let Some(bad) = h.iter().find(|x| !(**x >= 100.0 * lo && **x <= 100.0 * hi)) {
            bail!(
                "--heights: {bad} cm is out of reach; expected heights of {:.0}–{:.0} cm",
                100.0 * lo,
                100.0 * hi
            );
        }
        plan.heights_m = h.iter().map(|x| x / 100.0).collect();
    }
    if let Some(d) = args.duration_s {
        if !(d > 0.0 && d <= 600.0) {
            bail!("--duration-s {d}: expected (0, 600] s");
        }
        plan.duration_s = d;
    }
    if let Some(s) = args.seed {
        plan.seed = s;
    }
    plan.validate()?;
    if args.jobs == 0 {
        bail!("--jobs 0: expected at least one thread");
    }
    let device = sim::DeviceParams::load(&args.device)?;
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let start = std::time::Instant::now();
    let rec = args.rec.open("simbench_collect")?;
    let manifest = collect::collect(
        &plan,
        &device,
        &args.out,
        args.force,
        args.jobs,
        progress,
        rec.as_ref(),
    )?;
    let mut text = format!(
        "{} episodes in {} ({:.1} s wall)\n{:>8} {:>8} {:>10} {:>8} {:>9} {:>8}\n",
        manifest.episodes.len(),
        args.out.display(),
        start.elapsed().as_secs_f64(),
        "freq Hz",
        "height",
        "label Hz",
        "erased",
        "force N",
        "success"
    );
    for e in &manifest.episodes {
        let get = |k: &str| e.extra.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let ok = e
            .extra
            .get("success")
            .and_then(|v| v.as_bool())
            .unwrap_or(false);
        text += &format!(
            "{:>8.2} {:>6.1}cm {:>10.3} {:>7.1}% {:>9.2} {:>8}\n",
            e.freq_cmd_hz,
            100.0 * e.height_m,
            e.label_freq_hz,
            100.0 * get("erased_fraction"),
            get("mean_normal_force_n"),
            if ok { "yes" } else { "no" }
        );
    }
    emit(&text)
}

fn run_task(task: &'static str, args: TaskArgs) -> anyhow::Result<()> {
    let path = args
        .scenario
        .clone()
        .unwrap_or_else(|| task::scenarios_dir().join(format!("{task}.toml")));
    let mut scenario = sim::Scenario::load(&path)?;
    if scenario.task() != task {
        bail!(
            "{} is a `{}` scenario; `simbench {task}` needs task = \"{task}\"",
            path.display(),
            scenario.task()
        );
    }
    if let Some(h) = args.height {
        let (lo, hi) = sim::PAPER_HEIGHT_RANGE_M;
        if !(h >= 100.0 * lo && h <= 100.0 * hi) {
            bail!("--height {h}: expected a height of {:.0}–{:.0} cm above the desk (the arm's reach)", 100.0 * lo, 100.0 * hi);
        }
        match &mut scenario {
            sim::Scenario::Erase { erase, .. } => erase.paper_height_m = h / 100.0,
            sim::Scenario::Slice { slice, .. } => slice.surface_height_m = h / 100.0,
        }
    }
    if let Some(f) = args.freq {
        if !(f > 0.0 && f <= sim::MAX_FREQ_HZ) {
            bail!(
                "--freq {f}: expected a frequency command in (0, {}] Hz",
                sim::MAX_FREQ_HZ
            );
        }
        scenario.set_freq_hz(f);
    }
    if let Some(d) = args.duration_s {
        if !(d > 0.0 && d <= 600.0) {
            bail!("--duration-s {d}: expected (0, 600] s");
        }
        scenario.set_duration_s(d);
    }
    scenario.validate()?;
    let policy: task::PolicyChoice = args.policy.parse()?;
    if !(args.script_amplitude_rad > 0.0 && args.script_amplitude_rad <= 0.6) {
        bail!(
            "--script-amplitude-rad {}: expected (0, 0.6] rad",
            args.script_amplitude_rad
        );
    }
    if !(args.script_press_n >= 0.0 && args.script_press_n <= 3.3) {
        bail!("--script-press-n {}: expected 0–3.3 N", args.script_press_n);
    }
    let device = sim::DeviceParams::load(&args.device)?;
    let script = task::ScriptParams {
        amplitude_rad: args.script_amplitude_rad,
        press_force_n: args.script_press_n,
    };
    let rec = args.rec.open(if task == "erase" {
        "simbench_erase"
    } else {
        "simbench_slice"
    })?;
    if let Some(p) = &args.trace {
        prepare_out_file(p)?;
    }
    let (report, log) = task::run(
        &scenario,
        &device,
        &policy,
        script,
        args.seed,
        &task::DriverCache::default(),
        rec.as_ref(),
    )?;
    if let Some(p) = &args.trace {
        log.write_csv(p, 1)?;
    }
    if let Some(r) = &rec {
        r.describe("run/result", "result", &serde_json::to_value(&report)?)?;
        r.finish();
    }
    if args.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&report)?))
    } else {
        emit(&report.to_string())
    }
}

/// Writes `text` to stdout; a closed pipe (`simbench … | head`) is not an error.
fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("writing to stdout"),
    }
}

/// Fails with a clear message, before any work, if the file `path` cannot be written.
fn prepare_out_file(path: &Path) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        );
    }
    let probe = dir.join(".simbench-write-test");
    std::fs::write(&probe, b"").with_context(|| {
        format!(
            "{}: directory {} is not writable",
            path.display(),
            dir.display()
        )
    })?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// Creates `dir` (and parents), failing with a clear message if it cannot be written.
fn prepare_out_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let probe = dir.join(".simbench-write-test");
    std::fs::write(&probe, b"")
        .with_context(|| format!("output directory {} is not writable", dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}
