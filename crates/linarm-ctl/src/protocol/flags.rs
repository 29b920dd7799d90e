//! Status, fault and switch words (bit sets on the wire; tables in `docs/protocol.md`).

macro_rules! bitword {
    ($(#[$m:meta])* $name:ident($t:ty) { $($(#[$fm:meta])* $flag:ident = $v:expr;)* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $t);
        impl $name {
            $($(#[$fm])* pub const $flag: Self = Self($v);)*
            /// No bit set.
            pub const EMPTY: Self = Self(0);
            /// Whether every bit of `other` is set.
            pub const fn contains(self, other: Self) -> bool { self.0 & other.0 == other.0 }
            /// Whether any bit of `other` is set.
            pub const fn intersects(self, other: Self) -> bool { self.0 & other.0 != 0 }
            /// Whether no bit is set.
            pub const fn is_empty(self) -> bool { self.0 == 0 }
            /// Sets the bits of `other`.
            pub fn insert(&mut self, other: Self) { self.0 |= other.0; }
            /// Clears the bits of `other`.
            pub fn remove(&mut self, other: Self) { self.0 &= !other.0; }
            /// Sets or clears the bits of `other`.
            pub fn set(&mut self, other: Self, on: bool) { if on { self.insert(other) } else { self.remove(other) } }
            /// The names of the set bits (for logs and messages).
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                [$((stringify!($flag), $v),)*].into_iter().filter(move |(_, v)| self.0 & v != 0).map(|(n, _)| n)
            }
        }
        impl std::ops::BitOr for $name {
            type Output = Self;
            fn bitor(self, rhs: Self) -> Self { Self(self.0 | rhs.0) }
        }
        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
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
