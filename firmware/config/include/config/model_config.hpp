#pragma once
// Loading the CR10 model (control::Cr10Model) from YAML: the `model:` section of
// config/cr10_model.yaml and of the teleoperation configuration.
//
// Layout of the section (every key is checked; unknown keys are errors):
//   joints:              optional; if given, 6 entries joint1..joint6, each
//                        {name?: jointN, xyz_m: [3], rpy_rad: [3], axis?: [0, 0, 1]}
//   links:               optional; if given, 6 entries Link1..Link6, each
//                        {name?: LinkN, mass_kg, com_m: [3],
//                         inertia_kgm2: {ixx, ixy, ixz, iyy, iyz, izz}}
//   limits:              optional map:
//     position_limits:   v4 | v3 | {q_min_rad: [6], q_max_rad: [6]}   (default v4)
//     qd_max_radps:      [6] in [0.01, 6.28]                          (default 1.0 each)
//     qdd_max_radps2:    [6] in [0.01, 50]                            (default 2.0 each)
//     qddd_max_radps3:   [6] in [0.1, 2000]                           (default 20 each)
//   tcp_speed_max_mps:   in [0.001, 2.0]                              (default 0.25)
//   gravity_mps2:        in [0, 20]                                   (default 9.81)
//   tool_offset:         optional {xyz_m: [3], rpy_rad: [3]}          (default identity)
// Absent optional parts take the values of control::default_cr10_model().
//
// Configuration time only: these functions allocate and throw ConfigError.
#include <string>

#include "config/yaml_reader.hpp"
#include "control/cr10_model.hpp"

namespace cr10::config {

//! Reads a `model:` section. @param section reader positioned on the section (its path is used
//! in messages). @return a prepared model. Throws ConfigError on any invalid or unknown entry.
[[nodiscard]] control::Cr10Model load_model(const YamlReader& section);

//! Reads a `model:` section given as a YAML node found at key path `path`.
[[nodiscard]] control::Cr10Model load_model(const YAML::Node& section,
                                            const std::string& path = "model");

//! Reads a file whose only top-level key is `model:` (config/cr10_model.yaml).
[[nodiscard]] control::Cr10Model load_model_file(const std::string& file_path);

}  // namespace cr10::config
