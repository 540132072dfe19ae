//! `simbench erase` and `simbench slice`: one autonomous trial and its report.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct TaskArgs {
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
    /// time-rescaled, the recorded values moved in time as the paper does),
    /// `motion-copy-scaled` (the same with its velocities scaled by the time factor),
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
    /// Perturb the simulated world: factors NAME=F, comma-separated, on eraser-friction,
    /// eraser-stiffness, rotor-inertia, joint-friction (as `simbench sweep --perturb`).
    #[arg(long, value_name = "SPEC")]
    perturb: Option<sim::Perturbation>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Write the trial's time series to this CSV file: time, the slave's response and
    /// command (θ, θ̇, τ per joint) and the environment's force, every millisecond.
    #[arg(long, value_name = "PATH.csv")]
    trace: Option<PathBuf>,
    #[command(flatten)]
    device: DeviceArg,
    #[command(flatten)]
    backend: BackendArgs,
    /// Who judges the trial's success on --backend touch (the device has no sensor of
    /// it): `ask` (y/n on stdin after the trial) or `later` (stored as unjudged).
    #[arg(long, value_enum, default_value_t = Judge::Ask)]
    judge: Judge,
    /// Overwrite an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Directory for the trial's report.json (--backend touch; default out/<task>-touch).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl TaskArgs {
    /// `--trace` and `--record` must name two files.
    fn refuse_same_outputs(&self) -> anyhow::Result<()> {
        match (&self.trace, &self.rec.record) {
            (Some(t), Some(r)) => refuse_same_output(("--trace", t), ("--record", r)),
            _ => Ok(()),
        }
    }
}

/// Who judges a trial on the devices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Judge {
    /// The person, y/n on stdin after the trial.
    Ask,
    /// Nobody now: the report stores the trial as unjudged.
    Later,
}

