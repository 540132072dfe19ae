//! The summary of a sweep (`summary.json`): success rates with their intervals,
//! frequency reproduction and the paper's findings, stated with numbers.

use serde::Serialize;
use std::collections::BTreeMap;

use crate::sweep::{Rate, SweepGrid, TrialRow};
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
        .filter(|m| {
            !matches!(
                m.as_str(),
                "motion-copy" | "motion-copy-scaled" | "slave-replay" | "scripted"
            )
        })
        .collect();
    if nets.iter().any(|m| m.as_str() == "nn") {
        Some("nn".to_owned())
    } else if let [only] = nets.as_slice() {
        Some((*only).clone())
    } else {
        None
    }
}

/// The text key of a height or frequency in the summary's maps (two decimals).
pub fn key(x: f64) -> String {
    format!("{x:.2}")
}

/// The demonstrations' frequency range: their labels, as the NN's config records them (or the
/// default plan's metronome range when no model is in the sweep).
fn demo_range(grid: &SweepGrid) -> (f64, f64) {
    for m in &grid.methods {
        if let Ok(PolicyChoice::Nn(dir)) = m.parse::<PolicyChoice>() {
            if let Ok(cfg) = policies::model::load_config(&dir) {
                return cfg.demonstrated_freq_range_hz();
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
        assert_eq!(
            pick(&[
                "motion-copy",
                "motion-copy-scaled",
                "slave-replay",
                "scripted"
            ]),
            None
        );
    }
}
