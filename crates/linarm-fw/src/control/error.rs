//! What the control code refuses (no_std; the host's `LinarmError` converts from it).

/// A refused controller configuration or name.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A controller parameter that is not finite or outside its admissible range.
    Parameter {
        /// Which parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A mode name that is none of `passive`, `assistive`, `resistive`, `corrective`.
    UnknownMode,
}

impl core::fmt::Display for ControlError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Parameter { name, value } => {
                write!(f, "controller parameter {name} = {value} is not admissible")
            }
            Self::UnknownMode => {
                f.write_str("unknown mode (expected passive, assistive, resistive or corrective)")
            }
        }
    }
}

impl core::error::Error for ControlError {}
