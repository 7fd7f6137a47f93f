//! The simulator: one swing with any controller, demonstrations, initial conditions, energy and
//! kinematics.

use grp_jobs::jobs::Demonstrations;
use grp_jobs::policy::{LearnedController, PolicyStep};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use swingleg_sim::{
    ControlError, Controller, InitialCondition, Observation, PlantParams, Scenario, ScenarioConfig,
    State, Swing, TargetController, Torque, kinematics, mechanical_energy_j, rollout_disturbed,
    sample_initial_conditions,
};

use crate::config::{parse, scenario_of};
use crate::errors::{
    Array, arg_array, arg_count, arg_f64, arg_u64, check_finite, fmt_shape, initial_err, no_panic,
    raise, shape_err, sim_err,
};
use crate::model::config_json;
use crate::pair::Model;

/// Largest number of swings or initial conditions one call may ask for.
const MAX_SWINGS: u64 = 10_000_000;

/// A Python callable `f(state, features) -> (tau_h, tau_k)` as a controller. An exception it
/// raises (or a bad return value) is kept and re-raised as itself once the rollout stops.
struct PyController<'py> {
    f: Bound<'py, PyAny>,
    error: Option<PyErr>,
}

impl PyController<'_> {
    fn call(&self, obs: &Observation<'_>) -> PyResult<Torque> {
        let py = self.f.py();
        let s = obs.state;
        let state = PyArray1::from_vec(
            py,
            vec![
                s.hip_angle_rad,
                s.knee_angle_rad,
                s.hip_velocity_rad_s,
                s.knee_velocity_rad_s,
            ],
        );
        let feats = PyArray1::from_slice(py, &obs.features);
        let out = self.f.call1((state, feats))?;
        let a = arg_array(&out, "controller output").map_err(|_| {
            PyTypeError::new_err(format!(
                "the controller must return (tau_h, tau_k), two numbers in N·m; at step {} it returned {}",
                obs.step,
                out.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        if a.shape.as_slice() != [2] {
            return Err(raise(
                py,
                "ShapeError",
                format!(
                    "the controller must return (tau_h, tau_k): expected shape (2,), got shape {} at step {} (t = {} s)",
                    fmt_shape(&a.shape),
                    obs.step,
                    obs.t_s
                ),
            ));
        }
        let (h, k) = (a.data[0], a.data[1]);
        if !(h.is_finite() && k.is_finite()) {
            return Err(raise(
                py,
                "NonFiniteError",
                format!(
                    "the controller returned a non-finite torque at step {} (t = {} s): tau_h = {h}, tau_k = {k} N·m; return finite torques",
                    obs.step, obs.t_s
                ),
            ));
        }
        Ok(Torque {
            hip_nm: h,
            knee_nm: k,
        })
    }
}

impl Controller for PyController<'_> {
    fn control(&mut self, obs: &Observation<'_>) -> Result<Torque, ControlError> {
        self.call(obs).map_err(|e| {
            self.error = Some(e);
            ControlError::msg("the Python controller failed")
        })
    }
}

fn flat<const K: usize>(rows: impl Iterator<Item = [f64; K]>, n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n * K);
    for r in rows {
        v.extend_from_slice(&r);
    }
    v
}

fn state_row(s: &State) -> [f64; 4] {
    [
        s.hip_angle_rad,
        s.knee_angle_rad,
        s.hip_velocity_rad_s,
        s.knee_velocity_rad_s,
    ]
}

fn policy_dict<'py>(
    py: Python<'py>,
    steps: &[PolicyStep],
    hip: bool,
    m: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let n = steps.len();
    let (mut g, mut b, mut p, mut t) = (
        Vec::with_capacity(n * m),
        Vec::with_capacity(n * m),
        Vec::with_capacity(n * m),
        Vec::with_capacity(n),
    );
    for s in steps {
        let v = if hip { &s.hip } else { &s.knee };
        g.extend_from_slice(&v.generator);
        b.extend_from_slice(&v.rp_activation);
        p.extend_from_slice(&v.responsibility);
        t.push(v.total);
    }
    let d = PyDict::new(py);
    d.set_item("generator", PyArray1::from_vec(py, g).reshape([n, m])?)?;
    d.set_item("rp_activation", PyArray1::from_vec(py, b).reshape([n, m])?)?;
    d.set_item("responsibility", PyArray1::from_vec(py, p).reshape([n, m])?)?;
    d.set_item("total", PyArray1::from_vec(py, t))?;
    Ok(d)
}

