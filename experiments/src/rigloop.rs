//! The 1 kHz loops that tie a [`Rig`] to the controller, for every backend. The loops
//! own the clock: each tick returns its index and time with the responses, so no
//! experiment asks the rig what time it is.

use control::{ArmController, ControllerParams, JointState, Pair, Rig, CONTROL_PERIOD_S};

/// What one tick of a loop saw and did.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// The tick's number since the loop started, from 0.
    pub index: u64,
    /// Time at the end of the tick \[s\], `(index + 1)·T`: the instant its torques have
    /// acted for one period.
    pub time_s: f64,
    /// Responses `{θ, θ̇, τ_res}` of both arms, sensed at the start of the tick.
    pub response: Pair<JointState>,
    /// Torques sent to the motors this tick \[N·m\] (before the rig's own limits).
    pub torque_nm: Pair<[f64; 3]>,
}

/// The loops' clock: ticks counted from the loop's start.
#[derive(Debug, Clone, Copy, Default)]
struct Clock {
    ticks: u64,
}

impl Clock {
    fn advance(&mut self, response: Pair<JointState>, torque_nm: Pair<[f64; 3]>) -> Tick {
        let index = self.ticks;
        self.ticks += 1;
        Tick {
            index,
            time_s: self.ticks as f64 * CONTROL_PERIOD_S,
            response,
            torque_nm,
        }
    }
}

/// The slave driven by a command stream while the master holds its pose: the
/// configuration of autonomous runs, replays and the Bode measurement (the paper's
/// Fig. 2, right).
#[derive(Debug)]
pub struct SlaveLoop<R> {
    /// The rig.
    pub rig: R,
    controllers: Pair<ArmController>,
    master_hold: JointState,
    clock: Clock,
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
            clock: Clock::default(),
        })
    }

    /// The pose the master is held at.
    pub fn set_master_hold(&mut self, hold: JointState) {
        self.master_hold = hold;
    }

    /// One tick: senses both arms, commands the slave with `slave_command` (eq. (1)),
    /// applies the torques and advances 1 ms.
    pub fn tick(&mut self, slave_command: &JointState) -> Result<Tick, R::Error> {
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
        Ok(self.clock.advance(response, torque))
    }

    /// Hands the rig back.
    pub fn into_rig(self) -> R {
        self.rig
    }
}

/// Both arms under four-channel bilateral control, eq. (3).
#[derive(Debug)]
pub struct BilateralLoop<R> {
    /// The rig.
    pub rig: R,
    controller: control::Bilateral,
    clock: Clock,
    slave_offset: Option<sim::SlaveOffset>,
}

impl<R: Rig> BilateralLoop<R> {
    /// Starts bilateral control on `rig` with the paper's controller.
    pub fn new(rig: R) -> Self {
        let params = ControllerParams::paper(rig.torque_limit_nm());
        Self {
            rig,
            controller: control::Bilateral::new(params),
            clock: Clock::default(),
            slave_offset: None,
        }
    }

    /// Displaces the slave's position command by `offset`'s process from the next tick
    /// on (DART's perturbation of a demonstration, [`sim::SlaveOffsetParams`]).
    pub fn with_slave_offset(mut self, offset: sim::SlaveOffset) -> Self {
        self.slave_offset = Some(offset);
        self
    }

    /// One 1 ms tick of eq. (3).
    pub fn tick(&mut self) -> Result<Tick, R::Error> {
        let angles = self.rig.read_angles()?;
        let offset = self.slave_offset.as_mut().map(sim::SlaveOffset::step);
        let (response, torque_nm) = self.controller.tick_with_offset(&angles, offset.as_ref());
        self.rig.apply_torques(&torque_nm)?;
        Ok(self.clock.advance(response, torque_nm))
    }

    /// Hands the rig back.
    pub fn into_rig(self) -> R {
        self.rig
    }
}

/// How a rig is brought to the pose an experiment starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartMove {
    /// Peak joint speed of the ramp \[rad/s\].
    pub speed_rad_s: f64,
    /// Arms within this of the target on every joint need no move \[rad\] (a few encoder
    /// counts: a rig built at the pose reads it within half a count).
    pub tolerance_rad: f64,
    /// The move has settled when every joint is within `tolerance_rad` of the target and
    /// slower than this \[rad/s\].
    pub settled_speed_rad_s: f64,
    /// Longest hold after the ramp before the move counts as failed \[s\].
    pub max_settle_s: f64,
}

