//! The named learner recipes that `grp reproduce` compares side by side: the paper's
//! (`configs/paper.toml`), the previous defaults (`configs/per_step.toml`: per-step reference
//! responsibilities, a softmax over the RP outputs) and the built-in defaults (segment
//! references, latched responsibilities). Each recipe's hip + knee pair is trained on the run's
//! demonstrations with the run's scenario, seed and episode counts (the pair `grp train` would
//! give with that recipe), then driven in closed loop on the run's validation, test and extra
//! swings; its arg-max layers along the test swings are compared with the target's phases.

use grp_core::{Grp, GrpConfig};
use serde::{Deserialize, Serialize};

use crate::config::{RunConfig, SwitchChoice};
use crate::jobs::{Demonstrations, EvalReport, Joint, choose_switches, learner_seed, values_along};
use crate::model_file::ModelPair;
use crate::reproduce::{
    ClosedLoopSet, Experiment, Modularity, ReproduceError, argmax_layers, modularity_of,
};

/// `configs/paper.toml`, built in (a test checks the file is what `grp reproduce` runs).
pub const PAPER_TOML: &str = include_str!("../../../configs/paper.toml");
/// `configs/per_step.toml`, built in.
pub const PER_STEP_TOML: &str = include_str!("../../../configs/per_step.toml");

/// A recipe to compare: its name, where it comes from, and its two learners.
#[derive(Clone, Debug)]
pub struct Recipe {
    /// `paper`, `per_step` or `defaults`.
    pub name: &'static str,
    /// Where the recipe is written down (a shipped config, or the built-in defaults).
    pub source: &'static str,
    /// The hip learner, then the knee learner (named `<recipe>/hip-<m>`, …).
    pub learners: [Experiment; 2],
    /// The two are segmented together, as `grp train` would (the recipe's `shared_segments`,
    /// when both learners use `segments` and the run gives them the same episodes).
    pub together: bool,
    /// The switch choice after training, when the recipe's pair is trained together and its
    /// run config chooses switches ([`RunConfig::chooses_switches`]), as `grp train` would.
    pub switch_choice: Option<SwitchChoice>,
}

/// The three recipes with the run's scenario, master seed and episode counts.
pub fn recipes(run: &RunConfig) -> Result<Vec<Recipe>, ReproduceError> {
    let named = [
        (
            "paper",
            "configs/paper.toml",
            RunConfig::from_toml(PAPER_TOML)?,
        ),
        (
            "per_step",
            "configs/per_step.toml",
            RunConfig::from_toml(PER_STEP_TOML)?,
        ),
        ("defaults", "built-in defaults", RunConfig::default()),
    ];
    named
        .into_iter()
        .map(|(name, source, cfg)| {
            let learner = |joint: Joint, c: &GrpConfig, episodes: usize| {
                let c = GrpConfig {
                    episodes,
                    ..c.clone()
                };
                let full = format!("{name}/{}-{}", joint.name(), c.layers);
                let config = c.validate().map_err(|source| ReproduceError::Learner {
                    name: full.clone(),
                    source: Box::new(source),
                })?;
                Ok::<_, ReproduceError>(Experiment {
                    name: full,
                    joint,
                    config,
                    seed: learner_seed(run.seed, joint),
                })
            };
            let together = cfg.segmented_together() && run.hip.episodes == run.knee.episodes;
            Ok(Recipe {
                name,
                source,
                together,
                switch_choice: (together && cfg.chooses_switches())
                    .then(|| cfg.switch_choice.clone()),
                learners: [
                    learner(Joint::Hip, &cfg.hip, run.hip.episodes)?,
                    learner(Joint::Knee, &cfg.knee, run.knee.episodes)?,
                ],
            })
        })
        .collect()
}

