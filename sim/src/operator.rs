//! A simulated person holding the master: the demonstrator of the data-collection
//! phase (paper §III-A). The model acts on the master only through the force of a hand
//! on the stylus, and decides only from what a person perceives: the metronome, the
//! force felt through the stylus and the slave seen on the paper — both seen and felt
//! after a reaction delay.
//!
//! - **Hand impedance**: a spring–damper between the hand's intended position and the
//!   stylus (end-point stiffness 200–800 N/m, damping 5–20 N·s/m for a relaxed arm:
//!   Mussa-Ivaldi, Hogan & Bizzi 1985; Tsuji et al. 1995 — a light fingertip grip sits at
//!   the low end), plus a downward push that presses the eraser.
//! - **Rhythm**: the hand's stroke phase runs at the metronome's frequency with a
//!   cycle-to-cycle timing variability of a few percent of the period and a phase
//!   correction that removes a fraction of the asynchrony per cycle (sensorimotor
//!   synchronisation: Repp 2005 reports 2–5 % variability and correction gains of
//!   0.2–0.5). Above the fastest rhythm a person keeps (≈ 2 Hz for a whole-arm stroke)
//!   the hand cannot follow; below ≈ 0.6 Hz timing becomes irregular.
//! - **Reaction delay** (≈ 0.15 s, visual/haptic reaction times 0.1–0.2 s): the seen slave
//!   and the seen erasure are those of 0.15 s ago.
//! - **Adaptation, once per stroke**: enlarge or shrink the hand's swing so the slave's
//!   eraser reaches just past the working area's limits; move the stroke in or out so the
//!   eraser stays on the line; press harder when the line is not disappearing as fast as
//!   intended, lighter when it is ahead. What the person reads as progress is
//!   [`PerceivedProgress`]: how pale the line has become (the graphite removed from the
//!   working area, what the eye sees), or the success rule's count of cells below its
//!   threshold, which stays at zero while every cell is still half dark and then jumps,
//!   so a person pressing for it overshoots (to 0.6–0.8 N, kept long after the line is
//!   gone at slow strokes). The default plan reads the paleness; the shipped model learned
//!   from the count (`collect-erased-cells.toml`, docs/demonstrations.md).
//!   The aim itself wanders from stroke to stroke (planning noise, a random walk that the radial correction keeps bounded: van Beers
//!   2009, "Motor learning is optimally tuned to the properties of motor noise", finds
//!   trial-to-trial aim drift of a few millimetres in repeated movements), so the
//!   demonstrations hold the eraser near the line, not on it, and show the corrections.
//!   Optionally the planned swing wanders too (`swing_noise_cv`, off by default), so
//!   the demonstrations show strokes wider or narrower than meant, and their correction.
//!   This is how the person compensates for the
//!   control delay and the dynamic interaction: at high frequency the hand swings wider
//!   than the slave, and the master leads.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{kinematics, Eraser, SimRig};

