//! `simbench sweep --backend touch`: the paper's manual protocol, guided. The grid's
//! trials run height block by height block on the slave device; before each block the
//! person is asked to set the paper, after each trial to judge it (the device has no
//! erased-fraction sensor). Every judged trial is written to `results.csv` at once, so
//! a sweep stopped anywhere (`q` at a prompt, Ctrl-C, a fault) continues with
//! `--resume`; the finished sweep writes the same `summary.json` and report as a
//! simulated one.

use std::io::BufRead;

use experiments::sweep::{self, SweepGrid, TrialRow, TrialSpec};

use super::sweep::SweepArgs;
use super::*;

/// What the person answered at a prompt.
enum Answer {
    Go,
    Stop,
}

/// Waits for Enter (go) or `q` / end of input (stop).
fn wait_for_enter(prompt: &str) -> Answer {
    eprint!("{prompt} — press Enter to go on, q to stop: ");
    let mut line = String::new();
    match std::io::stdin().lock().read_line(&mut line) {
        Ok(0) | Err(_) => {
            eprintln!();
            Answer::Stop
        }
        Ok(_) if line.trim().eq_ignore_ascii_case("q") => Answer::Stop,
        Ok(_) => Answer::Go,
    }
}

/// The rows already judged in `out` (for `--resume`), checked against the grid.
fn judged_rows(grid: &SweepGrid, specs: &[TrialSpec], out: &Path) -> anyhow::Result<Vec<TrialRow>> {
    let path = out.join(sweep::RESULTS_FILE);
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let rows = sweep::read_results(&path)?;
    for r in &rows {
        let spec = specs.get(r.index).with_context(|| {
            format!(
                "{}: trial {} is beyond the grid's {} trials: resume with the grid the sweep began with",
                path.display(),
                r.index,
                specs.len()
            )
        })?;
        r.matches(grid, spec, false).map_err(|why| {
            anyhow::anyhow!(
                "{}: trial {}: {why}: resume with the grid the sweep began with",
                path.display(),
                r.index
            )
        })?;
    }
    Ok(rows)
}

/// The row of a trial the person judged.
fn judged_row(
    grid: &SweepGrid,
    spec: &TrialSpec,
    height_cm: f64,
    success: bool,
    motion: &experiments::trial::MotionSummary,
    measured: &touch::Measured,
) -> TrialRow {
    TrialRow {
        index: spec.index,
        method: spec.method.clone(),
        task: grid.task.clone(),
        height_cm,
        freq_cmd_hz: spec.freq_cmd_hz,
        trial: spec.trial,
        seed: spec.seed,
        extrapolation: spec.extrapolation,
        success,
        // no sensor of it on the device
        erased_fraction: f64::NAN,
        // part of the person's verdict, not a reading
        left_work_area: false,
        peak_freq_hz: motion.peak_freq_hz.unwrap_or(f64::NAN),
        theta1_amplitude_rad: motion.theta1_amplitude_rad,
        // the reaction-force observer's estimate of the pressing force
        mean_normal_force_n: measured.mean_slave_force_z_n,
        slices: 0,
        stalls: 0,
        peak_tau1_nm: motion.peak_torque_nm[0],
        peak_tau2_nm: motion.peak_torque_nm[1],
        peak_tau3_nm: motion.peak_torque_nm[2],
    }
}

