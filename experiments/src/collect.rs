//! Demonstrations under four-channel bilateral control (paper §III-A): a
//! [`Demonstrator`] moves the master of any [`Rig`] while the loop records both arms;
//! `simbench collect` runs the simulated operator on the erasing rig and writes a
//! Parquet dataset.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

use anyhow::Context;
use control::{JointState, Rig};
use policies::dataset::{
    ColumnSpec, DatasetWriter, Episode, EpisodeEntry, Manifest, FORMAT, FORMAT_VERSION,
};
use sim::{
    tasks, CollectPlan, DeviceParams, EraseParams, Eraser, Operator, OperatorParams, SimRig,
};

use crate::observe::{Progress, TickObserver};
use crate::rigloop::{BilateralLoop, Tick};

/// Who moves the master in a demonstration: a person's hand on a real device, or the
/// simulated operator (which pushes the simulated master and may add privileged
/// columns that only a simulation can measure).
pub trait Demonstrator<R> {
    /// Acts on the rig before each tick (a simulated hand pushes the master; a real
    /// person's hand needs nothing from the program).
    fn act(&mut self, _rig: &mut R) {}

    /// The extra columns this demonstrator writes after the arms' (units, meanings);
    /// privileged: for analysis, never policy inputs.
    fn privileged_columns(&self) -> Vec<ColumnSpec> {
        Vec::new()
    }

    /// Appends this tick's values of [`Demonstrator::privileged_columns`] to `row`.
    fn push_privileged(&self, _rig: &R, _row: &mut Vec<f64>) {}
}

/// The columns every demonstration has: time and both arms' responses and torques.
pub fn arm_columns() -> Vec<ColumnSpec> {
    let mut cols = vec![col("time_s", "s", "simulated time")];
    for arm in ["master", "slave"] {
        for j in 1..=3 {
            cols.push(col(
                &format!("{arm}_theta{j}_rad"),
                "rad",
                &format!("{arm} joint {j} angle response θ (encoder)"),
            ));
        }
        for j in 1..=3 {
            cols.push(col(
                &format!("{arm}_omega{j}_rad_s"),
                "rad/s",
                &format!("{arm} joint {j} velocity θ̇ (pseudo-derivative)"),
            ));
        }
        for j in 1..=3 {
            cols.push(col(
                &format!("{arm}_tau{j}_nm"),
                "N·m",
                &format!("{arm} joint {j} reaction torque τ_res (RFOB)"),
            ));
        }
        for j in 1..=3 {
            cols.push(col(
                &format!("{arm}_torque_ref{j}_nm"),
                "N·m",
                &format!("{arm} joint {j} motor torque command (eq. 1 + DOB, saturated)"),
            ));
        }
    }
    cols
}

/// The simulated operator's privileged columns: its hand force, the paper's force on
/// the eraser and the erased fraction.
fn simulated_operator_columns() -> Vec<ColumnSpec> {
    let mut cols = Vec::new();
    for a in ["x", "y", "z"] {
        cols.push(col(&format!("hand_force_{a}_n"), "N", "operator's hand force on the master's stylus (world frame; privileged, not a policy input)"));
    }
    for a in ["x", "y", "z"] {
        cols.push(col(
            &format!("contact_force_{a}_n"),
            "N",
            "paper's force on the eraser (slave base frame; privileged)",
        ));
    }
    cols.push(col(
        "erased_fraction",
        "-",
        "erased fraction of the working area (privileged)",
    ));
    cols
}

/// The columns of a simulated demonstration, with units and meanings.
pub fn schema() -> Vec<ColumnSpec> {
    let mut cols = arm_columns();
    cols.extend(simulated_operator_columns());
    cols
}

/// The simulated person of [`sim::Operator`] on the erasing rig.
#[derive(Debug)]
pub struct SimulatedOperator(pub Operator);

impl Demonstrator<SimRig<Eraser>> for SimulatedOperator {
    fn act(&mut self, rig: &mut SimRig<Eraser>) {
        self.0.act(rig);
    }

    fn privileged_columns(&self) -> Vec<ColumnSpec> {
        simulated_operator_columns()
    }

