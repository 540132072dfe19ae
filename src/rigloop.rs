//! The 1 kHz loop that ties a [`Rig`] to the controller, for every backend.

use control::{ArmController, ControllerParams, JointState, Pair, Rig};

/// The slave driven by a command stream while the master holds its pose: the
/// configuration of autonomous runs, replays and the Bode measurement (the paper's
/// Fig. 2, right).
#[derive(Debug)]
pub struct SlaveLoop<R> {
    /// The rig.
    pub rig: R,
    controllers: Pair<ArmController>,
    master_hold: JointState,
}

impl<R: Rig> SlaveLoop<R> {
    /// Starts the loop on `rig` with the paper's controller; the master holds the
    /// angles it reads now.
    pub fn new(mut rig: R) -> Result<Self, R::Error> {
        let params = ControllerParams::paper(rig.torque_limit_nm());
        let angles = rig.read_angles()?;
        let mut controllers = Pair {
            master: ArmController::new(params),
            slave: ArmController::new(params),
        };
        controllers.master.sense(angles.master);
        controllers.slave.sense(angles.slave);
        let master_hold = JointState {
            theta_rad: angles.master,
            ..Default::default()
        };
        Ok(Self {
            rig,
            controllers,
            master_hold,
        })
    }

    /// One tick: senses both arms, commands the slave with `slave_command` (eq. (1)),
    /// applies the torques and advances 1 ms. Returns the responses read this tick.
    pub fn tick(&mut self, slave_command: &JointState) -> Result<Pair<JointState>, R::Error> {
        let angles = self.rig.read_angles()?;
        let response = Pair {
            master: self.controllers.master.sense(angles.master),
            slave: self.controllers.slave.sense(angles.slave),
        };
        let torque = Pair {
            master: self
                .controllers
                .master
                .control(&response.master, &self.master_hold),
            slave: self
                .controllers
                .slave
                .control(&response.slave, slave_command),
        };
        self.rig.apply_torques(&torque)?;
        Ok(response)
    }
}

/// Both arms under four-channel bilateral control, eq. (3).
#[derive(Debug)]
pub struct BilateralLoop<R> {
    /// The rig.
    pub rig: R,
    controller: control::Bilateral,
}

/// What one bilateral tick saw and did.
#[derive(Debug, Clone, Copy)]
pub struct BilateralTick {
    /// Responses `{θ, θ̇, τ_res}` of both arms.
    pub response: Pair<JointState>,
    /// Torques sent to the motors [N·m].
    #[allow(dead_code, reason = "logged by the demonstration recorder")]
    pub torque_nm: Pair<[f64; 3]>,
}

impl<R: Rig> BilateralLoop<R> {
    /// Starts bilateral control on `rig` with the paper's controller.
    pub fn new(rig: R) -> Self {
        let params = ControllerParams::paper(rig.torque_limit_nm());
        Self {
            rig,
            controller: control::Bilateral::new(params),
        }
    }

    /// One 1 ms tick of eq. (3).
    pub fn tick(&mut self) -> Result<BilateralTick, R::Error> {
        let angles = self.rig.read_angles()?;
        let (response, torque_nm) = self.controller.tick(&angles);
        self.rig.apply_torques(&torque_nm)?;
        Ok(BilateralTick {
            response,
            torque_nm,
        })
    }
}
