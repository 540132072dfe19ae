//! The Touch's joint convention and its forward kinematics.
//!
//! `θ1` is the base yaw about the vertical (+z), `θ2` the upper arm's elevation above
//! the horizontal, `θ3` the forearm's absolute angle from the downward vertical
//! (positive: the tip swings forward). In the Rapier multibody (a serial chain) the
//! elbow joint is relative, `q3 = θ3 − θ2`.

/// Lengths that place the tool point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Height of the shoulder (joints 1–2 intersection) above the arm's base \[m\].
    pub shoulder_height_m: f64,
    /// Shoulder to elbow \[m\].
    pub upper_arm_m: f64,
    /// Elbow to the tool point along the forearm \[m\].
    pub tool_m: f64,
}

/// Tool-point position in the arm's base frame \[m\].
pub fn tool_position_m(g: &Geometry, theta_rad: &[f64; 3]) -> [f64; 3] {
    let [t1, t2, t3] = *theta_rad;
    let reach = g.upper_arm_m * t2.cos() + g.tool_m * t3.sin();
    [
        reach * t1.cos(),
        reach * t1.sin(),
        g.shoulder_height_m + g.upper_arm_m * t2.sin() - g.tool_m * t3.cos(),
    ]
}

/// Jacobian `∂p/∂θ` of the tool point, column `j` for joint `j` (`jac[j][axis]`).
pub fn tool_jacobian(g: &Geometry, theta_rad: &[f64; 3]) -> [[f64; 3]; 3] {
    let [t1, t2, t3] = *theta_rad;
    let reach = g.upper_arm_m * t2.cos() + g.tool_m * t3.sin();
    let (s1, c1) = t1.sin_cos();
    let d2 = -g.upper_arm_m * t2.sin();
    let d3 = g.tool_m * t3.cos();
    [
        [-reach * s1, reach * c1, 0.0],
        [d2 * c1, d2 * s1, g.upper_arm_m * t2.cos()],
        [d3 * c1, d3 * s1, g.tool_m * t3.sin()],
    ]
}

/// Joint torques [N·m] equivalent to a force `force_n` \[N\] at the tool point: `Jᵀ·F`.
pub fn joint_torque_from_tool_force(
    g: &Geometry,
    theta_rad: &[f64; 3],
    force_n: &[f64; 3],
) -> [f64; 3] {
    tool_jacobian(g, theta_rad).map(|col| col.iter().zip(force_n).map(|(a, b)| a * b).sum())
}

/// Multibody coordinates `q` from the Touch's `θ`.
pub fn q_from_theta(theta_rad: &[f64; 3]) -> [f64; 3] {
    [theta_rad[0], theta_rad[1], theta_rad[2] - theta_rad[1]]
}

/// The Touch's `θ` from multibody coordinates `q`.
pub fn theta_from_q(q: &[f64; 3]) -> [f64; 3] {
    [q[0], q[1], q[1] + q[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: Geometry = Geometry {
        shoulder_height_m: 0.14,
        upper_arm_m: 0.134,
        tool_m: 0.133,
    };

    #[test]
    fn reset_pose_puts_the_tool_below_the_elbow() {
        let p = tool_position_m(&G, &[0.0; 3]);
        approx::assert_abs_diff_eq!(p[0], 0.134, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(p[2], 0.14 - 0.133, epsilon = 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let th = [0.3, 0.2, 0.8];
        let jac = tool_jacobian(&G, &th);
        for j in 0..3 {
            let (mut a, mut b) = (th, th);
            a[j] += 1e-6;
            b[j] -= 1e-6;
            let (pa, pb) = (tool_position_m(&G, &a), tool_position_m(&G, &b));
            for k in 0..3 {
                approx::assert_abs_diff_eq!(jac[j][k], (pa[k] - pb[k]) / 2e-6, epsilon = 1e-8);
            }
        }
    }

    #[test]
    fn q_and_theta_round_trip() {
        let th = [0.1, -0.2, 0.7];
        assert_eq!(theta_from_q(&q_from_theta(&th)), th);
    }
}
