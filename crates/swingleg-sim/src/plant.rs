//! The plant: a planar double pendulum with point masses at the rod midpoints, hip fixed.

use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::state::{State, Torque};

/// Physical parameters of the leg. Defaults are the paper's values.
///
/// Both rods are massless; each segment's mass is a point at the rod's midpoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PlantParams {
    /// Thigh point mass m_t, kg (at the thigh's midpoint). Default 7.3.
    pub thigh_mass_kg: f64,
    /// Shank point mass m_s, kg (at the shank's midpoint). Default 4.3.
    pub shank_mass_kg: f64,
    /// Thigh length l_t (hip to knee), m. Default 0.5.
    pub thigh_length_m: f64,
    /// Shank length l_s (knee to foot), m. Default 0.5.
    pub shank_length_m: f64,
    /// Gravitational acceleration g along −y, m/s². Default 9.81.
    pub gravity_m_s2: f64,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            thigh_mass_kg: 7.3,
            shank_mass_kg: 4.3,
            thigh_length_m: 0.5,
            shank_length_m: 0.5,
            gravity_m_s2: 9.81,
        }
    }
}

impl PlantParams {
    /// Straight-leg length l0 = l_t + l_s, m.
    #[inline]
    pub fn full_length_m(&self) -> f64 {
        self.thigh_length_m + self.shank_length_m
    }

    /// Checks that masses and lengths are finite and strictly positive (a zero shank mass
    /// makes the mass matrix singular) and gravity finite and non-negative.
    ///
    /// Values that pass those checks but mean nothing physical (issue 14: `gravity_m_s2 =
    /// 1e30` made every demonstration diverge) are refused too: masses at most
    /// [`MAX_MASS_KG`], lengths at most [`MAX_LENGTH_M`], gravity at most [`MAX_GRAVITY_M_S2`].
    pub fn validate(&self) -> Result<(), SimError> {
        positive("plant.thigh_mass_kg", self.thigh_mass_kg, "a mass in kg")?;
        positive("plant.shank_mass_kg", self.shank_mass_kg, "a mass in kg")?;
        positive("plant.thigh_length_m", self.thigh_length_m, "a length in m")?;
        positive("plant.shank_length_m", self.shank_length_m, "a length in m")?;
        let g = self.gravity_m_s2;
        if !g.is_finite() || g < 0.0 {
            return Err(SimError::InvalidParameter {
                name: "plant.gravity_m_s2",
                value: g,
                reason: "gravity must be finite and >= 0 (it points along -y; 9.81 on Earth)"
                    .into(),
            });
        }
        at_most(
            "plant.thigh_mass_kg",
            self.thigh_mass_kg,
            MAX_MASS_KG,
            "kg (default 7.3)",
        )?;
        at_most(
            "plant.shank_mass_kg",
            self.shank_mass_kg,
            MAX_MASS_KG,
            "kg (default 4.3)",
        )?;
        at_most(
            "plant.thigh_length_m",
            self.thigh_length_m,
            MAX_LENGTH_M,
            "m (default 0.5)",
        )?;
        at_most(
            "plant.shank_length_m",
            self.shank_length_m,
            MAX_LENGTH_M,
            "m (default 0.5)",
        )?;
        at_most(
            "plant.gravity_m_s2",
            g,
            MAX_GRAVITY_M_S2,
            "m/s² (9.81 on Earth, 24.8 on Jupiter)",
        )
    }
}

/// Largest segment mass accepted, kg (the defaults are 7.3 and 4.3).
pub const MAX_MASS_KG: f64 = 1000.0;
/// Largest segment length accepted, m (the defaults are 0.5).
pub const MAX_LENGTH_M: f64 = 10.0;
/// Largest gravity accepted, m/s² (about 10 g; 9.81 on Earth).
pub const MAX_GRAVITY_M_S2: f64 = 100.0;

