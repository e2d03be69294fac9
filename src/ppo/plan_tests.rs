//! Tests of training plans ([`super`]).
use super::*;
use ccdrl_sitl::observation::ObsVariant;

fn spec(stages: &str) -> PlanSpec {
    toml::from_str(&format!("name = \"t\"\nppo = \"ppo.toml\"\nseed = 1\n{stages}")).unwrap()
}

#[test]
fn the_shipped_plan_covers_all_16_modes_with_fixed_neighbour_sources() {
    let p = Plan::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/train_plan.toml"))).unwrap();
    let mut trained = [false; 16];
    for (i, u) in p.units.iter().enumerate() {
        match u.init {
            UnitInit::Scratch => {}
            UnitInit::From { unit, mode } => {
                assert!(unit < i, "a unit depends only on an earlier one");
                assert_eq!(p.units[unit].mode, mode);
                assert!(mode == u.mode || hamming(mode, u.mode) == 1, "{u:?}");
            }
            UnitInit::File { .. } => panic!("the shipped plan starts from no file: {u:?}"),
        }
        trained[u.mode - 1] = true;
    }
    assert!(trained.iter().all(|t| *t) && p.complete());
}

#[test]
fn neighbour_sources_follow_the_plan_order_not_the_finish_order() {
    let s = spec(
        "[[stage]]\nname = \"a\"\nmodes = [1, 16]\ninit = \"scratch\"\nsteps = 10\n\
         [[stage]]\nname = \"b\"\nmodes = \"rest\"\ninit = \"neighbour\"\nsteps = 10\nfrom = { \"8\" = 16 }\n",
    );
    let p = Plan::new(s, PpoConfig::default()).unwrap();
    let src = |k: usize| {
        let u = p.units.iter().find(|u| u.mode == k && u.stage == 1).unwrap();
        match u.init {
            UnitInit::From { mode, .. } => mode,
            UnitInit::Scratch | UnitInit::File { .. } => 0,
        }
    };
    // Mode 2 (0001) has neighbours 1 (0000) and 4, 6, 10: the lowest trained one is 1.
    assert_eq!(src(2), 1);
    assert_eq!(src(8), 16, "explicit `from`");
    // Mode 4 (0011) waits for round 2: its lowest trained neighbour then is 2.
    assert_eq!(src(4), 2);
    assert_eq!(p.units.len(), 16);
    assert_eq!(p.units.iter().filter(|u| u.stage == 1).count(), 14);
}

#[test]
fn a_partial_plan_is_incomplete_and_a_plan_that_refines_nothing_is_refused() {
    let s = spec("[[stage]]\nname = \"a\"\nmodes = [1]\ninit = \"scratch\"\nsteps = 10\n");
    let p = Plan::new(s, PpoConfig::default()).unwrap();
    assert!(!p.complete() && p.final_unit[0] == Some(0) && p.final_unit[1].is_none());
    let s = spec("[[stage]]\nname = \"a\"\nmodes = [3]\ninit = \"self\"\nsteps = 10\n");
    let e = Plan::new(s, PpoConfig::default()).unwrap_err();
    assert!(e.contains("stage `a`") && e.contains("no earlier policy"), "{e}");
    let s = spec(
        "[[stage]]\nname = \"a\"\nmodes = \"all\"\ninit = \"scratch\"\nsteps = 10\n\
         [[stage]]\nname = \"b\"\nmodes = [2]\ninit = \"neighbour\"\nsteps = 10\nfrom = { \"2\" = 16 }\n",
    );
    let e = Plan::new(s, PpoConfig::default()).unwrap_err();
    assert!(e.contains("not a neighbour"), "{e}");
}

#[test]
fn shards_partition_the_units() {
    let s = spec("[[stage]]\nname = \"a\"\nmodes = \"all\"\ninit = \"scratch\"\nsteps = 10\n");
    let p = Plan::new(s, PpoConfig::default()).unwrap();
    let mut all: Vec<usize> = (0..3).flat_map(|i| p.shard(i, 3)).collect();
    all.sort_unstable();
    assert_eq!(all, (0..16).collect::<Vec<_>>());
    assert_eq!(p.units[5].seed, 1 + 6);
}

