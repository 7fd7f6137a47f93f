//! `LegBatch`: N swings stepped together from Python, one RK4 step per leg per call, with the
//! torques the caller gives (the engine of `grp_model.envs`).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swingleg_sim::{InitialCondition, Leg, Outcome, Scenario, SimError, Torque};

use crate::config::scenario_of;
use crate::errors::{
    Array, arg_array, arg_count, fmt_shape, initial_err, raise, shape_err, sim_err,
};
use crate::model::config_json;

/// Largest number of legs of one batch.
const MAX_LEGS: u64 = 1_000_000;

/// Status codes of `LegBatch.status()`.
const RUNNING: u8 = 0;
const TOUCHDOWN: u8 = 1;
const TIMEOUT: u8 = 2;
const DIVERGED: u8 = 3;
const NOT_STARTED: u8 = 255;

fn code(o: Option<Outcome>) -> u8 {
    match o {
        None => RUNNING,
        Some(Outcome::Touchdown) => TOUCHDOWN,
        Some(Outcome::Timeout) => TIMEOUT,
        Some(Outcome::Diverged) => DIVERGED,
    }
}

/// N legs of one scenario, each one swing in progress (`swingleg_sim::Leg`).
#[pyclass(module = "grp_model._grp_model")]
pub struct LegBatch {
    sc: Scenario,
    legs: Vec<Option<Leg>>,
    /// Swings started so far (the index of the next one's disturbance draw).
    started: usize,
}

impl LegBatch {
    fn vector(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
        let a: Array = arg_array(obj, name)?;
        if a.shape.as_slice() != [n] {
            return Err(shape_err(py, name, &format!("({n},)"), &a.shape));
        }
        Ok(a.data)
    }

    fn mask(&self, py: Python<'_>, mask: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<bool>> {
        let n = self.legs.len();
        match mask.filter(|m| !m.is_none()) {
            None => Ok(vec![true; n]),
            Some(m) => {
                let v: Vec<bool> = py
                    .import("numpy")?
                    .call_method1("asarray", (m, "bool"))?
                    .call_method0("tolist")?
                    .extract()
                    .map_err(|_| raise(py, "ShapeError", format!("`mask` must be {n} booleans")))?;
                if v.len() != n {
                    return Err(raise(
                        py,
                        "ShapeError",
                        format!("`mask` must have shape ({n},), got ({},)", v.len()),
                    ));
                }
                Ok(v)
            }
        }
    }

    fn column<'py>(&self, py: Python<'py>, f: impl Fn(&Leg) -> f64) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .legs
            .iter()
            .map(|l| l.as_ref().map_or(f64::NAN, &f))
            .collect();
        PyArray1::from_vec(py, v)
    }

    fn rows<'py, const K: usize>(
        &self,
        py: Python<'py>,
        f: impl Fn(&Leg) -> [f64; K],
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut v = Vec::with_capacity(self.legs.len() * K);
        for l in &self.legs {
            match l {
                Some(l) => v.extend_from_slice(&f(l)),
                None => v.extend_from_slice(&[f64::NAN; K]),
            }
        }
        Ok(PyArray1::from_vec(py, v)
            .reshape([self.legs.len(), K])?
            .into_any())
    }
}

/// The state as the controller sees it (with the scenario's sensor noise, if any).
fn state_row(l: &Leg) -> [f64; 4] {
    let s = l.observed_state();
    [
        s.hip_angle_rad,
        s.knee_angle_rad,
        s.hip_velocity_rad_s,
        s.knee_velocity_rad_s,
    ]
}

#[pymethods]
impl LegBatch {
    /// `LegBatch(n, *, scenario=None)`: n legs of the scenario, none started (call `reset`).
    #[new]
    #[pyo3(signature = (n, *, scenario=None))]
    fn new(
        py: Python<'_>,
        n: &Bound<'_, PyAny>,
        scenario: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let n = arg_count(n, "n", 1, MAX_LEGS)?;
        let json = config_json(scenario, "scenario")?;
        let sc = scenario_of(py, json.as_deref())?
            .validate()
            .map_err(|e| sim_err(py, &e))?;
        Ok(Self {
            sc,
            legs: vec![None; n],
            started: 0,
        })
    }

