//! The viewer layout a recording carries (a Rerun blueprint): per part of a run, the
//! 3-D scene large on the left with the run's configuration and result below it, and
//! on the right the time series grouped by quantity — joint angles, torques and
//! velocities, each arm in its own view with the slave's command beside its response —
//! and the task's own series (frequency, erased fraction, forces, …) in tabs.
//!
//! The recorders register what they log as they start ([`Layout::show`]); the layout
//! is sent when the recording is finished, so it names exactly the parts the run had.

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};

/// A group of time series shown in one view: its title and the entities it holds,
/// relative to the part's prefix (e.g. `plots/erased_fraction`).
pub type SeriesView = (&'static str, &'static [&'static str]);

/// One part of a run (a teleoperation phase, a demonstration episode, …): the
/// entities under `prefix`.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Part {
    prefix: String,
    scene: bool,
    task: Vec<SeriesView>,
}

/// What a recording shows, collected while it is written.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Layout {
    parts: Vec<Part>,
    bode: bool,
}

/// The joint series every part has, as (title, entities): one view per arm and
/// quantity, the slave's command beside its response.
const JOINT_VIEWS: [[SeriesView; 2]; 2] = [
    [
        ("master θ [rad]", &["plots/master/theta_rad"]),
        (
            "slave θ and its command [rad]",
            &["plots/slave/theta_rad", "plots/slave/theta_cmd_rad"],
        ),
    ],
    [
        ("master τ [N·m]", &["plots/master/tau_nm"]),
        (
            "slave τ and its command [N·m]",
            &["plots/slave/tau_nm", "plots/slave/tau_cmd_nm"],
        ),
    ],
];
const VELOCITY_VIEW: SeriesView = (
    "ω of both arms [rad/s]",
    &["plots/master/omega_rad_s", "plots/slave/omega_rad_s"],
);

impl Layout {
    /// Registers the part under `prefix` (`""` for a run of one part): with the 3-D
    /// scene if `scene`, and the task's series `task` (added to what it had). Returns
    /// whether the part is new.
    pub fn show(&mut self, prefix: &str, scene: bool, task: &[SeriesView]) -> bool {
        let new = !self.parts.iter().any(|p| p.prefix == prefix);
        let part = match self.parts.iter_mut().find(|p| p.prefix == prefix) {
            Some(p) => p,
            None => {
                self.parts.push(Part {
                    prefix: prefix.to_owned(),
                    scene: false,
                    task: Vec::new(),
                });
                self.parts.last_mut().expect("just pushed")
            }
        };
        part.scene |= scene;
        for view in task {
            if !part.task.contains(view) {
                part.task.push(*view);
            }
        }
        new
    }

    /// Registers the Bode measurement (`bode/` on the `freq_index` timeline).
    pub fn show_bode(&mut self) {
        self.bode = true;
    }

    /// The plan of every part, entity paths absolute, in layout order: what
    /// [`Layout::blueprint`] lays out.
    fn plan(&self) -> Vec<PartPlan> {
        self.parts
            .iter()
            .map(|part| {
                let abs = |(title, entities): &SeriesView| View {
                    title: (*title).to_owned(),
                    entities: entities
                        .iter()
                        .map(|e| format!("/{}{e}", part.prefix))
                        .collect(),
                };
                let mut rows: Vec<Vec<View>> = JOINT_VIEWS
                    .iter()
                    .map(|pair| pair.iter().map(abs).collect())
                    .collect();
                rows.push(vec![abs(&VELOCITY_VIEW)]);
                PartPlan {
                    name: if part.prefix.is_empty() {
                        "run".to_owned()
                    } else {
                        part.prefix.trim_end_matches('/').to_owned()
                    },
                    scene: part.scene.then(|| format!("/{}world", part.prefix)),
                    rows,
                    task: part.task.iter().map(abs).collect(),
                }
            })
            .collect()
    }

    /// The blueprint: one tab per part (a single part fills the window), the run's
    /// documents beside them.
    pub fn blueprint(&self) -> Blueprint {
        let mut tabs: Vec<ContainerLike> = self.plan().iter().map(part_layout).collect();
        if self.bode {
            let bode = TimeSeriesView::new("Bode: gain [dB], phase [°], frequency [Hz]")
                .with_contents(["/bode/**"]);
            tabs.push(
                Horizontal::new([bode.into(), docs()])
                    .with_column_shares([3.0, 1.0])
                    .with_name("Bode")
                    .into(),
            );
        }
        let root: ContainerLike = match tabs.len() {
            0 => docs(),
            1 => tabs.pop().expect("one"),
            _ => Tabs::new(tabs).into(),
        };
        // the views large: the side panels folded, the time panel a slider on the
        // simulated clock that follows the data, so a finished run opens at its end
        Blueprint::new(root)
            .with_auto_layout(false)
            .with_auto_views(false)
            .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
            .with_time_panel(
                TimePanel::new()
                    .with_state(PanelState::Collapsed)
                    .with_timeline(if self.parts.is_empty() && self.bode {
                        "freq_index"
                    } else {
                        "sim_time"
                    })
                    .with_play_state(PlayState::Following),
            )
    }

