use crate::{ArmController, ControllerParams, JointState, Pair};

/// Commands of four-channel bilateral control, eq. (3) and its mirror for the master:
/// each arm follows the other's position and velocity, and each arm's force command is
/// the negative of the other's reaction torque (`τ_m + τ_s → 0`).
pub fn bilateral_commands(response: &Pair<JointState>) -> Pair<JointState> {
    let mirror = |other: &JointState| JointState {
        theta_rad: other.theta_rad,
        omega_rad_s: other.omega_rad_s,
        torque_nm: other.torque_nm.map(|t| -t),
    };
    Pair {
        master: mirror(&response.slave),
        slave: mirror(&response.master),
    }
}

/// The two arms' controllers of a demonstration: the same law and gains on both.
#[derive(Debug, Clone)]
pub struct Bilateral {
    /// The master's controller.
    pub master: ArmController,
    /// The slave's controller.
    pub slave: ArmController,
}

impl Bilateral {
    /// Both arms with the same parameters.
    pub fn new(params: ControllerParams) -> Self {
        Self {
            master: ArmController::new(params),
            slave: ArmController::new(params),
        }
    }

    /// One 1 ms tick: senses both arms, applies eq. (3), returns the responses and the
    /// motor torques [N·m] to apply.
    pub fn tick(&mut self, theta_rad: &Pair<[f64; 3]>) -> (Pair<JointState>, Pair<[f64; 3]>) {
        self.tick_with_offset(theta_rad, None)
    }

    /// [`Bilateral::tick`] with the slave's position command displaced by
    /// `slave_offset_rad` and the master's by its negative, so the pair settles with the
    /// slave that far from the master (a perturbation of a demonstration; `None` is eq. (3)
    /// exactly).
    pub fn tick_with_offset(
        &mut self,
        theta_rad: &Pair<[f64; 3]>,
        slave_offset_rad: Option<&[f64; 3]>,
    ) -> (Pair<JointState>, Pair<[f64; 3]>) {
        let response = Pair {
            master: self.master.sense(theta_rad.master),
            slave: self.slave.sense(theta_rad.slave),
        };
        let mut command = bilateral_commands(&response);
        if let Some(offset) = slave_offset_rad {
            for (j, d) in offset.iter().enumerate() {
                command.slave.theta_rad[j] += d;
                command.master.theta_rad[j] -= d;
            }
        }
        let torque = Pair {
            master: self.master.control(&response.master, &command.master),
            slave: self.slave.control(&response.slave, &command.slave),
        };
        (response, torque)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_mirror_positions_and_negate_forces() {
        let m = JointState {
            theta_rad: [0.1, 0.2, 0.3],
            omega_rad_s: [1.0, 2.0, 3.0],
            torque_nm: [0.01, 0.02, 0.03],
        };
        let s = JointState {
            theta_rad: [0.4, 0.5, 0.6],
            omega_rad_s: [4.0, 5.0, 6.0],
            torque_nm: [-0.1, 0.0, 0.2],
        };
        let c = bilateral_commands(&Pair {
            master: m,
            slave: s,
        });
        assert_eq!(c.slave.theta_rad, m.theta_rad);
        assert_eq!(c.slave.omega_rad_s, m.omega_rad_s);
        assert_eq!(c.slave.torque_nm, [-0.01, -0.02, -0.03]);
        assert_eq!(c.master.theta_rad, s.theta_rad);
        assert_eq!(c.master.torque_nm, [0.1, -0.0, -0.2]);
    }

    #[test]
    fn an_offset_displaces_the_position_commands_oppositely_and_none_is_eq_3() {
        let params = ControllerParams::paper([0.18, 0.35, 0.2]);
        let theta = Pair {
            master: [0.10, 0.20, 0.30],
            slave: [0.11, 0.19, 0.32],
        };
        let (mut plain, mut none, mut offset) = (
            Bilateral::new(params),
            Bilateral::new(params),
            Bilateral::new(params),
        );
        let d = [0.0, 0.01, -0.02];
        for tick in 0..3 {
            let a = plain.tick(&theta);
            let b = none.tick_with_offset(&theta, None);
            let c = offset.tick_with_offset(&theta, Some(&d));
            assert_eq!(a, b);
            // the same sensing at first (later the observers see the other torques), other
            // torques: on joints 2 and 3 only, in opposite senses
            if tick == 0 {
                assert_eq!(a.0, c.0);
            }
            assert_eq!(a.1.slave[0], c.1.slave[0]);
            assert_eq!(a.1.master[0], c.1.master[0]);
            assert!(
                c.1.slave[1] > a.1.slave[1] && c.1.master[1] < a.1.master[1],
                "{a:?} {c:?}"
            );
            assert!(
                c.1.slave[2] < a.1.slave[2] && c.1.master[2] > a.1.master[2],
                "{a:?} {c:?}"
            );
        }
    }
}
