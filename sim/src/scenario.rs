//! Scenario files (`scenarios/*.toml`): every environment and metric parameter of a
//! task, with units in the keys, validated on load.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{
    environment::{PenaltyContact, StribeckFriction},
    limits, EraseParams, SimError, SliceParams,
};

/// A task and its environment.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "task", rename_all = "snake_case")]
pub enum Scenario {
    /// Erase a pencil line (paper §III-A, IV-C).
    Erase {
        /// Trial length \[s\].
        duration_s: f64,
        /// Frequency command \[Hz\].
        freq_hz: f64,
        /// The environment.
        erase: EraseParams,
    },
    /// Slice a cucumber (paper §IV-E).
    Slice {
        /// Trial length \[s\].
        duration_s: f64,
        /// Frequency command \[Hz\].
        freq_hz: f64,
        /// The environment.
        slice: SliceParams,
    },
}

#[derive(Deserialize)]
struct TaskTag {
    task: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EraseFile {
    #[allow(dead_code, reason = "read by TaskTag")]
    task: String,
    duration_s: f64,
    freq_hz: f64,
    erase: EraseParams,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SliceFile {
    #[allow(dead_code, reason = "read by TaskTag")]
    task: String,
    duration_s: f64,
    freq_hz: f64,
    slice: SliceParams,
}

/// Heights of the paper surface the arm reaches with the eraser \[m\] (documented range:
/// the paper's 3.5–7.6 cm with margin on both sides).
pub const PAPER_HEIGHT_RANGE_M: (f64, f64) = (
    limits::SURFACE_HEIGHT_CM.min / 100.0,
    limits::SURFACE_HEIGHT_CM.max / 100.0,
);

/// Highest frequency command accepted \[Hz\]: a little above the paper's 2.69 Hz
/// extrapolation command, beyond which the arm cannot follow at any amplitude of use.
pub const MAX_FREQ_HZ: f64 = limits::FREQ_HZ.max;

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = read(path)?;
        let bad = |message: String| SimError::Scenario {
            path: path.to_owned(),
            message,
        };
        let parse_err = |e: toml::de::Error| bad(crate::error::toml_error_line(&text, &e));
        // Read the tag first, then the task's own file type, so that parse errors keep
        // the position of the offending key (serde's tagged enums lose it).
        let tag: TaskTag = toml::from_str(&text).map_err(parse_err)?;
        let scenario = match tag.task.as_str() {
            "erase" => {
                let f: EraseFile = toml::from_str(&text).map_err(parse_err)?;
                Self::Erase {
                    duration_s: f.duration_s,
                    freq_hz: f.freq_hz,
                    erase: f.erase,
                }
            }
            "slice" => {
                let f: SliceFile = toml::from_str(&text).map_err(parse_err)?;
                Self::Slice {
                    duration_s: f.duration_s,
                    freq_hz: f.freq_hz,
                    slice: f.slice,
                }
            }
            other => {
                return Err(bad(format!(
                    "unknown task `{other}`: expected \"erase\" or \"slice\""
                )))
            }
        };
        scenario.validate().map_err(|e| in_file(path, e))?;
        Ok(scenario)
    }

