//! Rerun recordings (`--record PATH.rrd`) of every command that runs the rig: a
//! timeline of time and ticks, the joints' time series and commands of any rig
//! ([`JointRecording`]), and on a simulated rig the 3-D scene (both arms from the
//! simulated bodies, the desk, paper, graphite line or slicer, contact force:
//! [`SimRecording`]), and the run's configuration and metrics as a text document and
//! properties.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use control::{JointState, Pair, Rig};
use experiments::collect::{DemoObserver, SimulatedOperator};
use experiments::observe::TickObserver;
use experiments::rigloop::Tick;
use rerun::RecordingStream;
use sim::{ArmPose, Eraser, SimRig, Simulated, Slicer};

mod layout;
pub use layout::{Layout, SeriesView};

/// Default logging rate \[Hz\]: smooth to scrub, small on disk.
pub const DEFAULT_RECORD_HZ: f64 = 50.0;

/// A recording being written. It is written under a temporary name beside `path`
/// (`.NAME.PID.part`) and renamed over `path` by [`Recorder::finish`], so a run that is
/// killed or fails leaves whatever recording was at `path` before it untouched, and two
/// runs recording to one path each leave a whole recording, never a mix.
#[derive(Debug, Clone)]
pub struct Recorder {
    rec: RecordingStream,
    every_ticks: u64,
    path: PathBuf,
    part: PathBuf,
    layout: Arc<Mutex<Layout>>,
}

