//! The mission protocol (<https://mavlink.io/en/services/mission.html>) for mission_type 0
//! (mission), 1 (geofence) and 2 (rally points): the vehicle's side ([`MissionServer`]) and a
//! downloader ([`Download`], what the companion uses to read the vehicle's fence).
//!
//! The messages are coded here from their raw payloads ([`Proto`]): the dialect is compiled
//! without MAVLink 2 extension fields, and `mission_type` is one.
//! - Upload: MISSION_COUNT -> MISSION_REQUEST_INT (per item, re-sent on silence) ->
//!   MISSION_ITEM_INT (or MISSION_ITEM) -> MISSION_ACK, the items checked as a whole first.
//! - Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT / MISSION_REQUEST
//!   -> MISSION_ITEM_INT / MISSION_ITEM -> MISSION_ACK. Stateless on the vehicle's side, so two
//!   ground stations can download at once.
//! - MISSION_CLEAR_ALL -> MISSION_ACK.

pub use crate::mission_wire::{global_frame, kind, result, Item, Proto, IDS};

/// What the server wants done.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Send this to `to` (system, component).
    Send { to: (u8, u8), msg: Proto },
    /// `mission_type`'s items were replaced (already stored).
    Committed { mission_type: u8 },
}

#[derive(Debug, Clone)]
struct Upload {
    from: (u8, u8),
    mission_type: u8,
    count: u16,
    items: Vec<Item>,
    at: f64,
    tries: u32,
}

/// How long the server waits for an item before asking again, s, and how often it asks.
pub const RETRY_AFTER: f64 = 0.5;
/// Requests sent before an upload or download is given up.
pub const TRIES: u32 = 5;

/// The vehicle's mission-protocol server: three stores (mission, fence, rally), one upload at
/// a time.
#[derive(Debug, Clone, Default)]
pub struct MissionServer {
    stores: [Vec<Item>; 3],
    upload: Option<Upload>,
}

/// Checks an uploaded list before it is stored: `Err((MAV_MISSION_RESULT, why))` refuses it.
pub type Check<'a> = &'a mut dyn FnMut(u8, &[Item]) -> Result<(), (u8, String)>;

fn slot(mission_type: u8) -> Option<usize> {
    (mission_type <= 2).then_some(mission_type as usize)
}

impl MissionServer {
    /// The stored items of `mission_type` (0, 1, 2).
    pub fn items(&self, mission_type: u8) -> &[Item] {
        slot(mission_type).map_or(&[], |i| &self.stores[i])
    }

    /// Replaces the stored items of `mission_type` (sequence numbers are renumbered).
    pub fn set_items(&mut self, mission_type: u8, mut items: Vec<Item>) {
        if let Some(i) = slot(mission_type) {
            for (k, it) in items.iter_mut().enumerate() {
                it.seq = k as u16;
                it.mission_type = mission_type;
            }
            self.stores[i] = items;
        }
    }

