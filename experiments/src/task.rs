//! One trial of a task in simulation (`simbench erase`, `simbench slice`): the
//! drivers that can replace the master ([`PolicyChoice`]), the baselines'
//! demonstration, and the erasing and slicing rigs with their metrics.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use policies::baselines::{Replay, ReplaySource, Velocities};
use policies::{Policy, ScriptedStroke};
use serde::Serialize;
use sim::{
    kinematics, tasks, ArmReach, DeviceParams, EraseMetrics, Eraser, Scenario, SimRig,
    SliceMetrics, Slicer,
};

use crate::observe::TickObserver;
use crate::rigloop::{SlaveLoop, Tick};
use crate::trial::{self, MotionSummary};

/// Where the shipped scenarios live (`scenarios/` under [`sim::data_root`]).
pub fn scenarios_dir() -> PathBuf {
    sim::data_root().join("scenarios")
}

/// The shipped default model (what the default pipeline trains on the default
/// demonstrations, `scenarios/collect.toml`, which its config records).
pub fn default_model_dir() -> PathBuf {
    sim::assets_dir().join("model")
}

/// The drivers that can replace the master.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyChoice {
    /// The learned CNN-LSTM in this model directory.
    Nn(PathBuf),
    /// Motion copying: the 1.22 Hz, 5.6 cm demonstration's master, time-rescaled (of the
    /// demonstrations the compared model learned from: [`DriverCache`]). `motion-copy`
    /// keeps the recorded velocities' values, as the paper's rescaling of the data's time
    /// axis does; `motion-copy-scaled` scales them with the time axis.
    MotionCopy(Velocities),
    /// Slave replay: the same demonstration's slave responses, time-rescaled (recorded
    /// velocities, as `motion-copy`).
    SlaveReplay,
    /// [`ScriptedStroke`]: sine on joint 1, constant press; blind to the environment.
    Scripted,
}

impl std::str::FromStr for PolicyChoice {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<Self> {
        match s {
            "nn" => Ok(Self::Nn(default_model_dir())),
            "motion-copy" => Ok(Self::MotionCopy(Velocities::Recorded)),
            "motion-copy-scaled" => Ok(Self::MotionCopy(Velocities::Rescaled)),
            "slave-replay" => Ok(Self::SlaveReplay),
            "scripted" => Ok(Self::Scripted),
            path if Path::new(path).join(policies::model::CONFIG_FILE).is_file() => {
                Ok(Self::Nn(PathBuf::from(path)))
            }
            other => bail!(
                "{other}: unknown policy; expected nn (the shipped model), motion-copy, motion-copy-scaled, slave-replay, scripted, or a model directory (with {})",
                policies::model::CONFIG_FILE
            ),
        }
    }
}

impl PolicyChoice {
    /// Its name in reports and result tables.
    pub fn name(&self) -> String {
        match self {
            Self::Nn(dir) if *dir == default_model_dir() => "nn".into(),
            Self::Nn(dir) => format!("nn:{}", dir.display()),
            Self::MotionCopy(Velocities::Recorded) => "motion-copy".into(),
            Self::MotionCopy(Velocities::Rescaled) => "motion-copy-scaled".into(),
            Self::SlaveReplay => "slave-replay".into(),
            Self::Scripted => "scripted".into(),
        }
    }
}

/// Frequency and height of the demonstration the baselines replay (the paper's).
pub const BASELINE_DEMO_FREQ_HZ: f64 = 1.22;
/// Paper height of that demonstration \[m\].
pub const BASELINE_DEMO_HEIGHT_M: f64 = 0.056;
/// Playback loops over whole cycles after this much of the demonstration \[s\].
const BASELINE_STEADY_FROM_S: f64 = 3.0;

/// A demonstration for the baselines: master and slave responses at 1 kHz.
#[derive(Debug, Clone)]
pub struct Demo {
    /// Master responses.
    pub master: Vec<control::JointState>,
    /// Slave responses.
    pub slave: Vec<control::JointState>,
    /// Its FFT-peak frequency \[Hz\].
    pub label_freq_hz: f64,
}

