#pragma once
// FieldRange: the closed range of one numeric configuration field. Each link and device
// configuration declares its ranges once, next to its struct (dobot_ranges, canopen_ranges,
// gamepad_ranges); its validate() checks them and the configuration loader's parameter tables
// (firmware/config/src/parameters.cpp) read and document with the same values.
namespace cr10::hal {

struct FieldRange {
  double min;  //!< smallest allowed value
  double max;  //!< largest allowed value
};

//! True when `v` is finite and in [r.min, r.max] (NaN is in no range).
[[nodiscard]] constexpr bool in_range(double v, FieldRange r) noexcept {
  return v >= r.min && v <= r.max;  // false for NaN; +-inf fail one side for a finite range
}

}  // namespace cr10::hal