pub(super) fn run_task(task: &'static str, args: TaskArgs) -> anyhow::Result<()> {
    let path = args
        .scenario
        .clone()
        .unwrap_or_else(|| experiments::task::scenarios_dir().join(format!("{task}.toml")));
    let mut scenario = sim::Scenario::load(&path)?;
    if scenario.task() != task {
        bail!(
            "{} is a `{}` scenario; `simbench {task}` needs task = \"{task}\"",
            path.display(),
            scenario.task()
        );
    }
    if let Some(h) = args.height {
        limits::SURFACE_HEIGHT_CM.check("--height", h)?;
        match &mut scenario {
            sim::Scenario::Erase { erase, .. } => erase.paper_height_m = h / 100.0,
            sim::Scenario::Slice { slice, .. } => slice.surface_height_m = h / 100.0,
        }
    }
    if let Some(f) = args.freq {
        limits::FREQ_HZ.check("--freq", f)?;
        scenario.set_freq_hz(f);
    }
    if let Some(d) = args.duration_s {
        limits::DURATION_S.check("--duration-s", d)?;
        scenario.set_duration_s(d);
    }
    if let Some(p) = &args.perturb {
        p.apply_to_scenario(&mut scenario);
    }
    scenario.validate()?;
    let policy: experiments::task::PolicyChoice = args.policy.parse().context("--policy")?;
    if !(args.script_amplitude_rad > 0.0 && args.script_amplitude_rad <= 0.6) {
        bail!(
            "--script-amplitude-rad {}: expected (0, 0.6] rad",
            args.script_amplitude_rad
        );
    }
    if !(args.script_press_n >= 0.0 && args.script_press_n <= 3.3) {
        bail!("--script-press-n {}: expected 0–3.3 N", args.script_press_n);
    }
    if args.backend.is_touch()? {
        if let Some(p) = args.perturb {
            bail!("--perturb {p}: a perturbation changes the simulated world; on --backend touch change the real one");
        }
        return run_task_touch(task, args, &scenario, &policy);
    }
    if args.judge != Judge::Ask || args.out.is_some() || args.force {
        bail!("--judge, --out and --force apply to --backend touch only (a simulated trial measures its own success and writes no report)");
    }
    let mut device = args.device.load()?;
    if let Some(p) = &args.perturb {
        p.apply_to_device(&mut device);
        device.validate()?;
    }
    let script = experiments::task::ScriptParams {
        amplitude_rad: args.script_amplitude_rad,
        press_force_n: args.script_press_n,
    };
    args.refuse_same_outputs()?;
    let rec = args.rec.open(if task == "erase" {
        "simbench_erase"
    } else {
        "simbench_slice"
    })?;
    if let Some(p) = &args.trace {
        prepare_out_file(p)?;
    }
    if let Some(r) = &rec {
        r.describe(
            "run/config",
            &format!("simbench {} (seed {})", scenario.task(), args.seed),
            &serde_json::to_value(&scenario)?,
        )?;
    }
    let mut observer = rec.as_ref().map(|r| {
        (
            record::SimRecording::new(r, ""),
            record::FrequencyPlots::new(r, scenario.freq_hz()),
        )
    });
    let result = experiments::task::run(
        &scenario,
        &device,
        &policy,
        script,
        args.seed,
        &experiments::task::DriverCache::default(),
        &mut observer,
    );
    if let Some(r) = &rec {
        // an interrupted or failed trial keeps its recording up to where it stopped
        if let Ok((report, _)) = &result {
            r.describe("run/result", "result", &serde_json::to_value(report)?)?;
        }
        r.finish();
    }
    let (report, log) = result?;
    if let Some(p) = &args.trace {
        log.write_csv(p, 1)?;
    }
    let perturbed = args.perturb.filter(|p| !p.is_none());
    if args.json {
        /// The report, and the perturbation of the world it ran in, if any.
        #[derive(serde::Serialize)]
        struct Json<'a, T: serde::Serialize> {
            #[serde(flatten)]
            report: &'a T,
            #[serde(skip_serializing_if = "Option::is_none")]
            perturb: Option<sim::Perturbation>,
        }
        let json = Json {
            report: &report,
            perturb: perturbed,
        };
        emit(&format!("{}\n", serde_json::to_string_pretty(&json)?))
    } else {
        let text = report.to_string();
        match perturbed {
            // the perturbation on the header line
            Some(p) => match text.split_once('\n') {
                Some((head, rest)) => emit(&format!("{head} | perturbed: {p}\n{rest}")),
                None => emit(&format!("{text} | perturbed: {p}\n")),
            },
            None => emit(&text),
        }
    }
}

/// One trial on the Touch slave: what it measured and how it was judged.
#[derive(Debug, serde::Serialize)]
struct TouchTrialReport {
    task: &'static str,
    /// Where the result came from: the real devices (or the stand-in library CI uses).
    backend: &'static str,
    policy: String,
    /// The surface height the person set, as given (the device does not measure it) \[cm\].
    height_cm: f64,
    freq_cmd_hz: f64,
    duration_s: f64,
    /// The person's verdict: "success", "failure" or "unjudged".
    judgement: &'static str,
    /// Frequency, stroke and peak RFOB torques of the slave.
    #[serde(flatten)]
    motion: experiments::trial::MotionSummary,
    /// Commanded torques, RFOB torques and the forces they imply.
    measured: touch::Measured,
    /// How the policy's thread kept up (late steps held the previous command).
    policy_timing: experiments::trial::PolicyTiming,
    /// The rig's counters and trips.
    rig: touch::RigSummary,
}

