//! The bottom layer: the leg's state and the joint torques, in the paper's coordinates and
//! units. Nothing here imports anything else of the crate.

use serde::{Deserialize, Serialize};

/// The leg's state: joint angles and velocities in the paper's coordinates.
///
/// Conventions (x forward, y up, hip at the origin):
/// - `hip_angle_rad` Φ_h: the thigh points along Φ_h − π/2 measured *clockwise* from +x, so
///   Φ_h = π is a thigh hanging straight down and Φ_h > π puts the knee behind the hip.
/// - `knee_angle_rad` Φ_k: interior knee angle, π = straight leg, smaller = more flexed. The
///   shank points along Φ_h − Φ_k + π/2 clockwise from +x.
/// - velocities are the time derivatives Φ̇_h, Φ̇_k in rad/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Hip angle Φ_h, rad.
    pub hip_angle_rad: f64,
    /// Interior knee angle Φ_k, rad (π = straight).
    pub knee_angle_rad: f64,
    /// Hip angular velocity Φ̇_h, rad/s.
    pub hip_velocity_rad_s: f64,
    /// Knee angular velocity Φ̇_k, rad/s (positive = extending).
    pub knee_velocity_rad_s: f64,
}

impl State {
    /// True when all four components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.hip_angle_rad.is_finite()
            && self.knee_angle_rad.is_finite()
            && self.hip_velocity_rad_s.is_finite()
            && self.knee_velocity_rad_s.is_finite()
    }
}

/// Joint torques, held constant over one integration step.
///
/// `hip_nm` is conjugate to Φ_h (positive raises Φ_h, i.e. swings the thigh backwards);
/// `knee_nm` is conjugate to Φ_k (positive extends the knee). Their power is
/// τ_h Φ̇_h + τ_k Φ̇_k.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Torque {
    /// Hip torque τ_h, N·m.
    pub hip_nm: f64,
    /// Knee torque τ_k, N·m.
    pub knee_nm: f64,
}

impl Torque {
    /// True when both components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.hip_nm.is_finite() && self.knee_nm.is_finite()
    }
}
