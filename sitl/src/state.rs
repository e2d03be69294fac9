//! The rigid-body state of the vehicle's centre of mass.
use nalgebra::{UnitQuaternion, Vector3};

/// Position and velocity of the CoM in world ENU (m, m/s), attitude body FLU -> world ENU, and body
/// angular velocity in FLU (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// CoM position in W, m.
    pub p: Vector3<f64>,
    /// CoM velocity in W, m/s.
    pub v: Vector3<f64>,
    /// Attitude: rotates body vectors into the world frame.
    pub q: UnitQuaternion<f64>,
    /// Body angular velocity, rad/s.
    pub w: Vector3<f64>,
}

impl State {
    /// At rest at `p`, level, zero yaw.
    pub fn at_rest(p: Vector3<f64>) -> Self {
        State { p, v: Vector3::zeros(), q: UnitQuaternion::identity(), w: Vector3::zeros() }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.p.iter().chain(self.v.iter()).chain(self.w.iter()).all(|x| x.is_finite())
            && self.q.coords.iter().all(|x| x.is_finite())
    }
}
