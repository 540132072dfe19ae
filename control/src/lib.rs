//! The paper's controller: observers, the slave law of eq. (1), the four-channel
//! bilateral law of eq. (3), and the [`Rig`] boundary to a pair of arms.
//!
//! This crate does no I/O and cannot fail: plain numbers in, plain numbers out, once
//! per 1 ms tick. The same code drives the Rapier simulation (`sim`) and the
//! Geomagic Touch hardware (`hardware`); the controller never knows which.
//!
//! # Discretisation
//! Every continuous-time block runs at `T = 1 ms` ([`CONTROL_PERIOD_S`]) and is
//! discretised with the backward-Euler map `s → (1 − z⁻¹)/T`, which keeps each
//! first-order filter unconditionally stable and gives the recursions
//! - low-pass `g/(s+g)`:            `y[k] = (y[k−1] + gT·x[k]) / (1 + gT)`
//! - pseudo-derivative `g·s/(s+g)`: `v[k] = (v[k−1] + g·(x[k] − x[k−1])) / (1 + gT)`
//!
//! At `g = 40 rad/s` and `T = 1 ms`, `gT = 0.04`: the discrete filters follow their
//! continuous prototypes to within 1 % in gain up to 5 Hz (see the unit tests).
//!
//! # Sign conventions
//! Angles and torques are positive in the same sense per joint. The reaction torque
//! `τ_res` is the torque the arm exerts on its surroundings (a hand on the master, the
//! paper on the slave): an arm held still by a hand that pushes it in `−θ` reads
//! `τ_res > 0`. With this convention, action and reaction in bilateral control read
//! `τ_m + τ_s = 0`, the force goal of eq. (3).

mod bilateral;
mod controller;
mod filters;
mod joint_state;
mod observers;
mod params;
mod peak;
mod rig;

pub use bilateral::{bilateral_commands, Bilateral};
pub use controller::ArmController;
pub use filters::{LowPass, PseudoDerivative};
pub use joint_state::{JointState, Pair, NUM_JOINTS};
pub use observers::{DisturbanceObserver, ReactionForceObserver};
pub use params::{ControllerParams, Gains, PlantModel};
pub use peak::peak_frequency_hz;
pub use rig::Rig;

/// Control period `T` of the 1 kHz loop, in seconds.
pub const CONTROL_PERIOD_S: f64 = 1.0e-3;

/// Period at which a learned policy is queried (the paper's "next step"), in seconds.
pub const POLICY_PERIOD_S: f64 = 20.0e-3;
