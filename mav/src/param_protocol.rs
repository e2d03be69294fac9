//! A typed MAVLink parameter table and the parameter protocol over it
//! (<https://mavlink.io/en/services/parameter.html>: PARAM_REQUEST_LIST / READ / SET,
//! answered by PARAM_VALUE with count and index). Values are REAL32; integer-valued
//! parameters are C-cast (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST).
use mavlink::dialects::common::{MavMessage, MavParamType, PARAM_VALUE_DATA};

pub use ccdrl_sitl::param_def::{ParamDef, ParamId};
use std::marker::PhantomData;

/// Why a PARAM_SET was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter of that id.
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    /// NaN, outside [min, max] or not whole for an integer parameter.
    #[error("{id}={value} rejected: must be {what} in [{min}, {max}]")]
    OutOfRange {
        /// Parameter id.
        id: &'static str,
        /// Value asked for.
        value: f32,
        /// "a whole number" or "a number".
        what: &'static str,
        /// Range.
        min: f32,
        /// Range.
        max: f32,
    },
}

/// What the protocol handler wants sent back.
#[derive(Debug, PartialEq)]
pub enum ParamReply {
    /// The message was not for us or not a parameter message.
    None,
    /// Send PARAM_VALUE for this index.
    One(usize),
    /// Send every parameter.
    All,
    /// A PARAM_SET was refused: send the unchanged value of `index` (if the id exists) and
    /// tell the operator why.
    Refused {
        /// Index of the named parameter, when it exists.
        index: Option<usize>,
        /// Why.
        error: ParamError,
    },
    /// A PARAM_SET was applied: send the new value.
    Changed(usize),
}

/// A parameter table: the declarations of the typed ids `P` plus their current values.
#[derive(Clone, Debug)]
pub struct ParamTable<P: ParamId> {
    values: Vec<f32>,
    ids: PhantomData<P>,
}

impl<P: ParamId> Default for ParamTable<P> {
    fn default() -> Self {
        Self::new()
    }
}

impl<P: ParamId> ParamTable<P> {
    /// A table at its defaults.
    pub fn new() -> Self {
        ParamTable { values: P::defs().iter().map(|d| d.default).collect(), ids: PhantomData }
    }

    /// The definitions.
    pub fn defs(&self) -> &'static [ParamDef] {
        P::defs()
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// True for an empty table.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Index of the parameter whose MAVLink id is `id`.
    pub fn index(&self, id: &str) -> Option<usize> {
        P::defs().iter().position(|d| d.id == id)
    }

    /// Current value of `p`.
    pub fn get(&self, p: P) -> f32 {
        self.values[p.index()]
    }

