//! The summary (`summary.json`) and report (`report.md` with figures) of a sweep: the
//! paper's Figs. 13–18 and 20 and its findings, stated with numbers.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;
use sim::DeviceParams;

use crate::plot::{self, Series};
use crate::sweep::{self, Rate, SweepGrid, TrialRow, TrialSpec};
use crate::task::PolicyChoice;

/// Frequency reproduction of one method at one command (mean over trials).
#[derive(Debug, Clone, Serialize)]
pub struct FreqPoint {
    /// Command \[Hz\].
    pub freq_cmd_hz: f64,
    /// Mean measured FFT peak of θ_s1 \[Hz\].
    pub measured_hz: f64,
    /// |measured − command| / command.
    pub rel_error: f64,
    /// Beyond the demonstrations.
    pub extrapolation: bool,
}

/// One method's results.
#[derive(Debug, Clone, Serialize)]
pub struct MethodSummary {
    /// Every trial of the main grid (not the extrapolation commands).
    pub overall: Rate,
    /// By height \[cm\] (as text keys).
    pub by_height: BTreeMap<String, Rate>,
    /// By frequency command \[Hz\].
    pub by_freq: BTreeMap<String, Rate>,
    /// Frequency reproduction at the frequency-study height.
    pub frequency: Vec<FreqPoint>,
    /// Largest relative frequency error within the demonstrations' range.
    pub max_rel_freq_error_in_range: f64,
}

/// The paper's findings, checked on this sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Findings {
    /// The method the findings are about: `nn` (the shipped model) when it ran, else the
    /// one model directory of the sweep; none when no network, or several, ran.
    pub network: Option<String>,
    /// NN success ≥ motion-copy success at every height.
    pub nn_at_least_motion_copy_every_height: Option<bool>,
    /// NN overall success (paper: 98.2 %).
    pub nn_overall_success: Option<f64>,
    /// Measured frequency within 10 % of the command inside the demonstrations' range (NN).
    pub nn_freq_within_10pct_in_range: Option<bool>,
    /// Highest measured NN frequency (paper: 2.08 Hz from a 2.69 Hz command).
    pub nn_fastest_measured_hz: Option<f64>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `erase` or `slice`.
    pub task: String,
    /// Trials in all.
    pub trials: usize,
    /// The demonstrations' frequency range \[Hz\] (the model's training labels).
    pub demo_range_hz: (f64, f64),
    /// Height of the frequency study \[cm\].
    pub freq_study_height_cm: f64,
    /// Per method.
    pub methods: BTreeMap<String, MethodSummary>,
    /// The paper's findings.
    pub findings: Findings,
}

/// The network whose findings a sweep reports: `nn` if it ran, else the only method
/// that is neither a baseline nor the scripted stroke (a model directory).
fn network_method<'a>(methods: impl Iterator<Item = &'a String>) -> Option<String> {
    let nets: Vec<&String> = methods
        .filter(|m| !matches!(m.as_str(), "motion-copy" | "slave-replay" | "scripted"))
        .collect();
    if nets.iter().any(|m| m.as_str() == "nn") {
        Some("nn".to_owned())
    } else if let [only] = nets.as_slice() {
        Some((*only).clone())
    } else {
        None
    }
}

fn key(x: f64) -> String {
    format!("{x:.2}")
}

/// The demonstrations' frequency range: the labels the NN was trained on (or the
/// default plan's metronome range when no model is in the sweep).
fn demo_range(grid: &SweepGrid) -> (f64, f64) {
    for m in &grid.methods {
        if let Ok(PolicyChoice::Nn(dir)) = m.parse::<PolicyChoice>() {
            if let Ok(cfg) = policies::model::load_config(&dir) {
                return cfg.trained_freq_range_hz();
            }
        }
    }
    (0.61, 1.83)
}

/// How far a demonstration's label (the FFT peak of its θ_s1) may lie from its
/// metronome command: `tests/collect.rs` asserts labels within 3 % of the commands.
const LABEL_TOLERANCE: f64 = 0.03;