pub(super) fn run_sweep_touch(a: &SweepArgs, grid: &SweepGrid) -> anyhow::Result<()> {
    if a.shard.is_some() {
        bail!("--shard applies to simulated sweeps; a sweep on the devices runs its grid in one session (stop and --resume it)");
    }
    // every method is a learned model: the baselines replay a simulated demonstration
    let mut drivers = std::collections::BTreeMap::new();
    for m in &grid.methods {
        match m.parse::<experiments::task::PolicyChoice>().context("methods")? {
            experiments::task::PolicyChoice::Nn(dir) => {
                let p = policies::model::CnnLstmPolicy::load(&dir)
                    .with_context(|| format!("method {m}: loading the model"))?;
                drivers.insert(m.clone(), p);
            }
            other => bail!(
                "methods: {}: --backend touch runs learned models (nn or a model directory) only yet",
                other.name()
            ),
        }
    }
    let device = a.device.load()?;
    let base = sweep::base_scenario(grid)?;
    let specs = grid.trials();
    if a.resume {
        if !a.out.join(sweep::RESULTS_FILE).is_file() {
            bail!(
                "--resume: {} holds no results.csv of a sweep to continue",
                a.out.display()
            );
        }
    } else if dir_occupied(&a.out) && !a.force {
        bail!(
            "{} already exists and is not empty: --resume continues the sweep there, --force starts it again",
            a.out.display()
        );
    }
    let mut rows = if a.resume {
        judged_rows(grid, &specs, &a.out)?
    } else {
        Vec::new()
    };
    let done: std::collections::BTreeSet<usize> = rows.iter().map(|r| r.index).collect();
    // height block by height block, in the grid's order within a block
    let mut todo: Vec<&TrialSpec> = specs.iter().filter(|s| !done.contains(&s.index)).collect();
    todo.sort_by(|x, y| {
        x.height_cm
            .unwrap_or(f64::NAN)
            .total_cmp(&y.height_cm.unwrap_or(f64::NAN))
            .then(x.index.cmp(&y.index))
    });
    eprintln!(
        "sweep on the devices: {} of {} trials to run ({} judged already), {} s each",
        todo.len(),
        specs.len(),
        rows.len(),
        grid.duration_s
    );
    let results = a.out.join(sweep::RESULTS_FILE);
    let mut lock: Option<OutLock> = None;
    let mut block: Option<f64> = None;
    let mut stopped = false;
    let spec_dev = a.device.spec()?;
    for (n, spec) in todo.iter().enumerate() {
        let mut scenario = base.clone();
        scenario.set_freq_hz(spec.freq_cmd_hz);
        scenario.set_duration_s(grid.duration_s);
        if let Some(h) = spec.height_cm {
            scenario.set_surface_height_m(h / 100.0);
        }
        let (start, height_cm) = touch::start_pose(&scenario, &device, spec.seed)?;
        if block != Some(height_cm) {
            let what = if grid.task == "erase" {
                "the paper"
            } else {
                "the slicer's surface"
            };
            if let Answer::Stop = wait_for_enter(&format!(
                "sweep: set {what} to {height_cm:.1} cm above the desk"
            )) {
                stopped = true;
                break;
            }
            block = Some(height_cm);
        }
        let driver = drivers
            .get_mut(&spec.method)
            .context("a method without a driver")?;
        let mut rig = touch::open_rig("sweep", &a.backend, &a.device, touch::Arms::SlaveOnly)?;
        // the first trial that opened the devices takes the output (a missing device
        // writes nothing)
        if lock.is_none() {
            match OutLock::acquire(&a.out) {
                Ok(l) => lock = Some(l),
                Err(e) => {
                    touch::close_rig(rig);
                    return Err(e);
                }
            }
            let grid_json = serde_json::json!({
                "grid": grid,
                "shard": null,
                "total_trials": specs.len(),
                "backend": "touch",
                "judged_by": "the person at the devices; erased_fraction is not measured",
            });
            write_file(
                &a.out.join(sweep::GRID_FILE),
                (serde_json::to_string_pretty(&grid_json)? + "\n").as_bytes(),
            )?;
        }
        eprintln!(
            "sweep: trial {}/{} — {} at {:.2} Hz, {:.1} cm, repetition {}",
            n + 1,
            todo.len(),
            spec.method,
            spec.freq_cmd_hz,
            height_cm,
            spec.trial + 1
        );
        let rec = if a.record_trials {
            let path = a
                .out
                .join("recordings")
                .join(format!("trial_{:05}.rrd", spec.index));
            match record::Recorder::create(&path, "simbench_sweep", record::DEFAULT_RECORD_HZ) {
                Ok(r) => Some(r),
                Err(e) => {
                    touch::close_rig(rig);
                    return Err(e);
                }
            }
        } else {
            None
        };
        if let Some(r) = &rec {
            r.describe(
                "run/config",
                "simbench sweep trial",
                &serde_json::to_value(spec)?,
            )?;
        }
        let mut measured = touch::Measured::new(spec_dev.links.geometry());
        let mut observer = (
            &mut measured,
            rec.as_ref().map(|r| record::JointRecording::new(r, "")),
        );
        let result = touch::drive_slave(
            "sweep",
            &mut rig,
            start,
            driver,
            spec.freq_cmd_hz,
            grid.duration_s,
            &mut observer,
        );
        // zero torque before anything else
        let summary = touch::close_rig(rig);
        // a fault stops the trial with an error (the judged trials are on disk); what
        // the rig logged and rode through (a missed tick) is in its summary line; the
        // recording keeps what ran
        let (log, _) = record::finish_on_error(rec.as_ref(), result)?;
        if !summary.trips.is_empty() {
            eprintln!(
                "sweep: the rig logged {} event(s) during the trial (above); judge it as you saw it",
                summary.trips.len()
            );
        }
        let verdict = touch::ask_judgement("sweep: did the trial succeed?");
        if let Some(r) = &rec {
            let judged = verdict.map_or("unjudged", |s| if s { "success" } else { "failure" });
            r.describe(
                "run/result",
                "result",
                &serde_json::json!({ "judgement": judged, "motion": log.summary(), "measured": &measured }),
            )?;
            r.finish();
        }
        let Some(success) = verdict else {
            eprintln!("sweep: no answer: the trial is not recorded");
            stopped = true;
            break;
        };
        rows.push(judged_row(
            grid,
            spec,
            height_cm,
            success,
            &log.summary(),
            &measured,
        ));
        rows.sort_by_key(|r| r.index);
        sweep::write_results(&results, &rows)?;
    }
    if stopped || rows.len() < specs.len() {
        return emit(&format!(
            "sweep stopped: {} of {} trials judged in {}; continue with the same command and --resume\n",
            rows.len(),
            specs.len(),
            results.display()
        ));
    }
    let _lock = match lock {
        Some(l) => l,
        None => OutLock::acquire(&a.out)?,
    };
    let summary = sweep_report::write(
        grid,
        &rows,
        &device,
        &a.out,
        None,
        sweep_report::Source::Judged,
    )?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&summary)?))
    } else {
        emit(&super::sweep::summary_text(&summary, &a.out))
    }
}
