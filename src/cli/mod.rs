//! The command line: one module per command turns its arguments into the library's
//! validated configurations and renders the results; the flags shared by several
//! commands (`--record`, `--device`, `--jobs`) are defined once here.

// clap prints these doc comments as `--help` verbatim, so their unit brackets (`[Hz]`)
// stay unescaped here, although rustdoc takes them for links.
#![allow(rustdoc::broken_intra_doc_links)]

mod augment;
mod bench;
mod bode;
mod collect;
mod dataset;
mod replay;
mod select;
mod sweep;
mod sweep_touch;
mod task;
mod teleop;
mod touch;
mod train;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};
use experiments::{STROKE_AMPLITUDE_RAD, TASK_POSE_RAD};
use sim::limits;

use crate::{dataset_plot, plot, record, sweep_report, training};
use augment::AugmentArgs;
use bench::BenchArgs;
use bode::BodeArgs;
use collect::CollectArgs;
use dataset::PlotDatasetArgs;
use replay::ReplayArgs;
use select::{EnsembleArgs, SelectArgs};
use sweep::{MergeArgs, SweepArgs};
use task::TaskArgs;
use teleop::TeleopArgs;
use train::TrainArgs;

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
    /// Replay the demonstrations on the slave at other speeds; keep the successful replays as teacher data.
    Augment(AugmentArgs),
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
    /// The Touch devices the OpenHaptics library reports (name, model, serial, calibration, max forces).
    Devices(touch::DevicesArgs),
    /// Figures of a dataset or a run.
    Plot {
        #[command(subcommand)]
        what: PlotCommand,
    },
}

#[derive(Debug, Subcommand)]
enum PlotCommand {
    /// θ_s1 and τ_s1 of the demonstrations at one height, per frequency (paper Figs. 4–5).
    Dataset(PlotDatasetArgs),
}

/// `--record` and `--record-hz`, shared by every command that runs the rig.
#[derive(Debug, Clone, Args)]
pub(crate) struct RecordArgs {
    /// Write a Rerun recording of the run to this .rrd file (open it with `rerun FILE`).
    #[arg(long, value_name = "PATH.rrd")]
    record: Option<PathBuf>,
    /// Samples per simulated second in the recording.
    #[arg(long, default_value_t = record::DEFAULT_RECORD_HZ)]
    record_hz: f64,
}

impl RecordArgs {
    /// Opens the recording before anything runs, so a bad path fails first.
    pub(crate) fn open(&self, app: &'static str) -> anyhow::Result<Option<record::Recorder>> {
        self.record
            .as_deref()
            .map(|p| record::Recorder::create(p, app, self.record_hz))
            .transpose()
    }
}

/// `--device`, shared by every command that builds a rig.
#[derive(Debug, Clone, Args)]
pub(crate) struct DeviceArg {
    /// Device file: the Touch's torque limits and encoders, naming its URDF and its
    /// simulation model (delay, friction, rotor inertia). [default: the shipped
    /// assets/touch.toml]
    #[arg(long = "device", value_name = "PATH.toml")]
    path: Option<PathBuf>,
}

impl DeviceArg {
    /// The device file given, or the shipped one.
    fn path(&self) -> PathBuf {
        self.path
            .clone()
            .unwrap_or_else(|| sim::assets_dir().join("touch.toml"))
    }

    /// Reads and validates the device file.
    pub(crate) fn load(&self) -> anyhow::Result<sim::DeviceParams> {
        Ok(sim::DeviceParams::load(&self.path())?)
    }

    /// Reads the device facts alone (what the Touch backend needs; no simulation model).
    pub(crate) fn spec(&self) -> anyhow::Result<hardware::DeviceSpec> {
        Ok(hardware::DeviceSpec::load(&self.path())?)
    }
}

/// Which rig runs an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Backend {
    /// The simulated pair of Touch arms.
    Sim,
    /// Two Geomagic Touch devices (or the slave alone) through OpenHaptics.
    Touch,
}

/// `--backend`, `--master-device`, `--slave-device`, shared by every command that can
/// run on the real devices.
#[derive(Debug, Clone, Args)]
pub(crate) struct BackendArgs {
    /// The rig: `sim` (the simulated pair) or `touch` (Geomagic Touch devices through
    /// the OpenHaptics HD library; docs/hardware.md).
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    backend: Backend,
    /// The master's device name in Touch Setup (--backend touch; teleoperation needs it).
    #[arg(long, value_name = "NAME")]
    master_device: Option<String>,
    /// The slave's device name in Touch Setup (--backend touch). Default: the library's
    /// default device.
    #[arg(long, value_name = "NAME")]
    slave_device: Option<String>,
}

impl BackendArgs {
    /// Whether the command runs on the Touch devices; device names with `--backend sim`
    /// are refused (they would be ignored).
    pub(crate) fn is_touch(&self) -> anyhow::Result<bool> {
        if self.backend == Backend::Sim {
            for (flag, v) in [
                ("--master-device", &self.master_device),
                ("--slave-device", &self.slave_device),
            ] {
                if let Some(name) = v {
                    bail!("{flag} {name}: device names apply to --backend touch only");
                }
            }
        }
        Ok(self.backend == Backend::Touch)
    }
}

/// Most threads a command may be asked to use: more than a machine has cores only
/// costs memory and switches.
const MAX_JOBS: usize = 1024;

/// `--jobs`, shared by every command that runs simulations in parallel.
#[derive(Debug, Clone, Args)]
pub(crate) struct JobsArg {
    /// Simulations run in parallel (threads).
    #[arg(long = "jobs", value_name = "N", default_value_t = default_jobs())]
    n: usize,
}

