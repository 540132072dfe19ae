//! A cucumber on the slave's tool, pushed across a slicer's blade.
//!
//! The slicer is a flat surface at a fixed height with a blade edge across the stroke
//! (a line of constant `y` in the arm's base frame) that cuts when the cucumber moves
//! towards `+y` (a mandoline cuts one way). The cucumber is a cylinder of radius `r`
//! standing on its cut end. While its cross-section crosses the edge, the blade is in
//! contact along the chord `c(u) = 2·√(r² − (r − u)²)` at cut depth `u ∈ [0, 2r]`, and
//! fracture needs the force `F_c(u) = G_c·c(u)` (fracture energy per new area × the
//! new area per unit advance). The blade indents the flesh elastically (stiffness
//! `k_b`) until that force is reached, then the cut front advances so the force stays at
//! `F_c`: a weak, slow stroke stalls against the blade, and a stroke arriving with enough
//! momentum (kinetic energy against `∫F_c du = G_c·π·r²`) cuts through.
//!
//! The edge stands a slice's thickness above the runway the cucumber slides on (the
//! slice passes under it), so the blade cuts while the cucumber's end is below the
//! edge, pressed on the runway or lifted by less than a slice; lifted higher, it passes
//! over. A stroke that stops or turns back in the flesh leaves its kerf: the cut is
//! counted as stalled, and the next pass meets the flesh where the kerf ends and cuts
//! on from there.

use serde::{Deserialize, Serialize};

use crate::environment::{Environment, PenaltyContact, StribeckFriction, ToolState};
use crate::error::EnvironmentError;

/// Everything that defines the slicing environment (scenario section `[slice]`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SliceParams {
    /// Slicer surface above the desk \[m\].
    pub surface_height_m: f64,
    /// Tangential position of the blade edge in the arm's base frame \[m\].
    pub blade_y_m: f64,
    /// Half size of the slicer surface \[m\]: radial, tangential (centred under the stroke).
    pub surface_half_size_m: [f64; 2],
    /// Upper-arm elevation of the nominal posture \[rad\]: places the surface under the stroke.
    pub nominal_shoulder_rad: f64,
    /// Cucumber radius \[m\].
    pub cucumber_radius_m: f64,
    /// Cucumber end beyond the stylus gimbal, along the forearm \[m\].
    pub cucumber_length_m: f64,
    /// Slice thickness \[m\]: the cucumber shortens by this much per slice.
    pub slice_thickness_m: f64,
    /// Fracture energy of cucumber flesh under a sharp blade `G_c` [J/m²].
    pub fracture_energy_j_m2: f64,
    /// Elastic stiffness of the flesh against the blade edge `k_b` [N/m].
    pub blade_stiffness_n_m: f64,
    /// Damping of the flesh against the blade [N·s/m].
    pub blade_damping_n_s_m: f64,
    /// Cucumber end on the slicer surface.
    pub contact: PenaltyContact,
    /// Wet cucumber on the slicer's plastic.
    pub friction: StribeckFriction,
    /// Success rule.
    pub success: SliceSuccessParams,
}

/// "Continuous slicing over the trial".
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SliceSuccessParams {
    /// At least this many slices per 10 s of trial [-].
    pub min_slices_per_10_s: f64,
    /// At most this fraction of the cuts started may stall [-].
    pub max_stall_fraction: f64,
}

/// What a trial sliced.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SliceMetrics {
    /// Slices completed.
    pub slices: u32,
    /// Cuts that started and were abandoned (the stroke stopped or reversed in the cucumber).
    pub stalls: u32,
    /// Peak force on the blade \[N\].
    pub peak_blade_force_n: f64,
    /// Peak normal force on the slicer surface \[N\].
    pub peak_normal_force_n: f64,
    /// Continuous slicing: enough slices and few stalls.
    pub success: bool,
}

/// A cut starts only if the cucumber meets the edge sliding along the surface: its
/// leading edge at most this far past the edge when it first touches \[m\]. (One tick at
/// 1 m/s moves 1 mm.)
const ENTRY_WINDOW_M: f64 = 0.003;

/// Where the cucumber is relative to the blade.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BladePhase {
    /// On the start side (−y) of the edge.
    Before,
    /// The edge is inside the cucumber's cross-section.
    Cutting,
    /// Beyond the edge after a slice (or lifted over it); returning passes freely.
    Past,
}

/// The slicing environment.
#[derive(Debug, Clone)]
pub struct Slicer {
    params: SliceParams,
    surface_center_m: [f64; 2],
    /// Cut depth `u` of the current slice \[m\]; 0 when not cutting.
    cut_depth_m: f64,
    /// Where the cucumber is relative to the blade.
    phase: BladePhase,
    /// The cucumber has been shortened by this much \[m\].
    consumed_m: f64,
    slices: u32,
    stalls: u32,
    peak_blade_n: f64,
    peak_normal_n: f64,
    blade_force_n: f64,
    elapsed_s: f64,
}

