//! The mission's channels as a geofence (mission_type 1; MAVLINK.md "Geofence"). Fences are 2D
//! prisms: a channel's walls, seen from above, are two exclusion rectangles
//! (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 4 vertices each, MAV_FRAME_GLOBAL lat/lon x
//! 1e7), one on each side of the slot, reaching [`WALL_SPAN`] outward.
//!
//! Back from a fence: every exclusion polygon is a wall, taken as its bounding box in the
//! local frame (x east, y north); walls whose x ranges overlap are one channel and must come
//! in pairs with a slot between them. The slot's x range is the walls' union. A fence has no
//! heights, so each channel keeps the vertical extent (centre height, wall height) of the
//! nearest current channel, or [`DEFAULT_VERTICAL`] without one; a channel within the protocol's
//! resolution ([`SNAP`]) of a current one is that channel, exactly.
use ccdrl_sitl::world::{airframe_spheres, Channel, Footprint};
use ccdrl_sitl::VehicleParams;
use nalgebra::{UnitQuaternion, Vector3};

use crate::geo::Origin;
use crate::mission_protocol::{global_frame, kind, result, Download, Item, Proto, Step};

/// How far each wall polygon reaches outward from the slot, m.
pub const WALL_SPAN: f64 = 1.0;
/// A channel this close (m, every dimension) to a current one is taken as that one: lat/lon
/// x 1e7 resolve about 1.1 cm.
pub const SNAP: f64 = 0.015;
/// (centre z, wall height), m, of a channel with no current channel to copy: the paper's.
pub const DEFAULT_VERTICAL: (f64, f64) = (-0.5, 0.4);

/// MAV_CMD ids of the fence items.
pub mod cmd {
    pub const RETURN_POINT: u16 = 5000;
    pub const POLYGON_INCLUSION: u16 = 5001;
    pub const POLYGON_EXCLUSION: u16 = 5002;
    pub const CIRCLE_INCLUSION: u16 = 5003;
    pub const CIRCLE_EXCLUSION: u16 = 5004;
}

/// Why a fence does not form channels: the MISSION_ACK result and a reason for STATUSTEXT.
#[derive(Debug, Clone, PartialEq)]
pub struct FenceError {
    /// MAV_MISSION_RESULT.
    pub result: u8,
    /// Why (short: it goes in a 50-character STATUSTEXT after "fence refused: ").
    pub why: String,
}

fn refuse(result: u8, why: String) -> FenceError {
    FenceError { result, why }
}

/// The fence of `channels` about `origin`.
pub fn to_fence(channels: &[Channel], origin: &Origin) -> Vec<Item> {
    let mut items = Vec::with_capacity(channels.len() * 8);
    for c in channels {
        let [xc, yc, _] = c.center;
        let (x0, x1) = (xc - c.length / 2.0, xc + c.length / 2.0);
        let (inner, outer) = (c.width / 2.0, c.width / 2.0 + WALL_SPAN);
        for (y0, y1) in [(yc - outer, yc - inner), (yc + inner, yc + outer)] {
            for (x, y) in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
                // ENU x east, y north.
                let (lat, lon) = origin.to_global_e7(y, x);
                items.push(Item {
                    seq: items.len() as u16,
                    frame: 0,
                    command: cmd::POLYGON_EXCLUSION,
                    param: [4.0, 0.0, 0.0, 0.0],
                    x: lat,
                    y: lon,
                    mission_type: kind::FENCE,
                    ..Default::default()
                });
            }
        }
    }
    items
}

#[derive(Debug, Clone, Copy)]
struct Wall {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    first_item: usize,
}

