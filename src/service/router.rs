//! Routing between the vehicle and the ground station, after mavlink-router's rules: a
//! message is never echoed back to the link it came from; a message with a target goes only
//! where that target lives (system 0 / component 0 are broadcasts); messages without a target
//! go everywhere else. On top: actuator messages from the ground station never reach the
//! vehicle (only the companion flies it), and frames for another system are dropped.
use mavlink::dialects::common::MavMessage;
use mavlink::Message;

/// Where a frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The vehicle link.
    Vehicle,
    /// The ground-station link.
    Gcs,
}

/// Where a frame goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Route {
    /// Handle it in the companion.
    pub local: bool,
    /// Forward it to the other link.
    pub forward: bool,
}

/// Ids of the actuator messages only the companion may send the vehicle
/// (HIL_CONTROLS, HIL_ACTUATOR_CONTROLS, SET_ACTUATOR_CONTROL_TARGET, ACTUATOR_CONTROL_TARGET).
const ACTUATOR_IDS: [u32; 4] = [91, 93, 139, 140];

/// Routes a decoded message from `src`. `me` is the companion's (system, component);
/// the vehicle is component 1 of the same system, the ground station another system.
pub fn route(src: Source, msg: &MavMessage, me: (u8, u8)) -> Route {
    let target = msg.target_system_id().map(|s| (s, msg.target_component_id().unwrap_or(0)));
    route_id(src, msg.message_id(), target, me)
}

/// [`route`] on a message id and target (for frames the dialect could not decode).
pub fn route_id(src: Source, msg_id: u32, target: Option<(u8, u8)>, (sys, comp): (u8, u8)) -> Route {
    match src {
        Source::Gcs => {
            if ACTUATOR_IDS.contains(&msg_id) {
                return Route::default();
            }
            match target {
                None => Route { local: true, forward: true },
                Some((0, _)) => Route { local: true, forward: true },
                Some((s, _)) if s != sys => Route::default(),
                Some((_, 0)) => Route { local: true, forward: true },
                Some((_, c)) if c == comp => Route { local: true, forward: false },
                Some(_) => Route { local: false, forward: true },
            }
        }
        // TIMESYNC is a clock exchange of one link (PX4 and MAVROS keep it per link): the
        // vehicle's requests are for the companion, never a ground station's to answer (MAVProxy
        // answered the SITL's, and its answers, sent on to the vehicle, stalled a lockstep flight).
        Source::Vehicle if msg_id == TIMESYNC_ID => Route { local: true, forward: false },
        Source::Vehicle => match target {
            None => Route { local: true, forward: true },
            Some((s, c)) if s == sys && c == comp => Route { local: true, forward: false },
            Some((s, _)) if s == sys => Route { local: true, forward: false },
            Some(_) => Route { local: false, forward: true },
        },
    }
}

/// TIMESYNC's message id.
const TIMESYNC_ID: u32 = 111;

#[cfg(test)]
mod tests {
    use super::*;
    const ME: (u8, u8) = (1, 191);

    #[test]
    fn the_vehicles_timesync_is_the_companions_and_not_forwarded() {
        assert_eq!(route_id(Source::Vehicle, 111, None, ME), Route { local: true, forward: false });
    }

    #[test]
    fn telemetry_from_the_vehicle_is_used_and_forwarded() {
        assert_eq!(route_id(Source::Vehicle, 331, None, ME), Route { local: true, forward: true });
    }

    #[test]
    fn a_command_for_the_companion_is_not_forwarded() {
        assert_eq!(route_id(Source::Gcs, 76, Some((1, 191)), ME), Route { local: true, forward: false });
    }

    #[test]
    fn a_command_for_the_vehicle_is_only_forwarded() {
        assert_eq!(route_id(Source::Gcs, 76, Some((1, 1)), ME), Route { local: false, forward: true });
    }

    #[test]
    fn broadcasts_go_to_both() {
        assert_eq!(route_id(Source::Gcs, 21, Some((1, 0)), ME), Route { local: true, forward: true });
        assert_eq!(route_id(Source::Gcs, 0, None, ME), Route { local: true, forward: true });
    }

    #[test]
    fn another_systems_traffic_and_gcs_actuator_messages_are_dropped() {
        assert_eq!(route_id(Source::Gcs, 76, Some((7, 1)), ME), Route::default());
        assert_eq!(route_id(Source::Gcs, 93, None, ME), Route::default());
    }

    #[test]
    fn vehicle_replies_to_the_gcs_are_forwarded_only() {
        assert_eq!(route_id(Source::Vehicle, 22, Some((255, 190)), ME), Route { local: false, forward: true });
    }
}