impl Recorder {
    /// Opens `path` for writing (fails at once, before any simulation, if it cannot be
    /// created or is not a regular file) and logs at most `record_hz` samples per
    /// simulated second.
    pub fn create(path: &Path, app: &'static str, record_hz: f64) -> anyhow::Result<Self> {
        anyhow::ensure!(
            record_hz > 0.0 && record_hz <= 1000.0,
            "--record-hz {record_hz}: expected a rate in (0, 1000] Hz"
        );
        anyhow::ensure!(
            path.extension().is_some_and(|e| e == "rrd"),
            "--record {}: expected a file name ending in .rrd",
            path.display()
        );
        crate::cli::refuse_non_regular(path).context("--record")?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!(
                    "--record {}: cannot create {}",
                    path.display(),
                    dir.display()
                )
            })?;
        }
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let part = path.with_file_name(format!(".{name}.{}.part", std::process::id()));
        // probe: rerun's file sink opens the file lazily on another thread
        std::fs::File::create(&part)
            .with_context(|| format!("--record {}: cannot write the recording", path.display()))?;
        let rec = rerun::RecordingStreamBuilder::new(app)
            .save(&part)
            .with_context(|| format!("--record {}: cannot write the recording", path.display()))?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let every_ticks = ((1.0 / record_hz) / control::CONTROL_PERIOD_S)
            .round()
            .max(1.0) as u64;
        Ok(Self {
            rec,
            every_ticks,
            path: path.to_owned(),
            part,
            layout: Arc::default(),
        })
    }

    /// Whether tick `tick` is one to log.
    pub fn due(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.every_ticks)
    }

    /// Sets the timelines (`sim_time`, `tick`) for what this thread logs next.
    pub fn at(&self, tick: u64) {
        self.rec.set_time_sequence("tick", tick as i64);
        self.rec
            .set_duration_secs("sim_time", tick as f64 * control::CONTROL_PERIOD_S);
    }

    /// Logs the run's configuration or results as a Markdown document at `entity`, and
    /// each top-level field of `json` as a recording property.
    pub fn describe(
        &self,
        entity: &str,
        title: &str,
        json: &serde_json::Value,
    ) -> anyhow::Result<()> {
        let pretty = serde_json::to_string_pretty(json)?;
        self.rec.log_static(
            entity,
            &rerun::TextDocument::from_markdown(format!("# {title}\n\n```json\n{pretty}\n```\n")),
        )?;
        if let Some(map) = json.as_object() {
            for (k, v) in map {
                let text = match v {
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                self.rec.send_property(
                    format!("{entity}/{k}").replace('/', "_"),
                    &rerun::TextDocument::new(text),
                )?;
            }
        }
        Ok(())
    }

    /// Logs a scalar time series point.
    pub fn scalar(&self, entity: &str, value: f64) -> anyhow::Result<()> {
        self.rec.log(entity, &rerun::Scalars::new([value]))?;
        Ok(())
    }

    /// Logs one arm's response (and command) as time series under `plots/{arm}/`, one
    /// entity per quantity with the three joints as its series.
    pub fn joints(
        &self,
        prefix: &str,
        arm: &str,
        response: &JointState,
        command: Option<&JointState>,
    ) -> anyhow::Result<()> {
        let series = |name: &str, v: &[f64; 3]| -> anyhow::Result<()> {
            self.rec.log(
                format!("{prefix}plots/{arm}/{name}"),
                &rerun::Scalars::new(*v),
            )?;
            Ok(())
        };
        series("theta_rad", &response.theta_rad)?;
        series("omega_rad_s", &response.omega_rad_s)?;
        series("tau_nm", &response.torque_nm)?;
        if let Some(c) = command {
            series("theta_cmd_rad", &c.theta_rad)?;
            series("tau_cmd_nm", &c.torque_nm)?;
        }
        Ok(())
    }

    /// Logs both arms' links and joint frames under `world/`.
    pub fn arms(&self, prefix: &str, poses: &Pair<ArmPose>) -> anyhow::Result<()> {
        for (name, arm) in [("master", &poses.master), ("slave", &poses.slave)] {
            let mut strip = vec![arm.base_m.map(|x| x as f32)];
            for (link, (p, q)) in ["turret", "upper_arm", "forearm"].iter().zip(arm.links) {
                self.rec.log(
                    format!("{prefix}world/{name}/world_from_{link}"),
                    &rerun::Transform3D::from_translation_rotation(
                        p,
                        rerun::Quaternion::from_xyzw(q),
                    ),
                )?;
                strip.push(p);
            }
            strip.push(arm.tool_m.map(|x| x as f32));
            let color = if name == "slave" {
                [230, 120, 30]
            } else {
                [60, 120, 220]
            };
            self.rec.log(
                format!("{prefix}world/{name}/links"),
                &rerun::LineStrips3D::new([strip.clone()])
                    .with_radii([0.004])
                    .with_colors([color]),
            )?;
            self.rec.log(
                format!("{prefix}world/{name}/joints"),
                &rerun::Points3D::new(strip).with_radii([0.006]),
            )?;
        }
        Ok(())
    }

    /// Logs the force of the environment on the slave's tool as an arrow (1 N ↦ 5 cm).
    pub fn contact(&self, prefix: &str, tool_m: [f32; 3], force_n: [f64; 3]) -> anyhow::Result<()> {
        let tool = tool_m;
        let f = force_n.map(|x| 0.05 * x as f32);
        self.rec.log(
            format!("{prefix}world/slave/contact_force"),
            &rerun::Arrows3D::from_vectors([f])
                .with_origins([tool])
                .with_colors([[220, 40, 40]]),
        )?;
        Ok(())
    }

    /// Flushes the file (it is also finished when the last clone drops).
    pub fn flush(&self) {
        let _ = self.rec.flush_blocking();
    }

    /// Registers a part of the run for the viewer's layout (see [`Layout::show`]).
    /// A part's joint series are named once, when it is first registered (`θ1`, `θ1
    /// cmd`, …), so a view that holds the response and its command tells them apart.
    pub fn show(&self, prefix: &str, scene: bool, task: &[SeriesView]) {
        let new = self
            .layout
            .lock()
            .is_ok_and(|mut l| l.show(prefix, scene, task));
        if new {
            for (arm, entity, names) in SERIES_NAMES {
                let _ = self.rec.log_static(
                    format!("{prefix}plots/{arm}/{entity}"),
                    &rerun::SeriesLines::new().with_names(names),
                );
            }
        }
    }

    /// Registers the Bode measurement for the viewer's layout.
    pub fn show_bode(&self) {
        if let Ok(mut l) = self.layout.lock() {
            l.show_bode();
        }
    }

    /// Sends the viewer layout of what was registered, then flushes, moves the
    /// recording to its path and tells where it is and how big it
    /// is, on stderr. A recording that cannot be moved stays under its temporary name,
    /// which the message gives.
    pub fn finish(&self) {
        let layout = self.layout.lock().map(|l| l.clone()).unwrap_or_default();
        if let Err(e) = layout.send(&self.rec) {
            eprintln!("recording: the viewer layout was not written: {e}");
        }
        self.flush();
        if let Err(e) = std::fs::rename(&self.part, &self.path) {
            eprintln!(
                "recording: cannot move {} to {}: {e}",
                self.part.display(),
                self.path.display()
            );
            return;
        }
        let size = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        eprintln!(
            "recording: {} ({:.1} MB; open with `rerun {}`)",
            self.path.display(),
            size as f64 / 1e6,
            self.path.display()
        );
    }

    /// The stream (for callers that log their own entities).
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }
}