/// A swing record as the dict `grp_model.Swing` is built from.
pub fn swing_dict<'py>(
    py: Python<'py>,
    sw: &Swing,
    dt_s: f64,
    controller: &str,
    policy: Option<(&[PolicyStep], usize, usize)>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = sw.len();
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &sw.t_s))?;
    let states = flat(sw.states.iter().map(state_row), n);
    d.set_item("state", PyArray1::from_vec(py, states).reshape([n, 4])?)?;
    let torques = flat(sw.torques.iter().map(|t| [t.hip_nm, t.knee_nm]), n);
    d.set_item("torque", PyArray1::from_vec(py, torques).reshape([n, 2])?)?;
    d.set_item("phase", PyArray1::from_slice(py, &sw.phases))?;
    let feats = flat(sw.features.iter().copied(), n);
    d.set_item(
        "features",
        PyArray1::from_vec(py, feats).reshape([n, swingleg_sim::N_FEATURES])?,
    )?;
    d.set_item("outcome", sw.outcome.as_str())?;
    d.set_item("alpha_end_deg", sw.alpha_end_rad.map(f64::to_degrees))?;
    d.set_item("error_deg", sw.error_deg())?;
    d.set_item("alpha_tgt_deg", sw.initial.alpha_tgt_rad.to_degrees())?;
    d.set_item("hip_velocity", sw.initial.hip_velocity_rad_s)?;
    d.set_item("knee_velocity", sw.initial.knee_velocity_rad_s)?;
    d.set_item(
        "final_state",
        PyArray1::from_vec(py, state_row(&sw.final_state).to_vec()),
    )?;
    d.set_item("t_end_s", sw.t_end_s)?;
    d.set_item("dt_s", dt_s)?;
    d.set_item("controller", controller)?;
    match policy {
        None => d.set_item("policy", py.None())?,
        Some((steps, mh, mk)) => {
            let steps = &steps[..steps.len().min(n)];
            let p = PyDict::new(py);
            p.set_item("hip", policy_dict(py, steps, true, mh)?)?;
            p.set_item("knee", policy_dict(py, steps, false, mk)?)?;
            d.set_item("policy", p)?;
        }
    }
    Ok(d)
}

fn validated(py: Python<'_>, cfg: &ScenarioConfig) -> PyResult<Scenario> {
    cfg.validate().map_err(|e| sim_err(py, &e))
}

