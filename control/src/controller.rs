use crate::{
    filters::PseudoDerivative, ControllerParams, DisturbanceObserver, JointState,
    ReactionForceObserver, NUM_JOINTS,
};

/// One arm's sensing and control: pseudo-derivative, RFOB, DOB and the position/force
/// law of eq. (1),
///
/// `τ_ref = J·(Kp + Kd·s)·(θ_cmd − θ_res) + Kf·(τ_cmd − τ_res) + τ̂_dis`,
///
/// saturated at the device's torque limit. The DOB term turns the arm into the nominal
/// inertia `J` (acceleration control); the observers see the torque that was actually
/// applied (after saturation), so saturation does not wind them up.
#[derive(Debug, Clone)]
pub struct ArmController {
    params: ControllerParams,
    velocity: [PseudoDerivative; NUM_JOINTS],
    dob: DisturbanceObserver,
    rfob: ReactionForceObserver,
    applied_torque_nm: [f64; NUM_JOINTS],
    disturbance_nm: [f64; NUM_JOINTS],
}

impl ArmController {
    /// A controller at rest (zero velocity, zero applied torque).
    pub fn new(params: ControllerParams) -> Self {
        let g = params.gains;
        Self {
            velocity: [PseudoDerivative::new(g.pseudo_derivative_rad_s, params.period_s);
                NUM_JOINTS],
            dob: DisturbanceObserver::new(params.model.inertia_kg_m2, g.dob_rad_s, params.period_s),
            rfob: ReactionForceObserver::new(params.model, g.rfob_rad_s, params.period_s),
            applied_torque_nm: [0.0; NUM_JOINTS],
            disturbance_nm: [0.0; NUM_JOINTS],
            params,
        }
    }

    /// The parameters this controller runs with.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Reads the encoders: updates the observers with the angles `θ[k]` and the torque
    /// applied over the last period, and returns the response `{θ, θ̇, τ_res}`.
    pub fn sense(&mut self, theta_rad: [f64; NUM_JOINTS]) -> JointState {
        let omega_rad_s: [f64; NUM_JOINTS] =
            std::array::from_fn(|j| self.velocity[j].update(theta_rad[j]));
        let torque_nm = self
            .rfob
            .update(&self.applied_torque_nm, &theta_rad, &omega_rad_s);
        self.disturbance_nm = self.dob.update(&self.applied_torque_nm, &omega_rad_s);
        JointState {
            theta_rad,
            omega_rad_s,
            torque_nm,
        }
    }

    /// Eq. (1) with DOB compensation and saturation: the motor torque [N·m] for this
    /// period, given the response from [`ArmController::sense`] and the command.
    pub fn control(&mut self, response: &JointState, command: &JointState) -> [f64; NUM_JOINTS] {
        let g = self.params.gains;
        let j_n = self.params.model.inertia_kg_m2;
        let torque: [f64; NUM_JOINTS] = std::array::from_fn(|i| {
            let position = j_n[i]
                * (g.kp * (command.theta_rad[i] - response.theta_rad[i])
                    + g.kd * (command.omega_rad_s[i] - response.omega_rad_s[i]));
            let force = g.kf * (command.torque_nm[i] - response.torque_nm[i]);
            let limit = self.params.torque_limit_nm[i];
            (position + force + self.disturbance_nm[i]).clamp(-limit, limit)
        });
        self.applied_torque_nm = torque;
        torque
    }

    /// Latest DOB estimate `τ̂_dis` [N·m] (for logging).
    pub fn disturbance_nm(&self) -> [f64; NUM_JOINTS] {
        self.disturbance_nm
    }

