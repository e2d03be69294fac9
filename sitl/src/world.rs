//! The mission world (MODEL.md "Mission world"): channels are slots in walls across the path,
//! checked against the rotor disks and the hub.
use crate::mass::MassProps;
use crate::params::VehicleParams;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A slot of clear width `width` (along y) in a wall of thickness `length` (along x) and
/// height `height` (along z). The wall is |x - xc| <= L/2, |z - zc| <= h/2, |y - yc| >= w/2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// Centre (x_c, y_c, z_c), m, world ENU.
    pub center: [f64; 3],
    /// L, wall thickness along x, m.
    pub length: f64,
    /// h, wall height along z, m.
    pub height: f64,
    /// w, clear slot width along y, m.
    pub width: f64,
}

impl Channel {
    /// The paper's channel at (x, z) = (x_c, -0.5): L = 0.3, h = 0.4, w = 0.40 (MODEL.md).
    pub fn paper(x_c: f64) -> Self {
        Channel { center: [x_c, 0.0, -0.5], length: 0.3, height: 0.4, width: 0.40 }
    }

    /// Distance from point `q` to the wall region (0 inside it).
    pub fn wall_distance(&self, q: &Vector3<f64>) -> f64 {
        let [xc, yc, zc] = self.center;
        let dx = ((q.x - xc).abs() - self.length / 2.0).max(0.0);
        let dz = ((q.z - zc).abs() - self.height / 2.0).max(0.0);
        // The nearer of the two wall halves, y >= yc + w/2 and y <= yc - w/2.
        let dy = (self.width / 2.0 - (q.y - yc).abs()).max(0.0);
        (dx * dx + dy * dy + dz * dz).sqrt()
    }

    /// True if `p` is inside the slot's box (between the wall faces in x and z, inside the slot in y).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let [xc, yc, zc] = self.center;
        (p.x - xc).abs() <= self.length / 2.0
            && (p.z - zc).abs() <= self.height / 2.0
            && (p.y - yc).abs() < self.width / 2.0
    }

    /// Checks positive finite sizes; the message names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !self.center.iter().all(|x| x.is_finite()) {
            return Err(("center".into(), "must be finite".into()));
        }
        for (k, v) in [("length", self.length), ("height", self.height), ("width", self.width)] {
            if !(v.is_finite() && v > 0.0) {
                return Err((k.into(), format!("must be > 0, got {v}")));
            }
        }
        Ok(())
    }
}

/// The channels of a mission.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct World {
    pub channels: Vec<Channel>,
}

/// Sphere radii used for collision: rotor disks and the hub.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub r_prop: f64,
    pub hub_radius: f64,
}

/// The airframe's collision sphere centres in the world frame with the CoM at `p` and attitude
/// `q` (MODEL.md collision geometry): rotor i = p + R (r_i - c), hub = p - R c.
pub fn airframe_spheres(
    props: &MassProps,
    p: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
) -> ([Vector3<f64>; 4], Vector3<f64>) {
    (std::array::from_fn(|i| p + q * props.levers[i]), p - q * props.com)
}

impl Footprint {
    /// The vehicle's rotor-disk and hub radii.
    pub fn of(p: &VehicleParams) -> Self {
        Footprint { r_prop: p.r_prop, hub_radius: p.hub_radius }
    }

    /// Clearance (m) of the rotor spheres at `rotors` and the hub sphere at `hub` to `c`'s walls;
    /// negative means a collision. THE airframe-to-wall clearance: the flight's collision check,
    /// the scheduler's prediction and the fence's slot check use it.
    pub fn clearance(&self, c: &Channel, rotors: &[Vector3<f64>; 4], hub: &Vector3<f64>) -> f64 {
        let mut best = f64::INFINITY;
        for r in rotors {
            best = best.min(c.wall_distance(r) - self.r_prop);
        }
        best.min(c.wall_distance(hub) - self.hub_radius)
    }

    /// The spheres' lateral reach (m) from the CoM along body y: the half-width of the vehicle
    /// seen from ahead, level, with the spheres at `rotors` and `hub` relative to the CoM.
    pub fn half_width(&self, rotors: &[Vector3<f64>; 4], hub: &Vector3<f64>) -> f64 {
        let rotor = rotors.iter().map(|l| l.y.abs()).fold(0.0, f64::max) + self.r_prop;
        rotor.max(self.hub_radius + hub.y.abs())
    }
}

impl World {
    /// Minimum clearance (m) of the rotor spheres and hub sphere to any wall; negative means a
    /// collision; +inf with no channels.
    pub fn clearance(&self, rotors: &[Vector3<f64>; 4], hub: &Vector3<f64>, fp: &Footprint) -> f64 {
        self.channels.iter().map(|c| fp.clearance(c, rotors, hub)).fold(f64::INFINITY, f64::min)
    }
}

/// Counts channel passes: the CoM enters a channel's box from one x side and leaves on the other.
#[derive(Debug, Clone, Default)]
pub struct PassCounter {
    entered_from: Vec<Option<f64>>,
    /// Completed passes per channel.
    pub passes: Vec<usize>,
}

impl PassCounter {
    /// A counter for `n` channels.
    pub fn new(n: usize) -> Self {
        PassCounter { entered_from: vec![None; n], passes: vec![0; n] }
    }

    /// Feeds one CoM sample; returns the index of a channel whose pass completed now.
    pub fn update(&mut self, world: &World, p: &Vector3<f64>) -> Option<usize> {
        let mut done = None;
        for (i, c) in world.channels.iter().enumerate() {
            let side = (p.x - c.center[0]).signum();
            match (self.entered_from[i], c.contains(p)) {
                (None, true) => {
                    // Which face did we come through? The side opposite to the direction we are heading is
                    // unknown here, so remember the side of the centre we are on at entry.
                    self.entered_from[i] = Some(side);
                }
                (Some(from), false) => {
                    self.entered_from[i] = None;
                    if side != from && (p.z - c.center[2]).abs() <= c.height / 2.0 + 1e-9 {
                        self.passes[i] += 1;
                        done = Some(i);
                    }
                }
                _ => {}
            }
        }
        done
    }

    /// Total passes over all channels.
    pub fn total(&self) -> usize {
        self.passes.iter().sum()
    }
}
