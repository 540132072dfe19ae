//! Physics of the contact environments, driven with a kinematic tool (no arm): the
//! tool's state is prescribed, the environment's forces and wear are compared with
//! their closed forms.

use crate::{
    environment::{Environment, ToolState},
    ArmReach, Eraser, Scenario, Slicer,
};

fn erase_params() -> crate::EraseParams {
    match Scenario::load(&crate::assets_dir().join("../scenarios/erase.toml")).expect("erase.toml")
    {
        Scenario::Erase { erase, .. } => erase,
        Scenario::Slice { .. } => unreachable!("erase.toml holds an erase scenario"),
    }
}

fn slice_params() -> crate::SliceParams {
    match Scenario::load(&crate::assets_dir().join("../scenarios/slice.toml")).expect("slice.toml")
    {
        Scenario::Slice { slice, .. } => slice,
        Scenario::Erase { .. } => unreachable!("slice.toml holds a slice scenario"),
    }
}

const REACH: ArmReach = ArmReach {
    shoulder_height_m: 0.14,
    upper_arm_m: 0.134,
    tool_m: 0.153,
};

#[test]
fn friction_coefficient_follows_the_stribeck_curve() {
    let f = erase_params().friction;
    // at rest: static; well above v_S: Coulomb plus the viscous rise
    approx::assert_relative_eq!(
        f.coefficient(0.0),
        f.static_coefficient,
        max_relative = 1e-12
    );
    let v = 0.5;
    let expected = f.coulomb_coefficient + f.viscous_coefficient_s_m * v;
    approx::assert_relative_eq!(f.coefficient(v), expected, max_relative = 1e-6);
    // the curve dips: its minimum lies above the Stribeck velocity, and both slower and
    // much faster sliding meet more friction
    let (vmin, mu_min) = (1..3000)
        .map(|i| i as f64 * 0.001)
        .map(|v| (v, f.coefficient(v)))
        .fold((0.0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a });
    assert!(
        vmin > f.stribeck_velocity_m_s && vmin < 1.0,
        "μ is smallest at {vmin} m/s"
    );
    assert!(
        f.coefficient(0.01) > mu_min + 0.3 && f.coefficient(2.0) > mu_min,
        "μ(v) must dip"
    );
}

#[test]
fn a_block_dragged_at_constant_speed_sees_mu_v_times_the_normal_force() {
    let p = erase_params();
    let mut eraser = Eraser::new(p.clone(), REACH).expect("layout");
    let r = eraser.line_radius_m();
    // pressed 0.05 mm into the paper, dragged along y at 0.2 m/s
    let depth = 5e-5;
    let v = 0.2;
    let mut y = -0.03;
    for _ in 0..100 {
        let tool = ToolState {
            position_m: [r, y, p.paper_height_m - depth],
            velocity_m_s: [0.0, v, 0.0],
            yaw_rad: 0.0,
        };
        let f = eraser.tool_force_n(&tool, 1e-3);
        let normal = p.contact.stiffness_n_m * depth;
        approx::assert_relative_eq!(f[2], normal, max_relative = 1e-9);
        let expected = -p.friction.coefficient(v)
            * normal
            * (v / p.friction.regularisation_velocity_m_s).tanh();
        approx::assert_relative_eq!(f[1], expected, max_relative = 1e-9);
        assert_eq!(f[0], 0.0);
        y += v * 1e-3;
    }
}

