// libFuzzer harness: the strict YAML loading of the cr10-teleop configuration (every section:
// model, tick, shaping, task, ik, workspace, safety, start, sim, joystick, link.dobot, link.can).
// Invariants: load_teleop_config_text either throws cr10::config::ConfigError (the documented
// error, with a non-empty message) or returns a configuration that passes every validator the
// program runs later: CoreConfig::validate(), the gamepad mapping check, a finite start pose
// and model, and link sections that load again (as the backends do) and validate. Any other
// exception is a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include "config/can_config.hpp"
#include "config/dobot_config.hpp"
#include "config/teleop_config.hpp"
#include "fuzz_check.hpp"

using namespace cr10;

namespace {

// model_file is resolved against the configuration folder, so the real model file is reachable.
const std::string kConfigDir = CR10_SOURCE_DIR "/config";

void check(const config::TeleopConfig& cfg) {
  const char* why = cfg.core.validate();
  if (why != nullptr) {
    std::fprintf(stderr, "CoreConfig::validate: %s\n", why);
    CR10_FUZZ_CHECK(false);
  }
  CR10_FUZZ_CHECK(hal::validate_mapping(cfg.gamepad) == nullptr);
  for (int i = 0; i < 6; ++i) {
    CR10_FUZZ_CHECK(std::isfinite(cfg.start_q_rad[i]));
  }
  for (const double v : {cfg.sim.servo_lag_s, cfg.sim.servo_variation, cfg.sim.q_noise_rad,
                         cfg.sim.qd_noise_radps, cfg.sim.tau_noise_nm}) {
    CR10_FUZZ_CHECK(std::isfinite(v) && v >= 0.0);
  }
  // The backends take the link sections as loaded; what load accepted must validate.
  std::string error;
  if (!hal::validate(cfg.dobot, error)) {
    std::fprintf(stderr, "dobot validate: %s\n", error.c_str());
    CR10_FUZZ_CHECK(false);
  }
  if (!hal::canopen::validate(cfg.can, error)) {
    std::fprintf(stderr, "can validate: %s\n", error.c_str());
    CR10_FUZZ_CHECK(false);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // A model_file naming a device or a kernel file would read forever or read the machine.
  for (const char* bad : {"/dev", "/proc", "/sys"}) {
    if (text.find(bad) != std::string::npos) {
      return 0;
    }
  }
  config::TeleopConfig cfg;
  try {
    cfg = config::load_teleop_config_text(text, "fuzz.yaml", kConfigDir);
  } catch (const config::ConfigError& e) {
    CR10_FUZZ_CHECK(e.what() != nullptr && e.what()[0] != '\0');
    return 0;
  }
  try {
    check(cfg);
  } catch (const config::ConfigError& e) {
    // Accepted at load, refused when read again: the two readers disagree.
    std::fprintf(stderr, "re-read refused: %s\n", e.what());
    CR10_FUZZ_CHECK(false);
  }
  return 0;
}