/// `result`, with `rec` finished first when it is an error: a run that stops (a fault,
/// Ctrl-C) keeps the recording of what ran until then.
pub fn finish_on_error<T>(rec: Option<&Recorder>, result: anyhow::Result<T>) -> anyhow::Result<T> {
    if result.is_err() {
        if let Some(r) = rec {
            r.finish();
        }
    }
    result
}

/// The names of the joint series in the viewer's legends: (arm, entity, per joint).
const SERIES_NAMES: [(&str, &str, [&str; 3]); 8] = [
    ("master", "theta_rad", ["θm1", "θm2", "θm3"]),
    ("master", "omega_rad_s", ["ωm1", "ωm2", "ωm3"]),
    ("master", "tau_nm", ["τm1", "τm2", "τm3"]),
    ("slave", "theta_rad", ["θs1", "θs2", "θs3"]),
    ("slave", "omega_rad_s", ["ωs1", "ωs2", "ωs3"]),
    ("slave", "tau_nm", ["τs1", "τs2", "τs3"]),
    ("slave", "theta_cmd_rad", ["θs1 cmd", "θs2 cmd", "θs3 cmd"]),
    ("slave", "tau_cmd_nm", ["τs1 cmd", "τs2 cmd", "τs3 cmd"]),
];

/// What an environment shows in a recording.
pub trait Scene {
    /// Geometry that does not move, logged once.
    fn log_static(&self, rec: &Recorder, prefix: &str, base_m: [f64; 3]) -> anyhow::Result<()>;
    /// What changes (the graphite, the cut), logged at the recording rate.
    fn log_dynamic(&self, rec: &Recorder, prefix: &str, base_m: [f64; 3]) -> anyhow::Result<()>;
    /// The tool on the slave (eraser, cucumber) at the tool point (world frame).
    fn log_tool(&self, _rec: &Recorder, _prefix: &str, _tool_m: [f32; 3]) -> anyhow::Result<()> {
        Ok(())
    }
    /// The views of what `log_dynamic` logs under `plots/`, for the viewer's layout.
    fn task_views(&self) -> &'static [SeriesView] {
        &[]
    }
}

impl Scene for () {
    fn log_static(&self, _: &Recorder, _: &str, _: [f64; 3]) -> anyhow::Result<()> {
        Ok(())
    }
    fn log_dynamic(&self, _: &Recorder, _: &str, _: [f64; 3]) -> anyhow::Result<()> {
        Ok(())
    }
}