/// Whether a command lies in the demonstrations' range, given as the range of their
/// labels: the 0.61 Hz command of the slowest demonstration is in it although that
/// demonstration's label is 0.6107 Hz.
fn in_demo_range(freq_cmd_hz: f64, (lo, hi): (f64, f64)) -> bool {
    freq_cmd_hz >= lo / (1.0 + LABEL_TOLERANCE) && freq_cmd_hz <= hi * (1.0 + LABEL_TOLERANCE)
}

/// Summarises `rows` of `grid`.
pub fn summarize(grid: &SweepGrid, rows: &[TrialRow]) -> Summary {
    let range = demo_range(grid);
    let study_h = grid
        .extrapolation
        .as_ref()
        .map(|e| e.height_cm)
        .or_else(|| {
            grid.heights_cm
                .iter()
                .copied()
                .min_by(|a, b| (a - 5.6).abs().total_cmp(&(b - 5.6).abs()))
        })
        .unwrap_or(f64::NAN);
    let mut methods = BTreeMap::new();
    for m in &grid.methods {
        let mine: Vec<&TrialRow> = rows.iter().filter(|r| &r.method == m).collect();
        let main: Vec<&&TrialRow> = mine.iter().filter(|r| !r.extrapolation).collect();
        let overall = Rate::of(main.iter().map(|r| r.success));
        let mut by_height = BTreeMap::new();
        let mut by_freq = BTreeMap::new();
        for r in &main {
            by_height
                .entry(key(r.height_cm))
                .or_insert_with(Vec::new)
                .push(r.success);
            by_freq
                .entry(key(r.freq_cmd_hz))
                .or_insert_with(Vec::new)
                .push(r.success);
        }
        let rate =
            |m: BTreeMap<String, Vec<bool>>| m.into_iter().map(|(k, v)| (k, Rate::of(v))).collect();
        // frequency study: the study height, main grid and extrapolation
        let mut by_cmd: BTreeMap<String, (f64, bool, Vec<f64>)> = BTreeMap::new();
        for r in mine
            .iter()
            .filter(|r| grid.task == "slice" || (r.height_cm - study_h).abs() < 1e-6)
        {
            let e = by_cmd.entry(key(r.freq_cmd_hz)).or_insert((
                r.freq_cmd_hz,
                r.extrapolation,
                Vec::new(),
            ));
            if r.peak_freq_hz.is_finite() {
                e.2.push(r.peak_freq_hz);
            }
        }
        let frequency: Vec<FreqPoint> = by_cmd
            .into_values()
            .filter(|(_, _, v)| !v.is_empty())
            .map(|(f, extrapolation, v)| {
                let measured_hz = v.iter().sum::<f64>() / v.len() as f64;
                FreqPoint {
                    freq_cmd_hz: f,
                    measured_hz,
                    rel_error: (measured_hz - f).abs() / f,
                    extrapolation,
                }
            })
            .collect();
        let max_err = frequency
            .iter()
            .filter(|p| in_demo_range(p.freq_cmd_hz, range))
            .map(|p| p.rel_error)
            .fold(f64::NAN, f64::max);
        methods.insert(
            m.clone(),
            MethodSummary {
                overall,
                by_height: rate(by_height),
                by_freq: rate(by_freq),
                frequency,
                max_rel_freq_error_in_range: max_err,
            },
        );
    }
    let network = network_method(methods.keys());
    let nn = network.as_ref().and_then(|m| methods.get(m));
    let mc = methods.get("motion-copy");
    let findings = Findings {
        network: network.clone(),
        nn_at_least_motion_copy_every_height: nn.zip(mc).map(|(n, c)| {
            n.by_height
                .iter()
                .all(|(h, r)| c.by_height.get(h).is_none_or(|m| r.rate >= m.rate))
        }),
        nn_overall_success: nn.map(|n| n.overall.rate),
        nn_freq_within_10pct_in_range: nn.map(|n| n.max_rel_freq_error_in_range <= 0.10),
        nn_fastest_measured_hz: nn
            .and_then(|n| n.frequency.iter().map(|p| p.measured_hz).reduce(f64::max)),
    };
    Summary {
        task: grid.task.clone(),
        trials: rows.len(),
        demo_range_hz: range,
        freq_study_height_cm: study_h,
        methods,
        findings,
    }
}

