//! An eraser on a paper plate at a configurable height, and the pencil line it wears.

use serde::{Deserialize, Serialize};

use crate::environment::{Environment, PenaltyContact, StribeckFriction, ToolState};
use crate::error::EnvironmentError;

/// Everything that defines the erasing environment (scenario section `[erase]`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EraseParams {
    /// Paper surface above the desk \[m\].
    pub paper_height_m: f64,
    /// Half size of the paper plate \[m\]: radial (along the arm at θ1 = 0), tangential.
    pub plate_half_size_m: [f64; 2],
    /// Eraser face beyond the stylus gimbal, along the forearm \[m\].
    pub eraser_length_m: f64,
    /// Contact patch of the eraser \[m\]: radial × tangential.
    pub footprint_m: [f64; 2],
    /// Compression of the rubber against paper (or the desk).
    pub contact: PenaltyContact,
    /// Rubber on paper.
    pub friction: StribeckFriction,
    /// The pencil line.
    pub line: LineParams,
    /// Graphite removal.
    pub wear: WearParams,
    /// The working area of Fig. 11 and the success rule.
    pub working_area: WorkingAreaParams,
}

/// The pencil line: an arc band centred on the yaw axis.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LineParams {
    /// Width of the graphite band \[m\].
    pub width_m: f64,
    /// Upper-arm elevation of the demonstrations' nominal posture \[rad\]: the line is
    /// drawn where the eraser touches the paper in that posture.
    pub nominal_shoulder_rad: f64,
    /// Side of a paper cell \[m\].
    pub cell_m: f64,
    /// Where the line lies when the paper is raised or lowered \[m\]: given, the plate
    /// stands on books above one point of the desk, so the line stays where the
    /// nominal posture touches a paper at this height, whatever the paper's height
    /// (the paper's setup); absent, the line follows the paper height, drawn where
    /// the nominal posture touches it at every height.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placed_at_height_m: Option<f64>,
}

/// Archard/Preston wear of graphite: `Δg = k·(p − p_th)⁺·Δs` for each cell under the
/// eraser, `g ∈ [0, 1]` the graphite left, `p` the contact pressure, `Δs` the sliding
/// distance.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WearParams {
    /// `k` [1/(Pa·m)].
    pub coefficient_per_pa_m: f64,
    /// `p_th`: pressure below which nothing is removed \[Pa\].
    pub threshold_pressure_pa: f64,
    /// A cell counts as erased once `g` falls below this level [-].
    pub erased_below: f64,
}

/// The fixed working area: the line's cells between two stroke limits (red lines).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorkingAreaParams {
    /// Half angle of the working area about the stroke centre θ1 = 0 \[rad\].
    pub half_angle_rad: f64,
    /// Success needs more than this fraction of the area erased [-].
    pub success_erased_fraction: f64,
}

/// Lengths of the arm that place the line and the plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmReach {
    /// Shoulder height above the desk \[m\].
    pub shoulder_height_m: f64,
    /// Shoulder to elbow \[m\].
    pub upper_arm_m: f64,
    /// Elbow to the eraser face \[m\].
    pub tool_m: f64,
}

impl ArmReach {
    /// Horizontal distance from the yaw axis at which the tool touches a surface at
    /// `height_m` with the upper arm at `shoulder_rad`; `None` if out of reach.
    pub fn contact_radius_m(&self, shoulder_rad: f64, height_m: f64) -> Option<f64> {
        let cos3 = (self.shoulder_height_m + self.upper_arm_m * shoulder_rad.sin() - height_m)
            / self.tool_m;
        (0.05..=1.0).contains(&cos3).then(|| {
            self.upper_arm_m * shoulder_rad.cos() + self.tool_m * (1.0 - cos3 * cos3).sqrt()
        })
    }
}

/// One paper cell of the pencil line.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cell {
    x_m: f64,
    y_m: f64,
    graphite: f64,
    in_working_area: bool,
}

/// What a trial did to the paper, and how it pressed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EraseMetrics {
    /// Erased fraction of the working area [-].
    pub erased_fraction: f64,
    /// The eraser's centre left the paper plate at some time.
    pub left_work_area: bool,
    /// Peak normal force \[N\].
    pub peak_normal_force_n: f64,
    /// Mean normal force while in contact \[N\].
    pub mean_normal_force_n: f64,
    /// Fraction of the time in contact with paper or desk [-].
    pub contact_fraction: f64,
    /// Success: erased fraction above the threshold and never off the paper.
    pub success: bool,
}