    /// True while an upload is under way.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// One message from `from` addressed to us, at time `now` (s).
    pub fn handle(&mut self, from: (u8, u8), p: &Proto, now: f64, check: Check<'_>) -> Vec<Reply> {
        let send = |msg| vec![Reply::Send { to: from, msg }];
        let mt = p.mission_type();
        if slot(mt).is_none() && !(mt == kind::ALL && matches!(p, Proto::ClearAll { .. })) {
            return send(Proto::Ack { result: result::UNSUPPORTED, mission_type: mt });
        }
        match *p {
            Proto::RequestList { mission_type } => {
                send(Proto::Count { count: self.items(mission_type).len() as u16, mission_type })
            }
            Proto::RequestInt { seq, mission_type } | Proto::Request { seq, mission_type } => {
                match self.items(mission_type).get(seq as usize) {
                    Some(it) if matches!(p, Proto::RequestInt { .. }) => send(Proto::ItemInt(*it)),
                    Some(it) => send(Proto::ItemFloat(*it)),
                    None => send(Proto::Ack { result: result::INVALID_SEQUENCE, mission_type }),
                }
            }
            Proto::Ack { .. } => Vec::new(), // a download finished
            Proto::ClearAll { mission_type } => {
                let types: Vec<u8> = if mission_type == kind::ALL { vec![0, 1, 2] } else { vec![mission_type] };
                for &t in &types {
                    if let Err((r, _)) = check(t, &[]) {
                        return send(Proto::Ack { result: r, mission_type });
                    }
                }
                let mut out = send(Proto::Ack { result: result::ACCEPTED, mission_type });
                for t in types {
                    self.stores[t as usize].clear();
                    out.push(Reply::Committed { mission_type: t });
                }
                out
            }
            Proto::Count { count, mission_type } => {
                if let Some(u) = &self.upload {
                    if u.from != from && now - u.at < RETRY_AFTER * TRIES as f64 {
                        return send(Proto::Ack { result: result::DENIED, mission_type });
                    }
                }
                self.upload = Some(Upload { from, mission_type, count, items: Vec::new(), at: now, tries: 0 });
                self.next(check)
            }
            Proto::ItemInt(it) | Proto::ItemFloat(it) => {
                let Some(u) = self.upload.as_mut().filter(|u| u.from == from && u.mission_type == it.mission_type)
                else {
                    return Vec::new();
                };
                if it.seq as usize == u.items.len() {
                    u.items.push(it);
                    u.at = now;
                    u.tries = 0;
                }
                self.next(check)
            }
        }
    }

    /// Asks for the next item of the upload, or checks and stores the whole list.
    fn next(&mut self, check: Check<'_>) -> Vec<Reply> {
        let Some(u) = &self.upload else { return Vec::new() };
        let (from, mt) = (u.from, u.mission_type);
        if u.items.len() < u.count as usize {
            let msg = Proto::RequestInt { seq: u.items.len() as u16, mission_type: mt };
            return vec![Reply::Send { to: from, msg }];
        }
        let u = self.upload.take().expect("an upload");
        match check(mt, &u.items) {
            Ok(()) => {
                self.set_items(mt, u.items);
                vec![
                    Reply::Send { to: from, msg: Proto::Ack { result: result::ACCEPTED, mission_type: mt } },
                    Reply::Committed { mission_type: mt },
                ]
            }
            Err((r, _)) => vec![Reply::Send { to: from, msg: Proto::Ack { result: r, mission_type: mt } }],
        }
    }

    /// Re-asks for an item the uploader has not sent (`now` in s); gives up after [`TRIES`].
    pub fn tick(&mut self, now: f64) -> Vec<Reply> {
        let Some(u) = self.upload.as_mut() else { return Vec::new() };
        if now - u.at < RETRY_AFTER {
            return Vec::new();
        }
        let (from, mt) = (u.from, u.mission_type);
        if u.tries >= TRIES {
            self.upload = None;
            let msg = Proto::Ack { result: result::OPERATION_CANCELLED, mission_type: mt };
            return vec![Reply::Send { to: from, msg }];
        }
        u.tries += 1;
        u.at = now;
        vec![Reply::Send { to: from, msg: Proto::RequestInt { seq: u.items.len() as u16, mission_type: mt } }]
    }
}

/// Downloading one list from a vehicle.
#[derive(Debug, Clone)]
pub struct Download {
    mission_type: u8,
    count: Option<u16>,
    items: Vec<Item>,
    last: Proto,
    at: f64,
    tries: u32,
}

/// A download's next step.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Send this to the vehicle.
    Send(Proto),
    /// Finished: send the closing ACK, here are the items.
    Done(Vec<Item>, Proto),
    /// Given up, with the reason.
    Failed(String),
    /// Nothing to do.
    Wait,
}

impl Download {
    /// Starts downloading `mission_type` at `now` (s); send the returned message.
    pub fn start(mission_type: u8, now: f64) -> (Self, Proto) {
        let last = Proto::RequestList { mission_type };
        (Download { mission_type, count: None, items: Vec::new(), last: last.clone(), at: now, tries: 0 }, last)
    }