fn desk(rec: &Recorder, prefix: &str) -> anyhow::Result<()> {
    rec.stream().log_static(
        format!("{prefix}world/desk"),
        &rerun::Boxes3D::from_centers_and_half_sizes([[0.15, 0.3, -0.005]], [[0.35, 0.55, 0.005]])
            .with_colors([[150, 120, 90]]),
    )?;
    Ok(())
}

impl Scene for Eraser {
    fn task_views(&self) -> &'static [SeriesView] {
        &[
            (
                "erased fraction of the working area",
                &["plots/erased_fraction"],
            ),
            ("normal force on the paper [N]", &["plots/normal_force_n"]),
        ]
    }

    fn log_static(&self, rec: &Recorder, prefix: &str, base_m: [f64; 3]) -> anyhow::Result<()> {
        desk(rec, prefix)?;
        let p = self.params();
        let h = p.paper_height_m as f32;
        let [hx, hy] = p.plate_half_size_m.map(|x| x as f32);
        let c = [
            self.line_radius_m() as f32 + base_m[0] as f32,
            base_m[1] as f32,
            0.5 * h,
        ];
        rec.stream().log_static(
            format!("{prefix}world/paper"),
            &rerun::Boxes3D::from_centers_and_half_sizes([c], [[hx, hy, 0.5 * h]])
                .with_colors([[245, 245, 240]]),
        )?;
        Ok(())
    }

    fn log_tool(&self, rec: &Recorder, prefix: &str, tool_m: [f32; 3]) -> anyhow::Result<()> {
        let [a, b] = self.params().footprint_m.map(|x| 0.5 * x as f32);
        rec.stream().log(
            format!("{prefix}world/slave/eraser"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[tool_m[0], tool_m[1], tool_m[2] + 0.01]],
                [[a, b, 0.01]],
            )
            .with_colors([[230, 90, 140]]),
        )?;
        Ok(())
    }

    fn log_dynamic(&self, rec: &Recorder, prefix: &str, base_m: [f64; 3]) -> anyhow::Result<()> {
        let z = (self.params().paper_height_m + 1e-4) as f32;
        let (mut pts, mut colors) = (Vec::new(), Vec::new());
        for (x, y, g, in_area) in self.cells() {
            pts.push([(x + base_m[0]) as f32, (y + base_m[1]) as f32, z]);
            let shade = (255.0 * (1.0 - g)).round() as u8;
            colors.push(if in_area {
                [shade, shade, shade]
            } else {
                [shade, shade, (shade as u16 + 40).min(255) as u8]
            });
        }
        rec.stream().log(
            format!("{prefix}world/paper/graphite"),
            &rerun::Points3D::new(pts)
                .with_colors(colors)
                .with_radii([0.0005]),
        )?;
        rec.scalar(
            &format!("{prefix}plots/erased_fraction"),
            self.erased_fraction(),
        )?;
        rec.scalar(
            &format!("{prefix}plots/normal_force_n"),
            self.normal_force_n(),
        )
    }
}