#[test]
fn a_stroke_removes_what_the_wear_law_predicts() {
    // One pass of the footprint over a cell with pressure p and tangential footprint
    // length b slides it a distance b under the eraser: Δg = k·(p − p_th)·b.
    let p = erase_params();
    let mut eraser = Eraser::new(p.clone(), REACH).expect("layout");
    let r = eraser.line_radius_m();
    let depth = 2.5e-5; // 0.5 N
    let normal = p.contact.stiffness_n_m * depth;
    let pressure = normal / (p.footprint_m[0] * p.footprint_m[1]);
    let expected_per_pass =
        p.wear.coefficient_per_pa_m * (pressure - p.wear.threshold_pressure_pa) * p.footprint_m[1];
    assert!(
        expected_per_pass > 0.05 && expected_per_pass < 0.5,
        "{expected_per_pass}"
    );
    let before = eraser.working_area_graphite();
    let cells = eraser.working_area_cells() as f64;
    // sweep along the arc θ1 ∈ [−0.3, 0.3] rad at 0.1 m/s, the footprint turning with yaw
    let (speed, dt) = (0.1, 1e-3);
    let mut yaw: f64 = -0.3;
    while yaw < 0.3 {
        let (s, c) = yaw.sin_cos();
        let tool = ToolState {
            position_m: [r * c, r * s, p.paper_height_m - depth],
            velocity_m_s: [-speed * s, speed * c, 0.0],
            yaw_rad: yaw,
        };
        eraser.tool_force_n(&tool, dt);
        yaw += speed * dt / r;
    }
    let removed_per_cell = (before - eraser.working_area_graphite()) / cells;
    let rel = removed_per_cell / expected_per_pass - 1.0;
    assert!(
        rel.abs() < 0.05,
        "removed {removed_per_cell:.4} per cell, wear law {expected_per_pass:.4} ({:+.1} %)",
        100.0 * rel
    );
    // what a person sees: the line has paled by that amount, though no cell is yet
    // below the success rule's threshold
    assert!(eraser.erased_fraction() == 0.0);
    approx::assert_relative_eq!(
        eraser.faded_fraction(),
        removed_per_cell,
        max_relative = 1e-9
    );
    // below the threshold pressure nothing goes
    let mut light = Eraser::new(p.clone(), REACH).expect("layout");
    let light_depth = 0.5 * p.wear.threshold_pressure_pa * p.footprint_m[0] * p.footprint_m[1]
        / p.contact.stiffness_n_m;
    for k in 0..200 {
        let y = -0.01 + k as f64 * 1e-4;
        light.tool_force_n(
            &ToolState {
                position_m: [r, y, p.paper_height_m - light_depth],
                velocity_m_s: [0.0, 0.1, 0.0],
                yaw_rad: 0.0,
            },
            dt,
        );
    }
    approx::assert_relative_eq!(light.working_area_graphite(), cells, max_relative = 1e-12);
    assert_eq!(light.faded_fraction(), 0.0);
}

#[test]
fn leaving_the_plate_is_flagged_and_the_tool_drops_to_the_desk() {
    let p = erase_params();
    let mut eraser = Eraser::new(p.clone(), REACH).expect("layout");
    let r = eraser.line_radius_m();
    let off = p.plate_half_size_m[1] + 0.01;
    let f = eraser.tool_force_n(
        &ToolState {
            position_m: [r, off, p.paper_height_m - 1e-4],
            ..Default::default()
        },
        1e-3,
    );
    assert_eq!(f, [0.0; 3], "no paper under the eraser beyond the plate");
    assert!(eraser.metrics().left_work_area);
    let f = eraser.tool_force_n(
        &ToolState {
            position_m: [r, off, -1e-4],
            ..Default::default()
        },
        1e-3,
    );
    assert!(f[2] > 0.0, "the desk is there");
}

#[test]
fn the_blade_needs_the_fracture_force_and_the_cut_takes_the_fracture_energy() {
    let p = slice_params();
    let mut slicer = Slicer::new(p.clone(), REACH).expect("layout");
    let r = p.cucumber_radius_m;
    approx::assert_relative_eq!(
        slicer.critical_force_n(r),
        p.fracture_energy_j_m2 * 2.0 * r,
        max_relative = 1e-12
    );
    assert_eq!(slicer.critical_force_n(0.0), 0.0);
    // Push the cucumber across the blade at constant speed, pressed on the surface:
    // the work against the blade is G_c·π·r² (the new surface), and one slice results.
    let depth = 5e-5;
    let (v, dt) = (0.05, 1e-4);
    let mut y = p.blade_y_m - r - 0.005;
    let mut work = 0.0;
    while y < p.blade_y_m + r + 0.005 {
        slicer.tool_force_n(&cucumber_at(&p, y, -depth, v), dt);
        work += slicer.blade_force_n() * v * dt;
        y += v * dt;
    }
    let m = slicer.metrics();
    assert_eq!((m.slices, m.stalls), (1, 0));
    let energy = p.fracture_energy_j_m2 * std::f64::consts::PI * r * r;
    // the elastic indentation stored at the end of the cut is not fracture work
    assert!(
        (work / energy - 1.0).abs() < 0.05,
        "work {work:.4} J vs G_c·π·r² = {energy:.4} J"
    );
}

