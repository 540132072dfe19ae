use std::collections::VecDeque;

use control::{Pair, Rig, NUM_JOINTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::{
    kinematics, kinematics::Geometry, DeviceParams, Environment, SimError, ToolState, TouchArm,
    UrdfError,
};

/// A rigid, frictionless wall for the slave's tool: the half-space `n·p ≥ d` is solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// A point on the wall's surface, world frame \[m\].
    pub point_m: [f64; 3],
    /// Outward unit normal (pointing at the slave) [-].
    pub normal: [f64; 3],
}

/// Radius of the ball collider at the slave's tool point \[m\] (a stylus tip).
const TOOL_RADIUS_M: f64 = 0.005;

/// Both Touch arms in one Rapier world, stepped at 1 kHz: the simulation backend of
/// [`control::Rig`].
///
/// Per tick the rig reads quantised encoder angles, takes the commanded motor torques,
/// saturates them at the motors' limit, delays them by the device's transport delay,
/// adds joint friction, and steps the physics by 1 ms. The only randomness, the
/// encoders' sub-count phase at power-on, is drawn from the seed: the same seed gives
/// the same run, bit for bit.
pub struct SimRig<E = ()> {
    env: E,
    env_force_n: [f64; 3],
    world: PhysicsWorld,
    arms: Pair<TouchArm>,
    device: DeviceParams,
    delay_line: Pair<VecDeque<[f64; NUM_JOINTS]>>,
    encoder_phase_rad: Pair<[f64; NUM_JOINTS]>,
    hand_force_n: [f64; 3],
    applied_torque_nm: Pair<[f64; NUM_JOINTS]>,
    /// The drives' heating state `h` [N²·m²] (the thermal limit's; zero when unmodelled).
    heat_nm2: Pair<[f64; NUM_JOINTS]>,
    tool_collider: Option<ColliderHandle>,
    tick: u64,
    /// Every body of the master's URDF (for [`SimRig::without_master`]).
    master_bodies: Vec<RigidBodyHandle>,
    /// `Some` once the master has left the world.
    absent_master: Option<AbsentMaster>,
}

/// What an absent master reports: where it was when it left the world.
#[derive(Debug, Clone, Copy)]
struct AbsentMaster {
    encoder_rad: [f64; NUM_JOINTS],
    true_rad: [f64; NUM_JOINTS],
    pose: crate::ArmPose,
}

impl<E> std::fmt::Debug for SimRig<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimRig")
            .field("arms", &self.arms)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