    fn push_privileged(&self, rig: &SimRig<Eraser>, row: &mut Vec<f64>) {
        row.extend_from_slice(&self.0.hand_force_n());
        row.extend_from_slice(&rig.env_force_n());
        row.push(rig.env().erased_fraction());
    }
}

/// Records `ticks` ticks of a demonstration by `person` on `lp`: one row per tick, the
/// arms' columns then the demonstrator's. `observer` sees each tick with the slave's
/// bilateral command.
pub fn record_episode<R: Rig, D: Demonstrator<R>>(
    lp: &mut BilateralLoop<R>,
    person: &mut D,
    ticks: usize,
    observer: &mut impl DemoObserver<R, D>,
) -> anyhow::Result<Episode> {
    let mut names: Vec<String> = arm_columns().into_iter().map(|c| c.name).collect();
    names.extend(person.privileged_columns().into_iter().map(|c| c.name));
    let mut ep = Episode::with_columns(&names);
    let mut row = Vec::with_capacity(names.len());
    for _ in 0..ticks {
        crate::interrupt::check()?;
        person.act(&mut lp.rig);
        let tick = lp.tick()?;
        row.clear();
        row.push(tick.time_s);
        for (state, torque) in [
            (tick.response.master, tick.torque_nm.master),
            (tick.response.slave, tick.torque_nm.slave),
        ] {
            push_state(&mut row, &state);
            row.extend_from_slice(&torque);
        }
        person.push_privileged(&lp.rig, &mut row);
        ep.push_row(&row);
        observer.on_tick(&lp.rig, &tick, person)?;
    }
    Ok(ep)
}

/// Sees a demonstration's ticks on a rig of type `R`, with its demonstrator.
pub trait DemoObserver<R, D> {
    /// Once, before the first tick.
    fn on_start(&mut self, _rig: &R) -> anyhow::Result<()> {
        Ok(())
    }
    /// After each tick.
    fn on_tick(&mut self, rig: &R, tick: &Tick, person: &D) -> anyhow::Result<()>;
}

impl<R, D> DemoObserver<R, D> for crate::observe::Unobserved {
    fn on_tick(&mut self, _: &R, _: &Tick, _: &D) -> anyhow::Result<()> {
        Ok(())
    }
}

impl<R, D, T: DemoObserver<R, D> + ?Sized> DemoObserver<R, D> for &mut T {
    fn on_start(&mut self, rig: &R) -> anyhow::Result<()> {
        (**self).on_start(rig)
    }
    fn on_tick(&mut self, rig: &R, tick: &Tick, person: &D) -> anyhow::Result<()> {
        (**self).on_tick(rig, tick, person)
    }
}

impl<R, D, T: DemoObserver<R, D>> DemoObserver<R, D> for Option<T> {
    fn on_start(&mut self, rig: &R) -> anyhow::Result<()> {
        self.as_mut().map_or(Ok(()), |o| o.on_start(rig))
    }
    fn on_tick(&mut self, rig: &R, tick: &Tick, person: &D) -> anyhow::Result<()> {
        self.as_mut()
            .map_or(Ok(()), |o| o.on_tick(rig, tick, person))
    }
}

/// A plain tick observer watches a demonstration too (with the slave's bilateral
/// command), whoever demonstrates.
#[derive(Debug)]
pub struct Ticks<T>(pub T);

impl<R, D, T: TickObserver<R>> DemoObserver<R, D> for Ticks<T> {
    fn on_start(&mut self, rig: &R) -> anyhow::Result<()> {
        self.0.on_start(rig)
    }
    fn on_tick(&mut self, rig: &R, tick: &Tick, _: &D) -> anyhow::Result<()> {
        let command = control::bilateral_commands(&tick.response).slave;
        self.0.on_tick(rig, tick, Some(&command))
    }
}

fn col(name: &str, unit: &str, description: &str) -> ColumnSpec {
    ColumnSpec {
        name: name.to_owned(),
        unit: unit.to_owned(),
        description: description.to_owned(),
    }
}