    /// Declares that the motors were switched off (e.g. on a stop): the observers then
    /// account for zero applied torque in the next period.
    pub fn zero_torque(&mut self) {
        self.applied_torque_nm = [0.0; NUM_JOINTS];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// 1-DOF plant with inertia `j_true`, viscous friction and a constant load, exact
    /// zero-order-hold integration per period.
    struct Plant {
        theta: f64,
        omega: f64,
        j_true: f64,
        viscous: f64,
        load: f64,
    }

    impl Plant {
        fn step(&mut self, torque: f64, t: f64) {
            // integrate with 10 sub-steps so viscous friction is resolved
            let h = t / 10.0;
            for _ in 0..10 {
                let acc = (torque - self.viscous * self.omega - self.load) / self.j_true;
                self.theta += self.omega * h + 0.5 * acc * h * h;
                self.omega += acc * h;
            }
        }
    }

    fn params() -> ControllerParams {
        ControllerParams::paper([10.0; 3])
    }

    /// Step response of eq. (1) with Kf = 0 on a plant, after 1 s of holding θ = 0.
    fn step_response(plant: &mut Plant, target: f64) -> Vec<f64> {
        let mut p = params();
        p.gains.kf = 0.0;
        let mut arm = ArmController::new(p);
        let mut hold = |plant: &mut Plant, cmd: &JointState| {
            let res = arm.sense([plant.theta, 0.0, 0.0]);
            let tau = arm.control(&res, cmd);
            plant.step(tau[0], p.period_s);
            plant.theta
        };
        for _ in 0..1000 {
            hold(plant, &JointState::default());
        }
        assert!(
            plant.theta.abs() < 1e-4,
            "load not rejected: θ = {}",
            plant.theta
        );
        let cmd = JointState {
            theta_rad: [target, 0.0, 0.0],
            ..Default::default()
        };
        (0..1500).map(|_| hold(plant, &cmd)).collect()
    }

    #[test]
    fn pd_with_dob_step_response_is_robust_to_inertia_error_friction_and_load() {
        // Position control with the DOB alone (Kf = 0). The DOB makes a plant with a 30 %
        // inertia error, a third of the modelled friction and a constant 0.03 N·m load
        // respond to a step of θ_cmd like the nominal plant, and the nominal response is
        // critically damped: no overshoot, and at t = 3/ω (ω = √Kp = 11 rad/s) near the
        // ideal 1 − e^{−3}(1 + 3) = 0.80 of the step (the observers' lag slows it).
        let target = 0.3;
        let nominal = step_response(
            &mut Plant {
                theta: 0.0,
                omega: 0.0,
                j_true: 3.49e-3,
                viscous: 12.1e-3,
                load: 0.0,
            },
            target,
        );
        let perturbed = step_response(
            &mut Plant {
                theta: 0.0,
                omega: 0.0,
                j_true: 1.3 * 3.49e-3,
                viscous: 4e-3,
                load: 0.03,
            },
            target,
        );
        let worst = nominal
            .iter()
            .zip(&perturbed)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 0.05 * target,
            "perturbed plant deviates by {worst} rad"
        );
        let peak = nominal.iter().copied().fold(f64::MIN, f64::max);
        assert!(peak < 1.01 * target, "overshoot: peak {peak}");
        let at_3_tau = nominal[(3.0 / 11.0 / 1e-3) as usize] / target;
        assert!(
            (0.65..0.85).contains(&at_3_tau),
            "fraction of step at 3/ω: {at_3_tau}"
        );
        assert!((nominal[1499] - target).abs() < 1e-3 && (perturbed[1499] - target).abs() < 1e-3);
    }

    #[test]
    fn an_external_torque_deflects_the_arm_like_a_spring_of_stiffness_j_kp() {
        // Kf = 1 with zero force command: the force loop cancels the DOB's rejection of
        // an unmodelled external torque, so the arm yields to it and settles where the
        // position loop balances it: Δθ = −τ_ext / (J·Kp) = −0.03 / (3.49e-3·121) rad.
        let p = params();
        let mut arm = ArmController::new(p);
        let mut plant = Plant {
            theta: 0.0,
            omega: 0.0,
            j_true: 3.49e-3,
            viscous: 12.1e-3,
            load: 0.03,
        };
        let mut res = JointState::default();
        for _ in 0..3000 {
            res = arm.sense([plant.theta, 0.0, 0.0]);
            let tau = arm.control(&res, &JointState::default());
            plant.step(tau[0], p.period_s);
        }
        approx::assert_relative_eq!(plant.theta, -0.03 / (3.49e-3 * 121.0), max_relative = 1e-3);
        // ... and the RFOB reads the load as the torque the arm exerts on its surroundings.
        approx::assert_relative_eq!(res.torque_nm[0], 0.03, max_relative = 1e-3);
    }