    /// The task's name.
    pub fn task(&self) -> &'static str {
        match self {
            Self::Erase { .. } => "erase",
            Self::Slice { .. } => "slice",
        }
    }

    /// Trial length \[s\].
    pub fn duration_s(&self) -> f64 {
        match self {
            Self::Erase { duration_s, .. } | Self::Slice { duration_s, .. } => *duration_s,
        }
    }

    /// Frequency command \[Hz\].
    pub fn freq_hz(&self) -> f64 {
        match self {
            Self::Erase { freq_hz, .. } | Self::Slice { freq_hz, .. } => *freq_hz,
        }
    }

    /// Overrides the trial length \[s\].
    pub fn set_duration_s(&mut self, value: f64) {
        match self {
            Self::Erase { duration_s, .. } | Self::Slice { duration_s, .. } => *duration_s = value,
        }
    }

    /// Height above the desk of the surface the tool works on — the paper or the
    /// slicer \[m\].
    pub fn surface_height_m(&self) -> f64 {
        match self {
            Self::Erase { erase, .. } => erase.paper_height_m,
            Self::Slice { slice, .. } => slice.surface_height_m,
        }
    }

    /// Overrides the height of the paper or the slicer \[m\].
    pub fn set_surface_height_m(&mut self, value: f64) {
        match self {
            Self::Erase { erase, .. } => erase.paper_height_m = value,
            Self::Slice { slice, .. } => slice.surface_height_m = value,
        }
    }

    /// Overrides the frequency command \[Hz\].
    pub fn set_freq_hz(&mut self, value: f64) {
        match self {
            Self::Erase { freq_hz, .. } | Self::Slice { freq_hz, .. } => *freq_hz = value,
        }
    }

    /// Checks every value; names the first one out of range.
    pub fn validate(&self) -> Result<(), SimError> {
        let duration = self.duration_s();
        check(
            "duration_s",
            duration,
            limits::DURATION_S.contains(duration),
            "0 < t ≤ 600 s",
        )?;
        let f = self.freq_hz();
        check("freq_hz", f, limits::FREQ_HZ.contains(f), "0 < f ≤ 3 Hz")?;
        match self {
            Self::Erase { erase: e, .. } => {
                let (lo, hi) = PAPER_HEIGHT_RANGE_M;
                check(
                    "erase.paper_height_m",
                    e.paper_height_m,
                    (lo..=hi).contains(&e.paper_height_m),
                    "0.02–0.09 m (2–9 cm)",
                )?;
                positive2("erase.plate_half_size_m", e.plate_half_size_m, 0.3)?;
                check(
                    "erase.eraser_length_m",
                    e.eraser_length_m,
                    (0.0..=0.06).contains(&e.eraser_length_m),
                    "0–0.06 m",
                )?;
                positive2("erase.footprint_m", e.footprint_m, 0.05)?;
                contact("erase.contact", &e.contact)?;
                friction("erase.friction", &e.friction)?;
                let l = &e.line;
                check(
                    "erase.line.width_m",
                    l.width_m,
                    l.width_m > 0.0 && l.width_m <= 0.05,
                    "0 < w ≤ 0.05 m",
                )?;
                check(
                    "erase.line.cell_m",
                    l.cell_m,
                    l.cell_m >= 2e-4 && l.cell_m <= 0.005,
                    "0.2–5 mm",
                )?;
                check(
                    "erase.line.nominal_shoulder_rad",
                    l.nominal_shoulder_rad,
                    l.nominal_shoulder_rad.abs() <= 1.2,
                    "|θ2| ≤ 1.2 rad",
                )?;
                if let Some(h) = l.placed_at_height_m {
                    check(
                        "erase.line.placed_at_height_m",
                        h,
                        (0.02..=0.09).contains(&h),
                        "2–9 cm above the desk, as a paper height",
                    )?;
                }
                let w = &e.wear;
                check(
                    "erase.wear.coefficient_per_pa_m",
                    w.coefficient_per_pa_m,
                    w.coefficient_per_pa_m > 0.0,
                    "k > 0",
                )?;
                check(
                    "erase.wear.threshold_pressure_pa",
                    w.threshold_pressure_pa,
                    w.threshold_pressure_pa >= 0.0,
                    "p_th ≥ 0 Pa",
                )?;
                fraction("erase.wear.erased_below", w.erased_below)?;
                let a = &e.working_area;
                check(
                    "erase.working_area.half_angle_rad",
                    a.half_angle_rad,
                    a.half_angle_rad > 0.0 && a.half_angle_rad <= 0.8,
                    "0 < φ ≤ 0.8 rad",
                )?;
                fraction(
                    "erase.working_area.success_erased_fraction",
                    a.success_erased_fraction,
                )?;
            }
            Self::Slice { slice: s, .. } => {
                let (lo, hi) = PAPER_HEIGHT_RANGE_M;
                check(
                    "slice.surface_height_m",
                    s.surface_height_m,
                    (lo..=hi).contains(&s.surface_height_m),
                    "0.02–0.09 m",
                )?;
                check(
                    "slice.blade_y_m",
                    s.blade_y_m,
                    s.blade_y_m.abs() <= 0.05,
                    "|y| ≤ 0.05 m",
                )?;
                positive2("slice.surface_half_size_m", s.surface_half_size_m, 0.3)?;
                check(
                    "slice.nominal_shoulder_rad",
                    s.nominal_shoulder_rad,
                    s.nominal_shoulder_rad.abs() <= 1.2,
                    "|θ2| ≤ 1.2 rad",
                )?;
                check(
                    "slice.cucumber_radius_m",
                    s.cucumber_radius_m,
                    s.cucumber_radius_m > 0.003 && s.cucumber_radius_m <= 0.03,
                    "3–30 mm",
                )?;
                check(
                    "slice.cucumber_length_m",
                    s.cucumber_length_m,
                    (0.0..=0.1).contains(&s.cucumber_length_m),
                    "0–0.1 m",
                )?;
                check(
                    "slice.slice_thickness_m",
                    s.slice_thickness_m,
                    s.slice_thickness_m > 0.0 && s.slice_thickness_m <= 0.01,
                    "0 < t ≤ 10 mm",
                )?;
                check(
                    "slice.fracture_energy_j_m2",
                    s.fracture_energy_j_m2,
                    s.fracture_energy_j_m2 > 0.0 && s.fracture_energy_j_m2 <= 5000.0,
                    "0 < G_c ≤ 5000 J/m²",
                )?;
                check(
                    "slice.blade_stiffness_n_m",
                    s.blade_stiffness_n_m,
                    s.blade_stiffness_n_m > 0.0 && s.blade_stiffness_n_m <= 1e5,
                    "0 < k_b ≤ 1e5 N/m",
                )?;
                check(
                    "slice.blade_damping_n_s_m",
                    s.blade_damping_n_s_m,
                    (0.0..=100.0).contains(&s.blade_damping_n_s_m),
                    "0–100 N·s/m",
                )?;
                contact("slice.contact", &s.contact)?;
                friction("slice.friction", &s.friction)?;
                check(
                    "slice.success.min_slices_per_10_s",
                    s.success.min_slices_per_10_s,
                    s.success.min_slices_per_10_s >= 0.0,
                    "≥ 0",
                )?;
                fraction(
                    "slice.success.max_stall_fraction",
                    s.success.max_stall_fraction,
                )?;
            }
        }
        Ok(())
    }
}

