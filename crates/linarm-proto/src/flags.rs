//! Status, fault and switch words (bit sets on the wire; tables in `docs/protocol.md`).

// A wire word: a `pub` newtype over the integer on the wire (`Status(0x0009)`, `.0`), its flags and
// set operations from the `bitflags` crate (`contains`, `intersects`, `insert`, `remove`, `set`, `|`,
// `&`, `iter_names`, …: bitflags' "impl" form over a type defined here), plus `EMPTY`, `names()` and
// the `A|B` display.
macro_rules! bitword {
    ($(#[$m:meta])* $name:ident($t:ty) { $($(#[$fa:ident $($fargs:tt)*])* $flag:ident = $v:expr;)* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $t);
        bitflags::bitflags! {
            impl $name: $t {
                $($(#[$fa $($fargs)*])* const $flag = $v;)*
            }
        }
        impl $name {
            /// No bit set.
            pub const EMPTY: Self = Self(0);
            /// The names of the set bits (for logs and messages), in the order of the table.
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                self.iter_names().map(|(n, _)| n)
            }
        }
        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                let mut first = true;
                for n in self.names() {
                    if !first { f.write_str("|")?; }
                    f.write_str(n)?;
                    first = false;
                }
                if first { f.write_str("-")?; }
                Ok(())
            }
        }
    };
}

bitword! {
    /// Device status word (`u16`, little-endian) in every state frame.
    Status(u16) {
        /// A valid hello was accepted since power-on/replug; the state stream runs.
        HANDSHAKEN = 0x0001;
        /// The homing sequence is running.
        HOMING = 0x0002;
        /// Homing completed: encoder counts are absolute.
        HOMED = 0x0004;
        /// Motors are enabled and follow the targets.
        ENABLED = 0x0008;
        /// At least one fault is latched (see the fault word); motors disabled.
        FAULTED = 0x0010;
        /// The e-stop is latched.
        ESTOP = 0x0020;
        /// The command watchdog is armed (always, once handshaken).
        WATCHDOG_ARMED = 0x0040;
        /// The receive queue overflowed since the previous state frame (bytes were lost).
        RX_OVERFLOW = 0x0080;
        /// Set-point mode (v3): the device's own 1 kHz loop renders the host's set-points.
        SETPOINT_MODE = 0x0100;
        /// The set-point watchdog expired (v3): no set-point for longer than its period; the device
        /// ramped (or is ramping) to the safe passive state and stays there until the next `ENABLE`.
        SETPOINT_STALE = 0x0200;
    }
}

bitword! {
    /// Latched fault word (`u16`, little-endian). Bits stay set until an `Enable` whose check passes.
    Faults(u16) {
        /// No valid command within the watchdog period.
        WATCHDOG = 0x0001;
        /// E-stop commanded.
        ESTOP = 0x0002;
        /// A carriage reached an end-stroke switch outside homing.
        END_STROKE = 0x0004;
        /// A coil spring reached its mechanical end stroke (l_s ≥ l_s,max).
        SPRING_LIMIT = 0x0008;
        /// Motor following error (stall, or a frozen motor encoder).
        FOLLOWING = 0x0010;
        /// Handle encoder implausible at the index switch (lost counts, frozen encoder).
        ENCODER = 0x0020;
        /// A switch inconsistent with the encoders (stuck switch).
        SWITCH = 0x0040;
        /// Homing did not complete within its timeout.
        HOMING = 0x0080;
        /// A motor target outside the stroke.
        TARGET_RANGE = 0x0100;
        /// Set-point watchdog (v3): an *event*, reported once in a `FAULT` frame's `faults` when the
        /// device ramps to passive for want of set-points. Never latched: the device stays enabled.
        SETPOINT_WATCHDOG = 0x0200;
        /// The device's control loop tripped a safety limit (v3, set-point mode): position, coil
        /// spring length, force, speed or a frozen handle encoder (`linarm_fw::control::safety`).
        LOOP_LIMIT = 0x0400;
    }
}