/// The walls (bounding boxes in the local frame) of a fence's exclusion polygons.
fn walls(items: &[Item], origin: &Origin) -> Result<Vec<Wall>, FenceError> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        match it.command {
            cmd::RETURN_POINT => {
                i += 1;
                continue;
            }
            cmd::POLYGON_EXCLUSION => {}
            cmd::POLYGON_INCLUSION | cmd::CIRCLE_INCLUSION | cmd::CIRCLE_EXCLUSION => {
                return Err(refuse(result::UNSUPPORTED, format!("item {i}: only exclusion polygons")));
            }
            c => return Err(refuse(result::UNSUPPORTED, format!("item {i}: command {c} is no fence item"))),
        }
        let n = it.param[0];
        if !(n.is_finite() && n.fract() == 0.0 && n >= 3.0) || i + n as usize > items.len() {
            return Err(refuse(result::INVALID_PARAM1, format!("item {i}: bad vertex count {n}")));
        }
        let n = n as usize;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (k, v) in items[i..i + n].iter().enumerate() {
            if v.command != cmd::POLYGON_EXCLUSION || v.param[0] as usize != n {
                return Err(refuse(result::INVALID_PARAM1, format!("item {}: polygon cut short", i + k)));
            }
            if !global_frame(v.frame) {
                return Err(refuse(result::UNSUPPORTED_FRAME, format!("item {}: frame {} not global", i + k, v.frame)));
            }
            let (north, east) = origin.to_local_e7(v.x, v.y);
            (x0, x1, y0, y1) = (x0.min(east), x1.max(east), y0.min(north), y1.max(north));
        }
        if !(x1 - x0 > 1e-3 && y1 - y0 > 1e-3 && x1 - x0 < 1e4 && y1 - y0 < 1e4) {
            return Err(refuse(result::INVALID, format!("item {i}: degenerate wall")));
        }
        out.push(Wall { x0, x1, y0, y1, first_item: i });
        i += n;
    }
    Ok(out)
}

fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The channels a fence describes (see the module docs), given the `current` channels.
///
/// # Errors
/// Items other than exclusion polygons (a return point is ignored), a polygon cut short, a
/// non-global frame, walls that do not pair into channels or leave no slot.
pub fn from_fence(items: &[Item], origin: &Origin, current: &[Channel]) -> Result<Vec<Channel>, FenceError> {
    let mut ws = walls(items, origin)?;
    ws.sort_by(|a, b| a.x0.total_cmp(&b.x0));
    let mut groups: Vec<Vec<Wall>> = Vec::new();
    for w in ws {
        match groups.last_mut() {
            Some(g) if w.x0 < g.iter().map(|v| v.x1).fold(f64::NEG_INFINITY, f64::max) => g.push(w),
            _ => groups.push(vec![w]),
        }
    }
    let mut out = Vec::with_capacity(groups.len());
    for (k, g) in groups.iter().enumerate() {
        if g.len() != 2 {
            let at = g[0].first_item;
            return Err(refuse(result::INVALID, format!("{} walls at item {at}: a channel is 2", g.len())));
        }
        let (s, n) = if g[0].y0 <= g[1].y0 { (g[0], g[1]) } else { (g[1], g[0]) };
        let width = n.y0 - s.y1;
        if width <= 0.0 {
            return Err(refuse(result::INVALID, format!("channel {}: walls overlap, no slot", k + 1)));
        }
        let (x0, x1) = (s.x0.min(n.x0), s.x1.max(n.x1));
        let (xc, yc, length) = ((x0 + x1) / 2.0, (s.y1 + n.y0) / 2.0, x1 - x0);
        let near = current.iter().min_by(|a, b| {
            let d = |c: &Channel| (c.center[0] - xc).hypot(c.center[1] - yc);
            d(a).total_cmp(&d(b))
        });
        let close = |c: &Channel| {
            (c.center[0] - xc).abs() <= SNAP
                && (c.center[1] - yc).abs() <= SNAP
                && (c.length - length).abs() <= SNAP
                && (c.width - width).abs() <= SNAP
        };
        out.push(match near {
            Some(c) if close(c) => *c,
            _ => {
                let (zc, h) = near.map_or(DEFAULT_VERTICAL, |c| (c.center[2], c.height));
                Channel { center: [mm(xc), mm(yc), zc], length: mm(length), height: h, width: mm(width) }
            }
        });
    }
    // The same channels as now, in any order: keep the mission's order.
    if out.len() == current.len() && out.iter().all(|c| current.contains(c)) {
        return Ok(current.to_vec());
    }
    Ok(out)
}