    fn ask(&mut self, now: f64) -> Step {
        let count = self.count.unwrap_or(0);
        if self.items.len() >= count as usize {
            let items = std::mem::take(&mut self.items);
            return Step::Done(items, Proto::Ack { result: result::ACCEPTED, mission_type: self.mission_type });
        }
        self.last = Proto::RequestInt { seq: self.items.len() as u16, mission_type: self.mission_type };
        self.at = now;
        self.tries = 0;
        Step::Send(self.last.clone())
    }

    /// A message from the vehicle for us.
    pub fn on(&mut self, p: &Proto, now: f64) -> Step {
        if p.mission_type() != self.mission_type {
            return Step::Wait;
        }
        match *p {
            Proto::Count { count, .. } if self.count.is_none() => {
                self.count = Some(count);
                self.ask(now)
            }
            Proto::ItemInt(it) if self.count.is_some() && it.seq as usize == self.items.len() => {
                self.items.push(it);
                self.ask(now)
            }
            Proto::Ack { result, .. } if result != 0 => {
                Step::Failed(format!("vehicle answered MAV_MISSION_RESULT {result}"))
            }
            _ => Step::Wait,
        }
    }

    /// Re-sends the last request after silence; gives up after [`TRIES`].
    pub fn tick(&mut self, now: f64) -> Step {
        if now - self.at < RETRY_AFTER {
            return Step::Wait;
        }
        if self.tries >= TRIES {
            return Step::Failed(format!("no answer to {:?} after {TRIES} tries", self.last));
        }
        self.tries += 1;
        self.at = now;
        Step::Send(self.last.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission_wire::test_item as item;

    #[test]
    fn an_upload_then_a_download_give_the_same_items() {
        let mut s = MissionServer::default();
        let gcs = (255, 190);
        let mut ok = |_: u8, _: &[Item]| Ok(());
        let r = s.handle(gcs, &Proto::Count { count: 2, mission_type: 1 }, 0.0, &mut ok);
        assert_eq!(r, vec![Reply::Send { to: gcs, msg: Proto::RequestInt { seq: 0, mission_type: 1 } }]);
        s.handle(gcs, &Proto::ItemInt(item(0)), 0.1, &mut ok);
        let r = s.handle(gcs, &Proto::ItemInt(item(1)), 0.2, &mut ok);
        assert!(r.contains(&Reply::Committed { mission_type: 1 }));
        let (mut d, _) = Download::start(1, 1.0);
        let mut step = Step::Wait;
        let mut msg = Proto::RequestList { mission_type: 1 };
        for _ in 0..5 {
            let r = s.handle((1, 191), &msg, 1.0, &mut ok);
            let Reply::Send { msg: m, .. } = &r[0] else { panic!() };
            step = d.on(m, 1.0);
            match &step {
                Step::Send(next) => msg = next.clone(),
                _ => break,
            }
        }
        let Step::Done(items, _) = step else { panic!("{step:?}") };
        assert_eq!(items, vec![item(0), item(1)]);
    }

    #[test]
    fn a_refused_upload_keeps_the_old_items_and_a_silent_uploader_is_asked_again_then_dropped() {
        let mut s = MissionServer::default();
        s.set_items(1, vec![item(0)]);
        let gcs = (255, 190);
        let mut no = |_: u8, _: &[Item]| Err((result::DENIED, "no".to_string()));
        s.handle(gcs, &Proto::Count { count: 1, mission_type: 1 }, 0.0, &mut no);
        let r = s.handle(gcs, &Proto::ItemInt(item(0)), 0.0, &mut no);
        assert_eq!(r, vec![Reply::Send { to: gcs, msg: Proto::Ack { result: result::DENIED, mission_type: 1 } }]);
        assert_eq!(s.items(1).len(), 1);
        s.handle(gcs, &Proto::Count { count: 3, mission_type: 1 }, 1.0, &mut no);
        let asks = (1..=6).map(|k| s.tick(1.0 + k as f64 * 0.6)).filter(|r| !r.is_empty()).count();
        assert_eq!(asks, 6); // five re-requests, then the cancel
        assert!(!s.uploading());
    }
}