impl Default for StartMove {
    /// 0.5 rad/s (a slow, visible move on the Touch), 2 mrad (five encoder counts),
    /// settled below 0.02 rad/s, at most 3 s of hold.
    fn default() -> Self {
        Self {
            speed_rad_s: 0.5,
            tolerance_rad: 2e-3,
            settled_speed_rad_s: 0.02,
            max_settle_s: 3.0,
        }
    }
}

/// Why a start-pose move failed.
#[derive(Debug)]
pub enum MoveError<E> {
    /// The rig failed.
    Rig(E),
    /// A stop was requested (Ctrl-C, SIGTERM) during the move.
    Interrupted,
    /// The arms did not settle at the target in time.
    NotSettled {
        /// Largest remaining error over both arms \[rad\].
        error_rad: f64,
    },
}

impl<E: std::fmt::Display> std::fmt::Display for MoveError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Rig(e) => e.fmt(f),
            Self::Interrupted => crate::interrupt::Interrupted.fmt(f),
            Self::NotSettled { error_rad } => write!(
                f,
                "the arms did not settle at the start pose: {error_rad:.4} rad away after the hold"
            ),
        }
    }
}

impl<E: std::error::Error + 'static> std::error::Error for MoveError<E> {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Rig(e) => Some(e),
            Self::Interrupted | Self::NotSettled { .. } => None,
        }
    }
}

/// Moves both arms to `target` with a ramped command of the slave loop (the master's
/// hold ramps alongside), then holds until they settle. Returns the ticks it took: none
/// when the arms already stand at the target (as a simulated rig built at the pose does),
/// so the move changes nothing there. A stop request (`crate::interrupt`) ends it at
/// the next tick with [`MoveError::Interrupted`].
pub fn move_to_start<R: Rig>(
    lp: &mut SlaveLoop<R>,
    target: Pair<[f64; 3]>,
    how: &StartMove,
) -> Result<u64, MoveError<R::Error>> {
    let from = lp.rig.read_angles().map_err(MoveError::Rig)?;
    let distance = |a: &Pair<[f64; 3]>| {
        (0..3)
            .map(|j| {
                (a.master[j] - target.master[j])
                    .abs()
                    .max((a.slave[j] - target.slave[j]).abs())
            })
            .fold(0.0f64, f64::max)
    };
    let d0 = distance(&from);
    if d0 <= how.tolerance_rad {
        return Ok(0);
    }
    // a cosine ramp whose peak speed is `speed_rad_s` on the joint that moves furthest
    let ramp_s = (std::f64::consts::FRAC_PI_2 * d0 / how.speed_rad_s.max(1e-6)).max(0.05);
    let ramp_ticks = (ramp_s / CONTROL_PERIOD_S).ceil() as u64;
    let at = |a: &[f64; 3], b: &[f64; 3], s: f64, ds: f64| JointState {
        theta_rad: std::array::from_fn(|j| a[j] + s * (b[j] - a[j])),
        omega_rad_s: std::array::from_fn(|j| ds * (b[j] - a[j])),
        torque_nm: [0.0; 3],
    };
    let mut ticks = 0u64;
    for k in 1..=ramp_ticks {
        let x = k as f64 / ramp_ticks as f64;
        let s = 0.5 - 0.5 * (std::f64::consts::PI * x).cos();
        let ds = 0.5 * std::f64::consts::PI * (std::f64::consts::PI * x).sin() / ramp_s;
        lp.set_master_hold(at(&from.master, &target.master, s, ds));
        crate::interrupt::check().map_err(|_| MoveError::Interrupted)?;
        lp.tick(&at(&from.slave, &target.slave, s, ds))
            .map_err(MoveError::Rig)?;
        ticks += 1;
    }
    let hold = Pair {
        master: at(&target.master, &target.master, 0.0, 0.0),
        slave: at(&target.slave, &target.slave, 0.0, 0.0),
    };
    lp.set_master_hold(hold.master);
    let max_hold = (how.max_settle_s / CONTROL_PERIOD_S).ceil() as u64;
    let mut error_rad = f64::INFINITY;
    for _ in 0..max_hold {
        crate::interrupt::check().map_err(|_| MoveError::Interrupted)?;
        let tick = lp.tick(&hold.slave).map_err(MoveError::Rig)?;
        ticks += 1;
        let theta = Pair {
            master: tick.response.master.theta_rad,
            slave: tick.response.slave.theta_rad,
        };
        error_rad = distance(&theta);
        let speed = [tick.response.master, tick.response.slave]
            .iter()
            .flat_map(|s| s.omega_rad_s)
            .fold(0.0f64, |m, w| m.max(w.abs()));
        if error_rad <= how.tolerance_rad && speed <= how.settled_speed_rad_s {
            return Ok(ticks);
        }
    }
    Err(MoveError::NotSettled { error_rad })
}