impl SimRig {
    /// Builds both arms from `device` (its URDF and effects), at rest at `theta_rad`.
    pub fn new(
        device: DeviceParams,
        theta_rad: Pair<[f64; 3]>,
        seed: u64,
    ) -> Result<Self, SimError> {
        let urdf_path = device.urdf_path();
        let text = std::fs::read_to_string(&urdf_path).map_err(|source| SimError::Io {
            path: urdf_path.clone(),
            source,
        })?;
        let bad_urdf = |source| SimError::Urdf {
            path: urdf_path.clone(),
            source,
        };
        let robot = urdf_rs::read_from_string(&text).map_err(|e| bad_urdf(UrdfError::Parse(e)))?;
        let geometry = touch_geometry(&robot, &device.spec).map_err(bad_urdf)?;

        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = control::CONTROL_PERIOD_S as Real;
        // Haptic scale: lengths of centimetres, so contact tolerances scale with 1 cm.
        world.integration_parameters.length_unit = 0.01;
        world.integration_parameters.num_solver_iterations = device.physics.solver_iterations;

        let mut build = |base_m: [f64; 3]| -> Result<(TouchArm, Vec<RigidBodyHandle>), SimError> {
            let options = UrdfLoaderOptions {
                make_roots_fixed: true,
                squeeze_empty_fixed_links: false,
                create_colliders_from_collision_shapes: false,
                shift: Pose::from_translation(Vector::new(
                    base_m[0] as Real,
                    base_m[1] as Real,
                    base_m[2] as Real,
                )),
                ..Default::default()
            };
            let urdf = UrdfRobot::from_robot(&robot, options, &device.base_dir);
            let handles = urdf.insert_using_multibody_joints(
                &mut world.bodies,
                &mut world.colliders,
                &mut world.multibody_joints,
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
            );
            let body = |name: &'static str| {
                robot
                    .links
                    .iter()
                    .position(|l| l.name == name)
                    .and_then(|i| handles.links.get(i))
                    .map(|h| h.body)
                    .ok_or_else(|| bad_urdf(UrdfError::MissingLink { name }))
            };
            let arm = TouchArm {
                turret: body("turret")?,
                upper_arm: body("upper_arm")?,
                forearm: body("forearm")?,
                geometry,
                base_m,
            };
            configure_multibody(&mut world, &arm, &device.motor.rotor_inertia_kg_m2);
            Ok((arm, handles.links.iter().map(|l| l.body).collect()))
        };
        let (master, master_bodies) = build(device.layout.master_base_m)?;
        let (slave, _) = build(device.layout.slave_base_m)?;
        let arms = Pair { master, slave };
        arms.master.set_pose(&mut world, &theta_rad.master);
        arms.slave.set_pose(&mut world, &theta_rad.slave);

        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let count_rad = device.encoder.count_rad();
        let mut phase = || std::array::from_fn(|_| rng.gen_range(0.0..1.0) * count_rad);
        let encoder_phase_rad = Pair {
            master: phase(),
            slave: phase(),
        };
        let delay = device.motor.actuation_delay_ticks;
        let line = || VecDeque::from(vec![[0.0; NUM_JOINTS]; delay]);
        Ok(Self {
            env: (),
            env_force_n: [0.0; 3],
            world,
            arms,
            delay_line: Pair {
                master: line(),
                slave: line(),
            },
            encoder_phase_rad,
            device,
            hand_force_n: [0.0; 3],
            applied_torque_nm: Pair::default(),
            heat_nm2: Pair::default(),
            tool_collider: None,
            tick: 0,
            master_bodies,
            absent_master: None,
        })
    }

    /// The shipped device at the given pose.
    pub fn shipped(theta_rad: Pair<[f64; 3]>, seed: u64) -> Result<Self, SimError> {
        Self::new(DeviceParams::shipped()?, theta_rad, seed)
    }

    /// Puts the slave's tool in a contact environment: `tool_m` is the distance from
    /// the elbow to the tool point (eraser face, cucumber end) \[m\].
    pub fn with_environment<E: Environment>(self, env: E, tool_m: f64) -> SimRig<E> {
        let mut arms = self.arms;
        arms.slave.geometry.tool_m = tool_m;
        SimRig {
            env,
            env_force_n: [0.0; 3],
            world: self.world,
            arms,
            device: self.device,
            delay_line: self.delay_line,
            encoder_phase_rad: self.encoder_phase_rad,
            hand_force_n: self.hand_force_n,
            applied_torque_nm: self.applied_torque_nm,
            heat_nm2: self.heat_nm2,
            tool_collider: self.tool_collider,
            tick: self.tick,
            master_bodies: self.master_bodies,
            absent_master: self.absent_master,
        }
    }
}

impl<E: Environment> SimRig<E> {
    /// Takes the master out of the world, as the hardware backend opens no master
    /// device for the runs that need only the slave (autonomous trials, replays, the
    /// Bode measurement): from now on the master reports the encoder angles it read
    /// when it left, its torques go nowhere, a hand on it pushes nothing, and each tick
    /// steps one arm's physics instead of two. The slave's motion is the same, bit for
    /// bit: the arms are separate multibodies that never touch.
    pub fn without_master(mut self) -> Self {
        if self.absent_master.is_none() {
            let encoder_rad = self.read_encoders(&self.arms.master, &self.encoder_phase_rad.master);
            let true_rad = self.arms.master.angles_rad(&self.world);
            let pose = crate::Simulated::arm_poses(&self).master;
            // leaves first: a multibody's links are removed from its tip
            for body in self.master_bodies.iter().rev() {
                self.world.remove_body(*body);
            }
            self.absent_master = Some(AbsentMaster {
                encoder_rad,
                true_rad,
                pose,
            });
        }
        self
    }