    /// Number of legs.
    #[getter]
    fn n(&self) -> usize {
        self.legs.len()
    }

    /// Integration step (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.sc.dt_s()
    }

    /// Most steps of one swing (the timeout).
    #[getter]
    fn max_steps(&self) -> usize {
        self.sc.max_steps()
    }

    /// The scenario's ranges of the initial condition and its leg geometry, as a dict.
    fn scenario_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.sc.config();
        let p = self.sc.plant();
        let d = PyDict::new(py);
        d.set_item("alpha_tgt_range_deg", c.alpha_tgt_range_deg.to_vec())?;
        d.set_item(
            "hip_velocity_range_rad_s",
            c.hip_velocity_range_rad_s.to_vec(),
        )?;
        d.set_item(
            "knee_velocity_range_rad_s",
            c.knee_velocity_range_rad_s.to_vec(),
        )?;
        d.set_item("thigh_length_m", p.thigh_length_m)?;
        d.set_item("shank_length_m", p.shank_length_m)?;
        d.set_item("touchdown_length_m", self.sc.touchdown_length_m())?;
        d.set_item("t_max_s", self.sc.t_max_s())?;
        d.set_item("dt_s", self.sc.dt_s())?;
        Ok(d)
    }

    /// Starts a new swing on the legs `index` (all legs when None) from the given initial
    /// conditions, arrays of the same length as `index`.
    #[pyo3(signature = (alpha_tgt_deg, hip_velocity, knee_velocity, index=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        alpha_tgt_deg: &Bound<'_, PyAny>,
        hip_velocity: &Bound<'_, PyAny>,
        knee_velocity: &Bound<'_, PyAny>,
        index: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let n = self.legs.len();
        let index: Vec<usize> = match index.filter(|i| !i.is_none()) {
            None => (0..n).collect(),
            Some(i) => py
                .import("numpy")?
                .call_method1("asarray", (i, "int64"))?
                .call_method0("tolist")?
                .extract::<Vec<i64>>()
                .map_err(|_| raise(py, "ShapeError", "`index` must be a 1-D array of integers"))?
                .into_iter()
                .map(|i| {
                    usize::try_from(i).ok().filter(|&i| i < n).ok_or_else(|| {
                        raise(
                            py,
                            "InputError",
                            format!("`index` {i} is out of range for {n} legs"),
                        )
                    })
                })
                .collect::<PyResult<_>>()?,
        };
        let k = index.len();
        let a = Self::vector(py, alpha_tgt_deg, "alpha_tgt_deg", k)?;
        let h = Self::vector(py, hip_velocity, "hip_velocity", k)?;
        let kv = Self::vector(py, knee_velocity, "knee_velocity", k)?;
        let mut new = Vec::with_capacity(k);
        for j in 0..k {
            let ic = InitialCondition::new(a[j], h[j], kv[j])
                .map_err(|e| initial_err(py, &e, &format!(" (leg {})", index[j])))?;
            // Swings are numbered in the order they start, across the legs: swing i meets
            // draw i of the scenario's disturbance, whatever drives it.
            let dist = grp_jobs::jobs::swing_disturbance(&self.sc, self.started + j, &ic)
                .map_err(|e| sim_err(py, &e))?;
            new.push(Leg::disturbed(&self.sc, &ic, &dist).map_err(|e| sim_err(py, &e))?);
        }
        self.started += k;
        for (i, leg) in index.into_iter().zip(new) {
            self.legs[i] = Some(leg);
        }
        Ok(())
    }

    /// One step of every running leg selected by `mask` (all when None) with `torque`, shape
    /// (n, 2) in N·m ([tau_h, tau_k] per leg); ended and unselected legs are left as they
    /// are. Returns `status()`. Nothing is stepped when a selected running leg's torque is not
    /// finite (`NonFiniteError`) or a selected leg was never reset (`InputError`).
    #[pyo3(signature = (torque, mask=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        torque: &Bound<'py, PyAny>,
        mask: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let n = self.legs.len();
        let t: Array = arg_array(torque, "torque")?;
        if t.shape.as_slice() != [n, 2] {
            return Err(raise(
                py,
                "ShapeError",
                format!(
                    "`torque` must have shape ({n}, 2) ([tau_h, tau_k] in N·m per leg), got shape {}",
                    fmt_shape(&t.shape)
                ),
            ));
        }
        let mask = self.mask(py, mask)?;
        for (i, (leg, &m)) in self.legs.iter().zip(&mask).enumerate() {
            if !m {
                continue;
            }
            let Some(leg) = leg else {
                return Err(raise(
                    py,
                    "InputError",
                    format!("leg {i} has not been started: call reset first"),
                ));
            };
            let (th, tk) = (t.data[2 * i], t.data[2 * i + 1]);
            if leg.outcome().is_none() && !(th.is_finite() && tk.is_finite()) {
                return Err(raise(
                    py,
                    "NonFiniteError",
                    format!(
                        "the torque of leg {i} is not finite at step {} (t = {} s): tau_h = {th}, tau_k = {tk} N·m; give finite torques",
                        leg.steps(),
                        leg.t_s()
                    ),
                ));
            }
        }
        let legs = &mut self.legs;
        let r: Result<(), SimError> = py.detach(|| {
            for (i, (leg, &m)) in legs.iter_mut().zip(&mask).enumerate() {
                if let (Some(leg), true) = (leg.as_mut(), m) {
                    leg.step(Torque {
                        hip_nm: t.data[2 * i],
                        knee_nm: t.data[2 * i + 1],
                    })?;
                }
            }
            Ok(())
        });
        r.map_err(|e| sim_err(py, &e))?;
        Ok(self.status(py))
    }

    /// Per leg: 0 running, 1 touchdown, 2 timeout, 3 diverged, 255 not started.
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let v: Vec<u8> = self
            .legs
            .iter()
            .map(|l| l.as_ref().map_or(NOT_STARTED, |l| code(l.outcome())))
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// The eight features of every leg's current state, shape (n, 8) (NaN rows for legs not
    /// started).
    fn features<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.rows(py, |l| l.features())
    }

    /// Every leg's current state [Φ_h, Φ_k, Φ̇_h, Φ̇_k], shape (n, 4).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.rows(py, state_row)
    }

    /// The features followed by the state, shape (n, 12).
    fn features_and_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.rows(py, |l| {
            let (f, s) = (l.features(), state_row(l));
            let mut r = [0.0; 12];
            r[..8].copy_from_slice(&f);
            r[8..].copy_from_slice(&s);
            r
        })
    }

    /// Every leg's hip→knee→foot geometry: (n, 4) rows [knee_x, knee_y, foot_x, foot_y] (m).
    fn joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.rows(py, |l| {
            let k = l.kinematics();
            [k.knee_x_m, k.knee_y_m, k.foot_x_m, k.foot_y_m]
        })
    }

    /// Time of every leg's current state (s).
    fn t_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |l| l.t_s())
    }

    /// Steps taken by every leg.
    fn steps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<i64> = self
            .legs
            .iter()
            .map(|l| l.as_ref().map_or(0, |l| l.steps() as i64))
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// Every leg's target leg angle (deg).
    fn alpha_tgt_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |l| l.initial().alpha_tgt_rad.to_degrees())
    }

    /// Leg angle at touchdown (deg); NaN unless the leg touched down.
    fn alpha_end_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |l| l.alpha_end_rad().map_or(f64::NAN, f64::to_degrees))
    }

    /// Landing error |α_end − α_tgt| (deg); NaN unless the leg touched down.
    fn error_deg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |l| l.error_deg().unwrap_or(f64::NAN))
    }

    /// Ground height −l_td sin α_tgt of every leg (m).
    fn ground_y_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let l_td = self.sc.touchdown_length_m();
        self.column(py, |l| -l_td * l.initial().alpha_tgt_rad.sin())
    }
}
