//! `simbench replay`: the preliminary experiment of §IV-B and its figures.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct ReplayArgs {
    #[command(flatten)]
    backend: BackendArgs,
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
    /// Overwrite an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    device: DeviceArg,
    /// Dataset whose demonstration is replayed (--backend touch: one recorded on the
    /// devices with `simbench collect --backend touch`); its episode nearest --freq and
    /// --height.
    #[arg(long)]
    data: Option<PathBuf>,
}

pub(super) fn run_replay(args: ReplayArgs) -> anyhow::Result<()> {
    limits::FREQ_HZ.check("--freq", args.freq)?;
    limits::SURFACE_HEIGHT_CM.check("--height", args.height)?;
    if args.backend.is_touch()? {
        return run_replay_touch(&args);
    }
    if args.data.is_some() {
        bail!("--data applies to --backend touch (the simulation records its own demonstration)");
    }
    let path = args
        .scenario
        .clone()
        .unwrap_or_else(|| experiments::task::scenarios_dir().join("collect.toml"));
    let plan = sim::CollectPlan::load(&path)?;
    let device = args.device.load()?;
    let _lock = claim_out_dir(&args.out, args.force)?;
    let rec = args.rec.open("simbench_replay")?;
    let observer = |prefix: &str| rec.as_ref().map(|r| record::SimRecording::new(r, prefix));
    let (r, traces) = experiments::replay::run(
        &plan,
        &device,
        args.freq,
        args.height / 100.0,
        args.seed,
        observer,
    )?;
    replay_figures(&traces, &args.out, r.label_freq_hz, args.height / 100.0)?;
    if let Some(rec) = &rec {
        rec.describe("run/result", "simbench replay", &serde_json::to_value(&r)?)?;
        rec.finish();
    }
    render(&args, &r)
}

/// The demonstration's episode in `data` nearest `freq_hz` and `height_m`.
fn nearest_episode(
    data: &Path,
    freq_hz: f64,
    height_m: f64,
) -> anyhow::Result<(policies::dataset::Episode, policies::dataset::EpisodeEntry)> {
    let manifest = policies::dataset::Manifest::load(data)?;
    let entry = manifest
        .episodes
        .iter()
        .min_by(|a, b| {
            let d = |e: &policies::dataset::EpisodeEntry| {
                ((e.freq_cmd_hz - freq_hz) / freq_hz).abs()
                    + ((e.height_m - height_m) / height_m).abs()
            };
            d(a).total_cmp(&d(b))
        })
        .with_context(|| format!("{}: the dataset holds no episodes", data.display()))?
        .clone();
    let episode = policies::dataset::Manifest::read_episode(data, &entry)?;
    Ok((episode, entry))
}

