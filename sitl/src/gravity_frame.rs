//! Disturbance feedforward for the learned policies (issue 21 item 3): the paper's eq.-6 policies
//! take no reference acceleration, so `a_ref - d` cannot reach them, and the `ff15` ones fly
//! better shown the same frame (docs/training.md). The companion shows them the world in which
//! the disturbance is part of gravity, and an `ff15` policy its reference acceleration in it
//! ([`GravityFrame::reference`]).
//!
//! MODEL.md's translational dynamics with an unmodelled acceleration d (world, m/s^2):
//! v' = R e3 T/m - g e3 + d = R e3 T/m - g_e u, with u = (g e3 - d) / g_e and g_e = |g e3 - d|.
//! Let Q be the smallest rotation taking u to e3. The error e = p - p_ref, seen as Q e, obeys
//! (Q e)'' = (Q R) e3 T/m - g_e e3 - Q a_ref: the vehicle of attitude Q R in a world whose gravity
//! is g_e, straight down, tracking the reference acceleration Q a_ref (= a_ref to first order in
//! |d|/g). So the controller is handed the errors rotated by Q (about the reference point) and
//! the attitude Q R (body rates unchanged), and its collective thrust is scaled by g_e / g with
//! its body torques kept (the rotor speeds re-mixed, [`crate::mixer`]): levelling what it sees
//! tilts the vehicle against d, and its hover thrust carries g_e. (Scaling the rotor speeds
//! alone would scale the torques too, a stiffer attitude loop on the same inertia: single:1
//! under +20 % mass then lost 3.1 reward in the robustness sweep.) With d = 0 (below [`ROUNDING`]) this is the identity, to the bit.
use crate::dynamics::rotor_wrench;
use crate::mass::MassProps;
use crate::mixer::Mixer;
use crate::params::VehicleParams;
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
    /// g_e / g: the collective thrust's scale.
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
        GravityFrame { q, scale: up.norm() / g }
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

    /// The reference point `r` as the controller is shown it: its acceleration rotated by Q and
    /// divided by g_e / g (the controller's thrust is scaled by g_e / g, so Q a_ref in the real
    /// world is (g / g_e) Q a_ref in the one it sees); position and velocity, the centre of the
    /// rotation, as they are.
    pub fn reference(&self, r: &RefPoint) -> RefPoint {
        if self.is_identity() {
            return *r;
        }
        RefPoint { a: self.q * r.a / self.scale, ..*r }
    }

    /// The rotor speeds (rad/s) that fly the controller's `n` in the real world: its collective
    /// thrust times g_e / g, its body torques as they are, on `params`' vehicle with the mass
    /// properties `props` gives (asked for only when the frame is not the identity).
    pub fn rotors(&self, params: &VehicleParams, props: impl FnOnce() -> MassProps, n: [f64; 4]) -> [f64; 4] {
        if self.is_identity() {
            return n;
        }
        let props = props();
        let (t, tau) = rotor_wrench(params, &props, &n);
        Mixer::new(params, &props).speeds(t * self.scale, &tau)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props() -> (VehicleParams, MassProps) {
        let p = VehicleParams::paper();
        let props = crate::mass::mass_props(&p, &crate::mass::hub_inertia(&p), &[0.15, 0.25, 0.2, 0.15]);
        (p, props)
    }

    #[test]
    fn zero_disturbance_is_the_identity_and_a_sideways_one_tilts_the_seen_vertical() {
        let (p, props) = props();
        let r = RefPoint::new(Vector3::new(1.0, 2.0, 3.0), Vector3::zeros(), Vector3::zeros());
        let mut s = State::at_rest(Vector3::new(1.1, 2.0, 3.0));
        s.v = Vector3::new(0.3, -0.1, 0.2);
        let none = GravityFrame::new(&Vector3::new(1e-13, -1e-13, 1e-13), 9.81);
        assert!(none.is_identity());
        assert!(!GravityFrame::new(&Vector3::new(0.0, 1e-6, 0.0), 9.81).is_identity());
        assert_eq!(none.state(&s, &r), s);
        assert_eq!(none.rotors(&p, || props, [1.0, 2.0, 3.0, 4.0]), [1.0, 2.0, 3.0, 4.0]);

        // A push toward +y: the rotors must lean toward -y, so the vehicle held level is shown
        // rolled toward +y (its body z seen with a +y component), and told to level.
        let d = Vector3::new(0.0, 0.5, 0.0);
        let f = GravityFrame::new(&d, 9.81);
        let seen = f.state(&s, &r);
        let bz = seen.q * Vector3::z();
        assert!(bz.y > 0.0 && (bz.y - 0.5 / (9.81f64.powi(2) + 0.25).sqrt()).abs() < 1e-12, "{bz}");
        // The attitude the controller levels is the one whose thrust cancels d.
        let thrust_dir = f.q.inverse() * Vector3::z();
        let needed = (Vector3::new(0.0, 0.0, 9.81) - d).normalize();
        assert!((thrust_dir - needed).norm() < 1e-12);
        // Errors rotate about the reference point; their length is kept.
        assert!(((seen.p - r.p).norm() - (s.p - r.p).norm()).abs() < 1e-12);
        assert_eq!(seen.w, s.w);
    }

    #[test]
    fn the_collective_carries_the_effective_gravity_and_the_torques_are_kept() {
        let (p, props) = props();
        let n = [420.0, 455.0, 438.0, 401.0];
        let (t0, tau0) = rotor_wrench(&p, &props, &n);
        for (d, scale) in [
            (Vector3::new(0.0, 0.0, 0.981), 0.9),
            (Vector3::new(0.0, 0.0, -0.981), 1.1),
            (Vector3::new(0.4, -0.3, 0.0), (9.81f64.powi(2) + 0.25).sqrt() / 9.81),
        ] {
            let out = GravityFrame::new(&d, 9.81).rotors(&p, || props, n);
            let (t, tau) = rotor_wrench(&p, &props, &out);
            assert!((t - t0 * scale).abs() < 1e-9 * t0, "{d}: thrust {t} vs {}", t0 * scale);
            assert!((tau - tau0).norm() < 1e-9, "{d}: torque {tau} vs {tau0}");
        }
        let clipped = GravityFrame::new(&Vector3::new(0.0, 0.0, 50.0), 9.81);
        assert!((rotor_wrench(&p, &props, &clipped.rotors(&p, || props, n)).0 - 0.5 * t0).abs() < 1e-9 * t0);
    }

    /// A controller that flies the reference acceleration it is shown, as a specific force
    /// a' + g e3 in its world, gets a_ref in the real one: the frame's thrust scale and rotation
    /// undo the shown acceleration's. Seen to fail with the division by the scale left out.
    #[test]
    fn the_reference_acceleration_shown_is_flown_as_the_true_one() {
        let g = 9.81;
        let r = RefPoint::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.5, 0.0, -0.2), Vector3::new(1.2, -0.4, 0.7));
        assert_eq!(GravityFrame::new(&Vector3::zeros(), g).reference(&r), r);
        for d in [Vector3::new(0.0, 0.5, 0.0), Vector3::new(0.4, -0.3, 0.9), Vector3::new(-0.2, 0.1, -1.1)] {
            let f = GravityFrame::new(&d, g);
            let shown = f.reference(&r);
            assert_eq!((shown.p, shown.v), (r.p, r.v));
            let real = f.q.inverse() * (shown.a + Vector3::new(0.0, 0.0, g)) * f.scale - Vector3::new(0.0, 0.0, g) + d;
            assert!((real - r.a).norm() < 1e-12, "{d}: {real} vs {}", r.a);
        }
    }
}