bitword! {
    /// The six microswitches (`u8`). 1 = switch closed.
    Switches(u8) {
        /// Carriage 1 at its outer (left) end stroke, x1 = 0: homing reference of motor 1.
        V1_HOME = 0x01;
        /// Carriage 2 at its outer (right) end stroke, x2 = rail length: homing reference of motor 2.
        V2_HOME = 0x02;
        /// Handle at the left end of its 600 mm stroke.
        HANDLE_MIN = 0x04;
        /// Handle at the right end of its 600 mm stroke.
        HANDLE_MAX = 0x08;
        /// Handle encoder reset switch (index) at the rail centre.
        HANDLE_INDEX = 0x10;
        /// A coil spring at its mechanical end stroke.
        SPRING_END = 0x20;
    }
}

impl Switches {
    /// The six switches in the order of the table (bit 0 first): the index order of
    /// [`Switches::pressed`].
    pub const ORDER: [Switches; 6] = [
        Switches::V1_HOME,
        Switches::V2_HOME,
        Switches::HANDLE_MIN,
        Switches::HANDLE_MAX,
        Switches::HANDLE_INDEX,
        Switches::SPRING_END,
    ];

    /// One `bool` per switch, `true` = pressed, in the order of [`Switches::ORDER`].
    pub fn pressed(self) -> [bool; 6] {
        Self::ORDER.map(|bit| self.contains(bit))
    }
}

/// What one latched fault bit means and what the operator should do (for error messages and logs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultInfo {
    /// The bit.
    pub bit: Faults,
    /// Its name as in `docs/protocol.md` §5 (`WATCHDOG`, …).
    pub name: &'static str,
    /// What tripped it.
    pub meaning: &'static str,
    /// What to do about it.
    pub action: &'static str,
}

const FAULT_INFO: [FaultInfo; 11] = [
    FaultInfo {
        bit: Faults::WATCHDOG,
        name: "WATCHDOG",
        meaning: "no valid command for the watchdog period in force (50 ms by default) — the host \
                  stalled or the link dropped; motors disabled, homing aborted",
        action: "check the link and the host's load (and that it sends TARGETS or HEARTBEAT every \
                 period), then re-enable (ENABLE; HOME first if homing was aborted)",
    },
    FaultInfo {
        bit: Faults::ESTOP,
        name: "ESTOP",
        meaning:
            "the e-stop was commanded; motors disabled; ENABLE and HOME are refused while it is \
                  latched",
        action:
            "make the device safe, then leave the e-stop deliberately with CLEAR_ESTOP carrying \
                 the current challenge (it ends disabled), then ENABLE",
    },
    FaultInfo {
        bit: Faults::END_STROKE,
        name: "END_STROKE",
        meaning: "a carriage home switch (V1_HOME or V2_HOME) was closed while the motors were \
                  enabled — a carriage hit its end of the rail (also checked as a level at ENABLE)",
        action: "keep targets at least the rail margin inside the rail; move the carriage off the \
                 switch (HOME does), then re-enable",
    },
    FaultInfo {
        bit: Faults::SPRING_LIMIT,
        name: "SPRING_LIMIT",
        meaning:
            "a coil spring reached its mechanical end stroke (SPRING_END closed, l_s ≥ 150.4 mm) \
                  while enabled — pretension plus handle deflection too large",
        action: "lower the pretension (v2 − v1) or the force on the handle, then re-enable",
    },
    FaultInfo {
        bit: Faults::FOLLOWING,
        name: "FOLLOWING",
        meaning: "a motor commanded faster than 0.02 m/s showed no encoder change for 100 ms — a \
                  stall, a blocked carriage or a frozen motor encoder (the detail names the motor)",
        action:
            "check the carriage for obstructions and the motor encoder's cable, then HOME again",
    },
    FaultInfo {
        bit: Faults::ENCODER,
        name: "ENCODER",
        meaning: "the handle encoder did not read 0 (±2 counts) when the handle crossed the index \
                  switch — lost counts or a frozen handle encoder",
        action:
            "check the handle encoder and its cable, then HOME again (it re-references the handle)",
    },
    FaultInfo {
        bit: Faults::SWITCH,
        name: "SWITCH",
        meaning:
            "a switch reads closed far from where the encoders say (a stuck or miswired switch, \
                  or an encoder that lost its reference)",
        action: "check the switch named by the detail value and its wiring, then HOME again",
    },
    FaultInfo {
        bit: Faults::HOMING,
        name: "HOMING",
        meaning:
            "homing did not complete within 20 s, or the handle index was not seen within 2 s \
                  of parking",
        action:
            "check that the carriages move freely and the home and index switches work, move the \
                 handle across the centre, then HOME again",
    },
    FaultInfo {
        bit: Faults::TARGET_RANGE,
        name: "TARGET_RANGE",
        meaning: "a TARGETS frame was outside the stroke (0 ≤ v1 ≤ v2 ≤ 40 000 counts, \
                  v2 − v1 ≤ 14 369 counts) — a host bug",
        action:
            "fix the host's target computation (it must clamp to the rail margin and the spring \
                 span), then re-enable",
    },
    FaultInfo {
        bit: Faults::SETPOINT_WATCHDOG,
        name: "SETPOINT_WATCHDOG",
        meaning: "set-point mode: no SETPOINT for the set-point watchdog period (500 ms by \
                  default) — the host stalled; the device ramped to the safe passive state (zero \
                  stiffness, still enabled); an event, never latched",
        action: "check the host's load; the device stays passive until ENABLE (the session \
                 reports the stall)",
    },
    FaultInfo {
        bit: Faults::LOOP_LIMIT,
        name: "LOOP_LIMIT",
        meaning: "set-point mode: the device's control loop tripped a safety limit (handle \
                  position, coil spring length, force, speed or a frozen handle encoder; the \
                  detail is the host fault code); motors disabled",
        action: "check the patient and the exercise's stiffness, then re-enable (ENABLE)",
    },
];