/// One swing (see `grp_model.simulate`), as a dict of arrays.
#[pyfunction]
#[pyo3(signature = (*, alpha_tgt_deg, hip_velocity, knee_velocity, controller=None, dt_s=None, scenario=None, disturbance=None, guard=None, mcap=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    alpha_tgt_deg: &Bound<'py, PyAny>,
    hip_velocity: &Bound<'py, PyAny>,
    knee_velocity: &Bound<'py, PyAny>,
    controller: Option<&Bound<'py, PyAny>>,
    dt_s: Option<&Bound<'py, PyAny>>,
    scenario: Option<&Bound<'py, PyAny>>,
    disturbance: Option<&Bound<'py, PyAny>>,
    guard: Option<&Bound<'py, PyAny>>,
    mcap: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let alpha = arg_f64(alpha_tgt_deg, "alpha_tgt_deg")?;
    let hv = arg_f64(hip_velocity, "hip_velocity")?;
    let kv = arg_f64(knee_velocity, "knee_velocity")?;
    let ic = InitialCondition::new(alpha, hv, kv).map_err(|e| initial_err(py, &e, ""))?;
    let controller = controller.filter(|c| !c.is_none());
    let model: Option<&Bound<'py, Model>> = match controller {
        Some(c) => c.cast::<Model>().ok(),
        None => None,
    };
    let callable = match (controller, model) {
        (Some(c), None) => {
            if !c.is_callable() {
                return Err(PyTypeError::new_err(format!(
                    "`controller` must be None (the target controller), a Model, or a callable f(state, features) -> (tau_h, tau_k); got {}",
                    c.get_type().name()?
                )));
            }
            Some(c.clone())
        }
        _ => None,
    };
    let sc_json = config_json(scenario, "scenario")?;
    let mut cfg = match (&sc_json, model) {
        (Some(j), _) => scenario_of(py, Some(j))?,
        (None, Some(m)) => m.get().pair.scenario.clone(),
        (None, None) => ScenarioConfig::default(),
    };
    if let Some(dt) = dt_s.filter(|d| !d.is_none()) {
        cfg.dt_s = arg_f64(dt, "dt_s")?;
    }
    let cfg = crate::model::with_disturbance(py, cfg, disturbance)?;
    let guard = crate::model::guard_of(guard)?;
    let sc = validated(py, &cfg)?;
    let dt = sc.dt_s();
    // The one swing is swing 0 of the disturbance's draws (as `grp simulate`).
    let dist = grp_jobs::jobs::swing_disturbance(&sc, 0, &ic).map_err(|e| sim_err(py, &e))?;
    no_panic(py, "simulate", || {
        if let Some(m) = model {
            let pair = &m.get().pair;
            let (r, rec) = py.detach(|| {
                let mut ctrl =
                    LearnedController::guarded(&pair.hip, &pair.knee, guard).with_record();
                let r = rollout_disturbed(&sc, &ic, &mut ctrl, &dist);
                (r, ctrl.take_record())
            });
            let sw = r.map_err(|e| sim_err(py, &e))?;
            let name = format!("learned:{}", pair.content_hash());
            write_log(
                py,
                mcap.as_deref(),
                &sc,
                &sw,
                &name,
                Some((pair, rec.as_slice())),
            )?;
            let pol = Some((rec.as_slice(), pair.hip.layers(), pair.knee.layers()));
            swing_dict(py, &sw, dt, &name, pol)
        } else if let Some(f) = callable {
            let mut ctrl = PyController { f, error: None };
            let r = rollout_disturbed(&sc, &ic, &mut ctrl, &dist);
            if let Some(e) = ctrl.error.take() {
                return Err(e);
            }
            let sw = r.map_err(|e| sim_err(py, &e))?;
            write_log(py, mcap.as_deref(), &sc, &sw, "python", None)?;
            swing_dict(py, &sw, dt, "python", None)
        } else {
            let sw = py
                .detach(|| rollout_disturbed(&sc, &ic, &mut TargetController::new(&sc), &dist))
                .map_err(|e| sim_err(py, &e))?;
            write_log(py, mcap.as_deref(), &sc, &sw, "target", None)?;
            swing_dict(py, &sw, dt, "target", None)
        }
    })
}

/// Writes the swing to `path` as `grp simulate --out` does (the same topics and metadata; a
/// learned pair's layers along the swing), replacing an existing file. `OSError` if it cannot be
/// written.
fn write_log(
    py: Python<'_>,
    path: Option<&std::path::Path>,
    sc: &Scenario,
    swing: &Swing,
    controller: &str,
    learned: Option<(&grp_jobs::model_file::ModelPair, &[PolicyStep])>,
) -> PyResult<()> {
    let Some(path) = path else {
        return Ok(());
    };
    let models = learned.map(|(m, _)| m);
    let log = grp_jobs::logs::SwingLog {
        swing,
        controller,
        policy: learned.map(|(_, rec)| rec),
        models,
    };
    let config = toml::to_string_pretty(sc.config()).unwrap_or_default();
    let metadata = grp_jobs::logs::run_metadata(&config, models);
    py.detach(|| grp_jobs::logs::write_swings(path, sc, &[log], &metadata, true))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))
}

fn ics_of(
    py: Python<'_>,
    sc: &Scenario,
    n: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    train: bool,
) -> PyResult<Vec<InitialCondition>> {
    let cfg = sc.config();
    let n = match n.filter(|v| !v.is_none()) {
        Some(v) => arg_count(v, "n", 0, MAX_SWINGS)?,
        None if train => cfg.train_swings,
        None => cfg.test_swings,
    };
    let seed = match seed.filter(|v| !v.is_none()) {
        Some(v) => arg_u64(v, "seed")?,
        None if train => cfg.train_seed,
        None => cfg.test_seed,
    };
    let _ = py;
    Ok(sample_initial_conditions(sc, n, seed))
}