impl Slicer {
    /// Places the slicer under the nominal contact radius of an arm of `reach`.
    pub fn new(
        params: SliceParams,
        reach: crate::eraser::ArmReach,
    ) -> Result<Self, EnvironmentError> {
        let radius = reach
            .contact_radius_m(params.nominal_shoulder_rad, params.surface_height_m)
            .ok_or(EnvironmentError::SlicerOutOfReach {
                height_m: params.surface_height_m,
            })?;
        Ok(Self {
            params,
            surface_center_m: [radius, 0.0],
            cut_depth_m: 0.0,
            phase: BladePhase::Before,
            consumed_m: 0.0,
            slices: 0,
            stalls: 0,
            peak_blade_n: 0.0,
            peak_normal_n: 0.0,
            blade_force_n: 0.0,
            elapsed_s: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SliceParams {
        &self.params
    }

    /// Force the blade exerts on the cucumber this tick \[N\] (along −y).
    pub fn blade_force_n(&self) -> f64 {
        self.blade_force_n
    }

    /// Critical cutting force at cut depth `u` \[N\]: `G_c·c(u)`.
    pub fn critical_force_n(&self, cut_depth_m: f64) -> f64 {
        let r = self.params.cucumber_radius_m;
        let u = cut_depth_m.clamp(0.0, 2.0 * r);
        self.params.fracture_energy_j_m2 * 2.0 * (r * r - (r - u) * (r - u)).max(0.0).sqrt()
    }

    /// The trial's metrics so far.
    pub fn metrics(&self) -> SliceMetrics {
        let s = &self.params.success;
        let started = self.slices + self.stalls;
        let stall_fraction = if started > 0 {
            f64::from(self.stalls) / f64::from(started)
        } else {
            1.0
        };
        let needed = s.min_slices_per_10_s * self.elapsed_s / 10.0;
        SliceMetrics {
            slices: self.slices,
            stalls: self.stalls,
            peak_blade_force_n: self.peak_blade_n,
            peak_normal_force_n: self.peak_normal_n,
            success: self.slices > 0
                && f64::from(self.slices) >= needed
                && stall_fraction <= s.max_stall_fraction,
        }
    }

    fn on_surface(&self, x: f64, y: f64) -> bool {
        let [hx, hy] = self.params.surface_half_size_m;
        (x - self.surface_center_m[0]).abs() <= hx && (y - self.surface_center_m[1]).abs() <= hy
    }

    /// Blade interaction; `y`, `vy`: the cucumber's centre and its velocity along the
    /// stroke; `under_edge`: its end is below the blade's edge.
    fn blade(&mut self, y: f64, vy: f64, under_edge: bool) -> f64 {
        let r = self.params.cucumber_radius_m;
        // how far the cucumber's leading edge is past the blade edge
        let engaged = (y + r) - self.params.blade_y_m;
        match self.phase {
            BladePhase::Before => {
                if !under_edge || engaged <= 0.0 {
                    return 0.0;
                }
                if engaged > self.cut_depth_m + ENTRY_WINDOW_M {
                    // set down beyond the edge (it was lifted over it): no cut
                    self.phase = BladePhase::Past;
                    return 0.0;
                }
                // a new cut, or back into the kerf of an unfinished one
                self.phase = BladePhase::Cutting;
            }
            BladePhase::Past => {
                // the return stroke slides back over the blade's back
                if engaged <= 0.0 {
                    self.phase = BladePhase::Before;
                }
                return 0.0;
            }
            BladePhase::Cutting => {}
        }
        if engaged <= 0.0 || !under_edge {
            // retreated out of the blade, or lifted over its edge, with the slice
            // unfinished: the kerf stays in the flesh, and the next pass cuts on from it
            self.stalls += 1;
            self.phase = if engaged <= 0.0 {
                BladePhase::Before
            } else {
                BladePhase::Past
            };
            return 0.0;
        }
        let indentation = engaged - self.cut_depth_m;
        if indentation <= 0.0 {
            return 0.0; // pulled back within its own cut: the blade is free
        }
        let k = self.params.blade_stiffness_n_m;
        let elastic = k * indentation + self.params.blade_damping_n_s_m * vy.max(0.0);
        let critical = self.critical_force_n(self.cut_depth_m + indentation);
        let force = if elastic > critical && vy > 0.0 {
            // fracture: the front advances until the elastic force is the critical one
            self.cut_depth_m = engaged - (critical / k).min(indentation);
            critical
        } else {
            elastic.max(0.0)
        };
        if self.cut_depth_m >= 2.0 * r {
            self.slices += 1;
            self.consumed_m += self.params.slice_thickness_m;
            self.cut_depth_m = 0.0;
            self.phase = BladePhase::Past;
        }
        force
    }
}

impl Environment for Slicer {
    fn tool_force_n(&mut self, tool: &ToolState, dt_s: f64) -> [f64; 3] {
        self.elapsed_s += dt_s;
        let [x, y, z] = tool.position_m;
        let [vx, vy, vz] = tool.velocity_m_s;
        // the cucumber's end sits `consumed` above the tool point once slices are cut
        let end_z = z + self.consumed_m;
        let surface_z = if self.on_surface(x, y) {
            self.params.surface_height_m
        } else {
            0.0
        };
        let depth = surface_z - end_z;
        let normal = self.params.contact.normal_force_n(depth, -vz);
        self.peak_normal_n = self.peak_normal_n.max(normal);
        let [fx, fy] = self.params.friction.force_n([vx, vy], normal);
        // the blade's edge stands a slice's thickness above the runway the cucumber
        // slides on (the slice passes under it): it cuts while the cucumber's end is
        // below the edge, pressed on the runway or lifted by less than that
        let under_edge = self.on_surface(x, y) && depth > -self.params.slice_thickness_m;
        let blade = self.blade(y, vy, under_edge);
        self.blade_force_n = blade;
        self.peak_blade_n = self.peak_blade_n.max(blade);
        [fx, fy - blade, normal]
    }
}