/// Refuses a value above a physical bound, naming the field, the bound and the unit.
pub(crate) fn at_most(
    name: &'static str,
    value: f64,
    max: f64,
    unit: &str,
) -> Result<(), SimError> {
    if value.abs() <= max {
        return Ok(());
    }
    Err(SimError::InvalidParameter {
        name,
        value,
        reason: format!(
            "is physically meaningless here: its magnitude must be at most {max} {unit}"
        ),
    })
}

pub(crate) fn positive(name: &'static str, value: f64, what: &str) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name,
            value,
            reason: format!("must be {what}, finite and strictly positive"),
        })
    }
}

/// Joint accelerations [Φ̈_h, Φ̈_k] in rad/s² from M(q) q̈ + h(q, q̇) = τ.
///
/// With m1 = m_t, m2 = m_s, l1 = l_t, l2 = l_s, c = m2 l1 l2 sin Φ_k:
/// - M11 = m1 l1²/4 + m2 (l1² + l2²/4 − l1 l2 cos Φ_k), M12 = m2 (l1 l2 cos Φ_k / 2 − l2²/4),
///   M22 = m2 l2²/4;
/// - h1 = −g (m1 l1/2 + m2 l1) sin Φ_h + g m2 (l2/2) sin(Φ_h − Φ_k) + c Φ̇_h Φ̇_k − (c/2) Φ̇_k²;
/// - h2 = −g m2 (l2/2) sin(Φ_h − Φ_k) − (c/2) Φ̇_h².
///
/// The 2×2 system is solved by hand (Cramer's rule); det M = M11 M22 − M12² > 0 for positive
/// masses (it equals m1 m2 l1² l2²/16 + m2² l1² l2² sin²Φ_k / 4).
#[inline]
pub fn accelerations(p: &PlantParams, s: &State, tau: Torque) -> [f64; 2] {
    let hip = s.hip_angle_rad.sin_cos();
    let knee = s.knee_angle_rad.sin_cos();
    accel_trig(
        p,
        hip,
        knee,
        s.hip_velocity_rad_s,
        s.knee_velocity_rad_s,
        tau,
    )
}

/// [`accelerations`] with (sin, cos) of Φ_h and Φ_k given.
#[inline(always)]
fn accel_trig(
    p: &PlantParams,
    (sh, ch): (f64, f64),
    (sk, ck): (f64, f64),
    dh: f64,
    dk: f64,
    tau: Torque,
) -> [f64; 2] {
    let (m1, m2) = (p.thigh_mass_kg, p.shank_mass_kg);
    let (l1, l2, g) = (p.thigh_length_m, p.shank_length_m, p.gravity_m_s2);
    // sin(Φ_h − Φ_k) without a third trigonometric call.
    let s_hk = sh * ck - ch * sk;

    let l1l2 = l1 * l2;
    let l2sq4 = 0.25 * l2 * l2;
    let m11 = 0.25 * m1 * l1 * l1 + m2 * (l1 * l1 + l2sq4 - l1l2 * ck);
    let m12 = m2 * (0.5 * l1l2 * ck - l2sq4);
    let m22 = m2 * l2sq4;

    let c = m2 * l1l2 * sk;
    let grav2 = g * m2 * 0.5 * l2 * s_hk;
    let h1 = -g * (0.5 * m1 * l1 + m2 * l1) * sh + grav2 + c * dh * dk - 0.5 * c * dk * dk;
    let h2 = -grav2 - 0.5 * c * dh * dh;

    let r1 = tau.hip_nm - h1;
    let r2 = tau.knee_nm - h2;
    let inv_det = 1.0 / (m11 * m22 - m12 * m12);
    [
        (m22 * r1 - m12 * r2) * inv_det,
        (m11 * r2 - m12 * r1) * inv_det,
    ]
}

/// Largest angle increment (rad) for which [`shifted_sin_cos`] uses its series.
const SERIES_MAX_RAD: f64 = 0.1;