    /// Whether the master is in the world (see [`SimRig::without_master`]).
    pub fn has_master(&self) -> bool {
        self.absent_master.is_none()
    }

    /// Where an absent master stands (see [`SimRig::without_master`]).
    pub(crate) fn absent_master_pose(&self) -> Option<crate::ArmPose> {
        self.absent_master.map(|a| a.pose)
    }

    /// The contact environment.
    pub fn env(&self) -> &E {
        &self.env
    }

    /// The contact environment, mutably.
    pub fn env_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Force \[N\] the environment exerted on the slave's tool during the last tick
    /// (slave base frame).
    pub fn env_force_n(&self) -> [f64; 3] {
        self.env_force_n
    }

    /// The slave's tool point in its base frame (the environments' coordinates), from
    /// the joint state through the arm's kinematics.
    pub fn slave_tool(&self) -> ToolState {
        let (theta, omega) = self.arms.slave.joint_state(&self.world);
        tool_state(&self.arms.slave.geometry, &theta, &omega)
    }

    /// The device this rig simulates.
    pub fn device(&self) -> &DeviceParams {
        &self.device
    }

    /// The arms' handles and geometry.
    pub fn arms(&self) -> &Pair<TouchArm> {
        &self.arms
    }

    /// The Rapier world (read-only: for recordings and checks).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// Ticks stepped so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time \[s\].
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * control::CONTROL_PERIOD_S
    }

    /// True joint angles \[rad\] (not quantised), for evaluation only.
    pub fn true_angles_rad(&self) -> Pair<[f64; 3]> {
        Pair {
            master: match self.absent_master {
                Some(a) => a.true_rad,
                None => self.arms.master.angles_rad(&self.world),
            },
            slave: self.arms.slave.angles_rad(&self.world),
        }
    }

    /// True joint velocities [rad/s], for evaluation only.
    pub fn true_velocities_rad_s(&self) -> Pair<[f64; 3]> {
        Pair {
            master: match self.absent_master {
                Some(_) => [0.0; 3],
                None => self.arms.master.velocities_rad_s(&self.world),
            },
            slave: self.arms.slave.velocities_rad_s(&self.world),
        }
    }

    /// Motor torques [N·m] that acted during the last tick (after limit and delay).
    pub fn applied_torque_nm(&self) -> Pair<[f64; 3]> {
        self.applied_torque_nm
    }

    /// Sets the force \[N\] a hand applies at the master's tool point (world frame), held
    /// until changed (none reaches an absent master).
    pub fn set_hand_force_n(&mut self, force_n: [f64; 3]) {
        self.hand_force_n = force_n;
    }

    /// Puts a rigid wall in front of the slave's tool, which gets a ball collider.
    pub fn add_wall(&mut self, wall: Wall) {
        let n = Vector::new(
            wall.normal[0] as Real,
            wall.normal[1] as Real,
            wall.normal[2] as Real,
        )
        .normalize_or_zero();
        let p = Vector::new(
            wall.point_m[0] as Real,
            wall.point_m[1] as Real,
            wall.point_m[2] as Real,
        );
        // A thick box whose face through `p` is normal to `n`.
        let half: Real = 0.05;
        let rot = Rotation::from_rotation_arc(Vector::Z, n);
        let body = self
            .world
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(Pose::from_parts(p - n * half, rot)));
        let wall_collider = ColliderBuilder::cuboid(0.3, 0.3, half)
            .friction(0.0)
            .build();
        self.world
            .colliders
            .insert_with_parent(wall_collider, body, &mut self.world.bodies);
        if self.tool_collider.is_none() {
            let tool = ColliderBuilder::ball(TOOL_RADIUS_M as Real)
                .translation(Vector::new(
                    0.0,
                    0.0,
                    -(self.arms.slave.geometry.tool_m as Real),
                ))
                .density(0.0)
                .friction(0.0)
                .build();
            let handle = self.world.colliders.insert_with_parent(
                tool,
                self.arms.slave.forearm,
                &mut self.world.bodies,
            );
            self.tool_collider = Some(handle);
        }
    }

    /// Contact force \[N\] the environment exerts on the slave's tool during the last
    /// step (world frame); zero without contact.
    pub fn tool_contact_force_n(&self) -> [f64; 3] {
        let Some(tool) = self.tool_collider else {
            return [0.0; 3];
        };
        let dt = self.world.integration_parameters.dt;
        let mut f = Vector::ZERO;
        for pair in self.world.narrow_phase.contact_pairs_with(tool) {
            let sign: Real = if pair.collider1 == tool { -1.0 } else { 1.0 };
            for manifold in pair.manifolds() {
                let impulse: Real = manifold.points.iter().map(|p| p.data.impulse).sum();
                f += manifold.data.normal * (sign * impulse / dt);
            }
        }
        [f.x, f.y, f.z].map(f64::from)
    }

    fn read_encoders(&self, arm: &TouchArm, phase: &[f64; 3]) -> [f64; 3] {
        let count = self.device.encoder.count_rad();
        let theta = arm.angles_rad(&self.world);
        if count == 0.0 {
            return theta;
        }
        std::array::from_fn(|j| {
            ((theta[j] + phase[j]) / count).floor() * count - phase[j] + 0.5 * count
        })
    }

    fn friction_nm(&self, omega: &[f64; 3]) -> [f64; 3] {
        let f = &self.device.friction;
        std::array::from_fn(|j| {
            -(f.coulomb_nm[j] * (omega[j] / f.stribeck_velocity_rad_s).tanh()
                + f.viscous_nm_s_rad[j] * omega[j])
        })
    }
}

