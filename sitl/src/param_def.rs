//! A tunable parameter's one declaration (id, unit, default, range, doc), as PX4 declares its
//! parameters in `*_params.yaml`: the MAVLink parameter table (`ccdrl_mav::param_protocol`)
//! and the configuration checks read the same declaration. Typed ids ([`ParamId`]) name a
//! parameter of one table, so a lookup cannot miss.

/// One parameter, declared once with its unit, default and range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDef {
    /// MAVLink id (at most 16 characters).
    pub id: &'static str,
    /// Default value.
    pub default: f32,
    /// Smallest accepted value.
    pub min: f32,
    /// Largest accepted value.
    pub max: f32,
    /// Only whole numbers are accepted.
    pub integer: bool,
    /// Unit, for the docs.
    pub unit: &'static str,
    /// What it does.
    pub doc: &'static str,
    /// The configuration key that sets its start value, when a file sets it (the key inside
    /// its section, e.g. `max_tilt_deg` in `[failsafe]`).
    pub key: Option<&'static str>,
}

impl ParamDef {
    /// True when `v` is accepted: finite, in [min, max], and whole for an integer parameter.
    pub fn accepts(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min as f64 && v <= self.max as f64 && !(self.integer && v.fract() != 0.0)
    }
}

/// A typed parameter id: a value of an enum whose variants index one declaration table.
pub trait ParamId: Copy + 'static {
    /// The table, in variant order.
    fn defs() -> &'static [ParamDef];
    /// This parameter's index in [`ParamId::defs`].
    fn index(self) -> usize;
    /// This parameter's declaration.
    fn def(self) -> &'static ParamDef {
        &Self::defs()[self.index()]
    }
}
