//! How [`Plan::new`](super::Plan::new) lays out a plan's units: each stage's checks, its modes,
//! its explicit sources, and the breadth-first order of a `neighbour` stage.
use super::{hamming, ModeSet, StageInit, StageSpec, Unit, UnitInit};
use std::collections::BTreeMap;

/// A plan's units as [`Plan::new`] lays them out, and per mode the latest unit that trained it.
pub(super) struct Layout {
    pub(super) units: Vec<Unit>,
    pub(super) latest: [Option<usize>; 16],
}

impl Layout {
    /// Appends `u`; it is now its mode's latest unit.
    pub(super) fn push(&mut self, u: Unit) {
        let k = u.mode;
        self.units.push(u);
        self.latest[k - 1] = Some(self.units.len() - 1);
    }

    /// A `neighbour` stage's units, breadth first: each round takes the pending modes that have a
    /// trained neighbour now, in mode order, each from its explicit or lowest neighbour.
    pub(super) fn neighbours(
        &mut self,
        modes: &[usize],
        explicit: &BTreeMap<usize, usize>,
        unit: &dyn Fn(usize, UnitInit) -> Unit,
    ) -> Result<(), String> {
        let mut pending = modes.to_vec();
        pending.sort_unstable();
        while !pending.is_empty() {
            let latest = &self.latest;
            let ready: Vec<(usize, usize)> = pending
                .iter()
                .filter_map(|&k| {
                    let src = match explicit.get(&k) {
                        Some(&f) => latest[f.checked_sub(1)?].map(|_| f),
                        None => (1..=16).find(|&f| hamming(f, k) == 1 && latest[f - 1].is_some()),
                    };
                    src.map(|f| (k, f))
                })
                .collect();
            if ready.is_empty() {
                return Err(format!("modes {pending:?} have no trained neighbour to start from"));
            }
            for &(k, f) in &ready {
                if let Some(&e) = explicit.get(&k) {
                    if hamming(e, k) != 1 {
                        return Err(format!("from: mode {e} is not a neighbour of mode {k}"));
                    }
                }
                let src = self.latest[f - 1].unwrap_or(0);
                self.push(unit(k, UnitInit::From { unit: src, mode: f }));
            }
            pending.retain(|k| !ready.iter().any(|(r, _)| r == k));
        }
        Ok(())
    }
}

/// A stage's name (unique, non-empty, no slash), curriculum, steps and learning rate.
pub(super) fn check_stage(st: &StageSpec, names: &mut std::collections::HashSet<String>) -> Result<(), String> {
    if !names.insert(st.name.clone()) || st.name.is_empty() || st.name.contains(['/', '\\']) {
        return Err("stage names must be unique, non-empty and without slashes".into());
    }
    if let Some(c) = st.curriculum.filter(|c| !(0.0..=1.0).contains(c)) {
        return Err(format!("curriculum must be in [0, 1], got {c}"));
    }
    if st.steps == 0 {
        return Err("steps must be >= 1".into());
    }
    if let Some(lr) = st.lr.filter(|lr| !(lr.is_finite() && *lr > 0.0)) {
        return Err(format!("lr must be a positive number, got {lr}"));
    }
    Ok(())
}

/// The modes a stage trains (`rest`: those no earlier stage trained), each in 1..=16 once.
pub(super) fn stage_modes(st: &StageSpec, latest: &[Option<usize>; 16]) -> Result<Vec<usize>, String> {
    let modes: Vec<usize> = match &st.modes {
        ModeSet::List(v) => v.clone(),
        ModeSet::Named(n) if n == "all" => (1..=16).collect(),
        ModeSet::Named(n) if n == "rest" => (1..=16).filter(|k| latest[k - 1].is_none()).collect(),
        ModeSet::Named(n) => return Err(format!("modes must be a list, \"all\" or \"rest\", got \"{n}\"")),
    };
    if modes.is_empty() {
        return Err("trains no mode".into());
    }
    let mut seen = [false; 16];
    for &k in &modes {
        if !(1..=16).contains(&k) || std::mem::replace(&mut seen[k - 1], true) {
            return Err(format!("mode {k} is out of 1..=16 or listed twice"));
        }
    }
    Ok(modes)
}

/// A `neighbour` stage's explicit sources (`from`: mode -> neighbour); only that init has them.
pub(super) fn stage_from(st: &StageSpec) -> Result<BTreeMap<usize, usize>, String> {
    let explicit: BTreeMap<usize, usize> = st
        .from
        .iter()
        .map(|(k, v)| k.parse::<usize>().map(|k| (k, *v)).map_err(|_| format!("from: `{k}` is not a mode")))
        .collect::<Result<_, _>>()?;
    if !matches!(st.init, StageInit::Neighbour | StageInit::File) && !explicit.is_empty() {
        return Err("`from` is only for init = \"neighbour\" or \"file\"".into());
    }
    Ok(explicit)
}
