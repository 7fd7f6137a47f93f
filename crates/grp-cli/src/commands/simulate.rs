//! `grp simulate`: one swing, logged to MCAP (and optionally CSV).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use grp_jobs::logs::{self, SwingLog};
use grp_jobs::model_file::ModelPair;
use grp_jobs::output;
use grp_jobs::policy::{LearnedController, PolicyStep};
use swingleg_sim::{
    FEATURE_NAMES_ASCII, InitialCondition, InitialField, ScenarioConfig, SimError, Swing,
    TargetController, rollout_disturbed,
};

use super::disturbance::DisturbanceArgs;
use super::{Code, Failure, WithCode, distinct_files, eval, interrupt, models, usage};

/// Options of `grp simulate`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  grp simulate --alpha-tgt-deg 70 --hip-velocity-rad-s -2 --knee-velocity-rad-s -4 --out swing.mcap\n  grp simulate --alpha-tgt-deg 60 --hip-velocity-rad-s -1 --knee-velocity-rad-s -3 --model runs/default/model.json --out learned.mcap --csv learned.csv\n  grp simulate --alpha-tgt-deg 60 --hip-velocity-rad-s -1 --knee-velocity-rad-s -3 --hip runs/reproduce/models/hip-1.json --knee runs/reproduce/models/knee-7.json --config runs/reproduce/config.toml --out h1k7.mcap"
)]
pub struct Args {
    /// Target leg angle α_tgt, degrees (the training range is 50–85).
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    pub alpha_tgt_deg: f64,
    /// Initial hip velocity Φ̇_h0, rad/s (training range −4 to 0).
    #[arg(
        long,
        value_name = "V",
        allow_negative_numbers = true,
        visible_alias = "hip-velocity"
    )]
    pub hip_velocity_rad_s: f64,
    /// Initial knee velocity Φ̇_k0, rad/s (training range −7 to −1).
    #[arg(
        long,
        value_name = "W",
        allow_negative_numbers = true,
        visible_alias = "knee-velocity"
    )]
    pub knee_velocity_rad_s: f64,
    /// `target` (the brain's controller) or a model pair file written by `grp train`.
    #[arg(
        long,
        visible_alias = "controller",
        value_name = "target|MODEL.json",
        default_value = "target",
        conflicts_with_all = ["hip", "knee", "config"]
    )]
    pub model: String,
    #[arg(long, value_name = "FILE", requires = "knee", help = models::HIP_HELP)]
    pub hip: Option<PathBuf>,
    #[arg(long, value_name = "FILE", requires = "hip", help = models::KNEE_HELP)]
    pub knee: Option<PathBuf>,
    #[arg(long, value_name = "FILE.toml", requires = "hip", help = models::CONFIG_HELP)]
    pub config: Option<PathBuf>,
    /// Integration step, seconds (default: the scenario's, 0.001).
    #[arg(long, value_name = "DT", allow_negative_numbers = true)]
    pub dt_s: Option<f64>,
    /// The MCAP log to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    /// Also write the per-step record as CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
    /// Print nothing on stdout (errors and warnings still go to stderr).
    #[arg(long, short, conflicts_with = "json")]
    pub quiet: bool,
    /// Print the outcome as one JSON object on stdout (keys in the README, "Output for
    /// scripts").
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub disturbance: DisturbanceArgs,
}