impl Scene for Slicer {
    fn task_views(&self) -> &'static [SeriesView] {
        &[
            ("slices and stalls", &["plots/slices", "plots/stalls"]),
            ("blade force [N]", &["plots/blade_force_n"]),
        ]
    }

    fn log_static(&self, rec: &Recorder, prefix: &str, base_m: [f64; 3]) -> anyhow::Result<()> {
        desk(rec, prefix)?;
        let p = self.params();
        let h = p.surface_height_m as f32;
        let [hx, hy] = p.surface_half_size_m.map(|x| x as f32);
        let cx = 0.24 + base_m[0] as f32;
        rec.stream().log_static(
            format!("{prefix}world/slicer"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[cx, base_m[1] as f32, 0.5 * h]],
                [[hx, hy, 0.5 * h]],
            )
            .with_colors([[200, 200, 210]]),
        )?;
        let y = (p.blade_y_m + base_m[1]) as f32;
        rec.stream().log_static(
            format!("{prefix}world/slicer/blade"),
            &rerun::LineStrips3D::new([[[cx - hx, y, h + 1e-3], [cx + hx, y, h + 1e-3]]])
                .with_radii([0.001])
                .with_colors([[40, 40, 40]]),
        )?;
        Ok(())
    }

    fn log_tool(&self, rec: &Recorder, prefix: &str, tool_m: [f32; 3]) -> anyhow::Result<()> {
        let r = self.params().cucumber_radius_m as f32;
        let l = self.params().cucumber_length_m as f32;
        rec.stream().log(
            format!("{prefix}world/slave/cucumber"),
            &rerun::Cylinders3D::from_lengths_and_radii([l], [r])
                .with_centers([[tool_m[0], tool_m[1], tool_m[2] + 0.5 * l]])
                .with_colors([[80, 160, 60]]),
        )?;
        Ok(())
    }

    fn log_dynamic(&self, rec: &Recorder, prefix: &str, _base_m: [f64; 3]) -> anyhow::Result<()> {
        let m = self.metrics();
        rec.scalar(&format!("{prefix}plots/slices"), f64::from(m.slices))?;
        rec.scalar(&format!("{prefix}plots/stalls"), f64::from(m.stalls))?;
        rec.scalar(
            &format!("{prefix}plots/blade_force_n"),
            self.blade_force_n(),
        )
    }
}

/// Records a run on any rig: both arms' joints and the slave's command, under `prefix`.
#[derive(Debug, Clone)]
pub struct JointRecording<'a> {
    rec: &'a Recorder,
    prefix: String,
}

impl<'a> JointRecording<'a> {
    /// Logs to `rec` under `prefix` (e.g. `free/`, or empty).
    pub fn new(rec: &'a Recorder, prefix: &str) -> Self {
        rec.show(prefix, false, &[]);
        Self {
            rec,
            prefix: prefix.to_owned(),
        }
    }
}

impl<R: Rig> TickObserver<R> for JointRecording<'_> {
    fn on_tick(
        &mut self,
        _: &R,
        tick: &Tick,
        slave_command: Option<&JointState>,
    ) -> anyhow::Result<()> {
        // the recording's tick counts the ticks done, as the simulation's clock does
        let done = tick.index + 1;
        if !self.rec.due(done) {
            return Ok(());
        }
        self.rec.at(done);
        self.rec
            .joints(&self.prefix, "master", &tick.response.master, None)?;
        self.rec
            .joints(&self.prefix, "slave", &tick.response.slave, slave_command)
    }
}

/// Records a run on a simulated rig: the 3-D scene and the environment, then the
/// joints as [`JointRecording`] does.
#[derive(Debug, Clone)]
pub struct SimRecording<'a>(JointRecording<'a>);

impl<'a> SimRecording<'a> {
    /// Logs to `rec` under `prefix` (e.g. `episode_003/`, or empty).
    pub fn new(rec: &'a Recorder, prefix: &str) -> Self {
        Self(JointRecording::new(rec, prefix))
    }
}

impl<R: Simulated> TickObserver<R> for SimRecording<'_>
where
    R::Env: Scene,
{
    fn on_start(&mut self, rig: &R) -> anyhow::Result<()> {
        let base = rig.arm_poses().slave.base_m;
        self.0
            .rec
            .show(&self.0.prefix, true, rig.env().task_views());
        rig.env().log_static(self.0.rec, &self.0.prefix, base)
    }

    fn on_tick(
        &mut self,
        rig: &R,
        tick: &Tick,
        slave_command: Option<&JointState>,
    ) -> anyhow::Result<()> {
        let (rec, prefix) = (self.0.rec, self.0.prefix.as_str());
        let done = tick.index + 1;
        if !rec.due(done) {
            return Ok(());
        }
        rec.at(done);
        let poses = rig.arm_poses();
        rec.arms(prefix, &poses)?;
        let tool = poses.slave.tool_m.map(|x| x as f32);
        rec.contact(prefix, tool, rig.env_force_n())?;
        rig.env().log_tool(rec, prefix, tool)?;
        rec.joints(prefix, "master", &tick.response.master, None)?;
        rec.joints(prefix, "slave", &tick.response.slave, slave_command)?;
        rig.env().log_dynamic(rec, prefix, poses.slave.base_m)
    }
}