/// Both replays on the slave device of a demonstration recorded on the devices: the
/// slave is moved to the demonstration's first pose before each, then driven tick by
/// tick with the recorded responses; what the devices measure is compared with the
/// recording (no sensor measures the erased fraction: NaN).
fn run_replay_touch(args: &ReplayArgs) -> anyhow::Result<()> {
    let data = args.data.as_deref().context(
        "--backend touch replays a demonstration recorded on the devices: give its dataset with --data DIR (simbench collect --backend touch)",
    )?;
    let (demo, entry) = nearest_episode(data, args.freq, args.height / 100.0)?;
    eprintln!(
        "replay: {} of {} ({:.2} Hz command, label {:.3} Hz, {:.1} cm)",
        entry.file,
        data.display(),
        entry.freq_cmd_hz,
        entry.label_freq_hz,
        100.0 * entry.height_m
    );
    let mut rig = touch::open_rig(
        "replay",
        &args.backend,
        &args.device,
        touch::Arms::SlaveOnly,
    )?;
    let claimed = claim_out_dir(&args.out, args.force)
        .and_then(|lock| Ok((lock, args.rec.open("simbench_replay")?)));
    let (_lock, rec) = match claimed {
        Ok(c) => c,
        Err(e) => {
            touch::close_rig(rig);
            return Err(e);
        }
    };
    let replay = |part: &str,
                  commands: &dyn Fn(usize) -> control::JointState,
                  ticks: usize|
     -> anyhow::Result<(Vec<control::JointState>, f64)> {
        let mut lp = experiments::rigloop::SlaveLoop::new(&mut rig)?;
        let target = touch::slave_target(lp.rig, commands(0).theta_rad)?;
        eprintln!("replay: {part} moving the slave to the demonstration's first pose");
        experiments::rigloop::move_to_start(&mut lp, target, &touch::START_MOVE)?;
        let mut lp = experiments::rigloop::SlaveLoop::new(lp.into_rig())?;
        eprintln!(
            "replay: {part} {:.1} s of recorded commands (Ctrl-C stops it)",
            ticks as f64 * control::CONTROL_PERIOD_S
        );
        // each replay its own part of the recording (`replay_master/`, `replay_slave/`)
        let mut obs = rec.as_ref().map(|r| record::JointRecording::new(r, part));
        let out = experiments::replay::drive(&mut lp, commands, ticks, &mut obs)?;
        Ok((out, f64::NAN))
    };
    let result = experiments::replay::analyse(
        &demo,
        entry.label_freq_hz,
        entry.freq_cmd_hz,
        entry.height_m,
        replay,
    );
    // zero torque before anything else
    let summary = touch::close_rig(rig);
    let (r, traces) = record::finish_on_error(rec.as_ref(), result)?;
    replay_figures(&traces, &args.out, r.label_freq_hz, entry.height_m)?;
    if let Some(rec) = &rec {
        rec.describe("run/result", "simbench replay", &serde_json::to_value(&r)?)?;
        rec.finish();
    }
    let mut value = serde_json::to_value(&r)?;
    value["backend"] = serde_json::json!("touch");
    value["demonstration"] = serde_json::json!(data.join(&entry.file).display().to_string());
    value["touch"] = serde_json::to_value(&summary)?;
    write_file(
        &args.out.join("replay.json"),
        (serde_json::to_string_pretty(&value)? + "\n").as_bytes(),
    )?;
    render(args, &r)
}

/// The report on stdout.
fn render(args: &ReplayArgs, r: &experiments::replay::ReplayReport) -> anyhow::Result<()> {
    if args.json {
        return emit(&format!("{}\n", serde_json::to_string_pretty(r)?));
    }
    let row = |name: &str, c: &experiments::replay::ReplayComparison| {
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

/// The paper's Figs. 9–10: 3 s of θ_s1 and τ_s1, original and both replays.
fn replay_figures(
    traces: &experiments::replay::ReplayTraces,
    out: &Path,
    label_freq_hz: f64,
    height_m: f64,
) -> anyhow::Result<()> {
    let (t, skip) = (&traces.time_s, traces.skip);
    let window = |v: &[f64]| -> Vec<(f64, f64)> {
        (skip..(skip + 3000).min(v.len()))
            .step_by(2)
            .map(|k| (t[k], v[k]))
            .collect()
    };
    for (name, y, series) in [
        ("replay_theta_s1", "θs1 [rad]", &traces.theta_s1_rad),
        ("replay_tau_s1", "τs1 [N·m]", &traces.tau_s1_nm),
    ] {
        let data: Vec<Vec<(f64, f64)>> = series.iter().map(|s| window(s)).collect();
        let labels = [
            "original slave response",
            "(a) master responses as commands",
            "(b) slave responses as commands",
        ];
        let s: Vec<plot::Series<'_>> = labels
            .iter()
            .zip(&data)
            .map(|(l, xy)| plot::Series { label: l, xy })
            .collect();
        let title = format!(
            "replay of a {:.2} Hz demonstration at {:.1} cm",
            label_freq_hz,
            100.0 * height_m
        );
        plot::line_plot(
            &s,
            &title,
            "time [s]",
            y,
            &out.join(format!("{name}.png")),
            &out.join(format!("{name}.svg")),
        )?;
    }
    Ok(())
}