/// The operator's parameters (scenario section `[operator]`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorParams {
    /// Hand end-point stiffness [N/m].
    pub hand_stiffness_n_m: f64,
    /// Hand damping [N·s/m].
    pub hand_damping_n_s_m: f64,
    /// Reaction delay on what is seen and felt \[s\].
    pub reaction_delay_s: f64,
    /// Cycle-to-cycle timing variability (coefficient of variation of the period) [-].
    pub timing_cv: f64,
    /// Fraction of the asynchrony to the metronome corrected per cycle [-].
    pub phase_correction_per_cycle: f64,
    /// Fastest stroke rhythm the hand can produce \[Hz\].
    pub max_rhythm_hz: f64,
    /// Below this rhythm, timing variability grows \[Hz\].
    pub steady_rhythm_min_hz: f64,
    /// Where the slave's eraser should turn, beyond the working area's limits \[rad\].
    pub target_turn_margin_rad: f64,
    /// Fraction of the swing error corrected per stroke [-].
    pub swing_gain: f64,
    /// Fraction of the radial error corrected per stroke [-].
    pub radial_gain: f64,
    /// Initial downward push \[N\].
    pub initial_press_n: f64,
    /// Press range \[N\].
    pub press_range_n: [f64; 2],
    /// Press change per stroke when behind or ahead of the intended erasure \[N\].
    pub press_step_n: f64,
    /// The person means to have the working area erased after this long \[s\].
    pub intended_erase_time_s: f64,
    /// Standard deviation of the hand's positional tremor/noise \[m\], drawn afresh for
    /// every stroke (execution noise: it does not accumulate).
    pub hand_noise_m: f64,
    /// Standard deviation of the per-stroke change of where the person aims the stroke
    /// radially \[m\] (planning noise: it accumulates as a random walk until the radial
    /// correction notices the eraser off the line).
    #[serde(default)]
    pub aim_drift_m: f64,
    /// Largest radial error of where the person first aims the stroke, off the stylus's
    /// start position \[m\], drawn uniformly within ±this once per demonstration (bounded:
    /// a person starts on the paper, and the plate is ±5 cm): a person picks the
    /// stylus up where it lies and finds the line by looking, so the demonstrations
    /// start off the line by a centimetre or two and show the recovery (the DART idea
    /// of demonstrations that visit, and leave, the states a learner's error reaches).
    /// Left out of a written plan when 0, so older plans' manifests are reproduced.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub start_aim_error_m: f64,
    /// Standard deviation of the per-stroke change of the planned swing, as a fraction
    /// of it [-] (planning noise on a stroke's extent: the extent of repeated reaching
    /// movements varies by 5–10 % of their length, more than their direction — Gordon,
    /// Ghilardi & Ghez 1994, "Accuracy of planar reaching movements I"; van Beers 2009).
    /// It accumulates until the swing adaptation notices the slave turning short or long,
    /// so the demonstrations show strokes that overshoot and the person shrinking the next
    /// one. Left out of a written plan when 0 (the default person), whose demonstrations it
    /// then reproduces draw for draw.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub swing_noise_cv: f64,
    /// What the person takes for the erasing progress they press for. Left out of a
    /// written plan when it is the serde default, so that manifests of older datasets
    /// are reproduced byte for byte.
    #[serde(default, skip_serializing_if = "PerceivedProgress::is_erased_cells")]
    pub perceived_progress: PerceivedProgress,
}

/// What the simulated person reads as the erasing progress.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PerceivedProgress {
    /// How pale the line has become: the share of the working area's graphite removed
    /// ([`Eraser::faded_fraction`]), which is what the eye sees.
    FadedLine,
    /// The success rule's count of cells below its graphite threshold
    /// ([`Eraser::erased_fraction`]): zero while every cell is still half dark, then a
    /// jump. The operator of the first demonstrations (the default when a plan does not
    /// say, so that older plans give their demonstrations byte for byte).
    #[default]
    ErasedCells,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl PerceivedProgress {
    fn is_erased_cells(&self) -> bool {
        *self == Self::ErasedCells
    }
}

/// The person first settles the eraser on the paper, then strokes \[s\].
const SETTLE_S: f64 = 1.0;

/// A person does not swing wider than this many times the intended turn [-].
const MAX_SWING_FACTOR: f64 = 1.6;

/// What the person perceives, sampled every tick and read after the reaction delay.
#[derive(Debug, Clone, Copy, Default)]
struct Percept {
    slave_yaw_rad: f64,
    slave_radius_m: f64,
    progress: f64,
}

/// The simulated demonstrator.
#[derive(Debug, Clone)]
pub struct Operator {
    p: OperatorParams,
    freq_cmd_hz: f64,
    rng: ChaCha8Rng,
    time_s: f64,
    phase_rad: f64,
    rate_factor: f64,
    swing_rad: f64,
    radius_m: f64,
    press_n: f64,
    percepts: VecDeque<Percept>,
    delay_ticks: usize,
    half_cycle: i64,
    stroke_peak_yaw_rad: f64,
    stroke_radius_sum_m: f64,
    stroke_samples: usize,
    noise_m: [f64; 2],
    hand_force_n: [f64; 3],
}