/// (sin, cos) of `x + d` from (sin x, cos x) = `sc` by the addition theorem, with sin d and
/// cos d − 1 from their Taylor series when |d| ≤ 0.1 (truncation below 3e-18 relative, i.e.
/// under one ulp); otherwise (or for non-finite d) a direct `sin_cos(x_plus_d)`.
#[inline(always)]
fn shifted_sin_cos((s, c): (f64, f64), d: f64, x_plus_d: f64) -> (f64, f64) {
    if d.abs() <= SERIES_MAX_RAD {
        let d2 = d * d;
        // sin d = d (1 − d²/6 + d⁴/120 − d⁶/5040 + d⁸/362880)
        let sd = d
            * (1.0
                + d2 * (-1.0 / 6.0
                    + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0 + d2 * (1.0 / 362_880.0)))));
        // cos d − 1 = −d²/2 + d⁴/24 − d⁶/720 + d⁸/40320 − d¹⁰/3628800
        let cdm1 = d2
            * (-0.5
                + d2 * (1.0 / 24.0
                    + d2 * (-1.0 / 720.0 + d2 * (1.0 / 40_320.0 + d2 * (-1.0 / 3_628_800.0)))));
        (s + (s * cdm1 + c * sd), c + (c * cdm1 - s * sd))
    } else {
        x_plus_d.sin_cos()
    }
}

#[inline(always)]
fn axpy(s: &State, a: f64, d: &State) -> State {
    State {
        hip_angle_rad: s.hip_angle_rad + a * d.hip_angle_rad,
        knee_angle_rad: s.knee_angle_rad + a * d.knee_angle_rad,
        hip_velocity_rad_s: s.hip_velocity_rad_s + a * d.hip_velocity_rad_s,
        knee_velocity_rad_s: s.knee_velocity_rad_s + a * d.knee_velocity_rad_s,
    }
}

/// Derivative of the RK4 stage state `s + a·k`, reusing the trigonometry of `s`.
#[inline(always)]
fn stage(
    p: &PlantParams,
    s: &State,
    trig: ((f64, f64), (f64, f64)),
    a: f64,
    k: &State,
    tau: Torque,
) -> State {
    let x = axpy(s, a, k);
    let hip = shifted_sin_cos(trig.0, a * k.hip_angle_rad, x.hip_angle_rad);
    let knee = shifted_sin_cos(trig.1, a * k.knee_angle_rad, x.knee_angle_rad);
    let [ah, ak] = accel_trig(
        p,
        hip,
        knee,
        x.hip_velocity_rad_s,
        x.knee_velocity_rad_s,
        tau,
    );
    State {
        hip_angle_rad: x.hip_velocity_rad_s,
        knee_angle_rad: x.knee_velocity_rad_s,
        hip_velocity_rad_s: ah,
        knee_velocity_rad_s: ak,
    }
}

/// One classic fourth-order Runge–Kutta step of length `dt_s` seconds, with `tau` held
/// constant over the step. Pure: the same inputs give the same bits.
///
/// For speed, sin and cos are evaluated once per step (at the step's start); the three later
/// stages get theirs by the addition theorem with a short series in the angle increment
/// (a few 10⁻³ rad at 1 ms), accurate to about one ulp. Large increments fall back to direct
/// evaluation.
#[inline]
pub fn rk4_step(p: &PlantParams, s: State, tau: Torque, dt_s: f64) -> State {
    rk4_step_trig(p, s, Trig::of(&s), tau, dt_s)
}

/// (sin, cos) of Φ_h and of Φ_k of one state, shared by kinematics and the RK4 step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trig {
    pub(crate) hip: (f64, f64),
    pub(crate) knee: (f64, f64),
}

impl Trig {
    #[inline(always)]
    pub(crate) fn of(s: &State) -> Self {
        Self {
            hip: s.hip_angle_rad.sin_cos(),
            knee: s.knee_angle_rad.sin_cos(),
        }
    }
}