impl Faults {
    /// Every defined bit, in bit order.
    pub const ALL: [Self; 11] = [
        Self::WATCHDOG,
        Self::ESTOP,
        Self::END_STROKE,
        Self::SPRING_LIMIT,
        Self::FOLLOWING,
        Self::ENCODER,
        Self::SWITCH,
        Self::HOMING,
        Self::TARGET_RANGE,
        Self::SETPOINT_WATCHDOG,
        Self::LOOP_LIMIT,
    ];

    /// Name, meaning and action of a single defined bit; `None` for an undefined bit or for a value
    /// with zero or several bits set.
    pub fn info(self) -> Option<FaultInfo> {
        FAULT_INFO.iter().copied().find(|i| i.bit == self)
    }

    /// The descriptions of the defined bits set in `self`, in bit order.
    pub fn infos(self) -> impl Iterator<Item = FaultInfo> {
        FAULT_INFO
            .iter()
            .copied()
            .filter(move |i| self.contains(i.bit))
    }

    /// Bits set in `self` that this protocol version does not define.
    pub fn unknown_bits(self) -> Self {
        Self(Self::ALL.iter().fold(self.0, |acc, b| acc & !b.0))
    }

    /// A full, human-readable decoding of the word for error messages, e.g.
    /// `"0x0001 WATCHDOG: no valid command … — check the link …"`; bits set but undefined are named
    /// `"0x0200 unknown fault bit"`; an empty word is `"no fault"`.
    #[cfg(feature = "std")]
    pub fn describe(self) -> String {
        self.description().to_string()
    }

    /// [`Faults::describe`] without allocation: a value whose `Display` writes the description
    /// (no_std).
    pub fn description(self) -> FaultsDescription {
        FaultsDescription(self)
    }
}

/// The `Display` form of [`Faults::describe`] ([`Faults::description`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultsDescription(pub Faults);

impl core::fmt::Display for FaultsDescription {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let w = self.0;
        if w.is_empty() {
            return f.write_str("no fault");
        }
        let mut first = true;
        for i in w.infos() {
            if !first {
                f.write_str(" ")?;
            }
            first = false;
            write!(
                f,
                "0x{:04X} {}: {}. What to do: {}.",
                i.bit.0, i.name, i.meaning, i.action
            )?;
        }
        let unknown = w.unknown_bits();
        for bit in 0..16 {
            let b = 1u16 << bit;
            if unknown.0 & b != 0 {
                if !first {
                    f.write_str(" ")?;
                }
                first = false;
                write!(f, "0x{b:04X} unknown fault bit (newer firmware?).")?;
            }
        }
        Ok(())
    }
}