impl<E: Environment> Rig for SimRig<E> {
    /// The simulated rig cannot fail once built.
    type Error = std::convert::Infallible;

    fn read_angles(&mut self) -> Result<Pair<[f64; 3]>, Self::Error> {
        Ok(Pair {
            master: match self.absent_master {
                Some(a) => a.encoder_rad,
                None => self.read_encoders(&self.arms.master, &self.encoder_phase_rad.master),
            },
            slave: self.read_encoders(&self.arms.slave, &self.encoder_phase_rad.slave),
        })
    }

    fn apply_torques(&mut self, torque_nm: &Pair<[f64; 3]>) -> Result<(), Self::Error> {
        let motor = &self.device.motor;
        let peak = motor.torque_limit_nm;
        let thermal = motor.thermal.as_ref();
        // the drive's limit now: the peak, or the continuous rating once the winding is hot
        let limit = |heat: &[f64; 3]| -> [f64; 3] {
            std::array::from_fn(|j| match thermal {
                Some(t) if heat[j] >= t.continuous_torque_nm[j].powi(2) => {
                    t.continuous_torque_nm[j]
                }
                _ => peak[j],
            })
        };
        let delayed = |line: &mut VecDeque<[f64; 3]>, t: [f64; 3], heat: &mut [f64; 3]| {
            let lim = limit(heat);
            line.push_back(std::array::from_fn(|j| t[j].clamp(-lim[j], lim[j])));
            let applied = line.pop_front().unwrap_or([0.0; 3]);
            if let Some(t) = thermal {
                let a = control::CONTROL_PERIOD_S / t.time_constant_s;
                for j in 0..NUM_JOINTS {
                    heat[j] += a * (applied[j] * applied[j] - heat[j]);
                }
            }
            applied
        };
        self.applied_torque_nm = Pair {
            master: delayed(
                &mut self.delay_line.master,
                torque_nm.master,
                &mut self.heat_nm2.master,
            ),
            slave: delayed(
                &mut self.delay_line.slave,
                torque_nm.slave,
                &mut self.heat_nm2.slave,
            ),
        };
        if self.absent_master.is_some() {
            // torques sent to an absent arm go nowhere
            self.applied_torque_nm.master = [0.0; NUM_JOINTS];
        }
        // one read of each multibody per tick: friction and the tool state use it
        let slave_state = self.arms.slave.joint_state(&self.world);
        let master = self.absent_master.is_none().then(|| {
            (
                &self.arms.master,
                self.applied_torque_nm.master,
                self.arms.master.joint_state(&self.world).1,
            )
        });
        let slave = Some((
            &self.arms.slave,
            self.applied_torque_nm.slave,
            slave_state.1,
        ));
        for (arm, motor, omega) in [master, slave].into_iter().flatten() {
            let friction = self.friction_nm(&omega);
            arm.reset_torques(&mut self.world);
            arm.add_joint_torques(
                &mut self.world,
                &std::array::from_fn(|j| motor[j] + friction[j]),
            );
        }
        let tool = tool_state(&self.arms.slave.geometry, &slave_state.0, &slave_state.1);
        self.env_force_n = self.env.tool_force_n(&tool, control::CONTROL_PERIOD_S);
        if self.env_force_n != [0.0; 3] {
            let base = self.arms.slave.base_m;
            let point = Vector::new(
                (tool.position_m[0] + base[0]) as Real,
                (tool.position_m[1] + base[1]) as Real,
                (tool.position_m[2] + base[2]) as Real,
            );
            let f = self.env_force_n.map(|x| x as Real);
            if let Some(rb) = self.world.bodies.get_mut(self.arms.slave.forearm) {
                rb.add_force_at_point(Vector::new(f[0], f[1], f[2]), point, true);
            }
        }
        if self.hand_force_n != [0.0; 3] && self.absent_master.is_none() {
            let tool = self.arms.master.tool_position_world_m(&self.world);
            let force = Vector::new(
                self.hand_force_n[0] as Real,
                self.hand_force_n[1] as Real,
                self.hand_force_n[2] as Real,
            );
            let point = Vector::new(tool[0] as Real, tool[1] as Real, tool[2] as Real);
            if let Some(rb) = self.world.bodies.get_mut(self.arms.master.forearm) {
                rb.add_force_at_point(force, point, true);
            }
        }
        self.world.step();
        self.tick += 1;
        Ok(())
    }