/// Records the baselines' demonstration, by simulation: the 1.22 Hz, 5.6 cm episode of
/// the demonstrations `model` learned from (same plan, operator, environment and seed
/// as when they were collected, from its config's `dataset.scenario`). A model whose
/// config does not record them (trained before simbench did) gets the default plan's,
/// `scenarios/collect.toml`, with a note on stderr.
pub fn baseline_demo(device: &DeviceParams, model: &Path) -> anyhow::Result<Demo> {
    let config = policies::model::load_config(model)
        .with_context(|| format!("reading the model in {}", model.display()))?;
    let (plan, erase) = match &config.dataset.scenario {
        Some(scenario) => {
            let bad = |what: &str, e: serde_json::Error| {
                anyhow::anyhow!(
                    "{}: dataset.scenario.{what} is not a collection {what}: {e}",
                    model.join(policies::model::CONFIG_FILE).display()
                )
            };
            let plan: sim::CollectPlan =
                serde_json::from_value(scenario["plan"].clone()).map_err(|e| bad("plan", e))?;
            let erase: sim::EraseParams =
                serde_json::from_value(scenario["erase"].clone()).map_err(|e| bad("erase", e))?;
            plan.validate()?;
            (plan, erase)
        }
        None => {
            eprintln!(
                "note: {} does not record its demonstrations; the baselines replay scenarios/collect.toml's",
                model.display()
            );
            let plan = sim::CollectPlan::load(&scenarios_dir().join("collect.toml"))?;
            let erase = plan
                .erase
                .clone()
                .context("the collection plan's erase scenario was not loaded")?;
            (plan, erase)
        }
    };
    let spec = crate::collect::episodes(&plan)
        .into_iter()
        .find(|e| {
            (e.freq_hz - BASELINE_DEMO_FREQ_HZ).abs() < 1e-9
                && (e.height_m - BASELINE_DEMO_HEIGHT_M).abs() < 1e-9
        })
        .with_context(|| {
            format!(
                "the demonstrations of {} hold no {BASELINE_DEMO_FREQ_HZ} Hz, {} cm episode for the baselines",
                model.display(),
                BASELINE_DEMO_HEIGHT_M * 100.0
            )
        })?;
    let (ep, entry) = crate::collect::demonstrate(
        device,
        &erase,
        &plan.operator,
        plan.slave_offset.as_ref(),
        spec,
        &mut crate::observe::Unobserved,
    )?;
    Ok(Demo {
        master: crate::collect::arm_states(&ep, "master")?,
        slave: crate::collect::arm_states(&ep, "slave")?,
        label_freq_hz: entry.label_freq_hz,
    })
}

/// What building a driver may need, made once and shared by every trial of a sweep.
#[derive(Debug)]
pub struct DriverCache {
    /// The model whose demonstrations the baselines replay.
    reference_model: PathBuf,
    demo: std::sync::OnceLock<Demo>,
}

impl Default for DriverCache {
    /// The baselines replay the shipped model's demonstrations.
    fn default() -> Self {
        Self::replaying_demonstrations_of(default_model_dir())
    }
}

impl DriverCache {
    /// The baselines replay a demonstration of the dataset `model` learned from.
    pub fn replaying_demonstrations_of(model: PathBuf) -> Self {
        Self {
            reference_model: model,
            demo: std::sync::OnceLock::new(),
        }
    }

    /// For a comparison of `policies`: the baselines replay the demonstrations of the
    /// first learned model among them (the shipped model's when there is none), so that
    /// motion copying and the network learn from the same person.
    pub fn for_policies<'a>(policies: impl IntoIterator<Item = &'a PolicyChoice>) -> Self {
        policies
            .into_iter()
            .find_map(|p| match p {
                PolicyChoice::Nn(dir) => Some(Self::replaying_demonstrations_of(dir.clone())),
                _ => None,
            })
            .unwrap_or_default()
    }

    /// The model whose demonstrations the baselines replay.
    pub fn reference_model(&self) -> &Path {
        &self.reference_model
    }

    fn demo(&self, device: &DeviceParams) -> anyhow::Result<&Demo> {
        if let Some(d) = self.demo.get() {
            return Ok(d);
        }
        let d = baseline_demo(device, &self.reference_model)?;
        Ok(self.demo.get_or_init(|| d))
    }
}

fn driver(
    policy: &PolicyChoice,
    cache: &DriverCache,
    device: &DeviceParams,
    freq_hz: f64,
    scripted: impl FnOnce() -> anyhow::Result<ScriptedStroke>,
) -> anyhow::Result<Box<dyn Policy>> {
    let replay = |source, velocities| -> anyhow::Result<Box<dyn Policy>> {
        let demo = cache.demo(device)?;
        let rec = match source {
            ReplaySource::Master => &demo.master,
            ReplaySource::Slave => &demo.slave,
        };
        let r = Replay::new(
            rec,
            source,
            velocities,
            1.0 / control::CONTROL_PERIOD_S,
            demo.label_freq_hz,
            freq_hz,
            BASELINE_STEADY_FROM_S,
        )?;
        Ok(Box::new(r))
    };
    match policy {
        PolicyChoice::Nn(dir) => Ok(Box::new(
            policies::model::CnnLstmPolicy::load(dir)
                .with_context(|| format!("loading the model in {}", dir.display()))?,
        )),
        PolicyChoice::MotionCopy(velocities) => replay(ReplaySource::Master, *velocities),
        PolicyChoice::SlaveReplay => replay(ReplaySource::Slave, Velocities::Recorded),
        PolicyChoice::Scripted => Ok(Box::new(scripted()?)),
    }
}