/// The half-width (m) of the vehicle's footprint seen from ahead with the arms at `l_min`,
/// level: the rotor disks' and the hub's lateral reach.
pub fn retracted_half_width(p: &VehicleParams) -> f64 {
    let j = ccdrl_sitl::mass::hub_inertia(p);
    let props = ccdrl_sitl::mass::mass_props(p, &j, &[p.l_min; 4]);
    let (rotors, hub) = airframe_spheres(&props, &Vector3::zeros(), &UnitQuaternion::identity());
    Footprint::of(p).half_width(&rotors, &hub)
}

/// The vehicle's own check of a fence's channels (what a SITL without the companion's
/// scheduler can tell): sizes valid, and every slot wider than the retracted vehicle.
pub fn basic_check(channels: &[Channel], p: &VehicleParams) -> Result<(), String> {
    let need = 2.0 * retracted_half_width(p);
    for (i, c) in channels.iter().enumerate() {
        c.validate().map_err(|(k, why)| format!("channel {} {k} {why}", i + 1))?;
        if c.width <= need {
            return Err(format!("ch {}: slot {:.2} m < vehicle {:.2} m", i + 1, c.width, need));
        }
    }
    Ok(())
}

/// What [`FenceSync`] wants done.
#[derive(Debug, Clone, PartialEq)]
pub enum SyncOut {
    /// Send this to the vehicle (1/1).
    Send(Proto),
    /// The vehicle's fence was read: its channels, or why it forms none.
    Fence(Result<Vec<Channel>, FenceError>),
    /// A download was given up.
    Failed(String),
    /// Ask the vehicle for its HOME_POSITION (MAV_CMD_REQUEST_MESSAGE 242).
    RequestHome,
}

/// A companion keeping the vehicle's fence in step, as a companion of PX4 would: it downloads
/// the fence once the vehicle's HOME_POSITION gives the frame's origin, and again whenever the
/// vehicle accepts an upload from someone else (its MISSION_ACK passes the companion).
#[derive(Debug, Clone)]
pub struct FenceSync {
    origin: Option<Origin>,
    wanted: bool,
    download: Option<Download>,
    home_asked: Option<f64>,
}

impl Default for FenceSync {
    fn default() -> Self {
        FenceSync { origin: None, wanted: true, download: None, home_asked: None }
    }
}

impl FenceSync {
    /// A download runs or is about to: a MISSION_START should wait for it.
    pub fn busy(&self) -> bool {
        self.download.is_some() || (self.wanted && self.origin.is_some())
    }

    /// The vehicle's HEARTBEAT: without its origin yet, ask for its HOME_POSITION (once a second).
    pub fn on_heard(&mut self, now: f64) -> Vec<SyncOut> {
        if self.origin.is_some() || self.home_asked.is_some_and(|t| now - t < 1.0) {
            return Vec::new();
        }
        self.home_asked = Some(now);
        vec![SyncOut::RequestHome]
    }

    /// The vehicle's HOME_POSITION (the origin of its frame).
    pub fn on_home(&mut self, origin: Origin, now: f64) -> Vec<SyncOut> {
        self.origin = Some(origin);
        self.start(now)
    }

    /// A mission-protocol message from the vehicle: `to_us` if addressed to the companion
    /// (its download), else one the companion forwards (an upload's end). `current`: the
    /// channels flown now.
    pub fn on_proto(&mut self, p: &Proto, to_us: bool, now: f64, current: &[Channel]) -> Vec<SyncOut> {
        if to_us {
            let step = self.download.as_mut().map_or(Step::Wait, |d| d.on(p, now));
            return self.step(step, now, current);
        }
        if matches!(p, Proto::Ack { result: 0, mission_type: kind::FENCE | kind::ALL }) {
            self.wanted = true;
            return self.start(now);
        }
        Vec::new()
    }

    /// Retries (`now` in s).
    pub fn tick(&mut self, now: f64, current: &[Channel]) -> Vec<SyncOut> {
        let step = self.download.as_mut().map_or(Step::Wait, |d| d.tick(now));
        self.step(step, now, current)
    }

    fn start(&mut self, now: f64) -> Vec<SyncOut> {
        if !self.wanted || self.download.is_some() || self.origin.is_none() {
            return Vec::new();
        }
        self.wanted = false;
        let (d, first) = Download::start(kind::FENCE, now);
        self.download = Some(d);
        vec![SyncOut::Send(first)]
    }