#[test]
fn a_blend_selected_stage_flies_beside_the_set_the_earlier_stages_left() {
    let s = spec(
        "[[stage]]\nname = \"a\"\nmodes = \"all\"\ninit = \"scratch\"\nsteps = 10\n\
         [[stage]]\nname = \"b\"\nmodes = [16]\ninit = \"self\"\nsteps = 10\n\
         [[stage]]\nname = \"c\"\nmodes = [1, 16]\ninit = \"self\"\nsteps = 10\n\
         select_missions = [\"m.toml\"]\n",
    );
    let p = Plan::new(s, PpoConfig::default()).unwrap();
    let c: Vec<&Unit> = p.units.iter().filter(|u| u.stage == 2).collect();
    assert_eq!(c.len(), 2);
    for u in &c {
        let set = u.blend_set.expect("a set beside the candidate");
        // Mode 16 from stage b (unit 16), every other mode from stage a; the units of stage c
        // itself are never in it (mode 1 and 16 train at once, each beside the other's old one).
        assert_eq!(set[15], 16, "{u:?}");
        assert!((0..15).all(|k| set[k] == k), "{set:?}");
        assert_eq!(u.select_missions, vec![PathBuf::from("m.toml")]);
    }
    assert!(p.units.iter().filter(|u| u.stage < 2).all(|u| u.blend_set.is_none()));
    let s = spec(
        "[[stage]]\nname = \"a\"\nmodes = [1]\ninit = \"scratch\"\nsteps = 10\n\
         select_missions = [\"m.toml\"]\n",
    );
    let e = Plan::new(s, PpoConfig::default()).unwrap_err();
    assert!(e.contains("stage `a`") && e.contains("every mode trained by an earlier stage"), "{e}");
}

/// A `file` stage starts each mode from the output folder's file of that mode, or of the mode
/// its `from` table names, whatever the Hamming distance (`ccdrl train --all --refine` and
/// `--from K`). Breaks if `File` units take their own mode for a `from` entry (the `8` below).
#[test]
fn a_file_stage_starts_each_mode_from_its_own_file_or_the_named_one() {
    let s = spec("[[stage]]\nname = \"f\"\nmodes = [3, 8]\ninit = \"file\"\nsteps = 10\nfrom = { \"8\" = 1 }\n");
    let p = Plan::new(s, PpoConfig::default()).unwrap();
    let inits: Vec<_> = p.units.iter().map(|u| (u.mode, u.init)).collect();
    assert_eq!(inits, [(3, UnitInit::File { mode: 3 }), (8, UnitInit::File { mode: 1 })]);
    let bad = spec("[[stage]]\nname = \"s\"\nmodes = [3]\ninit = \"scratch\"\nsteps = 10\nfrom = { \"3\" = 1 }\n");
    assert!(Plan::new(bad, PpoConfig::default()).unwrap_err().contains("only for init"));
}

/// A stage with its own PPO config (another observation variant) trains with it; a stage that
/// would narrow a policy's input, or a set of mixed variants, is refused before any training. Seen to fail with `check_variants` skipped.
#[test]
fn a_stage_trains_with_its_own_config_and_a_narrowing_or_mixed_plan_is_refused() {
    let ff15 = PpoConfig { obs_variant: ObsVariant::Ff15, ..PpoConfig::default() };
    let stages = |last: &str| {
        spec(&format!(
            "[[stage]]\nname = \"a\"\nmodes = \"all\"\ninit = \"scratch\"\nsteps = 10\n\
             [[stage]]\nname = \"b\"\nmodes = {last}\ninit = \"self\"\nsteps = 10\nppo = \"ff15.toml\"\n"
        ))
    };
    let p = Plan::with_stage_configs(stages("\"all\""), PpoConfig::default(), vec![None, Some(ff15.clone())]).unwrap();
    assert_eq!(p.units.len(), 32);
    assert!(p
        .units
        .iter()
        .all(|u| p.unit_ppo(u).obs_variant == if u.stage == 1 { ObsVariant::Ff15 } else { ObsVariant::Paper12 }));
    // Stage b retrains only mode 3: the set would be 15 paper12 policies and one ff15.
    let e = Plan::with_stage_configs(stages("[3]"), PpoConfig::default(), vec![None, Some(ff15.clone())]).unwrap_err();
    assert!(e.contains("mix observation variants"), "{e}");
    // ff15 first, then paper12: a narrower input than the source's.
    let e = Plan::with_stage_configs(stages("\"all\""), ff15, vec![None, Some(PpoConfig::default())]).unwrap_err();
    assert!(e.contains("stage `b`") && e.contains("wider input"), "{e}");
    // A stage's own file is read by Plan::load only.
    let e = Plan::new(stages("\"all\""), PpoConfig::default()).unwrap_err();
    assert!(e.contains("stage `b`") && e.contains("not loaded"), "{e}");
}