    /// Sends the blueprint to `rec`, active and the default for this application.
    pub fn send(&self, rec: &rerun::RecordingStream) -> anyhow::Result<()> {
        self.blueprint().send(
            rec,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )?;
        Ok(())
    }
}

/// A time-series view: its title and the entities it shows.
#[derive(Debug, Clone, PartialEq, Eq)]
struct View {
    title: String,
    entities: Vec<String>,
}

/// How one part is laid out: its tab's name, the 3-D scene's origin (if it has a
/// scene), the joint views row by row, the task's views (tabs in the last row).
#[derive(Debug, Clone, PartialEq, Eq)]
struct PartPlan {
    name: String,
    scene: Option<String>,
    rows: Vec<Vec<View>>,
    task: Vec<View>,
}

/// The run's configuration and result documents, as tabs.
fn docs() -> ContainerLike {
    Tabs::new([
        TextDocumentView::new("configuration")
            .with_origin("/run/config")
            .into(),
        TextDocumentView::new("result")
            .with_origin("/run/result")
            .into(),
    ])
    .into()
}

fn series(view: &View) -> ContainerLike {
    TimeSeriesView::new(view.title.clone())
        .with_contents(view.entities.clone())
        .into()
}

fn part_layout(plan: &PartPlan) -> ContainerLike {
    let n = plan.rows.len();
    let rows: Vec<ContainerLike> = plan
        .rows
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let mut views: Vec<ContainerLike> = row.iter().map(series).collect();
            // the last row ends with the task's views, as tabs
            if i + 1 == n && !plan.task.is_empty() {
                views.push(Tabs::new(plan.task.iter().map(series)).into());
            }
            Horizontal::new(views).into()
        })
        .collect();
    let plots: ContainerLike = Vertical::new(rows).into();
    let (left, shares) = match &plan.scene {
        Some(origin) => {
            let scene = Spatial3DView::new("scene").with_origin(origin.as_str());
            let left: ContainerLike = Vertical::new([scene.into(), docs()])
                .with_row_shares([3.0, 1.0])
                .into();
            (left, [1.2, 1.0])
        }
        None => (docs(), [1.0, 3.0]),
    };
    Horizontal::new([left, plots])
        .with_column_shares(shares)
        .with_name(plan.name.clone())
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_gets_its_scene_its_joints_by_quantity_and_its_task_series() {
        let mut layout = Layout::default();
        layout.show("free/", true, &[]);
        layout.show("wall/", false, &[("force [N]", &["plots/force_n"])]);
        layout.show("free/", false, &[("press [N]", &["plots/press_n"])]);
        let plan = layout.plan();
        assert_eq!(plan.len(), 2, "one tab per part, in the order they started");
        let (free, wall) = (&plan[0], &plan[1]);
        assert_eq!(free.name, "free");
        assert_eq!(free.scene.as_deref(), Some("/free/world"));
        assert_eq!(
            wall.scene, None,
            "a part registered without a scene has none"
        );
        assert_eq!(
            free.rows[0][1],
            View {
                title: "slave θ and its command [rad]".into(),
                entities: vec![
                    "/free/plots/slave/theta_rad".into(),
                    "/free/plots/slave/theta_cmd_rad".into()
                ],
            }
        );
        assert_eq!(free.task.len(), 1);
        assert_eq!(free.task[0].entities, ["/free/plots/press_n"]);
        assert_eq!(wall.task[0].entities, ["/wall/plots/force_n"]);
        // every joint series of a part is in exactly one view
        for q in [
            "theta_rad",
            "tau_nm",
            "omega_rad_s",
            "theta_cmd_rad",
            "tau_cmd_nm",
        ] {
            for arm in ["master", "slave"] {
                let e = format!("/wall/plots/{arm}/{q}");
                let n = wall
                    .rows
                    .iter()
                    .flatten()
                    .filter(|v| v.entities.contains(&e))
                    .count();
                let expected = usize::from(arm == "slave" || !q.contains("cmd"));
                assert_eq!(n, expected, "{e}");
            }
        }
        // one part: its layout is the root (no tabs); the blueprint builds either way
        let mut one = Layout::default();
        one.show("", true, &[]);
        assert_eq!(one.plan()[0].name, "run");
        let _ = one.blueprint();
        let _ = layout.blueprint();
    }
}