/// One recipe's pair in `results.json` (`recipes[*]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecipeResult {
    /// `paper`, `per_step` or `defaults`.
    pub name: String,
    /// Where the recipe is written down.
    pub source: String,
    /// Hip layers.
    pub hip_layers: usize,
    /// Knee layers.
    pub knee_layers: usize,
    /// Why training failed (absent when both learners trained).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Content hash of the pair (as `grp train` would write it; absent when training failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_hash: Option<String>,
    /// Closed loop on the validation, test and extra swings (what the run has).
    #[serde(default)]
    pub sets: Vec<ClosedLoopSet>,
    /// The hip's arg-max layer against the target's phase along the test swings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_modularity: Option<Modularity>,
    /// The knee's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knee_modularity: Option<Modularity>,
}

impl RecipeResult {
    /// The closed-loop evaluation on the set named `set`, if any.
    pub fn set(&self, set: &str) -> Option<&EvalReport> {
        self.sets.iter().find(|s| s.set == set).map(|s| &s.report)
    }
}

/// What [`RecipeResult`] needs besides the trained models.
pub struct Context<'a> {
    /// The scenario of the run.
    pub scenario: &'a swingleg_sim::Scenario,
    /// The demonstrations the recipes were trained on (for the switch choice).
    pub demos: &'a Demonstrations,
    /// The closed-loop sets: (name, seed, initial conditions).
    pub sets: &'a [(&'static str, u64, Vec<swingleg_sim::InitialCondition>)],
    /// The target controller's test swings.
    pub test_swings: &'a [swingleg_sim::Swing],
    /// Their phases, 0-based.
    pub phases: &'a [Vec<usize>],
    /// Steps a layer must hold to be active.
    pub min_steps: usize,
}

