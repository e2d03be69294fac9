//! Reference trajectories, chosen in TOML: the paper's figure-8 (eq. 26), hover and a circle.
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A reference point: position, velocity, acceleration and jerk in world ENU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefPoint {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub a: Vector3<f64>,
    /// Jerk, m/s^3 (the classical controllers' body-rate feedforward; the policies never see it).
    pub j: Vector3<f64>,
}

impl RefPoint {
    /// A point with no jerk (holds, descents, the failsafe's references).
    pub fn new(p: Vector3<f64>, v: Vector3<f64>, a: Vector3<f64>) -> Self {
        RefPoint { p, v, a, j: Vector3::zeros() }
    }
}

/// A reference trajectory. TOML: `kind = "figure8" | "hover" | "circle"` plus its fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Reference {
    /// Eq. 26 generalised: x = ax cos(2 pi t / period), z = az sin(4 pi t / period), y = 0, around
    /// `center`. The paper's values are the defaults: ax = 1, az = 0.5, period 10 s.
    Figure8 {
        #[serde(default = "one")]
        amplitude_x: f64,
        #[serde(default = "half")]
        amplitude_z: f64,
        #[serde(default = "ten")]
        period: f64,
        #[serde(default)]
        center: [f64; 3],
    },
    /// Hold `position` (m, ENU).
    Hover { position: [f64; 3] },
    /// A circle of `radius` in the xOz plane around `center`, one lap per `period` seconds,
    /// starting at center + (radius, 0, 0).
    Circle {
        radius: f64,
        period: f64,
        #[serde(default)]
        center: [f64; 3],
    },
}

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
fn ten() -> f64 {
    10.0
}

impl Default for Reference {
    fn default() -> Self {
        Reference::figure8()
    }
}

impl Reference {
    /// The paper's figure-8 (eq. 26).
    pub const fn figure8() -> Self {
        Reference::Figure8 { amplitude_x: 1.0, amplitude_z: 0.5, period: 10.0, center: [0.0; 3] }
    }

    /// The reference at time `t`, s.
    pub fn sample(&self, t: f64) -> RefPoint {
        match *self {
            Reference::Figure8 { amplitude_x: ax, amplitude_z: az, period, center } => {
                let w = 2.0 * PI / period;
                let (s1, c1) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                RefPoint {
                    p: Vector3::new(center[0] + ax * c1, center[1], center[2] + az * s2),
                    v: Vector3::new(-ax * w * s1, 0.0, 2.0 * az * w * c2),
                    a: Vector3::new(-ax * w * w * c1, 0.0, -4.0 * az * w * w * s2),
                    j: Vector3::new(ax * w * w * w * s1, 0.0, -8.0 * az * w * w * w * c2),
                }
            }
            Reference::Hover { position } => RefPoint::new(Vector3::from(position), Vector3::zeros(), Vector3::zeros()),
            Reference::Circle { radius: r, period, center } => {
                let w = 2.0 * PI / period;
                let (s, c) = (w * t).sin_cos();
                RefPoint {
                    p: Vector3::new(center[0] + r * c, center[1], center[2] + r * s),
                    v: Vector3::new(-r * w * s, 0.0, r * w * c),
                    a: Vector3::new(-r * w * w * c, 0.0, -r * w * w * s),
                    j: Vector3::new(r * w * w * w * s, 0.0, -r * w * w * w * c),
                }
            }
        }
    }

    /// Checks that the numbers describe a trajectory (finite, positive periods and sizes).
    pub fn validate(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Reference::Figure8 { amplitude_x, amplitude_z, period, center } => {
                if !(finite(&[*amplitude_x, *amplitude_z]) && finite(center)) {
                    return Err("figure8 values must be finite".into());
                }
                if !(period.is_finite() && *period > 0.0) {
                    return Err(format!("figure8 period must be > 0, got {period}"));
                }
            }
            Reference::Hover { position } => {
                if !finite(position) {
                    return Err("hover position must be finite".into());
                }
            }
            Reference::Circle { radius, period, center } => {
                if !(radius.is_finite() && *radius > 0.0 && period.is_finite() && *period > 0.0 && finite(center)) {
                    return Err(format!("circle needs radius > 0 and period > 0, got {radius}, {period}"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_acceleration_and_jerk_are_the_derivatives_of_position() {
        for r in [Reference::figure8(), Reference::Circle { radius: 0.7, period: 6.0, center: [0.1, 0.2, 0.3] }] {
            for &t in &[0.0, 1.3, 7.7] {
                let h = 1e-5;
                let (a, b, c) = (r.sample(t - h), r.sample(t), r.sample(t + h));
                assert!(((c.p - a.p) / (2.0 * h) - b.v).norm() < 1e-8);
                assert!(((c.v - a.v) / (2.0 * h) - b.a).norm() < 1e-8);
                assert!(((c.a - a.a) / (2.0 * h) - b.j).norm() < 1e-8);
            }
        }
    }

    #[test]
    fn the_figure8_is_eq_26() {
        let s = Reference::figure8().sample(3.0);
        assert!((s.p.x - (PI * 3.0 / 5.0).cos()).abs() < 1e-15);
        assert!((s.p.z - 0.5 * (2.0 * PI * 3.0 / 5.0).sin()).abs() < 1e-15);
        assert_eq!(s.p.y, 0.0);
    }
}
