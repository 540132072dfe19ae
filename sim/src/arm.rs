use rapier3d::prelude::*;

use crate::kinematics::{q_from_theta, theta_from_q, Geometry};

/// One Touch arm in a Rapier world: the bodies of its three moving links.
#[derive(Debug, Clone)]
pub struct TouchArm {
    /// Turret (joint 1's child).
    pub turret: RigidBodyHandle,
    /// Upper arm (joint 2's child).
    pub upper_arm: RigidBodyHandle,
    /// Forearm (joint 3's child); the tool hangs on it.
    pub forearm: RigidBodyHandle,
    /// Lengths of the arm.
    pub geometry: Geometry,
    /// Base position in the world \[m\].
    pub base_m: [f64; 3],
}

/// Index of the revolute coordinate in a multibody joint's coordinates.
const ANG_X: usize = JointAxis::AngX as usize;

impl TouchArm {
    /// Joint coordinates `q` and velocities `q̇` of the multibody (relative elbow).
    fn q_and_qdot(&self, world: &PhysicsWorld) -> ([f64; 3], [f64; 3]) {
        let mut q = [0.0; 3];
        let mut qd = [0.0; 3];
        for (j, body) in [self.turret, self.upper_arm, self.forearm]
            .into_iter()
            .enumerate()
        {
            if let Some(link_id) = world.multibody_joints.rigid_body_link(body) {
                if let Some(mb) = world.multibody_joints.get_multibody(link_id.multibody) {
                    if let Some(link) = mb.link(link_id.id) {
                        q[j] = f64::from(link.joint().coords()[ANG_X]);
                        qd[j] = mb
                            .joint_velocity(link)
                            .get(0)
                            .copied()
                            .map_or(0.0, f64::from);
                    }
                }
            }
        }
        (q, qd)
    }

    /// True joint angles `θ` \[rad\] and velocities `θ̇` [rad/s] from one read of the
    /// multibody.
    pub fn joint_state(&self, world: &PhysicsWorld) -> ([f64; 3], [f64; 3]) {
        let (q, qd) = self.q_and_qdot(world);
        (theta_from_q(&q), theta_from_q(&qd))
    }

    /// True joint angles `θ` \[rad\] (Touch convention).
    pub fn angles_rad(&self, world: &PhysicsWorld) -> [f64; 3] {
        theta_from_q(&self.q_and_qdot(world).0)
    }

    /// True joint velocities `θ̇` [rad/s].
    pub fn velocities_rad_s(&self, world: &PhysicsWorld) -> [f64; 3] {
        theta_from_q(&self.q_and_qdot(world).1)
    }

    /// Unit vector of the pitch axes (joints 2, 3) in the world: the turret's −y.
    fn pitch_axis(&self, world: &PhysicsWorld) -> Vector {
        world
            .bodies
            .get(self.turret)
            .map_or(-Vector::Y, |rb| rb.rotation() * -Vector::Y)
    }

    /// Adds joint torques `τ` [N·m] in the Touch's coordinates for the next step.
    ///
    /// Motor 1 turns the turret against the base; motors 2 and 3 sit on the turret and
    /// turn the upper arm and (through the parallelogram) the forearm, so their
    /// reaction acts on the turret. In multibody coordinates this is exactly a
    /// generalised force `τ_j` on `θ_j`.
    pub fn add_joint_torques(&self, world: &mut PhysicsWorld, torque_nm: &[f64; 3]) {
        let axis = self.pitch_axis(world);
        let [t1, t2, t3] = torque_nm.map(|t| t as Real);
        if let Some(rb) = world.bodies.get_mut(self.turret) {
            rb.add_torque(Vector::Z * t1 - axis * (t2 + t3), true);
        }
        if let Some(rb) = world.bodies.get_mut(self.upper_arm) {
            rb.add_torque(axis * t2, true);
        }
        if let Some(rb) = world.bodies.get_mut(self.forearm) {
            rb.add_torque(axis * t3, true);
        }
    }

    /// Clears the torques added for the last step.
    pub fn reset_torques(&self, world: &mut PhysicsWorld) {
        for body in [self.turret, self.upper_arm, self.forearm] {
            if let Some(rb) = world.bodies.get_mut(body) {
                rb.reset_torques(true);
                rb.reset_forces(true);
            }
        }
    }

    /// Puts the arm at rest at `θ` (teleport; for initial conditions only).
    pub fn set_pose(&self, world: &mut PhysicsWorld, theta_rad: &[f64; 3]) {
        let (q, _) = self.q_and_qdot(world);
        let target = q_from_theta(theta_rad);
        let ids: Vec<_> = [self.turret, self.upper_arm, self.forearm]
            .iter()
            .filter_map(|b| world.multibody_joints.rigid_body_link(*b).copied())
            .collect();
        let Some(first) = ids.first() else { return };
        let Some(mb) = world.multibody_joints.get_multibody_mut(first.multibody) else {
            return;
        };
        let mut disp = vec![Real::default(); mb.ndofs()];
        for (j, id) in ids.iter().enumerate() {
            if let Some(link) = mb.link(id.id) {
                disp[link.assembly_id()] = (target[j] - q[j]) as Real;
            }
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, false);
    }

    /// World-frame pose of the tool point \[m\] (from the forearm body, for checks).
    pub fn tool_position_world_m(&self, world: &PhysicsWorld) -> [f64; 3] {
        world.bodies.get(self.forearm).map_or([f64::NAN; 3], |rb| {
            let p = rb.position().transform_point(Vector::new(
                0.0,
                0.0,
                -(self.geometry.tool_m as Real),
            ));
            [p.x, p.y, p.z].map(f64::from)
        })
    }
}