/// One demonstration to record.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeSpec {
    /// Index in the plan (names the file).
    pub index: usize,
    /// Metronome frequency \[Hz\].
    pub freq_hz: f64,
    /// Paper height \[m\].
    pub height_m: f64,
    /// Seed.
    pub seed: u64,
    /// Length \[s\].
    pub duration_s: f64,
}

/// One arm's responses `{θ, θ̇, τ_res}` per tick from a demonstration's columns
/// (`{arm}_theta1_rad` …); `arm` is `master` or `slave`.
pub fn arm_states(ep: &Episode, arm: &str) -> anyhow::Result<Vec<JointState>> {
    let col = |c: &str| {
        ep.column(&format!("{arm}_{c}"))
            .with_context(|| format!("the demonstration has no column {arm}_{c}"))
    };
    let th = [col("theta1_rad")?, col("theta2_rad")?, col("theta3_rad")?];
    let om = [
        col("omega1_rad_s")?,
        col("omega2_rad_s")?,
        col("omega3_rad_s")?,
    ];
    let ta = [col("tau1_nm")?, col("tau2_nm")?, col("tau3_nm")?];
    Ok((0..ep.rows())
        .map(|k| JointState {
            theta_rad: th.map(|c| c[k]),
            omega_rad_s: om.map(|c| c[k]),
            torque_nm: ta.map(|c| c[k]),
        })
        .collect())
}

/// Runs one demonstration of the simulated operator; returns its columns and
/// manifest entry.
pub fn demonstrate(
    device: &DeviceParams,
    erase: &EraseParams,
    operator: &OperatorParams,
    slave_offset: Option<&sim::SlaveOffsetParams>,
    spec: EpisodeSpec,
    observer: &mut impl DemoObserver<SimRig<Eraser>, SimulatedOperator>,
) -> anyhow::Result<(Episode, EpisodeEntry)> {
    let mut params = erase.clone();
    params.paper_height_m = spec.height_m;
    let rig = tasks::eraser_rig(device.clone(), &params, spec.seed)?;
    let mut person = SimulatedOperator(Operator::new(
        operator.clone(),
        spec.freq_hz,
        &rig,
        spec.seed,
    ));
    observer.on_start(&rig)?;
    let mut lp = BilateralLoop::new(rig);
    if let Some(p) = slave_offset {
        lp = lp.with_slave_offset(sim::SlaveOffset::new(*p, spec.seed));
    }
    let ticks = (spec.duration_s / control::CONTROL_PERIOD_S).round() as usize;
    let ep = record_episode(&mut lp, &mut person, ticks, observer)?;
    let label = label_hz(ep.column("slave_theta1_rad").unwrap_or(&[]))?;
    let person = person.0;
    let mut extra = erase_extra(&lp.rig.env().metrics());
    extra.insert(
        "final_press_n".to_owned(),
        serde_json::json!(person.press_n()),
    );
    Ok((
        ep,
        EpisodeEntry {
            file: format!("episode_{:03}.parquet", spec.index),
            rows: ticks,
            freq_cmd_hz: spec.freq_hz,
            height_m: spec.height_m,
            seed: spec.seed,
            label_freq_hz: label,
            extra,
        },
    ))
}

/// Runs `work` on every item, `jobs` threads at a time, and hands each result with its
/// item's index to `sink` on the calling thread as it finishes (in no fixed order). An
/// error from `sink` stops the workers: they take no further item.
pub(crate) fn on_threads<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    work: impl Fn(&T) -> R + Sync,
    mut sink: impl FnMut(usize, R) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    let result = std::thread::scope(|scope| -> anyhow::Result<()> {
        for _ in 0..jobs.max(1).min(items.len()) {
            let tx = tx.clone();
            let (next, work) = (&next, &work);
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                if tx.send((i, work(item))).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            if let Err(e) = sink(i, r) {
                // stop the other workers quickly: they see no more items
                next.store(items.len(), Ordering::Relaxed);
                return Err(e);
            }
        }
        Ok(())
    });
    result
}