/// What the simulated operator does, as the layout shows it.
const OPERATOR_VIEWS: &[SeriesView] = &[
    (
        "operator: press and hand force [N]",
        &["plots/operator/press_n", "plots/operator/hand_force_y_n"],
    ),
    ("operator: swing [rad]", &["plots/operator/swing_rad"]),
];

impl DemoObserver<SimRig<Eraser>, SimulatedOperator> for SimRecording<'_> {
    fn on_start(&mut self, rig: &SimRig<Eraser>) -> anyhow::Result<()> {
        self.0.rec.show(&self.0.prefix, true, OPERATOR_VIEWS);
        TickObserver::on_start(self, rig)
    }

    fn on_tick(
        &mut self,
        rig: &SimRig<Eraser>,
        tick: &Tick,
        person: &SimulatedOperator,
    ) -> anyhow::Result<()> {
        let command = control::bilateral_commands(&tick.response).slave;
        TickObserver::on_tick(self, rig, tick, Some(&command))?;
        let (rec, prefix) = (self.0.rec, self.0.prefix.as_str());
        if rec.due(tick.index + 1) {
            let person = &person.0;
            let h = person.hand_force_n();
            rec.scalar(&format!("{prefix}plots/operator/press_n"), person.press_n())?;
            rec.scalar(
                &format!("{prefix}plots/operator/swing_rad"),
                person.swing_rad(),
            )?;
            rec.scalar(&format!("{prefix}plots/operator/hand_force_y_n"), h[1])?;
        }
        Ok(())
    }
}

/// The frequency command and the measured frequency (FFT peak of θ_s1 over the last
/// 5 s, once a second) of an autonomous trial.
#[derive(Debug)]
pub struct FrequencyPlots<'a> {
    rec: &'a Recorder,
    freq_cmd_hz: f64,
    theta_s1: Vec<f64>,
}

impl<'a> FrequencyPlots<'a> {
    /// For a trial commanded at `freq_cmd_hz`.
    pub fn new(rec: &'a Recorder, freq_cmd_hz: f64) -> Self {
        rec.show(
            "",
            false,
            &[(
                "frequency: command and measured [Hz]",
                &["plots/freq_cmd_hz", "plots/measured_freq_hz"],
            )],
        );
        Self {
            rec,
            freq_cmd_hz,
            theta_s1: Vec::new(),
        }
    }
}

/// Window of the running frequency estimate in recordings \[s\].
const MEASURE_WINDOW_S: f64 = 5.0;

impl<R: Rig> TickObserver<R> for FrequencyPlots<'_> {
    fn on_tick(&mut self, _: &R, tick: &Tick, _: Option<&JointState>) -> anyhow::Result<()> {
        let done = tick.index + 1;
        self.theta_s1.push(tick.response.slave.theta_rad[0]);
        if self.rec.due(done) {
            self.rec.scalar("plots/freq_cmd_hz", self.freq_cmd_hz)?;
        }
        let window = (MEASURE_WINDOW_S / control::CONTROL_PERIOD_S) as usize;
        if done.is_multiple_of(1000) && self.theta_s1.len() >= window {
            let rate = 1.0 / control::CONTROL_PERIOD_S;
            let recent = &self.theta_s1[self.theta_s1.len() - window..];
            if let Some(f) = control::peak_frequency_hz(recent, rate) {
                self.rec.scalar("plots/measured_freq_hz", f)?;
            }
        }
        Ok(())
    }
}