/// How many collection plans may stand on one another (a longer chain is taken for a
/// cycle).
const MAX_PLAN_DEPTH: usize = 8;

/// When the plan in `text` (read from `path`) names another collection plan as its
/// `base`: the base plan's keys (its own bases resolved first) with this file's on
/// top, tables merged key by key, and `base` rewritten to the erasing scenario relative
/// to `path`. `None` when `base` names an erasing scenario (or is missing: the
/// deserialiser reports that).
fn inherited_plan(path: &Path, text: &str, depth: usize) -> Result<Option<toml::Table>, SimError> {
    let bad = |message: String| SimError::Scenario {
        path: path.to_owned(),
        message,
    };
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| bad(crate::error::toml_error_line(text, &e)))?;
    let Some(toml::Value::String(base)) = table.get("base").cloned() else {
        return Ok(None);
    };
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&base);
    let base_text = read(&base_path)?;
    let tag: TaskTag = toml::from_str(&base_text).map_err(|e| SimError::Scenario {
        path: base_path.clone(),
        message: crate::error::toml_error_line(&base_text, &e),
    })?;
    if tag.task != "collect" {
        return Ok(None);
    }
    if depth >= MAX_PLAN_DEPTH {
        return Err(bad(format!(
            "base = \"{base}\": plans stand on more than {MAX_PLAN_DEPTH} others (a cycle?)"
        )));
    }
    let mut merged = match inherited_plan(&base_path, &base_text, depth + 1)? {
        Some(t) => t,
        None => toml::from_str(&base_text).map_err(|e| SimError::Scenario {
            path: base_path.clone(),
            message: crate::error::toml_error_line(&base_text, &e),
        })?,
    };
    // the base plan's environment, as seen from this file
    if let Some(toml::Value::String(env)) = merged.get("base") {
        let env = Path::new(&base).parent().unwrap_or(Path::new("")).join(env);
        merged.insert(
            "base".into(),
            toml::Value::String(env.to_string_lossy().into_owned()),
        );
    }
    table.remove("base");
    merge_tables(&mut merged, table);
    Ok(Some(merged))
}