#[test]
fn a_push_weaker_than_the_fracture_force_stalls_and_is_counted_when_it_retreats() {
    let p = slice_params();
    let mut slicer = Slicer::new(p.clone(), REACH).expect("layout");
    let r = p.cucumber_radius_m;
    let depth = 5e-5;
    // creep into the blade until the elastic force balances a 0.5 N push (< 2·G_c·r)
    let push = 0.5;
    let mut y = p.blade_y_m - r - 0.002;
    for _ in 0..20000 {
        slicer.tool_force_n(&cucumber_at(&p, y, -depth, 0.01), 1e-4);
        if slicer.blade_force_n() >= push {
            break;
        }
        y += 1e-6;
    }
    assert!(slicer.blade_force_n() >= push, "the blade holds the push");
    // retreat
    for _ in 0..100 {
        y -= 1e-4;
        slicer.tool_force_n(&cucumber_at(&p, y, -depth, -0.1), 1e-3);
    }
    let m = slicer.metrics();
    assert_eq!((m.slices, m.stalls), (0, 1));
    assert!(!m.success);
}

/// The cucumber at `y` along the stroke, its end `lift_m` above the runway (negative:
/// pressed into it), moving at `vy_m_s`.
fn cucumber_at(p: &crate::SliceParams, y: f64, lift_m: f64, vy_m_s: f64) -> ToolState {
    ToolState {
        position_m: [0.236, y, p.surface_height_m + lift_m],
        velocity_m_s: [0.0, vy_m_s, 0.0],
        yaw_rad: 0.0,
    }
}

#[test]
fn a_retreat_leaves_the_kerf_and_the_next_pass_cuts_on_from_it() {
    let p = slice_params();
    let mut slicer = Slicer::new(p.clone(), REACH).expect("layout");
    let r = p.cucumber_radius_m;
    let (v, dt) = (0.05, 1e-4);
    // first pass: into the blade up to 6 mm of engagement, then back out
    let mut y = p.blade_y_m - r - 0.002;
    let mut work = 0.0;
    while y + r - p.blade_y_m < 0.006 {
        slicer.tool_force_n(&cucumber_at(&p, y, -5e-5, v), dt);
        work += slicer.blade_force_n() * v * dt;
        y += v * dt;
    }
    // on the way back the flesh's indentation unloads, and then the blade is free
    let mut last = f64::INFINITY;
    while y + r > p.blade_y_m - 0.002 {
        slicer.tool_force_n(&cucumber_at(&p, y, -5e-5, -v), dt);
        assert!(
            slicer.blade_force_n() <= last,
            "the blade unloads on the way back"
        );
        last = slicer.blade_force_n();
        y -= v * dt;
    }
    assert_eq!(last, 0.0);
    assert_eq!(
        (slicer.metrics().slices, slicer.metrics().stalls),
        (0, 1),
        "one unfinished cut"
    );
    // second pass: nothing to cut until the kerf's end, then on through the cucumber
    let mut free_until = None;
    while y < p.blade_y_m + r + 0.005 {
        slicer.tool_force_n(&cucumber_at(&p, y, -5e-5, v), dt);
        let f = slicer.blade_force_n();
        if f > 0.0 && free_until.is_none() {
            free_until = Some(y + r - p.blade_y_m);
        }
        work += f * v * dt;
        y += v * dt;
    }
    let m = slicer.metrics();
    assert_eq!((m.slices, m.stalls), (1, 1));
    let kerf = free_until.expect("the blade met the flesh again");
    assert!(
        kerf > 0.005 && kerf < 0.0061,
        "the second pass met the flesh {kerf} m in"
    );
    // two passes, one new surface: the work is still G_c·π·r² (plus the elastic
    // indentation of the first pass, given back on the retreat, not counted here)
    let energy = p.fracture_energy_j_m2 * std::f64::consts::PI * r * r;
    assert!(
        (work / energy - 1.0).abs() < 0.08,
        "work {work:.4} J vs G_c·π·r² = {energy:.4} J"
    );
}