/// [`rk4_step`] with the trigonometry of `s` given (`trig` must be `Trig::of(&s)`).
#[inline(always)]
pub(crate) fn rk4_step_trig(
    p: &PlantParams,
    s: State,
    trig: Trig,
    tau: Torque,
    dt_s: f64,
) -> State {
    let trig = (trig.hip, trig.knee);
    let [ah, ak] = accel_trig(
        p,
        trig.0,
        trig.1,
        s.hip_velocity_rad_s,
        s.knee_velocity_rad_s,
        tau,
    );
    let k1 = State {
        hip_angle_rad: s.hip_velocity_rad_s,
        knee_angle_rad: s.knee_velocity_rad_s,
        hip_velocity_rad_s: ah,
        knee_velocity_rad_s: ak,
    };
    let k2 = stage(p, &s, trig, 0.5 * dt_s, &k1, tau);
    let k3 = stage(p, &s, trig, 0.5 * dt_s, &k2, tau);
    let k4 = stage(p, &s, trig, dt_s, &k3, tau);
    let w = dt_s / 6.0;
    State {
        hip_angle_rad: s.hip_angle_rad
            + w * (k1.hip_angle_rad
                + 2.0 * (k2.hip_angle_rad + k3.hip_angle_rad)
                + k4.hip_angle_rad),
        knee_angle_rad: s.knee_angle_rad
            + w * (k1.knee_angle_rad
                + 2.0 * (k2.knee_angle_rad + k3.knee_angle_rad)
                + k4.knee_angle_rad),
        hip_velocity_rad_s: s.hip_velocity_rad_s
            + w * (k1.hip_velocity_rad_s
                + 2.0 * (k2.hip_velocity_rad_s + k3.hip_velocity_rad_s)
                + k4.hip_velocity_rad_s),
        knee_velocity_rad_s: s.knee_velocity_rad_s
            + w * (k1.knee_velocity_rad_s
                + 2.0 * (k2.knee_velocity_rad_s + k3.knee_velocity_rad_s)
                + k4.knee_velocity_rad_s),
    }
}

/// Leg geometry and leg-angle rate derived from a state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kinematics {
    /// Leg angle α of the hip→foot line, rad, measured from the forward horizontal (+x)
    /// downwards; α > π/2 means the foot is behind the hip. α = Φ_h − Φ_k/2 for equal segments.
    pub leg_angle_rad: f64,
    /// α̇, rad/s; Φ̇_h − Φ̇_k/2 for equal segments (exact, no filter).
    pub leg_angle_rate_rad_s: f64,
    /// Hip-to-foot distance l, m (2 l_t |sin(Φ_k/2)| for equal segments).
    pub leg_length_m: f64,
    /// Knee position x (forward), m.
    pub knee_x_m: f64,
    /// Knee position y (up), m.
    pub knee_y_m: f64,
    /// Foot position x (forward), m.
    pub foot_x_m: f64,
    /// Foot position y (up), m.
    pub foot_y_m: f64,
}

/// Leg angle, its rate, leg length, knee and foot positions.
///
/// Positions: knee = l_t (sin Φ_h, cos Φ_h), foot = knee − l_s (sin(Φ_h − Φ_k), cos(Φ_h − Φ_k)).
/// Leg length l = √(l_t² + l_s² − 2 l_t l_s cos Φ_k). For equal segments (the default) the
/// leg angle is α = Φ_h − Φ_k/2 (`docs/spec.md#plant`), unwrapped, and α̇ = Φ̇_h − Φ̇_k/2. For
/// unequal segments α = Φ_h − π/2 + β with β = atan2(l_s sin Φ_k, l_t − l_s cos Φ_k) the triangle's
/// angle at the hip, and α̇ = Φ̇_h + Φ̇_k l_s (l_t cos Φ_k − l_s) / l²; both reduce to the
/// equal-segment formulas when l_t = l_s and 0 < Φ_k < 2π.
#[inline]
pub fn kinematics(p: &PlantParams, s: &State) -> Kinematics {
    kinematics_trig(p, s, Trig::of(s))
}

