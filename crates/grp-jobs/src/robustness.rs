//! The robustness suite (`grp eval --suite robustness`): the target controller, a learned pair
//! and the linear behaviour-cloning baseline, from the same initial conditions under a standard
//! grid of disturbances (pushes on the hip, the knee and both, sensor noise, plant scales), every
//! controller meeting the same draws. Writes `robustness.json`, `robustness.md` and a figure of
//! touchdowns lost and imitation gap against push size.

use std::path::{Path, PathBuf};

use grp_core::Grp;
use serde::{Deserialize, Serialize};
use swingleg_sim::{
    DisturbanceConfig, InitialCondition, NoiseConfig, Outcome, PlantScale, PushConfig, Scenario,
};

use crate::baseline::LinearBc;
use crate::jobs::{EvalReport, JobError, evaluate_with, torques_along};
use crate::plot::{LineFigure, Panel, PlotError, Series, line_figure};
use crate::policy::{Guard, LearnedController};

/// A landing this far from the target's (degrees) counts as lost even though it touched down:
/// the leg wound round the hip or landed where no foot should.
pub const FAR_OFF_DEG: f64 = 30.0;

/// One disturbance of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// Short name, e.g. `hip 100 N·m`.
    pub name: String,
    /// `none`, `push_hip`, `push_knee`, `push_both`, `noise` or `plant`.
    pub family: String,
    /// The disturbance (its seed is the suite's).
    pub disturbance: DisturbanceConfig,
}

/// The standard grid: no disturbance; knee pushes of 10–300 N·m, hip pushes of 25–800 N·m and
/// both together (hip 50 + knee 20 up to hip 800 + knee 300), each 20 ms starting in 10–60 % of
/// the swing with a random sign per joint; sensor noise of 1° / 0.1 rad/s; masses × 0.8 and
/// × 1.2, lengths × 0.9 and × 1.1.
pub fn standard_grid(seed: u64) -> Vec<Condition> {
    let push = |family: &str, hip_nm: f64, knee_nm: f64| {
        let name = match family {
            "push_hip" => format!("hip {hip_nm} N·m"),
            "push_knee" => format!("knee {knee_nm} N·m"),
            _ => format!("hip {hip_nm} + knee {knee_nm} N·m"),
        };
        Condition {
            name,
            family: family.into(),
            disturbance: DisturbanceConfig {
                push: PushConfig {
                    hip_nm,
                    knee_nm,
                    ..PushConfig::default()
                },
                seed,
                ..DisturbanceConfig::default()
            },
        }
    };
    let mut grid = vec![Condition {
        name: "none".into(),
        family: "none".into(),
        disturbance: DisturbanceConfig {
            seed,
            ..DisturbanceConfig::default()
        },
    }];
    for k in [10.0, 25.0, 75.0, 150.0, 300.0] {
        grid.push(push("push_knee", 0.0, k));
    }
    for h in [25.0, 100.0, 200.0, 400.0, 800.0] {
        grid.push(push("push_hip", h, 0.0));
    }
    for (h, k) in [(50.0, 20.0), (200.0, 75.0), (400.0, 150.0), (800.0, 300.0)] {
        grid.push(push("push_both", h, k));
    }
    grid.push(Condition {
        name: "noise 1° / 0.1 rad/s".into(),
        family: "noise".into(),
        disturbance: DisturbanceConfig {
            noise: NoiseConfig {
                hip_angle_rad: 1f64.to_radians(),
                knee_angle_rad: 1f64.to_radians(),
                hip_velocity_rad_s: 0.1,
                knee_velocity_rad_s: 0.1,
            },
            seed,
            ..DisturbanceConfig::default()
        },
    });
    for (name, s) in [
        ("masses × 0.8", [0.8, 0.8, 1.0, 1.0]),
        ("masses × 1.2", [1.2, 1.2, 1.0, 1.0]),
        ("lengths × 0.9", [1.0, 1.0, 0.9, 0.9]),
        ("lengths × 1.1", [1.0, 1.0, 1.1, 1.1]),
    ] {
        grid.push(Condition {
            name: name.into(),
            family: "plant".into(),
            disturbance: DisturbanceConfig {
                plant_scale: PlantScale {
                    thigh_mass: s[0],
                    shank_mass: s[1],
                    thigh_length: s[2],
                    shank_length: s[3],
                },
                seed,
                ..DisturbanceConfig::default()
            },
        });
    }
    grid
}