/// The per-step record as CSV, ASCII throughout: a header, then one row per step (the state at
/// the start of the step and the torque held over it). The columns (README, "`grp simulate
/// --csv`"): `t_s`, the four state columns, `hip_torque_nm`, `knee_torque_nm`, then for the
/// target controller its `phase` (1–4) or for a learned pair (`policy` given) the layer in
/// charge of each joint, `hip_layer` and `knee_layer` (0-based, as `/grp/hip.layers[k]`), then
/// the 8 features under their ASCII names ([`FEATURE_NAMES_ASCII`]).
pub fn to_csv(swing: &Swing, policy: Option<&[PolicyStep]>) -> String {
    let mut s = String::from(
        "t_s,hip_angle_rad,knee_angle_rad,hip_velocity_rad_s,knee_velocity_rad_s,hip_torque_nm,knee_torque_nm",
    );
    s.push_str(if policy.is_some() {
        ",hip_layer,knee_layer"
    } else {
        ",phase"
    });
    for name in FEATURE_NAMES_ASCII {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    // The layer in charge: the one of largest responsibility (the latched rule's one-hot).
    let in_charge = |v: &grp_core::LayerValues| {
        (0..v.responsibility.len())
            .rev()
            .max_by(|&a, &b| v.responsibility[a].total_cmp(&v.responsibility[b]))
            .unwrap_or(0)
    };
    for i in 0..swing.len() {
        let (x, tau) = (&swing.states[i], &swing.torques[i]);
        let _ = write!(
            s,
            "{},{},{},{},{},{},{}",
            swing.t_s[i],
            x.hip_angle_rad,
            x.knee_angle_rad,
            x.hip_velocity_rad_s,
            x.knee_velocity_rad_s,
            tau.hip_nm,
            tau.knee_nm,
        );
        match policy {
            Some(p) => match p.get(i) {
                Some(step) => {
                    let _ = write!(s, ",{},{}", in_charge(&step.hip), in_charge(&step.knee));
                }
                None => s.push_str(",,"),
            },
            None => {
                let _ = write!(s, ",{}", swing.phases[i]);
            }
        }
        for f in &swing.features[i] {
            let _ = write!(s, ",{f}");
        }
        s.push('\n');
    }
    s
}

/// Runs `grp simulate`.
pub fn run(args: Args) -> Result<ExitCode, Failure> {
    // The one check of a hand-given initial condition (also the wheel's and the env's).
    let ic = InitialCondition::new(
        args.alpha_tgt_deg,
        args.hip_velocity_rad_s,
        args.knee_velocity_rad_s,
    )
    .map_err(|e| match e {
        SimError::InvalidInitialCondition {
            field,
            value,
            reason,
        } => {
            let flag = match field {
                InitialField::AlphaTgtDeg => "--alpha-tgt-deg",
                InitialField::HipVelocity => "--hip-velocity-rad-s",
                InitialField::KneeVelocity => "--knee-velocity-rad-s",
            };
            usage(format!("{flag} {reason}, got {value}"))
        }
        other => usage(other.to_string()),
    })?;
    for path in std::iter::once(&args.out).chain(args.csv.as_ref()) {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
            && !parent.is_dir()
        {
            return Err(Failure {
                code: Code::Output,
                error: anyhow::anyhow!(
                    "cannot write {}: directory {} does not exist; create it first",
                    path.display(),
                    parent.display()
                ),
            });
        }
    }
    let mut files = vec![("--out", args.out.as_path(), true)];
    if let Some(csv) = &args.csv {
        files.push(("--csv", csv.as_path(), true));
    }
    let model = (args.model != "target").then(|| Path::new(&args.model));
    for (flag, path) in [
        ("--model", model),
        ("--hip", args.hip.as_deref()),
        ("--knee", args.knee.as_deref()),
        ("--config", args.config.as_deref()),
    ] {
        if let Some(p) = path {
            files.push((flag, p, false));
        }
    }
    distinct_files(&files)?;
    let models: Option<ModelPair> = models::load(
        model,
        args.hip.as_deref(),
        args.knee.as_deref(),
        args.config.as_deref(),
    )?;
    let mut scenario: ScenarioConfig = models
        .as_ref()
        .map(|m| m.scenario.clone())
        .unwrap_or_default();
    if let Some(dt) = args.dt_s {
        scenario.dt_s = dt;
    }
    // Bounds the steps per swing (`swingleg_sim::MAX_STEPS_PER_SWING`; each step is logged,
    // about 1 kB of MCAP) before anything is allocated.
    let from = if args.dt_s.is_some() || models.is_none() {
        Code::Usage
    } else {
        Code::BadInput
    };
    let sc = args.disturbance.apply(&scenario.validate().code(from)?)?;
    let scenario = sc.config().clone();
    if models.is_some() {
        let [h0, h1] = scenario.hip_velocity_range_rad_s;
        let [k0, k1] = scenario.knee_velocity_range_rad_s;
        let [a0, a1] = scenario.alpha_tgt_range_deg;
        if !(h0..=h1).contains(&args.hip_velocity_rad_s)
            || !(k0..=k1).contains(&args.knee_velocity_rad_s)
            || !(a0..=a1).contains(&args.alpha_tgt_deg)
        {
            eprintln!(
                "warning: the initial condition is outside the model's training ranges \
                 (α_tgt {a0}–{a1}°, hip {h0}–{h1} rad/s, knee {k0}–{k1} rad/s); \
                 the learned controller may leave its domain"
            );
        }
    }
    output::check_absent(&args.out, args.force).code(Code::Output)?;
    if let Some(csv) = &args.csv {
        output::check_absent(csv, args.force).code(Code::Output)?;
    }
    interrupt::remove_on_exit(&eval::mcap_temp_path(&args.out));
    if let Some(csv) = &args.csv {
        interrupt::remove_on_exit(&output::temp_path(csv));
    }
    interrupt::install_immediate();
    // The one swing of this run is swing 0 of the disturbance's draws.
    let dist = grp_jobs::jobs::swing_disturbance(&sc, 0, &ic).code(Code::Failed)?;
    let (swing, policy, controller) = match &models {
        None => {
            let swing = rollout_disturbed(&sc, &ic, &mut TargetController::new(&sc), &dist)
                .code(Code::Failed)?;
            (swing, None, "target".to_string())
        }
        Some(m) => {
            let mut ctrl = LearnedController::guarded(&m.hip, &m.knee, args.disturbance.guard()?)
                .with_record();
            let swing = rollout_disturbed(&sc, &ic, &mut ctrl, &dist).code(Code::Failed)?;
            (
                swing,
                Some(ctrl.take_record()),
                format!("learned:{}", m.content_hash()),
            )
        }
    };
    let log = SwingLog {
        swing: &swing,
        controller: &controller,
        policy: policy.as_deref(),
        models: models.as_ref(),
    };
    let metadata = logs::run_metadata(&toml_of(&scenario), models.as_ref());
    logs::write_swings(&args.out, &sc, &[log], &metadata, args.force).code(Code::Output)?;
    if let Some(csv) = &args.csv {
        let text = to_csv(&swing, policy.as_deref());
        output::write_file(csv, text.as_bytes(), args.force).code(Code::Output)?;
    }
    let duration_s = swing.len() as f64 * sc.dt_s();
    if args.json {
        let summary = serde_json::json!({
            "controller": controller,
            "outcome": swing.outcome.as_str(),
            "duration_s": duration_s,
            "steps": swing.len(),
            "alpha_tgt_deg": args.alpha_tgt_deg,
            "alpha_end_deg": swing.alpha_end_rad.map(f64::to_degrees),
            "error_deg": swing.error_deg(),
            "mcap": args.out,
            "csv": args.csv,
        });
        super::outln!("{summary}");
        return Ok(ExitCode::SUCCESS);
    }
    if args.quiet {
        return Ok(ExitCode::SUCCESS);
    }
    match swing.error_deg() {
        Some(e) => super::outln!(
            "outcome touchdown after {:.3} s: α_end {:.2}°, error {:.2}°",
            swing.len() as f64 * sc.dt_s(),
            swing.alpha_end_rad.unwrap_or_default().to_degrees(),
            e
        ),
        None => super::outln!(
            "outcome {} after {:.3} s",
            swing.outcome,
            swing.len() as f64 * sc.dt_s()
        ),
    }
    let on_disk = super::eval::file_size(&args.out);
    match &args.csv {
        Some(csv) => super::outln!(
            "wrote {} ({on_disk}) and {}",
            args.out.display(),
            csv.display()
        ),
        None => super::outln!("wrote {} ({on_disk})", args.out.display()),
    }
    Ok(ExitCode::SUCCESS)
}

fn toml_of(sc: &ScenarioConfig) -> String {
    toml::to_string_pretty(sc).unwrap_or_default()
}