/// Puts `top`'s keys over `under`'s; tables present in both are merged key by key.
fn merge_tables(under: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (under.get_mut(&key), value) {
            (Some(toml::Value::Table(u)), toml::Value::Table(t)) => merge_tables(u, t),
            (_, value) => {
                under.insert(key, value);
            }
        }
    }
}

fn read(path: &Path) -> Result<String, SimError> {
    std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Names the file in a validation error.
fn in_file(path: &Path, e: SimError) -> SimError {
    match e {
        SimError::OutOfRange {
            name,
            value,
            expected,
        } => SimError::Scenario {
            path: path.to_owned(),
            message: format!("`{name}` = {value} is out of range: expected {expected}"),
        },
        other => other,
    }
}

fn check(name: &'static str, value: f64, ok: bool, expected: &'static str) -> Result<(), SimError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::OutOfRange {
            name,
            value: crate::limits::Shown(value).to_string(),
            expected,
        })
    }
}

fn fraction(name: &'static str, value: f64) -> Result<(), SimError> {
    check(
        name,
        value,
        (0.0..=1.0).contains(&value),
        "a fraction in 0–1",
    )
}

fn positive2(name: &'static str, v: [f64; 2], max: f64) -> Result<(), SimError> {
    match v.iter().find(|x| !(**x > 0.0 && **x <= max)) {
        Some(x) => Err(SimError::OutOfRange {
            name,
            value: crate::limits::Shown(*x).to_string(),
            expected: "positive sizes, at most 0.3 m",
        }),
        None => Ok(()),
    }
}

fn contact(name: &'static str, c: &PenaltyContact) -> Result<(), SimError> {
    // explicit at 1 ms: the stiffness must stay below what a ~40 g effective tip mass
    // integrates stably
    check(
        name,
        c.stiffness_n_m,
        c.stiffness_n_m > 0.0 && c.stiffness_n_m <= 1e5,
        "stiffness 0 < k ≤ 1e5 N/m",
    )?;
    check(
        name,
        c.damping_n_s_m,
        (0.0..=50.0).contains(&c.damping_n_s_m),
        "damping 0–50 N·s/m",
    )
}

fn friction(name: &'static str, f: &StribeckFriction) -> Result<(), SimError> {
    // each coefficient on its own, so the message names the one that is wrong
    check(
        name,
        f.coulomb_coefficient,
        f.coulomb_coefficient >= 0.0,
        "coulomb_coefficient μ_C ≥ 0",
    )?;
    check(
        name,
        f.static_coefficient,
        f.static_coefficient >= f.coulomb_coefficient && f.static_coefficient <= 3.0,
        "static_coefficient μ_C ≤ μ_S ≤ 3",
    )?;
    check(
        name,
        f.stribeck_velocity_m_s,
        f.stribeck_velocity_m_s > 0.0,
        "stribeck_velocity_m_s v_S > 0",
    )?;
    check(
        name,
        f.viscous_coefficient_s_m,
        f.viscous_coefficient_s_m >= 0.0,
        "viscous_coefficient_s_m μ_V ≥ 0",
    )?;
    check(
        name,
        f.regularisation_velocity_m_s,
        f.regularisation_velocity_m_s > 0.0,
        "regularisation_velocity_m_s v_ε > 0",
    )
}

