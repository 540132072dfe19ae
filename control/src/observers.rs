use crate::{filters::LowPass, PlantModel, NUM_JOINTS};

/// Disturbance observer (DOB) of each joint: estimates the lumped disturbance
/// `τ_dis = τ_ref − J·θ̈` as `g/(s+g)·(τ_ref + J·g·θ̇) − J·g·θ̇`, which needs only the
/// velocity, not the acceleration.
#[derive(Debug, Clone)]
pub struct DisturbanceObserver {
    inertia_kg_m2: [f64; NUM_JOINTS],
    cutoff_rad_s: f64,
    lpf: [LowPass; NUM_JOINTS],
}

impl DisturbanceObserver {
    /// A DOB with nominal inertias `J` and cut-off `g_DOB`, run every `period_s`.
    pub fn new(inertia_kg_m2: [f64; NUM_JOINTS], cutoff_rad_s: f64, period_s: f64) -> Self {
        Self {
            inertia_kg_m2,
            cutoff_rad_s,
            lpf: [LowPass::new(cutoff_rad_s, period_s, 0.0); NUM_JOINTS],
        }
    }

    /// Feeds the torque applied over the last period and the current velocity; returns `τ̂_dis` [N·m].
    pub fn update(
        &mut self,
        applied_torque_nm: &[f64; NUM_JOINTS],
        omega_rad_s: &[f64; NUM_JOINTS],
    ) -> [f64; NUM_JOINTS] {
        std::array::from_fn(|j| {
            let jg_w = self.inertia_kg_m2[j] * self.cutoff_rad_s * omega_rad_s[j];
            self.lpf[j].update(applied_torque_nm[j] + jg_w) - jg_w
        })
    }
}

/// Reaction-force observer (RFOB): a DOB from which the modelled friction `D·θ̇` and
/// gravity `τ_g(θ)` are removed, leaving the torque the arm exerts on its surroundings.
#[derive(Debug, Clone)]
pub struct ReactionForceObserver {
    model: PlantModel,
    cutoff_rad_s: f64,
    lpf: [LowPass; NUM_JOINTS],
}

impl ReactionForceObserver {
    /// An RFOB with the arm model `model` and cut-off `g_RFOB`, run every `period_s`.
    pub fn new(model: PlantModel, cutoff_rad_s: f64, period_s: f64) -> Self {
        Self {
            model,
            cutoff_rad_s,
            lpf: [LowPass::new(cutoff_rad_s, period_s, 0.0); NUM_JOINTS],
        }
    }

    /// Feeds the applied torque, the current angle and velocity; returns `τ_res` [N·m].
    pub fn update(
        &mut self,
        applied_torque_nm: &[f64; NUM_JOINTS],
        theta_rad: &[f64; NUM_JOINTS],
        omega_rad_s: &[f64; NUM_JOINTS],
    ) -> [f64; NUM_JOINTS] {
        let gravity = self.model.gravity_torque_nm(theta_rad);
        let friction = self.model.friction_torque_nm(omega_rad_s);
        std::array::from_fn(|j| {
            let jg_w = self.model.inertia_kg_m2[j] * self.cutoff_rad_s * omega_rad_s[j];
            self.lpf[j].update(applied_torque_nm[j] + jg_w - friction[j] - gravity[j]) - jg_w
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::PseudoDerivative;

    /// Exact zero-order-hold simulation of a 1-DOF plant `J·θ̈ = τ − τ_load` over one
    /// period with constant inputs (closed form of the double integrator).
    fn plant_step(theta: &mut f64, omega: &mut f64, j: f64, net_torque: f64, t: f64) {
        let acc = net_torque / j;
        *theta += *omega * t + 0.5 * acc * t * t;
        *omega += acc * t;
    }

    #[test]
    fn dob_estimates_a_step_disturbance_with_the_observer_time_constant() {
        // A free 1-DOF plant driven by a constant torque 0.05 N·m and hit at t = 0 by a
        // constant disturbance 0.02 N·m. The DOB's estimate must follow the closed form
        // below towards 0.02, independent of the motion itself.
        let (j, g, t) = (3.49e-3, 40.0, 1e-3);
        let (tau, dist) = (0.05, 0.02);
        let mut dob = DisturbanceObserver::new([j; 3], g, t);
        let mut pd = PseudoDerivative::new(g, t);
        let (mut theta, mut omega) = (0.0, 0.0);
        pd.update(theta);
        // 1 s without disturbance: the estimate settles to zero while the plant accelerates.
        let mut est = f64::NAN;
        for _ in 0..1000 {
            plant_step(&mut theta, &mut omega, j, tau, t);
            let w = pd.update(theta);
            est = dob.update(&[tau; 3], &[w; 3])[0];
        }
        assert!(est.abs() < 1e-6, "no disturbance yet, estimate {est}");
        for k in 1..=300 {
            plant_step(&mut theta, &mut omega, j, tau - dist, t);
            let w = pd.update(theta);
            let est = dob.update(&[tau; 3], &[w; 3])[0];
            let time = k as f64 * t;
            // The pseudo-derivative and the DOB's low-pass make two first-order lags of
            // 25 ms: the estimate is the step through (g/(s+g))², 1 − e^{−gt}(1 + gt).
            let exact = dist * (1.0 - (-g * time).exp() * (1.0 + g * time));
            assert!(
                (est - exact).abs() < 0.03 * dist,
                "t={time}: {est} vs {exact}"
            );
        }
    }

    #[test]
    fn rfob_estimates_a_known_external_torque_net_of_gravity_and_friction() {
        // 1-DOF plant (joint 3 of the model, gravity G3·sin θ3, viscous friction D·θ̇)
        // held by a PD law plus exact gravity feed-forward while a hand pushes with
        // τ_ext = 0.03 N·m. At rest the RFOB must read the external torque, not gravity.
        let model = PlantModel::PAPER;
        let (g, t) = (40.0, 1e-3);
        let j = model.inertia_kg_m2[2];
        let mut rfob = ReactionForceObserver::new(model, g, t);
        let mut pd = PseudoDerivative::new(g, t);
        let (mut theta, mut omega) = (0.4, 0.0);
        let ext = 0.03;
        pd.update(theta);
        let mut applied = [0.0; 3];
        let mut est = 0.0;
        for _ in 0..3000 {
            let load = model.gravity_torque_nm(&[0.0, 0.0, theta])[2]
                + model.friction_nm_s_rad * omega
                + ext;
            plant_step(&mut theta, &mut omega, j, applied[2] - load, t);
            let w = pd.update(theta);
            est = rfob.update(&applied, &[0.0, 0.0, theta], &[0.0, 0.0, w])[2];
            let hold =
                model.gravity_torque_nm(&[0.0, 0.0, theta])[2] + 0.5 * (0.5 - theta) - 0.05 * w;
            applied = [0.0, 0.0, hold];
        }
        approx::assert_abs_diff_eq!(est, ext, epsilon = 1e-4);
    }
}
