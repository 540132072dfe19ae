use crate::util::{json, simbench};

#[test]
fn bilateral_control_tracks_in_free_motion_and_balances_action_and_reaction_at_a_wall() {
    let v = json(&simbench(&["teleop", "--json"]));
    let free = &v["free"];
    let excursion = free["master_excursion_rad"][0].as_f64().expect("excursion");
    assert!(
        excursion > 0.1,
        "the hand must really move the master: {excursion} rad"
    );
    for j in 0..3 {
        let e = free["max_tracking_error_rad"][j].as_f64().expect("error");
        assert!(
            e < 0.1 * excursion.max(0.2),
            "joint {}: |θm − θs| up to {e} rad",
            j + 1
        );
    }
    let wall = &v["wall"];
    let force = wall["mean_contact_force_n"].as_f64().expect("force");
    // Statics through the bilateral link: the slave presses with the hand's force.
    assert!(
        (force - 1.0).abs() < 0.05,
        "mean contact force {force} N for a 1 N push"
    );
    let ratio = wall["action_reaction_ratio"].as_f64().expect("ratio");
    assert!(
        ratio < 0.05,
        "max |τm + τs| is {:.1} % of the contact torque",
        100.0 * ratio
    );
    let carried = wall["max_contact_torque_nm"][2].as_f64().expect("τc3");
    assert!(
        carried > 0.05,
        "the push must load the elbow: {carried} N·m"
    );
}