/// Parameters of the scripted stroke.
#[derive(Debug, Clone, Copy)]
pub struct ScriptParams {
    /// Amplitude of joint 1 \[rad\].
    pub amplitude_rad: f64,
    /// Downward force the script commands \[N\].
    pub press_force_n: f64,
}

/// The script aims at a surface this high whatever the real one is \[m\], 5 mm deep.
const SCRIPT_REFERENCE_HEIGHT_M: f64 = 0.056 - 0.005;

fn scripted(
    reach: &ArmReach,
    shoulder_rad: f64,
    freq_hz: f64,
    script: ScriptParams,
) -> anyhow::Result<ScriptedStroke> {
    let center = tasks::pose_at_height(reach, shoulder_rad, SCRIPT_REFERENCE_HEIGHT_M)
        .context("script pose out of reach")?;
    let geometry = kinematics::Geometry {
        shoulder_height_m: reach.shoulder_height_m,
        upper_arm_m: reach.upper_arm_m,
        tool_m: reach.tool_m,
    };
    // the torque the slave must exert to push down on the surface with `press_force_n`
    let press = kinematics::joint_torque_from_tool_force(
        &geometry,
        &center,
        &[0.0, 0.0, -script.press_force_n],
    );
    Ok(ScriptedStroke::new(
        center,
        script.amplitude_rad,
        freq_hz,
        press,
        1.0,
    ))
}

fn reach_of(g: &kinematics::Geometry) -> ArmReach {
    ArmReach {
        shoulder_height_m: g.shoulder_height_m,
        upper_arm_m: g.upper_arm_m,
        tool_m: g.tool_m,
    }
}

/// One erasing trial's report.
#[derive(Debug, Clone, Serialize)]
pub struct EraseReport {
    /// "erase".
    pub task: &'static str,
    /// The driver.
    pub policy: String,
    /// Paper height \[cm\].
    pub height_cm: f64,
    /// Frequency command \[Hz\].
    pub freq_cmd_hz: f64,
    /// Trial length \[s\].
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Environment metrics (success, erased fraction, left the paper, forces).
    #[serde(flatten)]
    pub metrics: EraseMetrics,
    /// Motion of the slave.
    #[serde(flatten)]
    pub motion: MotionSummary,
}

/// One slicing trial's report.
#[derive(Debug, Clone, Serialize)]
pub struct SliceReport {
    /// "slice".
    pub task: &'static str,
    /// The driver.
    pub policy: String,
    /// Frequency command \[Hz\].
    pub freq_cmd_hz: f64,
    /// Trial length \[s\].
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Environment metrics.
    #[serde(flatten)]
    pub metrics: SliceMetrics,
    /// Motion of the slave.
    #[serde(flatten)]
    pub motion: MotionSummary,
}

/// Sees the ticks of either task's rig: what [`run`] needs of an observer.
pub trait TaskObserver: TickObserver<SimRig<Eraser>> + TickObserver<SimRig<Slicer>> {}

impl<T: TickObserver<SimRig<Eraser>> + TickObserver<SimRig<Slicer>>> TaskObserver for T {}

/// Runs one trial of `scenario` (an erase or a slice); returns its report and log.
pub fn run(
    scenario: &Scenario,
    device: &DeviceParams,
    policy: &PolicyChoice,
    script: ScriptParams,
    seed: u64,
    cache: &DriverCache,
    observer: &mut impl TaskObserver,
) -> anyhow::Result<(TaskReport, trial::TrialLog)> {
    let (freq, duration) = (scenario.freq_hz(), scenario.duration_s());
    match scenario {
        Scenario::Erase { erase, .. } => {
            let rig = tasks::eraser_rig(device.clone(), erase, seed)?.without_master();
            let reach = reach_of(&rig.arms().slave.geometry);
            let mut driver = driver(policy, cache, device, freq, || {
                scripted(&reach, erase.line.nominal_shoulder_rad, freq, script)
            })?;
            let (rig, log) = run_on_sim(rig, driver.as_mut(), freq, duration, observer)?;
            Ok((
                TaskReport::Erase(EraseReport {
                    task: "erase",
                    policy: policy.name(),
                    height_cm: (100.0 * erase.paper_height_m * 1e6).round() / 1e6,
                    freq_cmd_hz: freq,
                    duration_s: duration,
                    seed,
                    metrics: rig.env().metrics(),
                    motion: log.summary(),
                }),
                log,
            ))
        }
        Scenario::Slice { slice, .. } => {
            let rig = tasks::slicer_rig(device.clone(), slice, seed)?.without_master();
            let reach = reach_of(&rig.arms().slave.geometry);
            let mut driver = driver(policy, cache, device, freq, || {
                scripted(&reach, slice.nominal_shoulder_rad, freq, script)
            })?;
            let (rig, log) = run_on_sim(rig, driver.as_mut(), freq, duration, observer)?;
            Ok((
                TaskReport::Slice(SliceReport {
                    task: "slice",
                    policy: policy.name(),
                    freq_cmd_hz: freq,
                    duration_s: duration,
                    seed,
                    metrics: rig.env().metrics(),
                    motion: log.summary(),
                }),
                log,
            ))
        }
    }
}