/// [`kinematics`] with the trigonometry of `s` given.
#[inline(always)]
pub(crate) fn kinematics_trig(p: &PlantParams, s: &State, trig: Trig) -> Kinematics {
    let (l1, l2) = (p.thigh_length_m, p.shank_length_m);
    let (sh, ch) = trig.hip;
    let (sk, ck) = trig.knee;
    let s_hk = sh * ck - ch * sk;
    let c_hk = ch * ck + sh * sk;
    let knee_x = l1 * sh;
    let knee_y = l1 * ch;
    let foot_x = knee_x - l2 * s_hk;
    let foot_y = knee_y - l2 * c_hk;
    let l_sq = (l1 * l1 + l2 * l2 - 2.0 * l1 * l2 * ck).max(0.0);
    let leg_length = l_sq.sqrt();
    let (alpha, alpha_rate) = if l1 == l2 {
        (
            s.hip_angle_rad - 0.5 * s.knee_angle_rad,
            s.hip_velocity_rad_s - 0.5 * s.knee_velocity_rad_s,
        )
    } else {
        let beta = (l2 * sk).atan2(l1 - l2 * ck);
        let dbeta = if l_sq > 0.0 {
            l2 * (l1 * ck - l2) / l_sq
        } else {
            0.0
        };
        (
            s.hip_angle_rad - std::f64::consts::FRAC_PI_2 + beta,
            s.hip_velocity_rad_s + dbeta * s.knee_velocity_rad_s,
        )
    };
    Kinematics {
        leg_angle_rad: alpha,
        leg_angle_rate_rad_s: alpha_rate,
        leg_length_m: leg_length,
        knee_x_m: knee_x,
        knee_y_m: knee_y,
        foot_x_m: foot_x,
        foot_y_m: foot_y,
    }
}

/// Mechanical energy T + V in J, potential zero at the hip height (y = 0).
///
/// Computed from the Cartesian velocities of the two point masses, independently of the mass
/// matrix used by [`accelerations`], so that energy tests check the equations of motion:
/// v_t = (l_t/2) Φ̇_h (cos Φ_h, −sin Φ_h), v_s = l_t Φ̇_h (cos Φ_h, −sin Φ_h) +
/// (l_s/2) ψ̇ (−cos ψ, sin ψ) with ψ = Φ_h − Φ_k; T = ½ m_t |v_t|² + ½ m_s |v_s|²,
/// V = g (m_t (l_t/2) cos Φ_h + m_s (l_t cos Φ_h − (l_s/2) cos ψ)).
pub fn mechanical_energy_j(p: &PlantParams, s: &State) -> f64 {
    let (m1, m2) = (p.thigh_mass_kg, p.shank_mass_kg);
    let (l1, l2, g) = (p.thigh_length_m, p.shank_length_m, p.gravity_m_s2);
    let (sh, ch) = s.hip_angle_rad.sin_cos();
    let psi = s.hip_angle_rad - s.knee_angle_rad;
    let (sp, cp) = psi.sin_cos();
    let dh = s.hip_velocity_rad_s;
    let dpsi = s.hip_velocity_rad_s - s.knee_velocity_rad_s;
    let (v1x, v1y) = (0.5 * l1 * dh * ch, -0.5 * l1 * dh * sh);
    let v2x = l1 * dh * ch - 0.5 * l2 * dpsi * cp;
    let v2y = -l1 * dh * sh + 0.5 * l2 * dpsi * sp;
    let kinetic = 0.5 * m1 * (v1x * v1x + v1y * v1y) + 0.5 * m2 * (v2x * v2x + v2y * v2y);
    let potential = g * (m1 * 0.5 * l1 * ch + m2 * (l1 * ch - 0.5 * l2 * cp));
    kinetic + potential
}