impl JobsArg {
    /// The checked thread count.
    pub(crate) fn get(&self) -> anyhow::Result<usize> {
        match self.n {
            0 => bail!("--jobs 0: expected at least one thread"),
            n if n > MAX_JOBS => bail!("--jobs {n}: expected at most {MAX_JOBS} threads"),
            n => Ok(n),
        }
    }
}

pub(crate) fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bode(args) => bode::run_bode(args),
        Command::Teleop(args) => teleop::run_teleop(args),
        Command::Bench(args) => bench::run_bench(args),
        Command::Erase(args) => task::run_task("erase", args),
        Command::Slice(args) => task::run_task("slice", args),
        Command::Collect(args) => collect::run_collect(args),
        Command::Plot {
            what: PlotCommand::Dataset(args),
        } => dataset::run_plot_dataset(args),
        Command::Replay(args) => replay::run_replay(args),
        Command::Devices(args) => touch::run_devices(args),
        Command::Augment(args) => augment::run_augment(args),
        Command::Train(args) => train::run_train(args),
        Command::Sweep(args) => sweep::run_sweep(args),
        Command::Merge(args) => sweep::run_merge(args),
        Command::Select(args) => select::run_select(args),
        Command::Ensemble(args) => select::run_ensemble(args),
    }
}

/// Writes `text` to stdout; a closed pipe (`simbench … | head`) is not an error.
pub(crate) fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("writing to stdout"),
    }
}

/// Fails with a clear message, before any work, if the file `path` cannot be written,
/// or if something other than a regular file is there (a device node, a FIFO, a
/// symbolic link, a directory): outputs are written under a temporary name and renamed
/// over `path`, which would replace such a thing rather than write to it.
pub(crate) fn prepare_out_file(path: &Path) -> anyhow::Result<()> {
    refuse_non_regular(path)?;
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

/// Takes `dir` for a command's output, as every command does: creates it, locks it
/// ([`OutLock`], held until the returned lock drops), refuses it when it already holds
/// something unless `force`, and fails with a clear message if it cannot be written.
pub(crate) fn claim_out_dir(dir: &Path, force: bool) -> anyhow::Result<OutLock> {
    let lock = OutLock::acquire(dir)?;
    if !force && dir_occupied(dir) {
        bail!(
            "{} already exists and is not empty: choose another --out or pass --force to overwrite it",
            dir.display()
        );
    }
    let probe = dir.join(".simbench-write-test");
    std::fs::write(&probe, b"")
        .with_context(|| format!("output directory {} is not writable", dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(lock)
}

/// Refuses an existing `path` that is not a regular file.
pub(crate) fn refuse_non_regular(path: &Path) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(meta) if !meta.file_type().is_file() => {
            let what = if meta.file_type().is_symlink() {
                "a symbolic link"
            } else if meta.is_dir() {
                "a directory"
            } else {
                "not a regular file (a device, FIFO or socket)"
            };
            bail!(
                "{}: is {what}; expected a regular file or a new path",
                path.display()
            )
        }
        _ => Ok(()),
    }
}

/// Refuses two outputs of one run that name the same file (`--trace x --record x`).
pub(crate) fn refuse_same_output(a: (&str, &Path), b: (&str, &Path)) -> anyhow::Result<()> {
    if a.1 == b.1 || same_path(a.1, b.1) {
        bail!(
            "{} and {} both name {}: expected two different files",
            a.0,
            b.0,
            a.1.display()
        );
    }
    Ok(())
}

/// Writes `bytes` to `path` under a temporary name beside it, then renames it over
/// `path`: a reader never sees half a file, and a failed write leaves the old one.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    refuse_non_regular(path)?;
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let part = path.with_file_name(format!(".{name}.{}.part", std::process::id()));
    std::fs::write(&part, bytes).with_context(|| format!("writing {}", path.display()))?;
    std::fs::rename(&part, path).with_context(|| format!("writing {}", path.display()))
}

/// An exclusive lock on an output directory (`flock` on the directory itself: no lock
/// file to clean up), held until it drops; the kernel releases it when the process ends,
/// however it ends. Two runs into one directory cannot both proceed: the second fails
/// at once.
#[derive(Debug)]
pub(crate) struct OutLock {
    _dir: std::fs::File,
}

impl OutLock {
    /// Creates `dir` if needed and locks it.
    pub(crate) fn acquire(dir: &Path) -> anyhow::Result<Self> {
        refuse_non_regular_dir(dir)?;
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        let handle = std::fs::File::open(dir)
            .with_context(|| format!("cannot open output directory {}", dir.display()))?;
        match handle.try_lock() {
            Ok(()) => Ok(Self { _dir: handle }),
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "{}: another simbench run is writing there; wait for it or choose another output",
                dir.display()
            ),
            Err(std::fs::TryLockError::Error(e)) => {
                Err(e).with_context(|| format!("cannot lock {}", dir.display()))
            }
        }
    }
}

/// Refuses an output directory path that exists as something other than a directory.
fn refuse_non_regular_dir(dir: &Path) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(dir) {
        Ok(meta) if !meta.is_dir() => bail!(
            "{}: exists and is not a directory; expected a directory or a new path",
            dir.display()
        ),
        _ => Ok(()),
    }
}

/// Whether `dir` exists and holds anything.
pub(crate) fn dir_occupied(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some())
}

/// Whether two paths name one existing file or directory.
pub(crate) fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