impl Operator {
    /// A person who starts at the metronome's first beat, stylus at the rig's start pose.
    pub fn new(params: OperatorParams, freq_cmd_hz: f64, rig: &SimRig<Eraser>, seed: u64) -> Self {
        let master = &rig.arms().master;
        let start = kinematics::tool_position_m(&master.geometry, &rig.true_angles_rad().master);
        let delay_ticks = (params.reaction_delay_s / control::CONTROL_PERIOD_S).round() as usize;
        let swing = rig.env().params().working_area.half_angle_rad + params.target_turn_margin_rad;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6f70_6572_6174_6f72);
        // drawn only when on, so `start_aim_error_m = 0` is the earlier person draw for draw
        let aim_error_m = if params.start_aim_error_m > 0.0 {
            params.start_aim_error_m * rng.gen_range(-1.0..=1.0)
        } else {
            0.0
        };
        Self {
            freq_cmd_hz,
            rng,
            time_s: 0.0,
            phase_rad: 0.0,
            rate_factor: 1.0,
            swing_rad: swing,
            radius_m: start[0].hypot(start[1]) + aim_error_m,
            press_n: params.initial_press_n,
            percepts: VecDeque::with_capacity(delay_ticks + 1),
            delay_ticks,
            half_cycle: 0,
            stroke_peak_yaw_rad: 0.0,
            stroke_radius_sum_m: 0.0,
            stroke_samples: 0,
            noise_m: [0.0; 2],
            hand_force_n: [0.0; 3],
            p: params,
        }
    }

    /// The hand's force on the stylus this tick \[N\] (world frame).
    pub fn hand_force_n(&self) -> [f64; 3] {
        self.hand_force_n
    }

    /// The current downward push \[N\].
    pub fn press_n(&self) -> f64 {
        self.press_n
    }

    /// The hand's current swing about the master's yaw axis \[rad\].
    pub fn swing_rad(&self) -> f64 {
        self.swing_rad
    }

    /// Timing variability at rhythm `f` [-]: the steady value, growing below the
    /// slowest steady rhythm.
    fn timing_cv(&self, f: f64) -> f64 {
        let slow = (self.p.steady_rhythm_min_hz - f).max(0.0) / self.p.steady_rhythm_min_hz;
        self.p.timing_cv * (1.0 + 6.0 * slow)
    }

    /// One tick: perceive, adapt at stroke ends, and set the hand force on the master.
    pub fn act(&mut self, rig: &mut SimRig<Eraser>) {
        let dt = control::CONTROL_PERIOD_S;
        self.time_s += dt;
        // perception, delayed
        let slave = rig.slave_tool();
        self.percepts.push_back(Percept {
            slave_yaw_rad: slave.position_m[1].atan2(slave.position_m[0]),
            slave_radius_m: slave.position_m[0].hypot(slave.position_m[1]),
            progress: match self.p.perceived_progress {
                PerceivedProgress::FadedLine => rig.env().faded_fraction(),
                PerceivedProgress::ErasedCells => rig.env().erased_fraction(),
            },
        });
        let seen = if self.percepts.len() > self.delay_ticks {
            self.percepts.pop_front().unwrap_or_default()
        } else {
            self.percepts.front().copied().unwrap_or_default()
        };
        self.stroke_peak_yaw_rad = self.stroke_peak_yaw_rad.max(seen.slave_yaw_rad.abs());
        self.stroke_radius_sum_m += seen.slave_radius_m;
        self.stroke_samples += 1;

        // rhythm: phase locked to the metronome (which starts once the eraser is down)
        // with variability and correction
        let f = self.freq_cmd_hz;
        let w_cmd = std::f64::consts::TAU * f;
        let metronome = w_cmd * (self.time_s - SETTLE_S).max(0.0);
        let asynchrony = wrap(metronome - self.phase_rad);
        let correction = self.p.phase_correction_per_cycle * f * asynchrony;
        let w_max = std::f64::consts::TAU * self.p.max_rhythm_hz;
        let rate = (w_cmd * self.rate_factor + correction).clamp(0.0, w_max);
        if self.time_s > SETTLE_S {
            self.phase_rad += rate * dt;
        }

        // a stroke ends at each turn of the hand (phase at π/2 + kπ)
        let half =
            ((self.phase_rad - std::f64::consts::FRAC_PI_2) / std::f64::consts::PI).floor() as i64;
        if half != self.half_cycle {
            self.half_cycle = half;
            self.end_of_stroke(rig, seen);
        }

        // first put the eraser on the paper (press ramps in over 1 s), then start the
        // strokes on the metronome, the swing growing over the next second
        let press_ramp = (self.time_s / SETTLE_S).min(1.0);
        let swing_ramp = ((self.time_s - SETTLE_S) / SETTLE_S).clamp(0.0, 1.0);
        let yaw = swing_ramp * self.swing_rad * self.phase_rad.sin();
        let master = &rig.arms().master;
        let theta = rig.true_angles_rad().master;
        let omega = rig.true_velocities_rad_s().master;
        let tip = kinematics::tool_position_m(&master.geometry, &theta);
        let jac = kinematics::tool_jacobian(&master.geometry, &theta);
        let v: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| jac[j][i] * omega[j]).sum());
        let target = [
            self.radius_m * yaw.cos() + self.noise_m[0],
            self.radius_m * yaw.sin() + self.noise_m[1],
        ];
        let (k, b) = (self.p.hand_stiffness_n_m, self.p.hand_damping_n_s_m);
        self.hand_force_n = [
            k * (target[0] - tip[0]) - b * v[0],
            k * (target[1] - tip[1]) - b * v[1],
            // vertically the hand follows the stylus and pushes down
            -b * v[2] - press_ramp * self.press_n,
        ];
        rig.set_hand_force_n(self.hand_force_n);
    }

    fn end_of_stroke(&mut self, rig: &SimRig<Eraser>, seen: Percept) {
        let p = &self.p;
        // swing: make the slave turn just past the working area's limit
        let target_turn = rig.env().params().working_area.half_angle_rad + p.target_turn_margin_rad;
        if self.time_s > 2.0 * SETTLE_S + p.reaction_delay_s {
            let short = self.stroke_peak_yaw_rad < target_turn - p.target_turn_margin_rad;
            // a person swings wider for a short stroke, but not without bound: past
            // MAX_SWING_FACTOR × the intended turn the eraser is dragging, so press lighter
            let max_swing = MAX_SWING_FACTOR * target_turn;
            // the next stroke's planned extent wanders (drawn only when on, so
            // `swing_noise_cv = 0` is the steady-swing operator draw for draw)
            let extent = if p.swing_noise_cv > 0.0 {
                1.0 + p.swing_noise_cv * gaussian(&mut self.rng)
            } else {
                1.0
            };
            self.swing_rad = ((self.swing_rad
                + p.swing_gain * (target_turn - self.stroke_peak_yaw_rad))
                * extent)
                .clamp(0.5 * target_turn, max_swing);
            let dragging = short && self.swing_rad >= 0.95 * max_swing;
            // radius: keep the eraser on the line
            let mean_radius = self.stroke_radius_sum_m / self.stroke_samples.max(1) as f64;
            // the aim's random walk (drawn only when on, so `aim_drift_m = 0` is the
            // steady-aim operator draw for draw)
            let drift_m = if p.aim_drift_m > 0.0 {
                p.aim_drift_m * gaussian(&mut self.rng)
            } else {
                0.0
            };
            self.radius_m += p.radial_gain * (rig.env().line_radius_m() - mean_radius) + drift_m;
            // press: erase at the intended pace
            let intended =
                ((self.time_s - 2.0 * SETTLE_S) / p.intended_erase_time_s).clamp(0.0, 1.0);
            if dragging || seen.progress > intended + 0.05 {
                self.press_n -= 0.5 * p.press_step_n;
            } else if seen.progress < intended - 0.05 && !short {
                self.press_n += p.press_step_n;
            }
            self.press_n = self.press_n.clamp(p.press_range_n[0], p.press_range_n[1]);
        }
        self.stroke_peak_yaw_rad = 0.0;
        self.stroke_radius_sum_m = 0.0;
        self.stroke_samples = 0;
        // next stroke's timing and the hand's positional noise
        let cv = self.timing_cv(self.freq_cmd_hz);
        self.rate_factor = 1.0 + cv * gaussian(&mut self.rng);
        self.noise_m = [
            p.hand_noise_m * gaussian(&mut self.rng),
            p.hand_noise_m * gaussian(&mut self.rng),
        ];
    }
}