/// `n` initial conditions from `seed` (as dicts with `alpha_tgt_deg`, `hip_velocity`,
/// `knee_velocity`), the scenario's sampler.
#[pyfunction]
#[pyo3(name = "sample_initial_conditions", signature = (n, *, seed, scenario=None))]
pub fn sample_initial_conditions_py<'py>(
    py: Python<'py>,
    n: &Bound<'py, PyAny>,
    seed: &Bound<'py, PyAny>,
    scenario: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let n = arg_count(n, "n", 0, MAX_SWINGS)?;
    let seed = arg_u64(seed, "seed")?;
    let json = config_json(scenario, "scenario")?;
    let sc = validated(py, &scenario_of(py, json.as_deref())?)?;
    let items = sample_initial_conditions(&sc, n, seed)
        .iter()
        .map(|ic| {
            let d = PyDict::new(py);
            d.set_item("alpha_tgt_deg", ic.alpha_tgt_rad.to_degrees())?;
            d.set_item("hip_velocity", ic.hip_velocity_rad_s)?;
            d.set_item("knee_velocity", ic.knee_velocity_rad_s)?;
            Ok(d)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

/// The target controller's swings (the training data of `grp train`), as swing dicts.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, n=None, seed=None))]
pub fn demonstrations<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    n: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let json = config_json(scenario, "scenario")?;
    let sc = validated(py, &scenario_of(py, json.as_deref())?)?;
    let ics = ics_of(py, &sc, n, seed, true)?;
    let demos = no_panic(py, "demonstrations", || {
        Ok(py.detach(|| Demonstrations::generate(&sc, &ics)))
    })?
    .map_err(|e| crate::errors::job_err(py, &e))?;
    let items = demos
        .swings
        .iter()
        .map(|s| swing_dict(py, s, sc.dt_s(), "target", None))
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, items)
}

fn plant_of(py: Python<'_>, plant: Option<&Bound<'_, PyAny>>) -> PyResult<PlantParams> {
    let p: PlantParams = match config_json(plant, "plant")? {
        None => PlantParams::default(),
        Some(j) => {
            let v: serde_json::Value = serde_json::from_str(&j)
                .map_err(|e| raise(py, "ConfigError", format!("PlantParams: {e}")))?;
            parse(py, "PlantParams", &v)?
        }
    };
    p.validate().map_err(|e| sim_err(py, &e))?;
    Ok(p)
}

fn states_of(py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<(Vec<State>, bool)> {
    let a: Array = arg_array(state, "state")?;
    let batch = match a.shape.as_slice() {
        [4] => false,
        [_, 4] => true,
        _ => return Err(shape_err(py, "state", "(4,) or (N, 4)", &a.shape)),
    };
    check_finite(py, "state", &a)?;
    let states = a
        .data
        .chunks_exact(4)
        .map(|r| State {
            hip_angle_rad: r[0],
            knee_angle_rad: r[1],
            hip_velocity_rad_s: r[2],
            knee_velocity_rad_s: r[3],
        })
        .collect();
    Ok((states, batch))
}

/// Mechanical energy (J) of states of shape (4,) or (N, 4): [Φ_h, Φ_k, Φ̇_h, Φ̇_k].
#[pyfunction]
#[pyo3(signature = (state, *, plant=None))]
pub fn mechanical_energy<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = plant_of(py, plant)?;
    let (states, batch) = states_of(py, state)?;
    let e: Vec<f64> = states.iter().map(|s| mechanical_energy_j(&p, s)).collect();
    if batch {
        Ok(PyArray1::from_vec(py, e).into_any())
    } else {
        Ok(e[0].into_pyobject(py)?.into_any())
    }
}

/// Reads one field of the kinematics.
type KinField = fn(&swingleg_sim::Kinematics) -> f64;

/// Kinematics of states of shape (4,) or (N, 4): a dict of floats or (N,) arrays.
#[pyfunction]
#[pyo3(name = "kinematics", signature = (state, *, plant=None))]
pub fn kinematics_py<'py>(
    py: Python<'py>,
    state: &Bound<'py, PyAny>,
    plant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = plant_of(py, plant)?;
    let (states, batch) = states_of(py, state)?;
    let ks: Vec<_> = states.iter().map(|s| kinematics(&p, s)).collect();
    let d = PyDict::new(py);
    let fields: [(&str, KinField); 7] = [
        ("leg_angle_rad", |k| k.leg_angle_rad),
        ("leg_angle_rate_rad_s", |k| k.leg_angle_rate_rad_s),
        ("leg_length_m", |k| k.leg_length_m),
        ("knee_x_m", |k| k.knee_x_m),
        ("knee_y_m", |k| k.knee_y_m),
        ("foot_x_m", |k| k.foot_x_m),
        ("foot_y_m", |k| k.foot_y_m),
    ];
    for (name, f) in fields {
        let v: Vec<f64> = ks.iter().map(f).collect();
        if batch {
            d.set_item(name, PyArray1::from_vec(py, v))?;
        } else {
            d.set_item(name, v[0])?;
        }
    }
    Ok(d)
}
