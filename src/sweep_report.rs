//! The report of a sweep (`report.md` with the paper's Figs. 13–18 and 20) and its
//! `summary.json`, written from the library's summary.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use experiments::summary::{key, summarize, Summary};
use experiments::sweep::{self, Rate, SweepGrid, TrialRow, TrialSpec};
use sim::DeviceParams;

use crate::plot::{self, Series};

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

/// Where a sweep's rows came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Simulated trials, measured by the environment.
    Simulated,
    /// Trials on the devices, judged by the person (no erased-fraction sensor).
    Judged,
}

/// Writes `summary.json`, `results.csv` (already there), the figures and `report.md`.
pub fn write(
    grid: &SweepGrid,
    rows: &[TrialRow],
    device: &DeviceParams,
    out: &Path,
    wall_s: Option<f64>,
    source: Source,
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
    if !grid.perturb.is_none() {
        md += &format!(
            "**Perturbed world**: {} (factors on the shipped physics, `sweep.json` keeps them; the networks and the baselines' demonstration are the unperturbed world's).\n\n",
            grid.perturb
        );
    }
    if grid.methods.iter().any(|m| {
        matches!(
            m.as_str(),
            "motion-copy" | "motion-copy-scaled" | "slave-replay"
        )
    }) {
        // whose demonstration the baselines replay: the model the sweep's cache chose
        let model = sweep::driver_cache(grid)?.reference_model().to_path_buf();
        let same =
            |a: &std::path::Path, b: &std::path::Path| match (a.canonicalize(), b.canonicalize()) {
                (Ok(a), Ok(b)) => a == b,
                _ => a == b,
            };
        let reference = if same(&model, &experiments::task::default_model_dir()) {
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
    let mut per_height: BTreeMap<String, Vec<(String, SuccessPoints)>> = BTreeMap::new();
    for (m, s) in &summary.methods {
        let mut by_h: BTreeMap<String, SuccessPoints> = BTreeMap::new();
        for h in s.by_height.keys() {
            let pts = success_points(grid, rows, m, h);
            per_height
                .entry(h.clone())
                .or_default()
                .push((m.clone(), pts.clone()));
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
        let groups: Vec<(&str, &SuccessPoints)> = labels
            .iter()
            .map(String::as_str)
            .zip(by_h.values())
            .collect();
        let name = format!("success_{}", m.replace([':', '/'], "_"));
        md += &success_figure(
            &groups,
            &format!("Success rate, {m}"),
            grid.trials,
            out,
            &name,
        )?;
    }
    // the paper's layout (Figs. 13–17, 20): one figure per height (the cucumber's one),
    // the methods side by side
    if summary.methods.len() > 1 {
        md += if grid.task == "erase" {
            "### Per height, the methods side by side\n\n"
        } else {
            "### The methods side by side\n\n"
        };
        for (h, methods) in &per_height {
            let groups: Vec<(&str, &SuccessPoints)> =
                methods.iter().map(|(m, v)| (m.as_str(), v)).collect();
            let (name, what) = if grid.task == "erase" {
                (
                    format!("success_at_{h}cm"),
                    format!("Success rate at {h} cm"),
                )
            } else if h == "NaN" {
                (
                    "success_cucumber".to_owned(),
                    "Cucumber: success rate".to_owned(),
                )
            } else {
                (
                    "success_cucumber".to_owned(),
                    format!("Cucumber at {h} cm: success rate"),
                )
            };
            md += &success_figure(&groups, &what, grid.trials, out, &name)?;
        }
    }
    // the overview: every command × height, per method
    if grid.task == "erase" && heights.len() > 1 {
        let map = success_map(grid, rows, &summary);
        let panels: Vec<plot::HeatPanel> = map
            .cells
            .iter()
            .map(|(m, cells)| plot::HeatPanel { title: m, cells })
            .collect();
        plot::heat_map(
            &panels,
            &map.x_labels,
            &map.y_labels,
            &format!(
                "Success rate [%] per command and height ({} trials per cell; * extrapolation)",
                grid.trials
            ),
            "frequency command [Hz]",
            "paper height",
            &out.join("success_map.png"),
            &out.join("success_map.svg"),
        )?;
        md += "### Overview\n\n![success_map](success_map.png)\n\n";
    }
    // measured vs commanded frequency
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
    let series: Vec<Series> = per_method
        .iter()
        .map(|(m, xy)| Series { label: m, xy })
        .collect();
    // every trial at the study height behind its method's mean
    let points: Vec<Vec<(f64, f64)>> = per_method
        .iter()
        .map(|(m, _)| frequency_points(rows, m, summary.freq_study_height_cm))
        .collect();
    let extrapolated: Vec<String> = summary
        .methods
        .values()
        .flat_map(|s| s.frequency.iter())
        .filter(|p| p.extrapolation)
        .map(|p| format!("{:.2}", p.freq_cmd_hz))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mark_label = if extrapolated.is_empty() {
        "demonstrations' range".to_string()
    } else {
        format!(
            "demonstrations' range (beyond: extrapolation, {} Hz)",
            extrapolated.join(", ")
        )
    };
    let notes = plot::Annotations {
        points: &points,
        marks: &[lo, hi],
        mark_label: &mark_label,
        identity_label: "command = measured",
        ..plot::Annotations::default()
    };
    plot::line_plot_annotated(
        &series,
        &notes,
        &format!(
            "Measured vs commanded frequency at {} cm (dots: trials, lines: means)",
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
    match source {
        // the traces are simulated re-runs of chosen trials
        Source::Simulated => md += &traces(grid, device, &summary, out)?,
        Source::Judged => {
            md += "\nTrials on the devices (`--backend touch`): success is the person's \
                   verdict after each trial; the erased fraction is not measured (NaN in \
                   results.csv) and `left_work_area` is part of the verdict, not a reading.\n";
        }
    }
    std::fs::write(out.join("report.md"), md)
        .with_context(|| format!("writing {}", out.join("report.md").display()))?;
    Ok(summary)
}

/// θ_s1 and τ_s1 traces at the frequency-study height for each method at the grid's
/// slowest, the middle (1.22 Hz, the baselines' demonstration) and the fastest command,
/// and the fastest extrapolation command at that height when the grid has one (the
/// paper's Figs. 14–17), re-run from their seeds (runs are deterministic).
fn traces(
    grid: &SweepGrid,
    device: &DeviceParams,
    summary: &Summary,
    out: &Path,
) -> anyhow::Result<String> {
    let base = sweep::base_scenario(grid)?;
    let cache = sweep::driver_cache(grid)?;
    let grid_freqs = || grid.freqs_hz.iter().copied();
    let middle = grid_freqs().min_by(|a, b| (a - 1.22).abs().total_cmp(&(b - 1.22).abs()));
    let mut freqs: Vec<(f64, bool)> = [
        grid_freqs().reduce(f64::min),
        middle,
        grid_freqs().reduce(f64::max),
    ]
    .into_iter()
    .flatten()
    .map(|f| (f, false))
    .collect();
    freqs.dedup();
    if let Some(e) = grid
        .extrapolation
        .as_ref()
        .filter(|e| grid.task == "erase" && e.height_cm == summary.freq_study_height_cm)
    {
        freqs.extend(
            e.freqs_hz
                .iter()
                .copied()
                .reduce(f64::max)
                .map(|f| (f, true)),
        );
    }
    let mut md = String::from("\n## Traces\n\n");
    let height = (grid.task == "erase").then_some(summary.freq_study_height_cm);
    for m in &grid.methods {
        let mut th: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        let mut tau: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for &(f, extrapolation) in &freqs {
            let spec = TrialSpec {
                index: 0,
                method: m.clone(),
                height_cm: height,
                freq_cmd_hz: f,
                trial: 0,
                seed: grid.seed,
                extrapolation,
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
        let red_lines = working_area_lines_rad(&base);
        for (what, y, data, levels) in [
            ("theta_s1", "θs1 [rad]", &th, red_lines.as_slice()),
            ("tau_s1", "τs1 [N·m]", &tau, &[][..]),
        ] {
            let series: Vec<Series> = data.iter().map(|(l, xy)| Series { label: l, xy }).collect();
            let name = format!("traces_{what}_{tag}");
            let notes = plot::Annotations {
                levels,
                level_label: if levels.is_empty() {
                    ""
                } else {
                    "working area (red lines)"
                },
                ..plot::Annotations::default()
            };
            plot::line_plot_annotated(
                &series,
                &notes,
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

/// θs1 at the working area's edges, the red lines of the paper's Figs. 11 and 14: the
/// eraser's working area spans ±`half_angle_rad` of base yaw about the stroke centre
/// (θ1 = 0). None for the slicer, whose success is not a stroke inside lines.
fn working_area_lines_rad(base: &sim::Scenario) -> Vec<f64> {
    match base {
        sim::Scenario::Erase { erase, .. } => {
            let a = erase.working_area.half_angle_rad;
            vec![-a, a]
        }
        sim::Scenario::Slice { .. } => Vec::new(),
    }
}

/// Draws the success rate of each `(label, points)` group against the command, with its
/// Wilson intervals, each group a little to the side so coinciding rates stay apart,
/// as `OUT/name.{png,svg}`; returns the report's line for it.
fn success_figure(
    groups: &[(&str, &SuccessPoints)],
    what: &str,
    trials: usize,
    out: &Path,
    name: &str,
) -> anyhow::Result<String> {
    let n = groups.len() as f64;
    let shift = |i: usize| 0.012 * (i as f64 - (n - 1.0) / 2.0);
    let lines: Vec<Vec<(f64, f64)>> = groups
        .iter()
        .enumerate()
        .map(|(i, (_, v))| v.iter().map(|p| (p.0 + shift(i), p.1)).collect())
        .collect();
    let bars: Vec<Vec<(f64, f64, f64)>> = groups
        .iter()
        .enumerate()
        .map(|(i, (_, v))| v.iter().map(|p| (p.0 + shift(i), p.2, p.3)).collect())
        .collect();
    let series: Vec<Series> = lines
        .iter()
        .zip(groups)
        .map(|(xy, (label, _))| Series { label, xy })
        .collect();
    plot::line_plot_with_bars(
        &series,
        &bars,
        &format!("{what} (bars: Wilson 95 % intervals, {trials} trials each)"),
        "frequency command [Hz]",
        "success [%]",
        &out.join(format!("{name}.png")),
        &out.join(format!("{name}.svg")),
    )?;
    Ok(format!("![{name}]({name}.png)\n\n"))
}

/// (command, success %, Wilson low %, high %) per frequency command.
type SuccessPoints = Vec<(f64, f64, f64, f64)>;

/// The [`SuccessPoints`] of `method` at height key `h`, per frequency command of the
/// grid (extrapolation trials aside).
fn success_points(grid: &SweepGrid, rows: &[TrialRow], method: &str, h: &str) -> SuccessPoints {
    let mut pts = Vec::new();
    for fq in &grid.freqs_hz {
        let r = Rate::of(
            rows.iter()
                .filter(|r| {
                    r.method == method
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
    pts
}

/// The success map of a sweep: per method, `cells[height][command]` (rate, `None`
/// where nothing ran), the grid's commands then the extrapolation commands (labelled
/// with `*`), heights from the lowest.
#[derive(Debug, Clone, PartialEq)]
struct SuccessMap {
    x_labels: Vec<String>,
    y_labels: Vec<String>,
    cells: Vec<(String, Vec<Vec<Option<f64>>>)>,
}

fn success_map(grid: &SweepGrid, rows: &[TrialRow], summary: &Summary) -> SuccessMap {
    let mut cols: Vec<(f64, bool)> = grid.freqs_hz.iter().map(|f| (*f, false)).collect();
    for f in grid.extrapolation.iter().flat_map(|e| &e.freqs_hz) {
        if !cols.iter().any(|(g, _)| key(*g) == key(*f)) {
            cols.push((*f, true));
        }
    }
    let heights: Vec<String> = summary
        .methods
        .values()
        .flat_map(|m| m.by_height.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut heights_cm: Vec<(f64, String)> = heights
        .iter()
        .map(|h| (h.parse::<f64>().unwrap_or(f64::NAN), h.clone()))
        .collect();
    heights_cm.sort_by(|a, b| a.0.total_cmp(&b.0));
    let cells = summary
        .methods
        .keys()
        .map(|m| {
            let grid_of: Vec<Vec<Option<f64>>> = heights_cm
                .iter()
                .map(|(_, h)| {
                    cols.iter()
                        .map(|(f, _)| {
                            let r = Rate::of(
                                rows.iter()
                                    .filter(|r| {
                                        r.method == *m
                                            && key(r.height_cm) == *h
                                            && key(r.freq_cmd_hz) == key(*f)
                                    })
                                    .map(|r| r.success),
                            );
                            (r.trials > 0).then_some(r.rate)
                        })
                        .collect()
                })
                .collect();
            (m.clone(), grid_of)
        })
        .collect();
    SuccessMap {
        x_labels: cols
            .iter()
            .map(|(f, x)| format!("{f:.2}{}", if *x { "*" } else { "" }))
            .collect(),
        y_labels: heights_cm.iter().map(|(_, h)| format!("{h} cm")).collect(),
        cells,
    }
}

/// (command, measured) of every trial of `method` at `height_cm` that has a measured
/// frequency.
fn frequency_points(rows: &[TrialRow], method: &str, height_cm: f64) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.method == method && (r.height_cm - height_cm).abs() < 1e-6)
        .filter(|r| r.peak_freq_hz.is_finite())
        .map(|r| (r.freq_cmd_hz, r.peak_freq_hz))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_red_lines_are_the_erasing_working_areas_edges() {
        let erase = sweep::base_scenario(
            &SweepGrid::load(&experiments::task::scenarios_dir().join("sweep-erase.toml"))
                .expect("grid"),
        )
        .expect("erase");
        let sim::Scenario::Erase { erase: e, .. } = &erase else {
            panic!("an erasing scenario")
        };
        let a = e.working_area.half_angle_rad;
        assert!(a > 0.0);
        assert_eq!(working_area_lines_rad(&erase), vec![-a, a]);
        let slice = sweep::base_scenario(
            &SweepGrid::load(&experiments::task::scenarios_dir().join("sweep-slice.toml"))
                .expect("grid"),
        )
        .expect("slice");
        assert!(working_area_lines_rad(&slice).is_empty());
    }

    #[test]
    fn the_frequency_and_per_height_figures_show_the_rows_of_their_method_and_height() {
        let path =
            std::env::temp_dir().join(format!("simbench-freqpts-{}.csv", std::process::id()));
        let header = "index,method,task,height_cm,freq_cmd_hz,trial,seed,extrapolation,success,erased_fraction,left_work_area,peak_freq_hz,theta1_amplitude_rad,mean_normal_force_n,slices,stalls,peak_tau1_nm,peak_tau2_nm,peak_tau3_nm";
        let row = |i: usize, m: &str, h: f64, f: f64, peak: &str| {
            format!("{i},{m},erase,{h},{f},0,0,false,true,1.0,false,{peak},0.2,0.5,0,0,0.1,0.1,0.1")
        };
        let text = [
            header.to_string(),
            row(0, "nn", 5.6, 1.22, "1.25"),
            row(1, "nn", 5.6, 1.22, "1.19"),
            row(2, "nn", 7.6, 1.22, "1.30"),
            row(3, "motion-copy", 5.6, 1.22, "1.22"),
            row(4, "nn", 5.6, 2.69, "NaN"),
        ]
        .join("\n");
        std::fs::write(&path, text + "\n").expect("write");
        let rows = sweep::read_results(&path).expect("rows");
        assert_eq!(
            frequency_points(&rows, "nn", 5.6),
            vec![(1.22, 1.25), (1.22, 1.19)]
        );
        assert_eq!(
            frequency_points(&rows, "motion-copy", 5.6),
            vec![(1.22, 1.22)]
        );
        // the per-height success figures: nn at 5.6 cm holds two successes of two at
        // 1.22 Hz (the 2.69 Hz row is not a grid command here)
        let grid = SweepGrid {
            freqs_hz: vec![1.22],
            ..SweepGrid::load(&experiments::task::scenarios_dir().join("sweep-erase.toml"))
                .expect("grid")
        };
        let h = key(5.6);
        let pts = success_points(&grid, &rows, "nn", &h);
        assert_eq!(pts.len(), 1);
        assert_eq!((pts[0].0, pts[0].1), (1.22, 100.0));
        assert!(
            pts[0].2 < 100.0 && pts[0].3 == 100.0,
            "Wilson interval {pts:?}"
        );
        assert!(success_points(&grid, &rows, "slave-replay", &h).is_empty());
        // the overview map: heights from the lowest, the grid's command then the
        // extrapolation commands; the 2.69 Hz trial (NaN frequency, but a success) is in
        // its cell, and a height without trials of a method has no value there
        let grid = SweepGrid {
            methods: vec!["nn".into(), "motion-copy".into()],
            ..grid
        };
        let map = success_map(&grid, &rows, &summarize(&grid, &rows));
        let extra = grid
            .extrapolation
            .as_ref()
            .expect("extrapolation")
            .freqs_hz
            .len();
        assert_eq!(map.y_labels, ["5.60 cm", "7.60 cm"]);
        assert_eq!(map.x_labels.len(), 1 + extra);
        assert_eq!(map.x_labels[0], "1.22");
        assert!(map.x_labels[1..].iter().all(|l| l.ends_with('*')));
        let cells = |m: &str| &map.cells.iter().find(|c| c.0 == m).expect(m).1;
        assert_eq!(cells("nn")[0][0], Some(1.0));
        assert_eq!(cells("nn")[1][0], Some(1.0));
        let at_269 = map
            .x_labels
            .iter()
            .position(|l| l == "2.69*")
            .expect("2.69*");
        assert_eq!(cells("nn")[0][at_269], Some(1.0));
        assert_eq!(cells("nn")[1][at_269], None);
        assert_eq!(cells("motion-copy")[0][0], Some(1.0));
        assert_eq!(cells("motion-copy")[1][0], None);
        std::fs::remove_file(&path).ok();
    }
}