/// DART's perturbation of a bilateral demonstration (plan section `[slave_offset]`, off
/// by default): the experimenter adds a slowly wandering offset to the slave's position
/// command (the master's command gets its negative, so the pair settles with the slave
/// displaced by it and the person's hand feels nothing of it). The slave then executes the
/// person's motion with an error the person sees and corrects, and the recording pairs
/// the displaced slave with the person's correcting master: demonstrations that visit,
/// and leave, the states a learner's own error reaches (Laskey et al. 2017, "DART: Noise
/// Injection for Robust Imitation Learning", inject noise into the supervisor's executed
/// action while recording the intended one).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlaveOffsetParams {
    /// Stationary standard deviation of the offset, per joint \[rad\].
    pub sd_rad: [f64; 3],
    /// Correlation time of the offset (an Ornstein–Uhlenbeck process) \[s\].
    pub time_constant_s: f64,
}

/// The offset process of [`SlaveOffsetParams`], one step per control period, starting
/// from zero.
#[derive(Debug, Clone)]
pub struct SlaveOffset {
    decay: f64,
    kick_rad: [f64; 3],
    rng: ChaCha8Rng,
    offset_rad: [f64; 3],
}

impl SlaveOffset {
    /// The process for one demonstration, drawn from its own seed.
    pub fn new(params: SlaveOffsetParams, seed: u64) -> Self {
        let decay = (-control::CONTROL_PERIOD_S / params.time_constant_s).exp();
        let scale = (1.0 - decay * decay).sqrt();
        Self {
            decay,
            kick_rad: params.sd_rad.map(|sd| sd * scale),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6461_7274),
            offset_rad: [0.0; 3],
        }
    }

    /// Advances one control period and returns the offset \[rad\].
    pub fn step(&mut self) -> [f64; 3] {
        for (x, kick) in self.offset_rad.iter_mut().zip(self.kick_rad) {
            *x = self.decay * *x + kick * gaussian(&mut self.rng);
        }
        self.offset_rad
    }
}

