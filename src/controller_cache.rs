//! The shells' controller build cache: what a mission start flies (the configured controller
//! under CC_CTRL and CC_BLEND), built by name ([`crate::catalog::build`]) only when that or a
//! file it loads changed since the last build. Blocking (it stats, and may load, the policy
//! files): the service calls it on tokio's blocking pool, never on an async worker, and hands
//! the controller to the autopilot ([`crate::autopilot::Autopilot::set_controller`]), which
//! keeps the last mission's controller and flies it again after a reset.
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::VehicleParams;

use crate::autopilot::Tunables;
use crate::catalog::{BuildKey, ControllerOpts};
use crate::weights::BlendMethod;

/// The configured controller: a [`crate::catalog::build`] name and its options.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerChoice {
    /// The name (`pid`, `ccdrl`, `single:K`, ...).
    pub kind: String,
    /// Its policies, blend and compensation.
    pub opts: ControllerOpts,
}

impl Default for ControllerChoice {
    fn default() -> Self {
        ControllerChoice { kind: "pid".into(), opts: ControllerOpts::default() }
    }
}

impl ControllerChoice {
    /// The name and options a mission start flies under `tun`: PID when CC_CTRL = 1, the blend
    /// CC_BLEND selects.
    pub fn under(&self, tun: &Tunables) -> (String, ControllerOpts) {
        let kind = if tun.force_pid { "pid".to_string() } else { self.kind.clone() };
        let mut opts = self.opts.clone();
        if let Some(b) = blend_method(tun.blend) {
            opts.blend = b;
        }
        (kind, opts)
    }
}

/// The blend method CC_BLEND = `v` selects (`None`: 0, or out of range, the configured one).
pub fn blend_method(v: u8) -> Option<BlendMethod> {
    use BlendMethod::*;
    [Maxnorm, Simplex, Multilinear, Nearest, Slsqp].get((v as usize).checked_sub(1)?).copied()
}

/// What was built last, and how many builds there were.
#[derive(Debug, Clone)]
pub struct ControllerCache {
    choice: ControllerChoice,
    params: VehicleParams,
    built: Option<BuildKey>,
    builds: u64,
}

impl ControllerCache {
    /// A cache for `choice` on vehicle `params` (nothing built yet).
    pub fn new(choice: ControllerChoice, params: VehicleParams) -> Self {
        ControllerCache { choice, params, built: None, builds: 0 }
    }

    /// Controllers built so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The controller a mission start under `tun` flies when it is not the one last built
    /// (`None`: the autopilot's kept controller is still right; `held` says it holds one).
    ///
    /// # Errors
    /// The build's error (an unknown name, missing or corrupt policy files), in one line.
    pub fn fresh(&mut self, tun: &Tunables, held: bool) -> Result<Option<Box<dyn Controller>>, String> {
        let (kind, opts) = self.choice.under(tun);
        let key = BuildKey::of(&kind, &self.params, &opts);
        if held && self.built.as_ref() == Some(&key) {
            return Ok(None);
        }
        self.builds += 1;
        let c = crate::catalog::build(&kind, &self.params, &opts).map_err(|e| format!("{e:#}"))?;
        self.built = Some(key);
        Ok(Some(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cc_blend_selects_the_blend_method_and_zero_keeps_the_configured_one() {
        assert_eq!(blend_method(0), None);
        let want = [
            BlendMethod::Maxnorm,
            BlendMethod::Simplex,
            BlendMethod::Multilinear,
            BlendMethod::Nearest,
            BlendMethod::Slsqp,
        ];
        for (i, m) in want.iter().enumerate() {
            assert_eq!(blend_method(i as u8 + 1), Some(*m));
        }
        assert_eq!(blend_method(6), None);
    }

    #[test]
    fn cc_ctrl_forces_the_pid_and_an_unchanged_choice_is_not_built_again() {
        let mut t = Tunables::defaults();
        let choice = ControllerChoice { kind: "recovery".into(), ..ControllerChoice::default() };
        let mut cache = ControllerCache::new(choice, VehicleParams::paper());
        assert_eq!(cache.fresh(&t, false).unwrap().unwrap().name(), "recovery");
        assert!(cache.fresh(&t, true).unwrap().is_none());
        assert!(cache.fresh(&t, false).unwrap().is_some(), "the autopilot holds none: build");
        t.force_pid = true;
        assert!(cache.fresh(&t, true).unwrap().unwrap().name().contains("pid"));
        assert_eq!(cache.builds(), 3);
    }
}
