//! `simbench bode`: the slave joint's frequency response and its figure.

#![allow(rustdoc::broken_intra_doc_links)]

use super::*;

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub(super) struct BodeArgs {
    #[command(flatten)]
    rec: RecordArgs,
    #[command(flatten)]
    device: DeviceArg,
    #[command(flatten)]
    backend: BackendArgs,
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
    #[command(flatten)]
    jobs: JobsArg,
    /// Seconds to settle at each frequency before measuring (at least two periods).
    #[arg(long, default_value_t = 2.0)]
    settle_s: f64,
    /// Overwrite an existing, non-empty output directory.
    #[arg(long)]
    force: bool,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for bode.png, bode.svg and bode.json.
    #[arg(long, default_value = "out/bode")]
    out: PathBuf,
}

fn bode_config(a: &BodeArgs) -> anyhow::Result<experiments::bode::BodeConfig> {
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
    if !(a.settle_s >= 0.0 && a.settle_s <= 60.0) {
        bail!("--settle-s {}: expected 0–60 s", a.settle_s);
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
    Ok(experiments::bode::BodeConfig {
        joint: (a.joint - 1) as usize,
        amplitude_rad: a.amplitude_rad,
        freqs_hz: experiments::bode::log_space(a.f_min_hz, a.f_max_hz, a.points),
        pose_rad,
        settle_s: a.settle_s,
        periods: 4,
        seed: a.seed,
    })
}

pub(super) fn run_bode(args: BodeArgs) -> anyhow::Result<()> {
    let cfg = bode_config(&args)?;
    let jobs = args.jobs.get()?;
    let touch = args.backend.is_touch()?;
    let (result, rig_summary, rec, _lock) = if touch {
        // the slave alone, the master absent; the rig is opened before any file is
        // written, so a missing library or device leaves nothing behind
        let mut rig = touch::open_rig("bode", &args.backend, &args.device, touch::Arms::SlaveOnly)?;
        let lock = claim_out_dir(&args.out, args.force)?;
        let rec = args.rec.open("simbench_bode")?;
        // one timeline across the loops of every frequency
        let mut observer = touch::OneClock::new(
            rec.as_ref()
                .map(|r| record::JointRecording::new(r, "ticks/")),
        );
        // run_on moves the slave to the pose (the device starts wherever it was left)
        // before each frequency; every loop checks for Ctrl-C each tick, and the rig is
        // dropped (zero torque) on every way out
        let result =
            experiments::bode::run_on_with(&mut rig, &cfg, &touch::START_MOVE, &mut observer);
        let summary = touch::close_rig(rig);
        (result?, Some(summary), rec, lock)
    } else {
        let device = args.device.load()?;
        let lock = claim_out_dir(&args.out, args.force)?;
        let rec = args.rec.open("simbench_bode")?;
        (
            experiments::bode::run_sim(&cfg, &device, jobs)?,
            None,
            rec,
            lock,
        )
    };
    if let Some(r) = &rec {
        record_bode(r, &cfg, &result)?;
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
    let mut value = serde_json::to_value(&result)?;
    value["backend"] = serde_json::json!(if touch { "touch" } else { "sim" });
    if let Some(s) = &rig_summary {
        value["touch"] = serde_json::to_value(s)?;
    }
    let json = serde_json::to_string_pretty(&value)?;
    write_file(&args.out.join("bode.json"), json.as_bytes())?;
    if args.json {
        return emit(&format!("{json}\n"));
    }
    let mut text = format!(
        "joint {} | amplitude {:.3} rad | pose {:?} rad | backend {}\n{:>10} {:>10} {:>10}\n",
        result.joint,
        result.amplitude_rad,
        result.pose_rad,
        if touch { "touch" } else { "sim" },
        "freq [Hz]",
        "gain [dB]",
        "phase [°]"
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

/// Logs the measured response to a recording: gain and phase on a `freq_index` timeline.
fn record_bode(
    rec: &record::Recorder,
    cfg: &experiments::bode::BodeConfig,
    result: &experiments::bode::BodeResult,
) -> anyhow::Result<()> {
    rec.describe("run/config", "simbench bode", &serde_json::to_value(cfg)?)?;
    rec.show_bode();
    for (i, p) in result.points.iter().enumerate() {
        rec.stream().set_time_sequence("freq_index", i as i64);
        rec.scalar("bode/freq_hz", p.freq_hz)?;
        rec.scalar("bode/gain_db", p.gain_db)?;
        rec.scalar("bode/phase_deg", p.phase_deg)?;
    }
    rec.describe("run/result", "result", &serde_json::to_value(result)?)?;
    rec.flush();
    Ok(())
}
