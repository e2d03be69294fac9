//! The catalog's names: a policy set after an `@`, the `ff:` prefix.
use super::*;

#[test]
fn a_policy_set_is_named_after_an_at_and_flown_under_that_name() {
    let p = VehicleParams::paper();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/config/policies");
    let c = build(&format!("single:3@{dir}"), &p, &ControllerOpts::default()).unwrap();
    assert_eq!(c.name(), format!("single:3@{dir}"));
    let e = build("ccdrl@/nonexistent", &p, &ControllerOpts::default()).err().unwrap();
    assert!(format!("{e:#}").contains("/nonexistent"), "{e:#}");
    assert!(build("pid@x", &p, &ControllerOpts::default()).is_err());
}

/// A name keeps what its controller asks of the companion: `ff:cascade` the disturbance
/// estimate as feedforward, a policy set flown as `single:1@DIR` the disturbance as gravity, as in
/// training (the name once dropped the flag). Seen to fail without
/// `Named::feeds_forward_acceleration`.
#[test]
fn a_name_or_the_ff_prefix_keeps_the_feedforward_flag_and_ff_takes_only_classical_laws() {
    let p = VehicleParams::paper();
    let raw = ControllerOpts { compensation: false, ..ControllerOpts::default() };
    let c = build_law("ff:cascade@config/gains/cascade.toml", &p, &raw).unwrap();
    assert!(c.feeds_forward_acceleration());
    assert_eq!(c.name(), "ff:cascade@config/gains/cascade.toml");
    let named = Named { name: "x".into(), inner: c };
    assert!(named.feeds_forward_acceleration(), "the name keeps the flag");
    assert!(!build_law("cascade", &p, &raw).unwrap().feeds_forward_acceleration());
    let policy = Named { name: "y".into(), inner: build_law("single:1", &p, &raw).unwrap() };
    assert!(policy.sees_disturbance_as_gravity() && !policy.feeds_forward_acceleration());
    assert!(!named.sees_disturbance_as_gravity());
    let e = build("ff:pid", &p, &ControllerOpts::default()).err().unwrap().to_string();
    assert!(e.contains("ff:pid") && e.contains("cascade or geometric"), "{e}");
    let k = BuildKey::of("ff:cascade@config/gains/cascade.toml", &p, &ControllerOpts::default());
    assert!(k.files.is_empty(), "a gains file is no policy directory: {:?}", k.files);
}