fn pct(r: &Rate) -> String {
    format!(
        "{:.1} % ({}/{}; 95 % CI {:.0}–{:.0} %)",
        100.0 * r.rate,
        r.successes,
        r.trials,
        100.0 * r.lo,
        100.0 * r.hi
    )
}

/// Writes `summary.json`, `results.csv` (already there), the figures and `report.md`.
pub fn write(
    grid: &SweepGrid,
    rows: &[TrialRow],
    device: &DeviceParams,
    out: &Path,
    wall_s: Option<f64>,
) -> anyhow::Result<Summary> {
    let summary = summarize(grid, rows);
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )
    .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    let mut md = format!(
        "# simbench sweep: {}\n\n{} trials ({} methods × {} frequency commands × {} heights × {} trials{}), {} s each{}.\n\n",
        grid.task,
        rows.len(),
        grid.methods.len(),
        grid.freqs_hz.len(),
        grid.heights_cm.len().max(1),
        grid.trials,
        grid.extrapolation
            .as_ref()
            .map(|e| format!(", plus {} extrapolation commands at {} cm", e.freqs_hz.len(), e.height_cm))
            .unwrap_or_default(),
        grid.duration_s,
        wall_s.map(|w| format!("; wall time {w:.0} s")).unwrap_or_default()
    );
    if grid
        .methods
        .iter()
        .any(|m| m == "motion-copy" || m == "slave-replay")
    {
        // whose demonstration the baselines replay: the model the sweep's cache chose
        let model = sweep::driver_cache(grid)?.reference_model().to_path_buf();
        let reference = if model == crate::task::default_model_dir() {
            "the shipped model (`nn`)".to_string()
        } else {
            format!("`{}`", model.display())
        };
        md += &format!(
            "The baselines replay the 1.22 Hz, 5.6 cm demonstration of the person {reference} learned from (its `config.json`, `dataset.scenario`).\n\n"
        );
    }
    md += "## Success rate\n\n| method | overall |";
    let heights: Vec<String> = summary
        .methods
        .values()
        .next()
        .map(|m| m.by_height.keys().cloned().collect())
        .unwrap_or_default();
    for h in &heights {
        md += &format!(" {h} cm |");
    }
    md += "\n|---|---|";
    md += &"---|".repeat(heights.len());
    md += "\n";
    for (m, s) in &summary.methods {
        md += &format!("| {m} | {} |", pct(&s.overall));
        for h in &heights {
            md += &s
                .by_height
                .get(h)
                .map_or(" – |".into(), |r| format!(" {:.0} % |", 100.0 * r.rate));
        }
        md += "\n";
    }
    let f = &summary.findings;
    md += &format!(
        "\n## The paper's findings, on this sweep\n\nThe network: {}\n\n- NN success ≥ motion copying at every height: **{}**\n- NN overall success: **{}** (paper: 98.2 %)\n- NN frequency within 10 % of the command inside the demonstrations' range ({:.2}–{:.2} Hz): **{}** (largest error {})\n- fastest measured NN frequency: **{}** (paper: 2.08 Hz from 2.69 Hz; bandwidth ≈ 2.3 Hz)\n\n",
        f.network.as_deref().map_or("none (no single network in this sweep)".into(), |m| format!("`{m}`")),
        f.nn_at_least_motion_copy_every_height.map_or("n/a".into(), |b| b.to_string()),
        f.nn_overall_success.map_or("n/a".into(), |x| format!("{:.1} %", 100.0 * x)),
        summary.demo_range_hz.0,
        summary.demo_range_hz.1,
        f.nn_freq_within_10pct_in_range.map_or("n/a".into(), |b| b.to_string()),
        f.network
            .as_ref()
            .and_then(|m| summary.methods.get(m))
            .map_or("n/a".into(), |n| format!("{:.1} %", 100.0 * n.max_rel_freq_error_in_range)),
        f.nn_fastest_measured_hz.map_or("n/a".into(), |x| format!("{x:.2} Hz")),
    );
    // figures
    for (m, s) in &summary.methods {
        let mut by_h: BTreeMap<String, Vec<(f64, f64, f64, f64)>> = BTreeMap::new();
        for h in s.by_height.keys() {
            let mut pts = Vec::new();
            for fq in &grid.freqs_hz {
                let r = Rate::of(
                    rows.iter()
                        .filter(|r| {
                            &r.method == m
                                && !r.extrapolation
                                && key(r.height_cm) == *h
                                && key(r.freq_cmd_hz) == key(*fq)
                        })
                        .map(|r| r.success),
                );
                if r.trials > 0 {
                    pts.push((*fq, 100.0 * r.rate, 100.0 * r.lo, 100.0 * r.hi));
                }
            }
            by_h.insert(h.clone(), pts);
        }
        let labels: Vec<String> = by_h
            .keys()
            .map(|h| {
                if grid.task == "slice" {
                    "cucumber".into()
                } else {
                    format!("{h} cm")
                }
            })
            .collect();
        // each height a little to the side, so coinciding rates stay apart
        let n = by_h.len() as f64;
        let shift = |i: usize| 0.012 * (i as f64 - (n - 1.0) / 2.0);
        let lines: Vec<Vec<(f64, f64)>> = by_h
            .values()
            .enumerate()
            .map(|(i, v)| v.iter().map(|p| (p.0 + shift(i), p.1)).collect())
            .collect();
        let bars: Vec<Vec<(f64, f64, f64)>> = by_h
            .values()
            .enumerate()
            .map(|(i, v)| v.iter().map(|p| (p.0 + shift(i), p.2, p.3)).collect())
            .collect();
        let series: Vec<Series> = lines
            .iter()
            .zip(&labels)
            .map(|(xy, l)| Series { label: l, xy })
            .collect();
        let name = format!("success_{}", m.replace([':', '/'], "_"));
        plot::line_plot_with_bars(
            &series,
            &bars,
            &format!(
                "Success rate, {m} (bars: Wilson 95 % intervals, {} trials each)",
                grid.trials
            ),
            "frequency command [Hz]",
            "success [%]",
            &out.join(format!("{name}.png")),
            &out.join(format!("{name}.svg")),
        )?;
        md += &format!("![{name}]({name}.png)\n\n");
    }
    // measured vs commanded frequency
    let fmax = rows.iter().map(|r| r.freq_cmd_hz).fold(0.0, f64::max);
    let identity = vec![(0.0, 0.0), (fmax, fmax)];
    let per_method: Vec<(String, Vec<(f64, f64)>)> = summary
        .methods
        .iter()
        .map(|(m, s)| {
            (
                m.clone(),
                s.frequency
                    .iter()
                    .map(|p| (p.freq_cmd_hz, p.measured_hz))
                    .collect(),
            )
        })
        .collect();
    let (lo, hi) = summary.demo_range_hz;
    let lo_line = vec![(lo, 0.0), (lo, fmax)];
    let hi_line = vec![(hi, 0.0), (hi, fmax)];
    let mut series = vec![Series {
        label: "command = measured",
        xy: &identity,
    }];
    series.extend(per_method.iter().map(|(m, xy)| Series { label: m, xy }));
    series.push(Series {
        label: "demonstrations' range",
        xy: &lo_line,
    });
    series.push(Series {
        label: "",
        xy: &hi_line,
    });
    plot::line_plot(
        &series,
        &format!(
            "Measured vs commanded frequency at {} cm",
            summary.freq_study_height_cm
        ),
        "frequency command [Hz]",
        "measured frequency of θs1 [Hz]",
        &out.join("frequency.png"),
        &out.join("frequency.svg"),
    )?;
    md += "## Frequency\n\n![frequency](frequency.png)\n\n| method | command [Hz] | measured [Hz] | error |\n|---|---|---|---|\n";
    for (m, s) in &summary.methods {
        for p in &s.frequency {
            md += &format!(
                "| {m} | {:.2}{} | {:.2} | {:.1} % |\n",
                p.freq_cmd_hz,
                if p.extrapolation {
                    " (extrapolation)"
                } else {
                    ""
                },
                p.measured_hz,
                100.0 * p.rel_error
            );
        }
    }
    md += &traces(grid, device, &summary, out)?;
    std::fs::write(out.join("report.md"), md)
        .with_context(|| format!("writing {}", out.join("report.md").display()))?;
    Ok(summary)
}