/// Wraps an angle to (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.gen_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slave_offset_starts_at_zero_wanders_with_its_spread_and_repeats_for_a_seed() {
        let params = SlaveOffsetParams {
            sd_rad: [0.0, 0.05, 0.02],
            time_constant_s: 0.5,
        };
        let run = |seed| {
            let mut p = SlaveOffset::new(params, seed);
            (0..200_000).map(|_| p.step()).collect::<Vec<_>>()
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));
        // the first step is one kick from zero: far below the stationary spread
        assert!(a[0][1].abs() < 0.01, "{:?}", a[0]);
        // 400 correlation times: the spread within 10 % of the asked one, per joint
        for (j, &sd) in params.sd_rad.iter().enumerate() {
            let x: Vec<f64> = a[20_000..].iter().map(|o| o[j]).collect();
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64;
            if sd == 0.0 {
                assert!(x.iter().all(|&v| v == 0.0), "joint {j}");
            } else {
                assert!(
                    (var.sqrt() / sd - 1.0).abs() < 0.1,
                    "joint {j}: {} vs {sd}",
                    var.sqrt()
                );
                assert!(mean.abs() < 0.2 * sd, "joint {j}: mean {mean}");
            }
        }
        // correlated over its time constant: the lag-T autocorrelation near e⁻¹
        let x: Vec<f64> = a[20_000..].iter().map(|o| o[1]).collect();
        let lag = 500;
        let c = |k: usize| {
            x.iter().zip(&x[k..]).map(|(u, v)| u * v).sum::<f64>() / (x.len() - k) as f64
        };
        let rho = c(lag) / c(0);
        assert!((rho - (-1.0f64).exp()).abs() < 0.1, "autocorrelation {rho}");
    }
}