/// The policy replaces the master every 20 ms (`experiments::trial::run` on a slave
/// loop over the device); the person judges success. Nothing is written before the rig
/// opened.
fn run_task_touch(
    task: &'static str,
    args: TaskArgs,
    scenario: &sim::Scenario,
    policy: &experiments::task::PolicyChoice,
) -> anyhow::Result<()> {
    let experiments::task::PolicyChoice::Nn(model) = policy else {
        bail!(
            "--policy {}: --backend touch runs a learned model (nn or a model directory) only yet",
            policy.name()
        );
    };
    let (start, height_cm) = touch::start_pose(scenario, &args.device.load()?, args.seed)?;
    let mut driver = policies::model::CnnLstmPolicy::load(model)
        .with_context(|| format!("loading the model in {}", model.display()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/{task}-touch")));
    let spec = args.device.spec()?;
    let mut rig = touch::open_rig(task, &args.backend, &args.device, touch::Arms::SlaveOnly)?;
    let prepared = (|| -> anyhow::Result<_> {
        args.refuse_same_outputs()?;
        let lock = claim_out_dir(&out, args.force)?;
        if let Some(p) = &args.trace {
            prepare_out_file(p)?;
        }
        let rec = args.rec.open(if task == "erase" {
            "simbench_erase"
        } else {
            "simbench_slice"
        })?;
        if let Some(r) = &rec {
            r.describe(
                "run/config",
                &format!("simbench {task} --backend touch"),
                &serde_json::to_value(scenario)?,
            )?;
        }
        Ok((rec, lock))
    })();
    let (rec, _lock) = match prepared {
        Ok(r) => r,
        Err(e) => {
            touch::close_rig(rig);
            return Err(e);
        }
    };
    let (freq, duration) = (scenario.freq_hz(), scenario.duration_s());
    let mut measured = touch::Measured::new(spec.links.geometry());
    let mut observer = (
        &mut measured,
        rec.as_ref().map(|r| record::JointRecording::new(r, "")),
    );
    let result = touch::drive_slave(
        task,
        &mut rig,
        start,
        &mut driver,
        freq,
        duration,
        &mut observer,
    );
    // zero torque before anything else
    let summary = touch::close_rig(rig);
    let (log, policy_timing) = record::finish_on_error(rec.as_ref(), result)?;
    if let Some(p) = &args.trace {
        log.write_csv(p, 1)?;
    }
    let judgement = match args.judge {
        Judge::Later => "unjudged",
        Judge::Ask => match touch::ask_judgement(&format!("{task}: did the trial succeed?")) {
            Some(true) => "success",
            Some(false) => "failure",
            None => {
                eprintln!("{task}: no answer on stdin: stored as unjudged");
                "unjudged"
            }
        },
    };
    let report = TouchTrialReport {
        task,
        backend: "touch",
        policy: policy.name(),
        height_cm: (height_cm * 1e6).round() / 1e6,
        freq_cmd_hz: freq,
        duration_s: duration,
        judgement,
        motion: log.summary(),
        measured,
        policy_timing,
        rig: summary,
    };
    let json = serde_json::to_string_pretty(&report)?;
    let path = out.join("report.json");
    write_file(&path, format!("{json}\n").as_bytes())?;
    if let Some(r) = &rec {
        r.describe("run/result", "result", &serde_json::to_value(&report)?)?;
        r.finish();
    }
    if args.json {
        return emit(&format!("{json}\n"));
    }
    let m = &report.motion;
    emit(&format!(
        "{task} | backend touch | height {:.1} cm (as set) | command {:.2} Hz | {:.0} s | policy {}\n  \
         judgement             {}\n  \
         measured frequency    {}\n  \
         θs1 amplitude         {:.3} rad\n  \
         peak |τs| commanded   [{}] mN·m\n  \
         peak |τres| (RFOB)    [{}] mN·m\n  \
         slave force (RFOB)    peak {:.2} N, mean vertical {:.2} N\n  \
         policy steps {} ({} late, longest {:.2} ms)\n  \
         missed ticks {} | trips {}\n  \
         report: {}\n",
        report.height_cm,
        freq,
        duration,
        report.policy,
        judgement,
        m.peak_freq_hz.map_or("n/a".to_owned(), |x| format!("{x:.2} Hz")),
        m.theta1_amplitude_rad,
        report.measured.peak_slave_torque_nm.map(|t| format!("{:.0}", 1e3 * t)).join(", "),
        m.peak_torque_nm.map(|t| format!("{:.0}", 1e3 * t)).join(", "),
        report.measured.peak_slave_force_n,
        report.measured.mean_slave_force_z_n,
        policy_timing.steps,
        policy_timing.late,
        1e3 * policy_timing.max_step_s,
        report.rig.missed_ticks,
        report.rig.trips.len(),
        path.display(),
    ))
}