    #[test]
    fn pd_with_dob_tracks_a_sine_with_the_linear_closed_loop_gain_and_phase() {
        // θ_cmd = A sin(ωt), θ̇_cmd its exact derivative, plant J s² θ = τ − D s θ (the
        // model's own J and D). Solving the loop by hand in the Laplace domain with the
        // pseudo-derivative v = s·P·θ, P = g/(s+g), DOB d̂ = P·τ + J g (P − 1) v and RFOB
        // r = P·τ + (J g (P − 1) − P D) v, Kf = 1, gives
        //   θ/θ_cmd = J (Kp + Kd s) / (J s² + D s + J Kp + J Kd s P − D s P²).
        // That closed form, evaluated at s = jω, is the reference for the simulated loop.
        let p = params();
        let (t, a) = (p.period_s, 0.2);
        let (kp, kd, g) = (p.gains.kp, p.gains.kd, p.gains.dob_rad_s);
        let (j, d) = (3.49e-3, p.model.friction_nm_s_rad);
        for f_hz in [0.5, 1.5, 3.0] {
            let w = 2.0 * PI * f_hz;
            let mut arm = ArmController::new(p);
            let mut plant = Plant {
                theta: 0.0,
                omega: 0.0,
                j_true: j,
                viscous: d,
                load: 0.0,
            };
            let (mut s, mut c, mut n) = (0.0, 0.0, 0.0);
            let total = (12.0 / f_hz / t) as usize;
            for k in 0..total {
                let time = k as f64 * t;
                let cmd = JointState {
                    theta_rad: [a * (w * time).sin(), 0.0, 0.0],
                    omega_rad_s: [a * w * (w * time).cos(), 0.0, 0.0],
                    torque_nm: [0.0; 3],
                };
                let res = arm.sense([plant.theta, 0.0, 0.0]);
                let tau = arm.control(&res, &cmd);
                if k >= total / 2 {
                    s += res.theta_rad[0] * (w * time).sin();
                    c += res.theta_rad[0] * (w * time).cos();
                    n += 1.0;
                }
                plant.step(tau[0], t);
            }
            let (re, im) = (2.0 * s / n / a, 2.0 * c / n / a);
            let sj = C(0.0, w);
            let pf = C(g, 0.0).div(C(g, w));
            let num = C(j * kp, j * kd * w);
            let den = sj
                .mul(sj)
                .scale(j)
                .add(sj.scale(d))
                .add(C(j * kp, 0.0))
                .add(sj.mul(pf).scale(j * kd))
                .add(sj.mul(pf).mul(pf).scale(-d));
            let h = num.div(den);
            let (gain, gain_ref) = (re.hypot(im), h.0.hypot(h.1));
            let (phase, phase_ref) = (im.atan2(re), h.1.atan2(h.0));
            assert!(
                (gain / gain_ref - 1.0).abs() < 0.02,
                "{f_hz} Hz: gain {gain} vs {gain_ref}"
            );
            assert!(
                (phase - phase_ref).abs() < 0.03,
                "{f_hz} Hz: phase {phase} vs {phase_ref}"
            );
        }
    }

    /// A minimal complex number for the closed-form reference.
    #[derive(Clone, Copy)]
    struct C(f64, f64);

    impl C {
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
        fn scale(self, k: f64) -> C {
            C(self.0 * k, self.1 * k)
        }
        fn div(self, o: C) -> C {
            let den = o.0 * o.0 + o.1 * o.1;
            C(
                (self.0 * o.0 + self.1 * o.1) / den,
                (self.1 * o.0 - self.0 * o.1) / den,
            )
        }
    }

    #[test]
    fn torque_reference_is_saturated_at_the_device_limit() {
        let mut arm = ArmController::new(ControllerParams::paper([0.1, 0.2, 0.3]));
        let res = arm.sense([0.0; 3]);
        let cmd = JointState {
            theta_rad: [10.0, -10.0, 10.0],
            ..Default::default()
        };
        assert_eq!(arm.control(&res, &cmd), [0.1, -0.2, 0.3]);
    }
}
