#pragma once
// The evaluation motion set: the reference paper's ten planar patterns (Ellipse 1-3, Infinity 1-3,
// Sinusoidal 1-3, Arbitrary 1) as joystick sources. The one table that defines them
// (docs/evaluation.md shows it). Offline code.
#include <span>
#include <string>

namespace cr10::analysis {

//! One pattern of the motion set.
struct MotionSpec {
  const char* name;      //!< "Ellipse 1" ...
  const char* id;        //!< file-name friendly: "ellipse-1" ...
  const char* joystick;  //!< app::make_joystick spec; "session:" paths relative to the source
  //! The same pattern for the closed-loop operator (operator:SHAPE spec without persona; the
  //! shape's size and laps as the scripted one's, at the operator's own mean speed);
  //! "operator:tracing:" paths relative to the source. "" if the operator cannot show it.
  const char* tracking;
  const char* description;  //!< size, speed and operator noise in words
  bool quick;               //!< part of the reduced set (cr10-study --quick)
};

//! The ten patterns, in the paper's order.
[[nodiscard]] std::span<const MotionSpec> paper_motion_set() noexcept;

//! The joystick spec of `spec` with a relative session path resolved against source_dir.
[[nodiscard]] std::string resolve_joystick_spec(const MotionSpec& spec,
                                                const std::string& source_dir);
//! A joystick spec (session:FILE or operator:tracing:FILE...) with a relative file path
//! resolved against source_dir; other specs unchanged.
[[nodiscard]] std::string resolve_spec_path(const std::string& spec, const std::string& source_dir);

}  // namespace cr10::analysis