#[test]
fn the_blade_cuts_under_its_edge_and_not_above_it() {
    let p = slice_params();
    let r = p.cucumber_radius_m;
    let t = p.slice_thickness_m;
    // a pass at constant lift: the slices and stalls it leaves
    let pass = |lift_m: f64| {
        let mut slicer = Slicer::new(p.clone(), REACH).expect("layout");
        let (v, dt) = (0.05, 1e-4);
        let mut y = p.blade_y_m - r - 0.002;
        let mut peak = 0.0_f64;
        while y < p.blade_y_m + r + 0.005 {
            slicer.tool_force_n(&cucumber_at(&p, y, lift_m, v), dt);
            peak = peak.max(slicer.blade_force_n());
            y += v * dt;
        }
        (slicer.metrics().slices, peak)
    };
    // lifted off the runway by half a slice, the cucumber still meets the edge
    let (slices, peak) = pass(0.5 * t);
    assert_eq!(slices, 1);
    assert!(
        peak > 0.5 * p.fracture_energy_j_m2 * 2.0 * r,
        "peak {peak} N"
    );
    // above the edge it passes over the blade
    assert_eq!(pass(1.5 * t), (0, 0.0));
    // mid-cut, a lift above the edge abandons the slice
    let mut slicer = Slicer::new(p.clone(), REACH).expect("layout");
    let mut y = p.blade_y_m - r - 0.002;
    while y + r - p.blade_y_m < 0.006 {
        slicer.tool_force_n(&cucumber_at(&p, y, -5e-5, 0.05), 1e-4);
        y += 0.05 * 1e-4;
    }
    slicer.tool_force_n(&cucumber_at(&p, y, 0.5 * t, 0.05), 1e-4);
    assert!(slicer.blade_force_n() > 0.0, "still under the edge");
    slicer.tool_force_n(&cucumber_at(&p, y, 1.5 * t, 0.05), 1e-4);
    assert_eq!(slicer.blade_force_n(), 0.0);
    assert_eq!((slicer.metrics().slices, slicer.metrics().stalls), (0, 1));
}

#[test]
fn slow_strokes_meet_more_friction_than_medium_ones() {
    // The tool swept along the line's arc at the stroke amplitude (0.25 rad) and a 0.5 N
    // press, at the slowest and a medium demonstration frequency. The RMS friction force
    // over a cycle is larger at 0.61 Hz than at 1.22 Hz: the Stribeck dip. (What the
    // fastest strokes need on top is inertia, J·A·ω², not friction.)
    let p = erase_params();
    let rms_friction = |freq_hz: f64| {
        let mut eraser = Eraser::new(p.clone(), REACH).expect("layout");
        let r = eraser.line_radius_m();
        let depth = 0.5 / p.contact.stiffness_n_m;
        let (w, amp, dt) = (std::f64::consts::TAU * freq_hz, 0.25, 1e-4);
        let n = (1.0 / freq_hz / dt) as usize;
        let mut sum = 0.0;
        for k in 0..n {
            let t = k as f64 * dt;
            let yaw = amp * (w * t).sin();
            let yaw_rate = amp * w * (w * t).cos();
            let (s, c) = yaw.sin_cos();
            let tool = ToolState {
                position_m: [r * c, r * s, p.paper_height_m - depth],
                velocity_m_s: [-r * yaw_rate * s, r * yaw_rate * c, 0.0],
                yaw_rad: yaw,
            };
            let f = eraser.tool_force_n(&tool, dt);
            sum += f[0] * f[0] + f[1] * f[1];
        }
        (sum / n as f64).sqrt()
    };
    let (slow, medium) = (rms_friction(0.61), rms_friction(1.22));
    assert!(
        slow > 1.05 * medium,
        "RMS friction {slow:.3} N at 0.61 Hz vs {medium:.3} N at 1.22 Hz"
    );
}

#[test]
fn a_line_placed_at_one_height_stays_above_the_same_point_of_the_desk() {
    let at = |height_m: f64, placed: Option<f64>| {
        let mut p = erase_params();
        p.paper_height_m = height_m;
        p.line.placed_at_height_m = placed;
        Eraser::new(p, REACH).expect("layout").line_radius_m()
    };
    // following the paper: the nominal posture's contact radius, which grows with the
    // height (the forearm swings out to meet a higher paper)
    let (low, mid, high) = (at(0.035, None), at(0.056, None), at(0.076, None));
    assert!(low < mid && mid < high, "{low} {mid} {high}");
    assert!(high - low > 0.02, "the radius moves {} m", high - low);
    // placed: the same radius at every height, the one the nominal posture meets at
    // the placement height
    for h in [0.035, 0.047, 0.056, 0.069, 0.076] {
        assert_eq!(at(h, Some(0.056)), mid, "at {h} m");
    }
    // validated like a paper height
    let mut s =
        Scenario::load(&crate::assets_dir().join("../scenarios/erase.toml")).expect("scenario");
    if let Scenario::Erase { erase, .. } = &mut s {
        erase.line.placed_at_height_m = Some(0.5);
    }
    let err = s.validate().expect_err("0.5 m is no paper height");
    assert!(
        err.to_string().contains("erase.line.placed_at_height_m"),
        "{err}"
    );
}