/// One controller under one condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Swings that touched down.
    pub touchdowns: usize,
    /// Swings that timed out.
    pub timeouts: usize,
    /// Swings that diverged.
    pub diverged: usize,
    /// Swings the target landed and this controller did not (or landed more than
    /// [`FAR_OFF_DEG`] from the target's landing).
    pub lost: usize,
    /// Touchdowns more than [`FAR_OFF_DEG`] from the target's.
    pub far_off: usize,
    /// Mean imitation gap over the swings both landed, degrees (`null` without any).
    pub mean_gap_deg: Option<f64>,
    /// Largest such gap, degrees.
    pub max_gap_deg: Option<f64>,
    /// Mean landing error |α_end − α_tgt| over this controller's touchdowns, degrees.
    pub mean_error_deg: Option<f64>,
}

impl Cell {
    fn of(report: &EvalReport) -> Self {
        let mut far_off = 0;
        let mut lost = 0;
        for s in &report.swings {
            let far = s.gap_deg.is_some_and(|g| g > FAR_OFF_DEG);
            far_off += usize::from(far);
            if s.target.outcome == Outcome::Touchdown
                && (s.learned.outcome != Outcome::Touchdown || far)
            {
                lost += 1;
            }
        }
        Cell {
            touchdowns: report.learned.touchdowns,
            timeouts: report.learned.timeouts,
            diverged: report.learned.diverged,
            lost,
            far_off,
            mean_gap_deg: report.imitation.mean_gap_deg,
            max_gap_deg: report.imitation.max_gap_deg,
            mean_error_deg: report.learned.mean_deg,
        }
    }
}

/// One row of the suite: a condition and what each controller did under it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The condition.
    pub condition: Condition,
    /// Touchdowns of the target controller under it.
    pub target_touchdowns: usize,
    /// The learned pair.
    pub grp: Cell,
    /// Linear least-squares behaviour cloning fitted on the same demonstrations.
    pub linear_bc: Cell,
}

/// The content of `robustness.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteReport {
    /// Swings per condition.
    pub swings: usize,
    /// Seed of their initial conditions.
    pub seed: u64,
    /// The learned pair's guard.
    pub guard: Guard,
    /// One row per condition, in grid order.
    pub rows: Vec<Row>,
}