/// Evaluates one recipe whose learners trained (or failed) as `hip` and `knee`, after the
/// recipe's switch choice when it has one.
pub fn evaluate(
    recipe: &Recipe,
    hip: Result<Grp, String>,
    knee: Result<Grp, String>,
    cx: &Context<'_>,
) -> Result<RecipeResult, ReproduceError> {
    let mut out = RecipeResult {
        name: recipe.name.to_string(),
        source: recipe.source.to_string(),
        hip_layers: recipe.learners[0].config.layers,
        knee_layers: recipe.learners[1].config.layers,
        error: None,
        model_hash: None,
        sets: Vec::new(),
        hip_modularity: None,
        knee_modularity: None,
    };
    let (hip, knee) = match (hip, knee) {
        (Ok(h), Ok(k)) => (h, k),
        (h, k) => {
            out.error = Some(
                [h.err(), k.err()]
                    .into_iter()
                    .flatten()
                    .collect::<Vec<_>>()
                    .join("; "),
            );
            return Ok(out);
        }
    };
    let modularity = |model: &Grp| -> Result<Modularity, ReproduceError> {
        let labels = cx
            .test_swings
            .iter()
            .enumerate()
            .map(|(swing, s)| {
                values_along(model, s)
                    .map(|v| argmax_layers(&v))
                    .map_err(|source| ReproduceError::Model {
                        name: recipe.name.to_string(),
                        swing,
                        source: Box::new(source),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(modularity_of(
            &labels,
            model.layers(),
            cx.phases,
            cx.min_steps,
        )?)
    };
    let (hip, knee) = match &recipe.switch_choice {
        Some(choice) => {
            let pair = ModelPair {
                scenario: cx.scenario.config().clone(),
                hip,
                knee,
            };
            let (chosen, _) = choose_switches(cx.scenario, choice, cx.demos, &pair)?;
            (chosen.hip, chosen.knee)
        }
        None => (hip, knee),
    };
    out.hip_modularity = Some(modularity(&hip)?);
    out.knee_modularity = Some(modularity(&knee)?);
    for (name, seed, ics) in cx.sets {
        let ev = crate::jobs::evaluate(cx.scenario, &hip, &knee, ics)?;
        out.sets.push(ClosedLoopSet {
            set: name.to_string(),
            seed: *seed,
            swings: ics.len(),
            report: ev.report,
        });
    }
    out.model_hash = Some(
        ModelPair {
            scenario: cx.scenario.config().clone(),
            hip,
            knee,
        }
        .content_hash(),
    );
    Ok(out)
}

/// Two decimals, or an en dash where there is no value (the recipes table's own dash).
fn two_decimals_or_en_dash(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |v| format!("{v:.2}"))
}

/// The report's table of the recipes side by side (one row per recipe and set).
pub fn report_section(s: &mut String, recipes: &[RecipeResult]) {
    use std::fmt::Write as _;
    if recipes.is_empty() {
        return;
    }
    s.push_str("## Recipes side by side\n\n");
    s.push_str(
        "Each recipe's hip + knee pair, trained on the same demonstrations with the run's seed \
         and episode counts (the pair `grp train --config <source>` gives), in closed loop from \
         the same initial conditions as the target controller. Landing error |α_end − α_tgt| \
         and signed mean α_end − α_tgt over touchdowns; imitation gap |α_end(learned) − \
         α_end(target)|; fit: open-loop torque RMSE along the target's swings of that set; \
         NMI and active layers (arg-max for ≥ 10 ms) of the knee along the **test** swings.\n\n",
    );
    s.push_str(
        "| recipe | layers hip / knee | set | touchdowns | mean err° | max err° | signed mean° \
         | mean gap° | max gap° | fit hip / knee N·m | knee NMI | knee active layers / swing \
         | knee switches / swing |\n",
    );
    s.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for r in recipes {
        let name = format!("{} (`{}`)", r.name, r.source);
        if let Some(e) = &r.error {
            let _ = writeln!(
                s,
                "| {name} | {} / {} | – | failed: {} | | | | | | | | | |",
                r.hip_layers,
                r.knee_layers,
                e.replace('|', "\\|")
            );
            continue;
        }
        let km = r.knee_modularity.as_ref();
        for set in &r.sets {
            let e = &set.report;
            let _ = writeln!(
                s,
                "| {name} | {} / {} | {} ({}) | {}/{} | {} | {} | {} | {} | {} | {:.2} / {:.2} \
                 | {} | {} | {} |",
                r.hip_layers,
                r.knee_layers,
                set.set,
                set.swings,
                e.learned.touchdowns,
                set.swings,
                two_decimals_or_en_dash(e.learned.mean_deg),
                two_decimals_or_en_dash(e.learned.max_deg),
                two_decimals_or_en_dash(e.learned.signed_mean_deg),
                two_decimals_or_en_dash(e.imitation.mean_gap_deg),
                two_decimals_or_en_dash(e.imitation.max_gap_deg),
                e.fit.hip_rmse_nm,
                e.fit.knee_rmse_nm,
                two_decimals_or_en_dash(km.map(|m| m.nmi)),
                two_decimals_or_en_dash(km.map(|m| m.mean_active_layers_per_swing)),
                two_decimals_or_en_dash(km.map(|m| m.mean_switches_per_swing)),
            );
        }
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in recipes are the shipped files, and they differ where they should.
    #[test]
    fn the_recipes_are_the_shipped_configs() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        for (text, file) in [(PAPER_TOML, "paper.toml"), (PER_STEP_TOML, "per_step.toml")] {
            assert_eq!(std::fs::read_to_string(dir.join(file)).unwrap(), text);
        }
        let run = RunConfig {
            seed: 7,
            ..RunConfig::default()
        };
        let r = recipes(&run).unwrap();
        let names: Vec<_> = r.iter().map(|r| r.name).collect();
        assert_eq!(names, ["paper", "per_step", "defaults"]);
        use grp_core::{ReferenceRule, ResponsibilityRule};
        let knee = |i: usize| r[i].learners[1].config.config().clone();
        assert_eq!(knee(0).responsibility, ResponsibilityRule::Sigmoid);
        assert_eq!(knee(1).reference, ReferenceRule::PerStep);
        assert_eq!(knee(1).responsibility, ResponsibilityRule::Softmax);
        assert_eq!(knee(2), run.knee);
        let together: Vec<_> = r.iter().map(|r| r.together).collect();
        assert_eq!(
            together,
            [false, false, true],
            "only the defaults segment the joints together"
        );
        let chooses: Vec<_> = r.iter().map(|r| r.switch_choice.is_some()).collect();
        assert_eq!(chooses, together, "only the defaults choose their switches");
        assert_eq!(r[2].learners[1].seed, learner_seed(7, Joint::Knee));
    }
}