/// θ_s1 and τ_s1 traces at the frequency-study height for each method at a slow, the
/// middle and the fastest in-range command (the paper's Figs. 14–17), re-run from their
/// seeds (runs are deterministic).
fn traces(
    grid: &SweepGrid,
    device: &DeviceParams,
    summary: &Summary,
    out: &Path,
) -> anyhow::Result<String> {
    let base = sweep::base_scenario(grid)?;
    let cache = sweep::driver_cache(grid)?;
    let (lo, hi) = summary.demo_range_hz;
    let in_range: Vec<f64> = grid
        .freqs_hz
        .iter()
        .copied()
        .filter(|f| *f >= lo - 1e-9 && *f <= hi + 1e-9)
        .collect();
    let pick = |target: f64| {
        in_range
            .iter()
            .copied()
            .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
    };
    let mut freqs: Vec<f64> = [pick(lo), pick(1.22), pick(hi)]
        .into_iter()
        .flatten()
        .collect();
    freqs.dedup();
    let mut md = String::from("\n## Traces\n\n");
    let height = (grid.task == "erase").then_some(summary.freq_study_height_cm);
    for m in &grid.methods {
        let mut th: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        let mut tau: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for &f in &freqs {
            let spec = TrialSpec {
                index: 0,
                method: m.clone(),
                height_cm: height,
                freq_cmd_hz: f,
                trial: 0,
                seed: grid.seed,
                extrapolation: false,
            };
            let (_, log) = sweep::run_trial(grid, &base, device, &cache, &spec)?;
            // 4 s after the first 5 s (or the last 4 s of a shorter trial)
            let end_s = log.time_s.last().copied().unwrap_or(0.0);
            let t0 = (end_s - 4.0).clamp(0.0, 5.0);
            let pts = |g: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
                (0..log.time_s.len())
                    .filter(|&k| log.time_s[k] >= t0 && log.time_s[k] < t0 + 4.0 && k % 4 == 0)
                    .map(|k| (log.time_s[k], g(k)))
                    .collect()
            };
            th.push((format!("{f:.2} Hz"), pts(&|k| log.slave[k].theta_rad[0])));
            tau.push((format!("{f:.2} Hz"), pts(&|k| log.slave[k].torque_nm[0])));
        }
        let tag = m.replace([':', '/'], "_");
        for (what, y, data) in [
            ("theta_s1", "θs1 [rad]", &th),
            ("tau_s1", "τs1 [N·m]", &tau),
        ] {
            let series: Vec<Series> = data.iter().map(|(l, xy)| Series { label: l, xy }).collect();
            let name = format!("traces_{what}_{tag}");
            plot::line_plot(
                &series,
                &format!(
                    "{m}: {what} at {}",
                    height.map_or("the slicer".into(), |h| format!("{h} cm"))
                ),
                "time [s]",
                y,
                &out.join(format!("{name}.png")),
                &out.join(format!("{name}.svg")),
            )?;
            md += &format!("![{name}]({name}.png)\n");
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demonstrated_commands_are_in_the_range_of_their_labels() {
        let labels = (0.6107, 1.8356);
        for f in [0.61, 0.85, 1.22, 1.83] {
            assert!(in_demo_range(f, labels), "{f} Hz");
        }
        for f in [0.49, 1.95, 2.08] {
            assert!(!in_demo_range(f, labels), "{f} Hz");
        }
    }

    #[test]
    fn the_findings_are_about_the_shipped_model_or_the_one_model_directory() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let pick = |v: &[&str]| network_method(names(v).iter());
        assert_eq!(pick(&["motion-copy", "nn"]).as_deref(), Some("nn"));
        assert_eq!(pick(&["nn", "out/m"]).as_deref(), Some("nn"));
        assert_eq!(
            pick(&["motion-copy", "out/m/snapshots/epoch-01000"]).as_deref(),
            Some("out/m/snapshots/epoch-01000")
        );
        assert_eq!(pick(&["out/a", "out/b"]), None);
        assert_eq!(pick(&["motion-copy", "slave-replay", "scripted"]), None);
    }
}
