//! Wire units (encoder counts) ↔ SI. The only place in the workspace where counts exist.
//!
//! Rail frame: x along the rail in metres, x = 0 at carriage 1's outer end stroke (its home switch),
//! x = [`RAIL_LENGTH_M`] at carriage 2's outer end stroke. After homing the motor counts are absolute in
//! this frame; the handle count is zero at the index switch at [`HANDLE_INDEX_M`] (the rail centre).

use super::{ProtocolError, Result};

/// Carriage (belt) resolution: 0.02 mm per motor encoder count (Malosio et al. §IV). Unit: \[m/count\].
pub const MOTOR_M_PER_COUNT: f64 = 0.02e-3;
/// Handle encoder resolution: 80 mm pulley / 84 cpr ≈ 0.95 mm per count (§IV). Unit: \[m/count\].
pub const HANDLE_M_PER_COUNT: f64 = 0.95e-3;
/// Total rail length, between the two carriages' home switches (§IV: 800 mm). Unit: \[m\].
pub const RAIL_LENGTH_M: f64 = 0.800;
/// Handle stroke (§IV: 600 mm), centred on the rail. Unit: \[m\].
pub const HANDLE_STROKE_M: f64 = 0.600;
/// Position of the handle index (encoder reset) switch: the rail centre. Unit: \[m\].
pub const HANDLE_INDEX_M: f64 = RAIL_LENGTH_M / 2.0;
/// Motor counts of carriage 2 at its home switch (x2 = rail length): 40 000.
pub const V2_HOME_COUNTS: i32 = 40_000;

/// Motor counts → rail position. Unit: \[m\].
pub fn motor_counts_to_m(counts: i32) -> f64 {
    f64::from(counts) * MOTOR_M_PER_COUNT
}

/// Handle counts → rail position. Unit: \[m\].
pub fn handle_counts_to_m(counts: i16) -> f64 {
    HANDLE_INDEX_M + f64::from(counts) * HANDLE_M_PER_COUNT
}

/// Rail position \[m\] → motor counts, rounded to the nearest count; `Err` outside `\[0, RAIL_LENGTH_M\]`
/// or if not finite.
pub fn m_to_motor_counts(x_m: f64) -> Result<i32> {
    if !x_m.is_finite() || !(0.0..=RAIL_LENGTH_M).contains(&x_m) {
        return Err(ProtocolError::PositionOutOfRange {
            value_m: x_m,
            min_m: 0.0,
            max_m: RAIL_LENGTH_M,
        });
    }
    // In range by the check above: 0 ≤ x ≤ 0.8 m → 0 … 40 000 counts; for a non-negative value,
    // truncating value + ½ is rounding half away from zero (`f64::round`, which core lacks).
    #[allow(clippy::cast_possible_truncation)]
    Ok((x_m / MOTOR_M_PER_COUNT + 0.5) as i32)
}