/// A data-collection plan (`scenarios/collect.toml`): the demonstrations of §III-A.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CollectPlan {
    /// Must be "collect".
    pub task: String,
    /// The erasing scenario the demonstrations run in, relative to this file.
    pub base: std::path::PathBuf,
    /// Length of each episode \[s\].
    pub duration_s: f64,
    /// Metronome frequencies \[Hz\].
    pub freqs_hz: Vec<f64>,
    /// Paper heights \[m\].
    pub heights_m: Vec<f64>,
    /// Seed of the first episode; episode `i` uses `seed + i`.
    pub seed: u64,
    /// The simulated demonstrator.
    pub operator: crate::OperatorParams,
    /// DART's offset of the slave's command during the demonstrations (off when absent,
    /// and then left out of a written plan, so older manifests are reproduced).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slave_offset: Option<crate::SlaveOffsetParams>,
    /// The erasing environment, read from `base`.
    #[serde(skip)]
    pub erase: Option<EraseParams>,
}

impl CollectPlan {
    /// Reads a plan and the erasing scenario it names, and validates both.
    ///
    /// `base` names either the erasing scenario or another collection plan. In the
    /// second case this file's keys replace the base plan's, `[operator]` key by key,
    /// so that a variant plan says only what differs (`collect-erased-cells.toml`).
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = read(path)?;
        let bad = |message: String| SimError::Scenario {
            path: path.to_owned(),
            message,
        };
        let mut plan: Self = match inherited_plan(path, &text, 0)? {
            // parsed from the text itself, so that errors keep the offending line
            None => toml::from_str(&text).map_err(|e: toml::de::Error| {
                let hint = if e.message().starts_with("missing field") {
                    " (a plan whose base is not another collection plan gives every key)"
                } else {
                    ""
                };
                bad(format!(
                    "{}{hint}",
                    crate::error::toml_error_line(&text, &e)
                ))
            })?,
            Some(merged) => {
                toml::Value::Table(merged)
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        bad(format!(
                            "{} (in this plan or the plans under it)",
                            e.message().replace('\n', " ")
                        ))
                    })?
            }
        };
        if plan.task != "collect" {
            return Err(bad(format!(
                "task = \"{}\": a collection plan needs task = \"collect\"",
                plan.task
            )));
        }
        let base = path.parent().unwrap_or(Path::new(".")).join(&plan.base);
        match Scenario::load(&base)? {
            Scenario::Erase { erase, .. } => plan.erase = Some(erase),
            Scenario::Slice { .. } => {
                return Err(bad(format!(
                    "base {} must be an erase scenario",
                    base.display()
                )))
            }
        }
        plan.validate().map_err(|e| in_file(path, e))?;
        Ok(plan)
    }

    /// Checks the plan's values.
    pub fn validate(&self) -> Result<(), SimError> {
        check(
            "duration_s",
            self.duration_s,
            limits::DURATION_S.contains(self.duration_s),
            "0 < t ≤ 600 s",
        )?;
        if self.freqs_hz.is_empty() || self.heights_m.is_empty() {
            return Err(SimError::OutOfRange {
                name: "freqs_hz / heights_m",
                value: "[]".into(),
                expected: "at least one value each",
            });
        }
        for &f in &self.freqs_hz {
            check("freqs_hz", f, limits::FREQ_HZ.contains(f), "0 < f ≤ 3 Hz")?;
        }
        let (lo, hi) = PAPER_HEIGHT_RANGE_M;
        for &h in &self.heights_m {
            check(
                "heights_m",
                h,
                (lo..=hi).contains(&h),
                "0.02–0.09 m (2–9 cm)",
            )?;
        }
        let o = &self.operator;
        check(
            "operator.hand_stiffness_n_m",
            o.hand_stiffness_n_m,
            o.hand_stiffness_n_m > 0.0 && o.hand_stiffness_n_m <= 2000.0,
            "0 < k ≤ 2000 N/m",
        )?;
        check(
            "operator.hand_damping_n_s_m",
            o.hand_damping_n_s_m,
            (0.0..=50.0).contains(&o.hand_damping_n_s_m),
            "0–50 N·s/m",
        )?;
        check(
            "operator.reaction_delay_s",
            o.reaction_delay_s,
            (0.0..=0.5).contains(&o.reaction_delay_s),
            "0–0.5 s",
        )?;
        check(
            "operator.timing_cv",
            o.timing_cv,
            (0.0..=0.3).contains(&o.timing_cv),
            "0–0.3",
        )?;
        fraction(
            "operator.phase_correction_per_cycle",
            o.phase_correction_per_cycle,
        )?;
        check(
            "operator.max_rhythm_hz",
            o.max_rhythm_hz,
            o.max_rhythm_hz > 0.0 && o.max_rhythm_hz <= 5.0,
            "0 < f ≤ 5 Hz",
        )?;
        check(
            "operator.steady_rhythm_min_hz",
            o.steady_rhythm_min_hz,
            o.steady_rhythm_min_hz > 0.0 && o.steady_rhythm_min_hz < o.max_rhythm_hz,
            "0 < f < max_rhythm_hz",
        )?;
        fraction("operator.swing_gain", o.swing_gain)?;
        fraction("operator.radial_gain", o.radial_gain)?;
        check(
            "operator.press_range_n",
            o.press_range_n[0],
            o.press_range_n[0] >= 0.0
                && o.press_range_n[1] > o.press_range_n[0]
                && o.press_range_n[1] <= 3.3,
            "0 ≤ min < max ≤ 3.3 N",
        )?;
        check(
            "operator.initial_press_n",
            o.initial_press_n,
            (o.press_range_n[0]..=o.press_range_n[1]).contains(&o.initial_press_n),
            "within press_range_n",
        )?;
        check(
            "operator.press_step_n",
            o.press_step_n,
            (0.0..=0.5).contains(&o.press_step_n),
            "0–0.5 N",
        )?;
        check(
            "operator.intended_erase_time_s",
            o.intended_erase_time_s,
            o.intended_erase_time_s > 0.0,
            "> 0 s",
        )?;
        check(
            "operator.hand_noise_m",
            o.hand_noise_m,
            (0.0..=0.01).contains(&o.hand_noise_m),
            "0–0.01 m",
        )?;
        check(
            "operator.aim_drift_m",
            o.aim_drift_m,
            (0.0..=0.01).contains(&o.aim_drift_m),
            "0–0.01 m",
        )?;
        check(
            "operator.swing_noise_cv",
            o.swing_noise_cv,
            (0.0..=0.3).contains(&o.swing_noise_cv),
            "0–0.3",
        )?;
        check(
            "operator.start_aim_error_m",
            o.start_aim_error_m,
            (0.0..=0.03).contains(&o.start_aim_error_m),
            "0–0.03 m",
        )?;
        check(
            "operator.target_turn_margin_rad",
            o.target_turn_margin_rad,
            (0.0..=0.3).contains(&o.target_turn_margin_rad),
            "0–0.3 rad",
        )?;
        if let Some(d) = &self.slave_offset {
            for &sd in &d.sd_rad {
                check(
                    "slave_offset.sd_rad",
                    sd,
                    (0.0..=0.2).contains(&sd),
                    "0–0.2 rad per joint",
                )?;
            }
            check(
                "slave_offset.time_constant_s",
                d.time_constant_s,
                d.time_constant_s > 0.0 && d.time_constant_s <= 60.0,
                "0 < T ≤ 60 s",
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join(name)
    }

    /// A fresh directory holding `files` (name, text).
    fn plans(test: &str, files: &[(&str, String)]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("simbench-plan-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        for (name, text) in files {
            std::fs::write(dir.join(name), text).expect("write plan");
        }
        dir
    }

    #[test]
    fn a_bad_friction_coefficient_is_the_one_named() {
        let text = std::fs::read_to_string(shipped("erase.toml")).expect("erase.toml");
        for (value, field) in [
            ("nan", "coulomb_coefficient"),
            ("-0.1", "coulomb_coefficient"),
            // above the static coefficient: the static one is the one out of its range
            ("2.9", "static_coefficient"),
        ] {
            let edited = text.replace(
                "coulomb_coefficient = 0.45",
                &format!("coulomb_coefficient = {value}"),
            );
            let dir = plans("friction", &[("erase.toml", edited)]);
            let e = Scenario::load(&dir.join("erase.toml"))
                .and_then(|s| s.validate())
                .expect_err(value)
                .to_string();
            assert!(e.contains(field), "{value}: {e}");
            if value == "nan" {
                assert!(e.contains("NaN"), "{e}");
            }
        }
    }

    #[test]
    fn a_plan_on_another_plan_changes_only_what_it_says() {
        let base = CollectPlan::load(&shipped("collect.toml")).expect("collect.toml");
        let text = format!(
            "task = \"collect\"\nbase = \"{}\"\nseed = 7\n[operator]\ninitial_press_n = 0.5\n",
            shipped("collect.toml").display()
        );
        let dir = plans("inherit", &[("variant.toml", text)]);
        let variant = CollectPlan::load(&dir.join("variant.toml")).expect("variant");
        let mut expected = base.clone();
        expected.seed = 7;
        expected.operator.initial_press_n = 0.5;
        // the environment is the base plan's, named from the variant's directory
        assert_eq!(variant.base, shipped("erase.toml"));
        expected.base = variant.base.clone();
        assert_eq!(variant, expected);
    }

    /// The error of loading a plan on the shipped `base` with these extra lines.
    fn variant_error(test: &str, base: &str, extra: &str) -> String {
        let text = format!(
            "task = \"collect\"\nbase = \"{}\"\n{extra}",
            shipped(base).display()
        );
        let dir = plans(test, &[("variant.toml", text)]);
        CollectPlan::load(&dir.join("variant.toml"))
            .expect_err("a bad plan")
            .to_string()
    }

    #[test]
    fn a_plan_on_another_plan_still_rejects_unknown_keys_and_cycles() {
        let e = variant_error("typo", "collect.toml", "[operator]\npress_harder = true\n");
        assert!(e.contains("press_harder"), "{e}");

        let a = "task = \"collect\"\nbase = \"b.toml\"\n".to_string();
        let b = "task = \"collect\"\nbase = \"a.toml\"\n".to_string();
        let dir = plans("cycle", &[("a.toml", a), ("b.toml", b)]);
        let e = CollectPlan::load(&dir.join("a.toml")).expect_err("cycle");
        assert!(e.to_string().contains("cycle"), "{e}");

        // a plan on a scenario that is not a plan inherits nothing, and says so
        let e = variant_error("not-a-plan", "slice.toml", "");
        assert!(e.contains("gives every key"), "{e}");
    }

    #[test]
    fn the_slave_offset_is_off_unless_a_plan_asks_and_is_checked_when_it_does() {
        let default = CollectPlan::load(&shipped("collect.toml")).expect("collect.toml");
        assert_eq!(default.slave_offset, None);
        // left out of the written plan, so the default manifest stays as it was
        let written = toml::to_string(&default).expect("toml");
        assert!(!written.contains("slave_offset"), "{written}");

        let dart = CollectPlan::load(&shipped("collect-dart.toml")).expect("collect-dart.toml");
        let offset = dart
            .slave_offset
            .expect("collect-dart.toml has a [slave_offset]");
        assert!(offset.sd_rad.iter().any(|&sd| sd > 0.0), "{offset:?}");
        // everything else is the default person's plan
        assert_eq!(
            CollectPlan {
                slave_offset: None,
                ..dart.clone()
            },
            default
        );

        for (extra, field) in [
            (
                "sd_rad = [0.0, 0.5, 0.0]\ntime_constant_s = 2.0",
                "slave_offset.sd_rad",
            ),
            (
                "sd_rad = [0.0, -0.01, 0.0]\ntime_constant_s = 2.0",
                "slave_offset.sd_rad",
            ),
            (
                "sd_rad = [0.0, 0.01, 0.0]\ntime_constant_s = 0.0",
                "slave_offset.time_constant_s",
            ),
            (
                "sd_rad = [0.0, 0.01, 0.0]\ntime_constant_s = nan",
                "slave_offset.time_constant_s",
            ),
            ("sd_rad = [0.0, 0.01, 0.0]", "time_constant_s"),
            // serde names no key for a plan merged onto its base, only what it expected
            (
                "sd_rad = [0.0, 0.01]\ntime_constant_s = 2.0",
                "array of length 3",
            ),
        ] {
            let e = variant_error(
                "slave-offset",
                "collect.toml",
                &format!("[slave_offset]\n{extra}\n"),
            );
            assert!(e.contains(field), "{extra}: {e}");
        }
    }
}