/// The erasing environment: paper plate on the desk, a pencil line, an eraser on the
/// slave's tool. Coordinates are the slave's base frame (z up, the desk at z = 0).
#[derive(Debug, Clone)]
pub struct Eraser {
    params: EraseParams,
    line_radius_m: f64,
    plate_center_m: [f64; 2],
    cells: Vec<Cell>,
    /// Dense lookup: grid index → cell index + 1 (0 = no line there).
    lookup: Vec<u32>,
    grid_origin_m: [f64; 2],
    grid_dims: [usize; 2],
    last_depth_m: f64,
    ticks: u64,
    contact_ticks: u64,
    force_sum_n: f64,
    peak_force_n: f64,
    left_paper: bool,
    last_normal_force_n: f64,
}

impl Eraser {
    /// Lays out the paper, plate and line for an arm of the given reach. The plate and
    /// the line are centred on the nominal posture's contact radius at this height, or
    /// at `line.placed_at_height_m` when given.
    pub fn new(params: EraseParams, reach: ArmReach) -> Result<Self, EnvironmentError> {
        let at = params
            .line
            .placed_at_height_m
            .unwrap_or(params.paper_height_m);
        let radius = reach
            .contact_radius_m(params.line.nominal_shoulder_rad, at)
            .ok_or(EnvironmentError::PaperOutOfReach { height_m: at })?;
        let cell = params.line.cell_m;
        let [hx, hy] = params.plate_half_size_m;
        let plate_center_m = [radius, 0.0];
        let grid_origin_m = [radius - hx, -hy];
        let grid_dims = [
            (2.0 * hx / cell).ceil() as usize,
            (2.0 * hy / cell).ceil() as usize,
        ];
        let mut cells = Vec::new();
        let mut lookup = vec![0u32; grid_dims[0] * grid_dims[1]];
        for iy in 0..grid_dims[1] {
            for ix in 0..grid_dims[0] {
                let x = grid_origin_m[0] + (ix as f64 + 0.5) * cell;
                let y = grid_origin_m[1] + (iy as f64 + 0.5) * cell;
                if (x.hypot(y) - radius).abs() <= 0.5 * params.line.width_m {
                    cells.push(Cell {
                        x_m: x,
                        y_m: y,
                        graphite: 1.0,
                        in_working_area: y.atan2(x).abs() <= params.working_area.half_angle_rad,
                    });
                    lookup[iy * grid_dims[0] + ix] = cells.len() as u32;
                }
            }
        }
        Ok(Self {
            params,
            line_radius_m: radius,
            plate_center_m,
            cells,
            lookup,
            grid_origin_m,
            grid_dims,
            last_depth_m: 0.0,
            ticks: 0,
            contact_ticks: 0,
            force_sum_n: 0.0,
            peak_force_n: 0.0,
            left_paper: false,
            last_normal_force_n: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &EraseParams {
        &self.params
    }

    /// Radius of the pencil line about the yaw axis \[m\].
    pub fn line_radius_m(&self) -> f64 {
        self.line_radius_m
    }

    /// Whether `(x, y)` lies on the paper plate.
    pub fn on_plate(&self, x_m: f64, y_m: f64) -> bool {
        let [hx, hy] = self.params.plate_half_size_m;
        (x_m - self.plate_center_m[0]).abs() <= hx && (y_m - self.plate_center_m[1]).abs() <= hy
    }

    /// Height of the surface under `(x, y)`: the paper on the plate, else the desk.
    pub fn surface_height_m(&self, x_m: f64, y_m: f64) -> f64 {
        if self.on_plate(x_m, y_m) {
            self.params.paper_height_m
        } else {
            0.0
        }
    }

    /// Normal force of the last tick \[N\].
    pub fn normal_force_n(&self) -> f64 {
        self.last_normal_force_n
    }

    /// Erased fraction of the working area [-].
    pub fn erased_fraction(&self) -> f64 {
        let (erased, total) =
            self.cells
                .iter()
                .filter(|c| c.in_working_area)
                .fold((0usize, 0usize), |(e, t), c| {
                    (
                        e + usize::from(c.graphite < self.params.wear.erased_below),
                        t + 1,
                    )
                });
        if total == 0 {
            0.0
        } else {
            erased as f64 / total as f64
        }
    }

    /// How much of the working area's graphite has been removed [-]: 0 for a fresh
    /// line, 1 once it is gone — how pale the line looks, as a person sees it.
    pub fn faded_fraction(&self) -> f64 {
        let cells = self.working_area_cells();
        if cells == 0 {
            0.0
        } else {
            1.0 - self.working_area_graphite() / cells as f64
        }
    }

    /// Graphite left in the working area, summed over its cells [cell units].
    pub fn working_area_graphite(&self) -> f64 {
        self.cells
            .iter()
            .filter(|c| c.in_working_area)
            .map(|c| c.graphite)
            .sum()
    }

    /// Number of cells in the working area.
    pub fn working_area_cells(&self) -> usize {
        self.cells.iter().filter(|c| c.in_working_area).count()
    }

    /// The line's cells as `(x, y, graphite, in_working_area)` (for plots and recordings).
    pub fn cells(&self) -> impl Iterator<Item = (f64, f64, f64, bool)> + '_ {
        self.cells
            .iter()
            .map(|c| (c.x_m, c.y_m, c.graphite, c.in_working_area))
    }

    /// The trial's metrics so far.
    pub fn metrics(&self) -> EraseMetrics {
        let erased_fraction = self.erased_fraction();
        EraseMetrics {
            erased_fraction,
            left_work_area: self.left_paper,
            peak_normal_force_n: self.peak_force_n,
            mean_normal_force_n: if self.contact_ticks > 0 {
                self.force_sum_n / self.contact_ticks as f64
            } else {
                0.0
            },
            contact_fraction: if self.ticks > 0 {
                self.contact_ticks as f64 / self.ticks as f64
            } else {
                0.0
            },
            success: erased_fraction > self.params.working_area.success_erased_fraction
                && !self.left_paper,
        }
    }

    /// Wears the cells under the footprint centred at `(x, y)`, oriented by `yaw`.
    fn wear(&mut self, x_m: f64, y_m: f64, yaw_rad: f64, pressure_pa: f64, slide_m: f64) {
        let w = &self.params.wear;
        let removal =
            w.coefficient_per_pa_m * (pressure_pa - w.threshold_pressure_pa).max(0.0) * slide_m;
        if removal <= 0.0 {
            return;
        }
        let [a, b] = self.params.footprint_m;
        let (s, c) = yaw_rad.sin_cos();
        let reach = 0.5 * a.hypot(b);
        let cell = self.params.line.cell_m;
        let ix0 = ((x_m - reach - self.grid_origin_m[0]) / cell)
            .floor()
            .max(0.0) as usize;
        let iy0 = ((y_m - reach - self.grid_origin_m[1]) / cell)
            .floor()
            .max(0.0) as usize;
        let ix1 = (((x_m + reach - self.grid_origin_m[0]) / cell)
            .ceil()
            .max(0.0) as usize)
            .min(self.grid_dims[0]);
        let iy1 = (((y_m + reach - self.grid_origin_m[1]) / cell)
            .ceil()
            .max(0.0) as usize)
            .min(self.grid_dims[1]);
        for iy in iy0..iy1 {
            for ix in ix0..ix1 {
                let k = self.lookup[iy * self.grid_dims[0] + ix];
                if k == 0 {
                    continue;
                }
                let cell = &mut self.cells[k as usize - 1];
                let (dx, dy) = (cell.x_m - x_m, cell.y_m - y_m);
                let radial = dx * c + dy * s;
                let tangential = -dx * s + dy * c;
                if radial.abs() <= 0.5 * a && tangential.abs() <= 0.5 * b {
                    cell.graphite = (cell.graphite - removal).max(0.0);
                }
            }
        }
    }
}

impl Environment for Eraser {
    fn tool_force_n(&mut self, tool: &ToolState, dt_s: f64) -> [f64; 3] {
        let [x, y, z] = tool.position_m;
        let [vx, vy, vz] = tool.velocity_m_s;
        self.ticks += 1;
        if !self.on_plate(x, y) {
            self.left_paper = true;
        }
        let depth = self.surface_height_m(x, y) - z;
        let normal = self.params.contact.normal_force_n(depth, -vz);
        self.last_depth_m = depth;
        self.last_normal_force_n = normal;
        if normal <= 0.0 {
            return [0.0; 3];
        }
        self.contact_ticks += 1;
        self.force_sum_n += normal;
        self.peak_force_n = self.peak_force_n.max(normal);
        let [fx, fy] = self.params.friction.force_n([vx, vy], normal);
        if self.on_plate(x, y) {
            let area = self.params.footprint_m[0] * self.params.footprint_m[1];
            self.wear(x, y, tool.yaw_rad, normal / area, vx.hypot(vy) * dt_s);
        }
        [fx, fy, normal]
    }
}