    fn torque_limit_nm(&self) -> [f64; 3] {
        self.device.motor.torque_limit_nm
    }
}

/// The tool point's state (arm base frame) from the joint state, through the kinematics.
fn tool_state(geometry: &Geometry, theta: &[f64; 3], omega: &[f64; 3]) -> ToolState {
    let jac = kinematics::tool_jacobian(geometry, theta);
    ToolState {
        position_m: kinematics::tool_position_m(geometry, theta),
        velocity_m_s: std::array::from_fn(|i| (0..3).map(|j| jac[j][i] * omega[j]).sum()),
        yaw_rad: theta[0],
    }
}

/// Clears Rapier's default joint damping and sets the rotor inertias as armature.
fn configure_multibody(world: &mut PhysicsWorld, arm: &TouchArm, rotor_inertia_kg_m2: &[f64; 3]) {
    let ids: Vec<_> = [arm.turret, arm.upper_arm]
        .iter()
        .filter_map(|b| world.multibody_joints.rigid_body_link(*b).copied())
        .collect();
    let Some(first) = ids.first() else { return };
    if let Some(mb) = world.multibody_joints.get_multibody_mut(first.multibody) {
        mb.damping_mut().fill(0.0);
        let assembly: Vec<usize> = ids
            .iter()
            .filter_map(|id| mb.link(id.id).map(|l| l.assembly_id()))
            .collect();
        for (j, a) in assembly.into_iter().enumerate() {
            // joints 1 and 2 are multibody coordinates q1 = θ1, q2 = θ2: their rotors map 1:1.
            mb.armature_mut()[a] = rotor_inertia_kg_m2[j] as Real;
        }
    }
}