    /// Sets `p` after checking the value is in range.
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`].
    pub fn set(&mut self, p: P, value: f32) -> Result<usize, ParamError> {
        self.set_at(p.index(), value)
    }

    /// Sets the parameter whose MAVLink id is `id` (a PARAM_SET).
    ///
    /// # Errors
    /// [`ParamError::Unknown`] or [`ParamError::OutOfRange`].
    pub fn set_named(&mut self, id: &str, value: f32) -> Result<usize, ParamError> {
        let i = self.index(id).ok_or_else(|| ParamError::Unknown(id.to_string()))?;
        self.set_at(i, value)
    }

    fn set_at(&mut self, i: usize, value: f32) -> Result<usize, ParamError> {
        let d = &P::defs()[i];
        if !d.accepts(value as f64) {
            return Err(ParamError::OutOfRange {
                id: d.id,
                value,
                what: if d.integer { "a whole number" } else { "a number" },
                min: d.min,
                max: d.max,
            });
        }
        self.values[i] = value;
        Ok(i)
    }

    /// PARAM_VALUE for index `i`.
    pub fn value_msg(&self, i: usize) -> MavMessage {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.values[i],
            param_count: self.values.len() as u16,
            param_index: i as u16,
            param_id: P::defs()[i].id.into(),
            param_type: if P::defs()[i].integer {
                MavParamType::MAV_PARAM_TYPE_INT32
            } else {
                MavParamType::MAV_PARAM_TYPE_REAL32
            },
        })
    }

    /// Handles a parameter-protocol message addressed to `(sys, comp)` (0 = broadcast).
    pub fn handle(&mut self, msg: &MavMessage, (sys, comp): (u8, u8)) -> ParamReply {
        let for_us = |ts: u8, tc: u8| (ts == sys || ts == 0) && (tc == comp || tc == 0);
        match msg {
            MavMessage::PARAM_REQUEST_LIST(m) if for_us(m.target_system, m.target_component) => ParamReply::All,
            MavMessage::PARAM_REQUEST_READ(m) if for_us(m.target_system, m.target_component) => {
                let idx = if m.param_index >= 0 {
                    Some(m.param_index as usize).filter(|&i| i < self.len())
                } else {
                    self.index(id_str(&m.param_id[..]))
                };
                idx.map_or(ParamReply::None, ParamReply::One)
            }
            MavMessage::PARAM_SET(m) if for_us(m.target_system, m.target_component) => {
                let id = id_str(&m.param_id[..]);
                match self.set_named(id, m.param_value) {
                    Ok(i) => ParamReply::Changed(i),
                    Err(error) => ParamReply::Refused { index: self.index(id), error },
                }
            }
            _ => ParamReply::None,
        }
    }
}

/// A 16-byte MAVLink param id as a string (NUL-terminated unless 16 characters long).
pub fn id_str(id: &[u8]) -> &str {
    let n = id.iter().position(|&b| b == 0).unwrap_or(id.len());
    std::str::from_utf8(&id[..n]).unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{PARAM_REQUEST_READ_DATA, PARAM_SET_DATA};

    #[derive(Clone, Copy, Debug)]
    enum P {
        FsTmo,
        CtrlKind,
    }

    impl ParamId for P {
        fn defs() -> &'static [ParamDef] {
            DEFS
        }
        fn index(self) -> usize {
            self as usize
        }
    }

    static DEFS: &[ParamDef] = &[
        ParamDef { id: "FS_TMO", default: 0.3, min: 0.05, max: 5.0, integer: false, unit: "s", doc: "", key: None },
        ParamDef { id: "CTRL_KIND", default: 0.0, min: 0.0, max: 1.0, integer: true, unit: "", doc: "", key: None },
    ];

    fn set(id: &str, v: f32) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 191,
            param_id: id.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    #[test]
    fn an_in_range_set_changes_the_value() {
        let mut t = ParamTable::<P>::new();
        assert_eq!(t.handle(&set("FS_TMO", 1.0), (1, 191)), ParamReply::Changed(0));
        assert_eq!(t.get(P::FsTmo), 1.0);
    }

    #[test]
    fn out_of_range_nan_and_fractional_integer_sets_are_refused_and_leave_the_value() {
        let mut t = ParamTable::<P>::new();
        for (id, v) in [("FS_TMO", 9.0), ("FS_TMO", f32::NAN), ("CTRL_KIND", 0.5)] {
            assert!(matches!(t.handle(&set(id, v), (1, 191)), ParamReply::Refused { index: Some(_), .. }));
        }
        assert_eq!((t.get(P::FsTmo), t.get(P::CtrlKind)), (0.3, 0.0));
    }

    #[test]
    fn messages_for_another_component_are_ignored() {
        let mut t = ParamTable::<P>::new();
        assert_eq!(t.handle(&set("FS_TMO", 1.0), (1, 1)), ParamReply::None);
    }

    #[test]
    fn a_read_by_name_or_index_finds_the_parameter() {
        let mut t = ParamTable::<P>::new();
        let by_name = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 0,
            param_id: "CTRL_KIND".into(),
        });
        let by_index = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: 1,
            target_system: 1,
            target_component: 191,
            param_id: "".into(),
        });
        assert_eq!(t.handle(&by_name, (1, 191)), ParamReply::One(1));
        assert_eq!(t.handle(&by_index, (1, 191)), ParamReply::One(1));
    }
}