/// Logs the environment's force on the tool, which only a simulation knows.
#[derive(Debug, Default)]
struct EnvForceLog(Vec<[f64; 3]>);

impl<E: sim::Environment> TickObserver<SimRig<E>> for EnvForceLog {
    fn on_tick(
        &mut self,
        rig: &SimRig<E>,
        _: &Tick,
        _: Option<&control::JointState>,
    ) -> anyhow::Result<()> {
        self.0.push(rig.env_force_n());
        Ok(())
    }
}

/// A trial on a simulated rig (built at its start pose), with the environment's force
/// in the log.
fn run_on_sim<E: sim::Environment>(
    rig: SimRig<E>,
    policy: &mut dyn Policy,
    freq: f64,
    duration: f64,
    observer: &mut impl TickObserver<SimRig<E>>,
) -> anyhow::Result<(SimRig<E>, trial::TrialLog)> {
    let mut lp = SlaveLoop::new(rig)?;
    let mut forces = EnvForceLog::default();
    let mut log = trial::run(
        &mut lp,
        policy,
        freq,
        duration,
        &mut (&mut forces, observer),
    )?;
    log.env_force_n = Some(forces.0);
    Ok((lp.into_rig(), log))
}

/// Either task's report.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum TaskReport {
    /// An erasing trial.
    Erase(EraseReport),
    /// A slicing trial.
    Slice(SliceReport),
}

impl std::fmt::Display for TaskReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let freq = |m: &MotionSummary| {
            m.peak_freq_hz
                .map_or("n/a".to_owned(), |x| format!("{x:.2} Hz"))
        };
        let torque = |m: &MotionSummary| {
            m.peak_torque_nm
                .map(|t| format!("{:.0}", 1e3 * t))
                .join(", ")
        };
        match self {
            Self::Erase(r) => {
                writeln!(
                    f,
                    "erase | height {:.1} cm | command {:.2} Hz | {:.0} s | policy {} | seed {}",
                    r.height_cm, r.freq_cmd_hz, r.duration_s, r.policy, r.seed
                )?;
                writeln!(
                    f,
                    "  success               {}",
                    if r.metrics.success { "yes" } else { "no" }
                )?;
                writeln!(
                    f,
                    "  erased working area   {:.1} %",
                    100.0 * r.metrics.erased_fraction
                )?;
                writeln!(
                    f,
                    "  left the paper        {}",
                    if r.metrics.left_work_area {
                        "yes"
                    } else {
                        "no"
                    }
                )?;
                writeln!(f, "  measured frequency    {}", freq(&r.motion))?;
                writeln!(
                    f,
                    "  θs1 amplitude         {:.3} rad",
                    r.motion.theta1_amplitude_rad
                )?;
                writeln!(f, "  normal force          mean {:.2} N, peak {:.2} N, contact {:.0} % of the time", r.metrics.mean_normal_force_n, r.metrics.peak_normal_force_n, 100.0 * r.metrics.contact_fraction)?;
                writeln!(f, "  peak |τs|             [{}] mN·m", torque(&r.motion))
            }
            Self::Slice(r) => {
                writeln!(
                    f,
                    "slice | command {:.2} Hz | {:.0} s | policy {} | seed {}",
                    r.freq_cmd_hz, r.duration_s, r.policy, r.seed
                )?;
                writeln!(
                    f,
                    "  success               {}",
                    if r.metrics.success { "yes" } else { "no" }
                )?;
                writeln!(
                    f,
                    "  slices / stalls       {} / {}",
                    r.metrics.slices, r.metrics.stalls
                )?;
                writeln!(
                    f,
                    "  peak blade force      {:.2} N",
                    r.metrics.peak_blade_force_n
                )?;
                writeln!(f, "  measured frequency    {}", freq(&r.motion))?;
                writeln!(
                    f,
                    "  θs1 amplitude         {:.3} rad",
                    r.motion.theta1_amplitude_rad
                )?;
                writeln!(f, "  peak |τs|             [{}] mN·m", torque(&r.motion))
            }
        }
    }
}