/// Checks that `robot` is the three-joint Touch chain of the device `spec` describes
/// (link lengths and joint ranges within 1 µm and 1 µrad) and reads its lengths, the
/// tool point at the gimbal.
fn touch_geometry(robot: &urdf_rs::Robot, spec: &touch::DeviceSpec) -> Result<Geometry, UrdfError> {
    const TOLERANCE: f64 = 1e-6;
    let joint = |name: &'static str,
                 parent: &'static str,
                 child: &'static str,
                 key: &'static str,
                 range: [f64; 2]| {
        let j = robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or(UrdfError::MissingJoint { name })?;
        if j.parent.link != parent || j.child.link != child {
            return Err(UrdfError::JointLinks {
                name,
                parent,
                child,
            });
        }
        if !matches!(j.joint_type, urdf_rs::JointType::Revolute) {
            return Err(UrdfError::NotRevolute { name });
        }
        let limit = [j.limit.lower, j.limit.upper];
        if (0..2).any(|i| !((limit[i] - range[i]).abs() <= TOLERANCE)) {
            return Err(UrdfError::JointRange {
                name,
                key,
                urdf_rad: limit,
                device_rad: range,
            });
        }
        Ok(j)
    };
    let r = &spec.joints;
    let j1 = joint("joint1", "base", "turret", "yaw_range_rad", r.yaw_range_rad)?;
    let j2 = joint(
        "joint2",
        "turret",
        "upper_arm",
        "shoulder_range_rad",
        r.shoulder_range_rad,
    )?;
    let j3 = joint(
        "joint3",
        "upper_arm",
        "forearm",
        "elbow_range_rad",
        r.elbow_range_rad,
    )?;
    for l in &robot.links {
        if !(l.inertial.mass.value > 0.0) {
            return Err(UrdfError::Massless {
                link: l.name.clone(),
            });
        }
        // principal moments positive and each at most the sum of the other two (a real
        // body's inertia), products of inertia small against them
        let i = &l.inertial.inertia;
        let (a, b, c) = (i.ixx, i.iyy, i.izz);
        let products = i.ixy.abs().max(i.ixz.abs()).max(i.iyz.abs());
        let physical = a > 0.0
            && b > 0.0
            && c > 0.0
            && a <= b + c
            && b <= a + c
            && c <= a + b
            && products.is_finite()
            && products <= 0.5 * a.min(b).min(c);
        if !physical {
            return Err(UrdfError::Inertia {
                link: l.name.clone(),
                moments_kg_m2: [a, b, c],
            });
        }
    }
    let links = &spec.links;
    let upper_arm_m = j3.origin.xyz[0];
    if !((upper_arm_m - links.upper_arm_m).abs() <= TOLERANCE) {
        return Err(UrdfError::LinkLength {
            what: "joint3 origin x",
            key: "upper_arm_m",
            urdf_m: upper_arm_m,
            device_m: links.upper_arm_m,
        });
    }
    let shoulder_height_m = j1.origin.xyz[2] + j2.origin.xyz[2];
    if !((shoulder_height_m - links.shoulder_height_m).abs() <= TOLERANCE) {
        return Err(UrdfError::LinkLength {
            what: "joint1 + joint2 origin z",
            key: "shoulder_height_m",
            urdf_m: shoulder_height_m,
            device_m: links.shoulder_height_m,
        });
    }
    Ok(Geometry {
        shoulder_height_m,
        upper_arm_m,
        tool_m: links.gimbal_m,
    })
}

#[cfg(test)]
impl<E> SimRig<E> {
    /// Pushes a torque into both arms' delay lines, so a test sees it act at once.
    pub(crate) fn delay_line_prefill(&mut self, slave_torque_nm: [f64; 3]) {
        self.delay_line.slave.pop_front();
        self.delay_line.slave.push_back(slave_torque_nm);
    }

    /// Teleports the slave (tests only).
    pub(crate) fn set_pose_for_test(&mut self, theta_rad: [f64; 3]) {
        self.arms.slave.set_pose(&mut self.world, &theta_rad);
    }
}