/// An episode's frequency label: the FFT peak of its θ_s1 (1 kHz), the strokes only,
/// not the first 2 s in which the person settles and starts.
pub(crate) fn label_hz(theta_s1: &[f64]) -> anyhow::Result<f64> {
    let skip = (2.0 / control::CONTROL_PERIOD_S) as usize;
    control::peak_frequency_hz(
        theta_s1.get(skip..).unwrap_or(&[]),
        1.0 / control::CONTROL_PERIOD_S,
    )
    .context("the slave did not move: no frequency label")
}

/// The erasing task's outcome as an episode's manifest `extra`.
pub(crate) fn erase_extra(metrics: &sim::EraseMetrics) -> BTreeMap<String, serde_json::Value> {
    BTreeMap::from([
        (
            "erased_fraction".to_owned(),
            serde_json::json!(metrics.erased_fraction),
        ),
        (
            "left_work_area".to_owned(),
            serde_json::json!(metrics.left_work_area),
        ),
        ("success".to_owned(), serde_json::json!(metrics.success)),
        (
            "mean_normal_force_n".to_owned(),
            serde_json::json!(metrics.mean_normal_force_n),
        ),
    ])
}

pub(crate) fn push_state(row: &mut Vec<f64>, s: &JointState) {
    row.extend_from_slice(&s.theta_rad);
    row.extend_from_slice(&s.omega_rad_s);
    row.extend_from_slice(&s.torque_nm);
}

/// The episodes of a plan, in file order (frequency-major at each height).
pub fn episodes(plan: &CollectPlan) -> Vec<EpisodeSpec> {
    let mut out = Vec::new();
    for &h in &plan.heights_m {
        for &f in &plan.freqs_hz {
            let index = out.len();
            out.push(EpisodeSpec {
                index,
                freq_hz: f,
                height_m: h,
                seed: plan.seed + index as u64,
                duration_s: plan.duration_s,
            });
        }
    }
    out
}

/// Records every episode of `plan` into `out`, `jobs` at a time; `observer(spec)` makes
/// each episode's observer, `progress` hears of each finished episode.
pub fn collect<O>(
    plan: &CollectPlan,
    device: &DeviceParams,
    out: &Path,
    force: bool,
    jobs: usize,
    progress: &dyn Progress,
    observer: &(dyn Fn(&EpisodeSpec) -> O + Sync),
) -> anyhow::Result<Manifest>
where
    O: DemoObserver<SimRig<Eraser>, SimulatedOperator>,
{
    let erase = plan
        .erase
        .clone()
        .context("the plan's erase scenario was not loaded")?;
    let manifest = Manifest {
        format: FORMAT.to_owned(),
        format_version: FORMAT_VERSION,
        software_version: format!("simbench {}", env!("CARGO_PKG_VERSION")),
        sample_rate_hz: 1.0 / control::CONTROL_PERIOD_S,
        schema: schema(),
        scenario: serde_json::json!({ "plan": plan, "erase": erase, "device": device_summary(device) }),
        episodes: Vec::new(),
    };
    let mut writer = DatasetWriter::create(out, manifest, force)?;
    let specs = episodes(plan);
    progress.start(specs.len() as u64);
    let result = on_threads(
        &specs,
        jobs,
        |spec| {
            demonstrate(
                device,
                &erase,
                &plan.operator,
                plan.slave_offset.as_ref(),
                *spec,
                &mut observer(spec),
            )
            .with_context(|| {
                format!(
                    "episode {} ({} Hz, {} cm)",
                    spec.index,
                    spec.freq_hz,
                    100.0 * spec.height_m
                )
            })
        },
        // the main thread writes, so each finished episode lands before the next
        |_, r| {
            let (ep, entry) = r?;
            writer.add(&ep, entry)?;
            progress.advance("");
            Ok(())
        },
    );
    progress.finish();
    result?;
    Ok(writer.manifest().clone())
}

