//! The rehabilitation modes (Nelson et al. 2020, §5).

/// A rehabilitation mode (Nelson et al. 2020, §5). How each is rendered is the renderer's: the
/// robot shapes its Cartesian compliance (`robot_kin::shaping::shape_mode`), LINarm places its
/// virtual spring along its one axis (`linarm_fw::control::Controller`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Mode {
    /// As compliant as possible: the device yields to the patient.
    #[default]
    Passive,
    /// Stiff along the path; the equilibrium leads the hand, pulling the patient along.
    Assistive,
    /// Stiff along the path; the equilibrium lags the hand, which stretches the spring.
    Resistive,
    /// Stiff across the path (off it), compliant along it.
    Corrective,
}

impl Mode {
    /// All modes, in a fixed order.
    pub const ALL: [Mode; 4] = [
        Mode::Passive,
        Mode::Assistive,
        Mode::Resistive,
        Mode::Corrective,
    ];

    /// The mode's name as the command lines, the logs and the Python API write it.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Passive => "passive",
            Mode::Assistive => "assistive",
            Mode::Resistive => "resistive",
            Mode::Corrective => "corrective",
        }
    }

    /// A stable small integer per mode (logs, and LINarm's SETPOINT message).
    pub const fn code(self) -> u8 {
        match self {
            Mode::Passive => 0,
            Mode::Assistive => 1,
            Mode::Resistive => 2,
            Mode::Corrective => 3,
        }
    }

    /// Inverse of [`Mode::code`].
    pub fn from_code(code: u8) -> Option<Self> {
        Mode::ALL.into_iter().find(|m| m.code() == code)
    }
}

impl core::fmt::Display for Mode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`Mode`]'s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct UnknownMode;

impl core::fmt::Display for UnknownMode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("unknown mode (expected passive, assistive, resistive or corrective)")
    }
}

impl core::error::Error for UnknownMode {}

impl core::str::FromStr for Mode {
    type Err = UnknownMode;
    fn from_str(s: &str) -> Result<Self, UnknownMode> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or(UnknownMode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_codes_round_trip_and_unknown_names_are_refused() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>(), Ok(m));
            assert_eq!(Mode::from_code(m.code()), Some(m));
        }
        assert_eq!("sideways".parse::<Mode>(), Err(UnknownMode));
        assert_eq!("Assistive".parse::<Mode>(), Err(UnknownMode));
        assert_eq!(Mode::from_code(4), None);
    }
}