    fn step(&mut self, step: Step, now: f64, current: &[Channel]) -> Vec<SyncOut> {
        let mut out = match step {
            Step::Wait => return Vec::new(),
            Step::Send(p) => return vec![SyncOut::Send(p)],
            Step::Done(items, ack) => {
                self.download = None;
                let origin = self.origin.expect("a download starts with an origin");
                vec![SyncOut::Send(ack), SyncOut::Fence(from_fence(&items, &origin, current))]
            }
            Step::Failed(why) => {
                self.download = None;
                vec![SyncOut::Failed(why)]
            }
        };
        // Another upload finished during this download: read that one too.
        out.extend(self.start(now));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ccdrl_sitl::mission::Home;

    fn paper() -> Vec<Channel> {
        vec![Channel::paper(-std::f64::consts::FRAC_1_SQRT_2), Channel::paper(std::f64::consts::FRAC_1_SQRT_2)]
    }

    #[test]
    fn the_channels_round_trip_through_their_fence_exactly() {
        let o = Origin::new(Home::default());
        let f = to_fence(&paper(), &o);
        assert_eq!(f.len(), 16);
        assert!(f.iter().all(|i| i.command == cmd::POLYGON_EXCLUSION && i.param[0] == 4.0));
        assert_eq!(from_fence(&f, &o, &paper()).unwrap(), paper());
        // Without current channels: the same within the resolution, the paper's heights.
        let back = from_fence(&f, &o, &[]).unwrap();
        for (a, b) in back.iter().zip(paper()) {
            assert!((a.width - b.width).abs() < 0.02 && (a.center[0] - b.center[0]).abs() < 0.01, "{a:?}");
            assert_eq!((a.center[2], a.height), DEFAULT_VERTICAL);
        }
    }

    #[test]
    fn wider_channels_come_back_wider_and_broken_fences_are_refused_with_a_reason() {
        let o = Origin::new(Home::default());
        let mut wide = paper();
        wide.iter_mut().for_each(|c| c.width = 0.6);
        let back = from_fence(&to_fence(&wide, &o), &o, &paper()).unwrap();
        assert!(back.iter().all(|c| (c.width - 0.6).abs() < 0.02 && c.height == 0.4), "{back:?}");
        let mut f = to_fence(&paper(), &o);
        f.truncate(12); // channel 2 has one wall
        let e = from_fence(&f, &o, &paper()).unwrap_err();
        assert_eq!(e.result, result::INVALID, "{e:?}");
        let mut f = to_fence(&paper(), &o);
        f[0].command = cmd::CIRCLE_INCLUSION;
        assert_eq!(from_fence(&f, &o, &paper()).unwrap_err().result, result::UNSUPPORTED);
        assert!(from_fence(&[], &o, &paper()).unwrap().is_empty());
    }

    #[test]
    fn the_sync_downloads_at_start_and_after_an_upload_and_makes_a_start_wait() {
        let o = Origin::new(Home::default());
        let mut s = FenceSync::default();
        assert!(!s.busy(), "no origin yet: nothing to wait for");
        let out = s.on_home(o, 0.0);
        assert_eq!(out, vec![SyncOut::Send(Proto::RequestList { mission_type: 1 })]);
        assert!(s.busy());
        let out = s.on_proto(&Proto::Count { count: 0, mission_type: 1 }, true, 0.1, &paper());
        assert_eq!(out[1], SyncOut::Fence(Ok(vec![])));
        assert!(!s.busy());
        let out = s.on_proto(&Proto::Ack { result: 0, mission_type: 1 }, false, 0.2, &[]);
        assert_eq!(out.len(), 1);
        assert!(s.busy());
    }

    #[test]
    fn the_basic_check_refuses_a_slot_narrower_than_the_retracted_vehicle() {
        let p = VehicleParams::paper();
        assert!(basic_check(&paper(), &p).is_ok());
        let mut narrow = paper();
        narrow[1].width = 0.3;
        let e = basic_check(&narrow, &p).unwrap_err();
        assert!(e.starts_with("ch 2: slot 0.30 m"), "{e}");
    }
}