fn device_summary(d: &DeviceParams) -> serde_json::Value {
    serde_json::json!({
        "torque_limit_nm": d.motor.torque_limit_nm,
        "actuation_delay_ticks": d.motor.actuation_delay_ticks,
        "encoder_counts_per_rev": d.encoder.counts_per_rev,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A demonstration of the default person, with `tweak` applied to their parameters,
    /// at 1.22 Hz on the 5.6 cm paper; and the device and erasing parameters it ran with.
    fn demo(
        tweak: impl FnOnce(&mut OperatorParams),
        seed: u64,
        duration_s: f64,
    ) -> (Episode, EpisodeEntry, DeviceParams, EraseParams) {
        demo_with_offset(tweak, None, seed, duration_s)
    }

    /// [`demo`] with DART's slave offset.
    fn demo_with_offset(
        tweak: impl FnOnce(&mut OperatorParams),
        slave_offset: Option<&sim::SlaveOffsetParams>,
        seed: u64,
        duration_s: f64,
    ) -> (Episode, EpisodeEntry, DeviceParams, EraseParams) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let plan = CollectPlan::load(&root.join("scenarios/collect.toml")).expect("plan");
        let device = DeviceParams::load(&root.join("assets/touch.toml")).expect("device");
        let mut operator = plan.operator.clone();
        tweak(&mut operator);
        let spec = EpisodeSpec {
            index: 0,
            freq_hz: 1.22,
            height_m: 0.056,
            seed,
            duration_s,
        };
        let erase = plan.erase.clone().expect("erase");
        let (ep, entry) = demonstrate(
            &device,
            &erase,
            &operator,
            slave_offset,
            spec,
            &mut crate::observe::Unobserved,
        )
        .expect("episode");
        (ep, entry, device, erase)
    }

    /// Spread (standard deviation) of the slave's shoulder angle θ2 over the strokes.
    fn shoulder_spread_rad(aim_drift_m: f64) -> (f64, bool) {
        let (ep, entry, ..) = demo(|o| o.aim_drift_m = aim_drift_m, 3, 12.0);
        let th2 = &ep.column("slave_theta2_rad").expect("θ2")[3000..];
        let mean = th2.iter().sum::<f64>() / th2.len() as f64;
        let var = th2.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / th2.len() as f64;
        (var.sqrt(), entry.extra["success"] == true)
    }

    /// The slave eraser's mean radius \[m\] over 0.5–2 s of a 3 s demonstration (the
    /// eraser settled on the paper, before the first radial correction).
    fn landing_radius_m(start_aim_error_m: f64, seed: u64) -> f64 {
        let (ep, _, device, erase) = demo(|o| o.start_aim_error_m = start_aim_error_m, seed, 3.0);
        // the eraser's face, beyond the gimbal
        let g = sim::kinematics::Geometry {
            tool_m: device.spec.links.gimbal_m + erase.eraser_length_m,
            ..device.spec.links.geometry()
        };
        let theta: Vec<&[f64]> = ["slave_theta1_rad", "slave_theta2_rad", "slave_theta3_rad"]
            .iter()
            .map(|c| ep.column(c).expect("θ"))
            .collect();
        let radii: Vec<f64> = (500..2000)
            .map(|k| {
                let p =
                    sim::kinematics::tool_position_m(&g, &[theta[0][k], theta[1][k], theta[2][k]]);
                p[0].hypot(p[1])
            })
            .collect();
        radii.iter().sum::<f64>() / radii.len() as f64
    }

    #[test]
    fn a_start_aim_error_starts_the_demonstrations_off_the_line_by_up_to_its_size() {
        let error_m = 0.01;
        let seeds = 0..6;
        let steady: Vec<f64> = seeds.clone().map(|s| landing_radius_m(0.0, s)).collect();
        let aimed: Vec<f64> = seeds.map(|s| landing_radius_m(error_m, s)).collect();
        let spread = |r: &[f64]| {
            r.iter().cloned().fold(f64::MIN, f64::max) - r.iter().cloned().fold(f64::MAX, f64::min)
        };
        // without it every seed lands where the start pose puts the eraser
        assert!(spread(&steady) < 0.002, "landing radii {steady:?}");
        // with it the landings spread over the range, each within the error of the steady one
        assert!(spread(&aimed) > 0.5 * error_m, "landing radii {aimed:?}");
        for (a, s) in aimed.iter().zip(&steady) {
            assert!((a - s).abs() <= 1.2 * error_m, "landed {a} m, steady {s} m");
        }
    }

    #[test]
    fn the_wandering_aim_shows_in_the_posture_and_the_person_still_erases() {
        let (steady, ok_steady) = shoulder_spread_rad(0.0);
        let (wandering, ok_wandering) = shoulder_spread_rad(0.003);
        assert!(
            ok_steady && ok_wandering,
            "both demonstrations erase the line"
        );
        assert!(
            wandering > 1.5 * steady,
            "θ2 spread {wandering:.4} rad with a 3 mm aim drift vs {steady:.4} rad without"
        );
    }

    /// The slave's stroke turns (the largest |θs1| between two zero crossings) over a
    /// 12 s demonstration after the swing has settled, and whether it erased.
    fn stroke_turns_rad(swing_noise_cv: f64) -> (Vec<f64>, bool) {
        let (ep, entry, ..) = demo(|o| o.swing_noise_cv = swing_noise_cv, 3, 12.0);
        let th1 = &ep.column("slave_theta1_rad").expect("θ1")[3000..];
        let mut turns = Vec::new();
        let mut peak = 0.0f64;
        for w in th1.windows(2) {
            peak = peak.max(w[1].abs());
            if w[0].signum() != w[1].signum() {
                turns.push(peak);
                peak = 0.0;
            }
        }
        // the first and last are partial strokes
        assert!(turns.len() > 2, "{} zero crossings of θs1", turns.len());
        (
            turns[1..turns.len() - 1].to_vec(),
            entry.extra["success"] == true,
        )
    }

    #[test]
    fn a_wandering_swing_varies_the_strokes_and_the_person_still_erases() {
        let spread = |t: &[f64]| {
            let mean = t.iter().sum::<f64>() / t.len() as f64;
            let sd = (t.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / t.len() as f64).sqrt();
            (mean, sd / mean)
        };
        let (steady, ok_steady) = stroke_turns_rad(0.0);
        let (wandering, ok_wandering) = stroke_turns_rad(0.08);
        assert!(
            steady.len() > 15 && wandering.len() > 15,
            "{} and {} strokes",
            steady.len(),
            wandering.len()
        );
        assert!(
            ok_steady && ok_wandering,
            "both demonstrations erase the line"
        );
        let ((m0, cv0), (m1, cv1)) = (spread(&steady), spread(&wandering));
        assert!(
            cv1 > 1.3 * cv0,
            "turns vary by {cv1:.3} with an 8 % swing noise vs {cv0:.3} without"
        );
        // the adaptation keeps the strokes where the person means them: the mean turn moves little
        assert!(
            (m1 / m0 - 1.0).abs() < 0.1,
            "mean turn {m1:.3} rad vs {m0:.3} rad"
        );
    }

    #[test]
    fn a_slave_offset_displaces_the_slave_from_the_master_and_the_person_still_erases() {
        let offset = sim::SlaveOffsetParams {
            sd_rad: [0.0, 0.05, 0.05],
            time_constant_s: 2.0,
        };
        // the spread of θs − θm on joints 2 and 3 after the first 3 s, and success
        let gap = |slave_offset: Option<&sim::SlaveOffsetParams>| {
            let (ep, entry, ..) = demo_with_offset(|_| {}, slave_offset, 5, 12.0);
            let sd = |j: usize| {
                let col =
                    |arm: &str| &ep.column(&format!("{arm}_theta{j}_rad")).expect("θ")[3000..];
                let d: Vec<f64> = col("slave")
                    .iter()
                    .zip(col("master"))
                    .map(|(s, m)| s - m)
                    .collect();
                let mean = d.iter().sum::<f64>() / d.len() as f64;
                (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
            };
            ([sd(2), sd(3)], entry.extra["success"] == true)
        };
        let (plain, ok_plain) = gap(None);
        let (dart, ok_dart) = gap(Some(&offset));
        assert!(ok_plain && ok_dart, "both demonstrations erase the line");
        for j in 0..2 {
            // the slave sits off the master by about the offset (the controller's own gap
            // without it is a few mrad)
            assert!(plain[j] < 0.01, "joint {}: {plain:?}", j + 2);
            assert!(
                dart[j] > 0.01 && dart[j] > 3.0 * plain[j],
                "joint {}: {dart:?} vs {plain:?}",
                j + 2
            );
        }
    }
}
