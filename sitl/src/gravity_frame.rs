//! Disturbance feedforward for a controller that sees only the error state (issue 21 item 3): the
//! paper's eq.-6 policies take no reference acceleration, so `a_ref - d` cannot reach them. The
//! companion instead shows them the world in which the disturbance is part of gravity.
//!
//! MODEL.md's translational dynamics with an unmodelled acceleration d (world, m/s^2):
//! v' = R e3 T/m - g e3 + d = R e3 T/m - g_e u, with u = (g e3 - d) / g_e and g_e = |g e3 - d|.
//! Let Q be the smallest rotation taking u to e3. The error e = p - p_ref, seen as Q e, obeys
//! (Q e)'' = (Q R) e3 T/m - g_e e3 - Q a_ref: the vehicle of attitude Q R in a world whose gravity
//! is g_e, straight down, tracking the reference acceleration Q a_ref (= a_ref to first order in
//! |d|/g). So the controller is handed the errors rotated by Q (about the reference point) and
//! the attitude Q R (body rates unchanged), and its rotor speeds are scaled by sqrt(g_e / g)
//! (thrust and torques go as n^2): levelling what it sees tilts the vehicle against d, and its
//! hover thrust carries g_e. With d = 0 (below [`ROUNDING`]) this is the identity, to the bit.
use crate::state::State;
use crate::trajectory::RefPoint;
use nalgebra::{UnitQuaternion, Vector3};

/// An estimate below this (m/s^2) is the rounding of an exact model's prediction (the nominal
/// world's stays below 1e-14 on the four shipped missions), not a disturbance: the frame is
/// then the identity, so a nominal flight is the bare controller's to the bit. 1 N of gust on
/// this vehicle is 0.58 m/s^2.
pub const ROUNDING: f64 = 1e-9;

/// The frame in which the disturbance `d` is part of gravity (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityFrame {
    q: UnitQuaternion<f64>,
    scale: f64,
}

impl GravityFrame {
    /// The frame for the unmodelled acceleration `d` (world, m/s^2) under gravity `g` (m/s^2).
    /// A disturbance that would cancel gravity (|g e3 - d| below g / 2) is clipped there; one
    /// below [`ROUNDING`] is none.
    pub fn new(d: &Vector3<f64>, g: f64) -> Self {
        if d.norm() < ROUNDING {
            return GravityFrame { q: UnitQuaternion::identity(), scale: 1.0 };
        }
        let mut up = Vector3::new(0.0, 0.0, g) - d;
        if up.z < 0.5 * g {
            up.z = 0.5 * g;
        }
        let q = UnitQuaternion::rotation_between(&up, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity);
        GravityFrame { q, scale: (up.norm() / g).sqrt() }
    }

    /// True when the frame changes nothing (d = 0).
    pub fn is_identity(&self) -> bool {
        self.scale == 1.0 && self.q == UnitQuaternion::identity()
    }

    /// The state `s` as the controller is shown it against reference point `r`.
    pub fn state(&self, s: &State, r: &RefPoint) -> State {
        if self.is_identity() {
            return *s;
        }
        State { p: r.p + self.q * (s.p - r.p), v: r.v + self.q * (s.v - r.v), q: self.q * s.q, w: s.w }
    }

    /// The rotor speeds (rad/s) that fly the controller's `n` in the real world.
    pub fn rotors(&self, n: [f64; 4]) -> [f64; 4] {
        n.map(|x| x * self.scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_disturbance_is_the_identity_and_a_sideways_one_tilts_the_seen_vertical() {
        let r = RefPoint::new(Vector3::new(1.0, 2.0, 3.0), Vector3::zeros(), Vector3::zeros());
        let mut s = State::at_rest(Vector3::new(1.1, 2.0, 3.0));
        s.v = Vector3::new(0.3, -0.1, 0.2);
        let none = GravityFrame::new(&Vector3::new(1e-13, -1e-13, 1e-13), 9.81);
        assert!(none.is_identity());
        assert!(!GravityFrame::new(&Vector3::new(0.0, 1e-6, 0.0), 9.81).is_identity());
        assert_eq!(none.state(&s, &r), s);
        assert_eq!(none.rotors([1.0, 2.0, 3.0, 4.0]), [1.0, 2.0, 3.0, 4.0]);

        // A push toward +y: the rotors must lean toward -y, so the vehicle held level is shown
        // rolled toward +y (its body z seen with a +y component), and told to level.
        let d = Vector3::new(0.0, 0.5, 0.0);
        let f = GravityFrame::new(&d, 9.81);
        let seen = f.state(&s, &r);
        let bz = seen.q * Vector3::z();
        assert!(bz.y > 0.0 && (bz.y - 0.5 / (9.81f64.powi(2) + 0.25).sqrt()).abs() < 1e-12, "{bz}");
        // The attitude the controller levels is the one whose thrust cancels d.
        let level_seen = f.q.inverse();
        let thrust_dir = level_seen * Vector3::z();
        let needed = (Vector3::new(0.0, 0.0, 9.81) - d).normalize();
        assert!((thrust_dir - needed).norm() < 1e-12);
        // Errors rotate about the reference point; their length is kept.
        assert!(((seen.p - r.p).norm() - (s.p - r.p).norm()).abs() < 1e-12);
        assert_eq!(seen.w, s.w);
        // Thrust (n^2) scales with the effective gravity.
        let n = f.rotors([100.0; 4])[0];
        assert!((n * n / 1e4 - (9.81f64.powi(2) + 0.25).sqrt() / 9.81).abs() < 1e-12);
    }

    #[test]
    fn an_updraft_lightens_the_thrust_and_a_huge_one_is_clipped() {
        let f = GravityFrame::new(&Vector3::new(0.0, 0.0, 0.981), 9.81);
        assert!((f.rotors([1.0; 4])[0].powi(2) - 0.9).abs() < 1e-12);
        let clipped = GravityFrame::new(&Vector3::new(0.0, 0.0, 50.0), 9.81);
        assert!((clipped.rotors([1.0; 4])[0].powi(2) - 0.5).abs() < 1e-12);
    }
}