/// Runs `grid` on the initial conditions `ics` (drawn from `seed`): per condition, the target,
/// the pair within `guard` and `bc`, swing i of every controller meeting draw i.
#[allow(clippy::too_many_arguments)]
pub fn run_suite(
    sc: &Scenario,
    hip: &Grp,
    knee: &Grp,
    guard: &Guard,
    bc: &LinearBc,
    grid: &[Condition],
    ics: &[InitialCondition],
    seed: u64,
    mut progress: impl FnMut(usize),
) -> Result<SuiteReport, JobError> {
    let mut rows = Vec::with_capacity(grid.len());
    for (i, c) in grid.iter().enumerate() {
        let sc = sc
            .with_disturbance(c.disturbance.clone())
            .map_err(|source| JobError::Sim {
                stage: format!("robustness condition {:?}", c.name),
                source: Box::new(source),
            })?;
        let (_, grp) = evaluate_with(
            &sc,
            ics,
            || LearnedController::guarded(hip, knee, *guard),
            |s| torques_along(hip, knee, s),
        )?;
        let (_, lin) = evaluate_with(&sc, ics, || bc, |s| bc.torques_along(s))?;
        rows.push(Row {
            condition: c.clone(),
            target_touchdowns: grp.target.touchdowns,
            grp: Cell::of(&grp),
            linear_bc: Cell::of(&lin),
        });
        progress(i + 1);
    }
    Ok(SuiteReport {
        swings: ics.len(),
        seed,
        guard: *guard,
        rows,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.2}"))
}

impl SuiteReport {
    /// The table of `robustness.md`.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "# Robustness suite\n\n{} swings (seed {}) per condition; every controller meets the \
             same pushes and noise. *lost*: swings the target landed and the controller did not, or \
             landed more than {FAR_OFF_DEG}° from the target's landing; *gap*: mean \
             |α_end(controller) − α_end(target)| over the swings both landed.\n\n\
             | condition | target | GRP touchdowns | lost | diverged | gap° | linear BC touchdowns | lost | diverged | gap° |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            self.swings, self.seed
        );
        for r in &self.rows {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.condition.name,
                r.target_touchdowns,
                r.grp.touchdowns,
                r.grp.lost,
                r.grp.diverged,
                opt(r.grp.mean_gap_deg),
                r.linear_bc.touchdowns,
                r.linear_bc.lost,
                r.linear_bc.diverged,
                opt(r.linear_bc.mean_gap_deg),
            ));
        }
        s
    }

    /// The figure `stem.svg` / `stem.png`: touchdowns lost and mean gap against the push size
    /// (the hip push, or the knee push for the knee family), one line per family and controller.
    pub fn figure(&self, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
        let mut lost = Vec::new();
        let mut gap = Vec::new();
        for (family, label) in [
            ("push_knee", "knee push"),
            ("push_hip", "hip push"),
            ("push_both", "hip + knee push"),
        ] {
            let rows: Vec<&Row> = self
                .rows
                .iter()
                .filter(|r| r.condition.family == family)
                .collect();
            let x: Vec<f64> = rows
                .iter()
                .map(|r| {
                    let p = &r.condition.disturbance.push;
                    if family == "push_knee" {
                        p.knee_nm
                    } else {
                        p.hip_nm
                    }
                })
                .collect();
            for (who, cell) in [
                ("GRP", (|r: &Row| r.grp.clone()) as fn(&Row) -> Cell),
                ("linear BC", |r: &Row| r.linear_bc.clone()),
            ] {
                let cells: Vec<Cell> = rows.iter().map(|r| cell(r)).collect();
                let name = format!("{who}, {label}");
                let l = Series::new(
                    name.clone(),
                    x.clone(),
                    cells.iter().map(|c| c.lost as f64).collect(),
                );
                let g = Series::new(
                    name,
                    x.clone(),
                    cells
                        .iter()
                        .map(|c| c.mean_gap_deg.unwrap_or(f64::NAN))
                        .collect(),
                );
                let (l, g) = if who == "GRP" {
                    (l, g)
                } else {
                    (l.dashed(), g.dashed())
                };
                lost.push(l);
                gap.push(g);
            }
        }
        let fig = LineFigure {
            title: format!(
                "Robustness: {} swings per push size, the same draws for every controller",
                self.swings
            ),
            x_label: "push amplitude (N·m; the knee's for knee pushes, else the hip's)".into(),
            panels: vec![
                Panel {
                    title: "touchdowns lost against the target".into(),
                    y_label: "swings".into(),
                    series: lost,
                    y_range: None,
                },
                Panel {
                    title: "mean imitation gap".into(),
                    y_label: "gap (°)".into(),
                    series: gap,
                    y_range: None,
                },
            ],
        };
        line_figure(&fig, stem)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::Demonstrations;

    #[test]
    fn the_grid_covers_pushes_noise_and_plants_and_validates() {
        let sc = Scenario::default();
        let grid = standard_grid(5);
        for c in &grid {
            sc.with_disturbance(c.disturbance.clone()).unwrap();
        }
        let fam = |f: &str| grid.iter().filter(|c| c.family == f).count();
        assert_eq!(
            [
                fam("none"),
                fam("push_knee"),
                fam("push_hip"),
                fam("push_both")
            ],
            [1, 5, 5, 4]
        );
        assert_eq!((fam("noise"), fam("plant")), (1, 4));
    }

    /// A small suite: the target is its own reference (gap 0 on every swing it lands), the
    /// baseline and an untrained pair are scored on the same swings, and nothing diverges
    /// within the guard.
    #[test]
    fn a_small_suite_scores_every_controller_on_the_same_swings() {
        let sc = Scenario::default();
        let demos = Demonstrations::generate(&sc, &sc.training_set()[..4]).unwrap();
        let bc = LinearBc::fit(&demos).unwrap();
        let cfg = grp_core::GrpConfig::default().validate().unwrap();
        let (hip, knee) = (Grp::new(&cfg, 1), Grp::new(&cfg, 2));
        let grid: Vec<Condition> = standard_grid(3)
            .into_iter()
            .filter(|c| ["none", "hip 800 N·m", "masses × 1.2"].contains(&c.name.as_str()))
            .collect();
        let ics = swingleg_sim::sample_initial_conditions(&sc, 4, 9);
        let mut ticks = 0;
        let r = run_suite(
            &sc,
            &hip,
            &knee,
            &Guard::default(),
            &bc,
            &grid,
            &ics,
            9,
            |_| ticks += 1,
        )
        .unwrap();
        assert_eq!((r.rows.len(), ticks), (3, 3));
        for row in &r.rows {
            assert_eq!(row.grp.touchdowns + row.grp.timeouts + row.grp.diverged, 4);
            assert_eq!(row.grp.diverged, 0, "{row:?}");
        }
        // Re-running gives the same report: the same draws.
        let again = run_suite(
            &sc,
            &hip,
            &knee,
            &Guard::default(),
            &bc,
            &grid,
            &ics,
            9,
            |_| {},
        )
        .unwrap();
        assert_eq!(r, again);
        assert!(r.markdown().contains("| hip 800 N·m |"));
    }
}
