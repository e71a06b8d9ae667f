// cr10-joy: lists input devices and shows the live, normalized state of one gamepad, exactly as
// the controller will see it (same decoder, same mapping). The first thing to run on the SBC.
#include <linux/input.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "config/argument_checks.hpp"
#include "config/gamepad_config.hpp"
#include "hal_codec/gamepad_decoder.hpp"
#include "hal_codec/joystick_spec.hpp"
#include "hal_host/evemu_joystick.hpp"
#include "hal_linux/evdev_joystick.hpp"
#include "hal_linux/input_devices.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;

void on_signal(int /*sig*/) {
  g_stop = 1;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

const char* bus_name(int bus) {
  switch (bus) {
    case BUS_USB:
      return "usb";
    case BUS_BLUETOOTH:
      return "bluetooth";
    case BUS_VIRTUAL:
      return "virtual";
    case BUS_I8042:
      return "i8042";
    case BUS_HOST:
      return "host";
    default:
      return "other";
  }
}

void print_axis(const char* name, const cr10::hal::AxisInfo& a, const int* value) {
  std::printf("    %-12s [%d, %d] fuzz %d flat %d res %d", name, a.minimum, a.maximum, a.fuzz,
              a.flat, a.resolution);
  if (value != nullptr) {
    std::printf("  value %d", *value);
  }
  std::printf("\n");
}

int cmd_list(const std::string& dir) {
  std::string error;
  const auto devices = cr10::hal::list_input_devices(dir, error);
  if (!error.empty()) {
    std::fprintf(stderr, "cr10-joy: %s\n", error.c_str());
    return 1;
  }
  int suitable = 0;
  int unreadable = 0;
  for (const auto& d : devices) {
    if (!d.opened) {
      ++unreadable;
      std::printf("%s\n  %s\n\n", d.path.c_str(), d.error.c_str());
      continue;
    }
    std::printf("%s  \"%s\"\n", d.path.c_str(), d.name.c_str());
    std::printf("  bus %s (0x%02x)  vendor 0x%04x  product 0x%04x  version 0x%04x\n",
                bus_name(d.bustype), d.bustype, d.vendor, d.product, d.version);
    if (!d.phys.empty() || !d.uniq.empty()) {
      std::printf("  phys %s  uniq %s\n", d.phys.empty() ? "-" : d.phys.c_str(),
                  d.uniq.empty() ? "-" : d.uniq.c_str());
    }
    if (!d.axes.empty()) {
      std::printf("  axes:\n");
      for (const auto& a : d.axes) {
        print_axis(a.name.c_str(), a.info, &a.value);
      }
    }
    if (!d.buttons.empty()) {
      std::printf("  buttons:");
      for (const auto& b : d.buttons) {
        std::printf(" %s", b.name.c_str());
      }
      std::printf("\n");
    }
    if (d.suitable) {
      ++suitable;
      std::printf("  suitable: yes\n\n");
    } else {
      std::printf("  suitable: no (%s)\n\n", d.reason.c_str());
    }
  }
  std::printf("%zu device(s), %d suitable, %d unreadable\n", devices.size(), suitable, unreadable);
  if (unreadable > 0) {
    std::printf(
        "some devices could not be opened: add the user to the 'input' group "
        "(sudo usermod -aG input $USER, then log in again) or install the udev rule "
        "(docs/gamepad.md)\n");
  }
  if (devices.empty()) {
    std::printf("no input devices: is the gamepad plugged in (or paired over Bluetooth)?\n");
  }
  return 0;
}

std::string buttons_text(std::uint32_t b) {
  std::string s;
  s += (b & cr10::hal::kButtonDeadman) != 0U ? "DEADMAN " : "-       ";
  s += (b & cr10::hal::kButtonModeCycle) != 0U ? "MODE " : "-    ";
  s += (b & cr10::hal::kButtonStop) != 0U ? "STOP" : "-   ";
  return s;
}

struct ShowOptions {
  std::string spec;
  std::string mapping_file;
  long count = 0;
  double duration_s = 0.0;
  double rate_hz = 20.0;
  bool grab = false;
  bool loop = false;
  bool all_samples = false;
};

int cmd_show(const ShowOptions& o, const cr10::hal::GamepadMapping& mapping) {
  std::string spec = o.spec;
  if (spec.rfind("/dev/", 0) == 0) {
    spec = "evdev:" + spec;
  }
  std::string error;
  std::unique_ptr<cr10::hal::Joystick> joy;
  switch (cr10::hal::classify_joystick_spec(spec)) {
    case cr10::hal::JoystickSpecKind::kEvdev:
      joy = cr10::hal::make_evdev_joystick(spec, mapping, error, o.grab);
      break;
    case cr10::hal::JoystickSpecKind::kEvemu:
      joy = cr10::hal::make_evemu_joystick(spec, mapping, error, o.loop);
      break;
    case cr10::hal::JoystickSpecKind::kOther:
      error = "unknown device '" + o.spec +
              "': expected evdev:/dev/input/eventN, evdev:name=TEXT, auto or evemu:FILE";
      break;
  }
  if (!joy) {
    std::fprintf(stderr, "cr10-joy: %s\n", error.c_str());
    return 2;
  }
  if (!joy->init(error)) {
    std::fprintf(stderr, "cr10-joy: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s\n", joy->name());
  const auto* replay = dynamic_cast<const cr10::hal::EvemuJoystick*>(joy.get());
  if (replay != nullptr) {
    const auto& rec = replay->recording();
    std::printf("  recorded device: bus 0x%02x vendor 0x%04x product 0x%04x, %zu events, %.3f s\n",
                rec.bustype, rec.vendor, rec.product, rec.events.size(),
                static_cast<double>(replay->duration_ns()) * 1e-9);
  }
  const char* dz_shape =
      mapping.deadzone_shape == cr10::hal::DeadzoneShape::kRadial ? "radial" : "per-axis";
  const auto code_name = [](int code, bool axis) {
    const char* n = code < 0 ? "none" : cr10::hal::gamepad_code_name(code, axis);
    return n != nullptr ? n : "?";
  };
  std::printf(
      "  mapping: vx=%s%s vy=%s%s deadzone %.2f (%s) deadman=%s trigger=%s mode=%s stop=%s\n",
      code_name(mapping.axis_vx, true), mapping.invert_vx ? " (inverted)" : "",
      code_name(mapping.axis_vy, true), mapping.invert_vy ? " (inverted)" : "",
      static_cast<double>(mapping.deadzone), dz_shape, code_name(mapping.button_deadman, false),
      code_name(mapping.trigger_deadman, true), code_name(mapping.button_mode_cycle, false),
      code_name(mapping.button_stop, false));

  const bool tty = ::isatty(STDOUT_FILENO) != 0;
  const double rate = o.rate_hz > 0.0 ? o.rate_hz : 20.0;
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rate));
  const std::int64_t start = now_ns();
  const std::int64_t end =
      o.duration_s > 0.0 ? start + static_cast<std::int64_t>(o.duration_s * 1e9) : INT64_MAX;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  long printed = 0;
  std::uint64_t last_seq = 0;
  int rc = 0;
  cr10::hal::DeviceStatus last_status = cr10::hal::DeviceStatus::kNoData;
  while (g_stop == 0) {
    const std::int64_t t = now_ns();
    if (t >= end) {
      break;
    }
    cr10::hal::JoystickState s;
    const cr10::hal::DeviceStatus st = joy->read(t, s);
    const bool fresh = s.sequence != last_seq || st != last_status;
    // Plain output: one line per new sample (heartbeats included) at most `rate` per second.
    if (tty || fresh || o.all_samples) {
      std::printf("%s%8.3f s  vx %+6.3f  vy %+6.3f  %s  seq %-8llu %s%s", tty ? "\r" : "",
                  static_cast<double>(t - start) * 1e-9, static_cast<double>(s.vx),
                  static_cast<double>(s.vy), buttons_text(s.buttons).c_str(),
                  static_cast<unsigned long long>(s.sequence), cr10::hal::to_string(st),
                  tty ? "   " : "\n");
      std::fflush(stdout);
      ++printed;
    }
    last_seq = s.sequence;
    last_status = st;
    if (o.count > 0 && printed >= o.count) {
      break;
    }
    if (replay != nullptr && replay->finished()) {
      break;
    }
    if (st == cr10::hal::DeviceStatus::kFault) {
      rc = 1;
      break;
    }
    std::this_thread::sleep_for(period);
  }
  if (tty) {
    std::printf("\n");
  }
  joy->shutdown();
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cr10-joy: list input devices and show a gamepad's normalized state as the controller "
      "sees it"};
  app.require_subcommand(1);

  std::string dir = "/dev/input";
  CLI::App* list = app.add_subcommand("list", "List input devices with capabilities and absinfo");
  list->add_option("--dir", dir, "Directory of event nodes")->capture_default_str();

  ShowOptions so;
  cr10::hal::GamepadMapping mapping;
  float deadzone = mapping.deadzone;
  std::string deadman;
  std::string trigger;
  std::string shape;
  CLI::App* show =
      app.add_subcommand("show", "Show live normalized vx, vy and logical buttons of one device");
  show->add_option("device", so.spec,
                   "evdev:/dev/input/eventN, /dev/input/eventN, evdev:name=TEXT, auto, or "
                   "evemu:FILE (replay of an evemu-record file)")
      ->required();
  show->add_option("--mapping-from", so.mapping_file,
                   "YAML config file whose joystick.gamepad section gives the mapping");
  show->add_option("--count", so.count, "Stop after N printed samples")
      ->check(CLI::Range(1L, 1L << 40));
  show->add_option("--duration", so.duration_s, "Stop after S seconds")
      ->check(CLI::Validator(
          [](const std::string& s) { return cr10::config::check_number_text(s, 0.001, 1e6); },
          "in [0.001, 1e6]"));
  show->add_option("--rate", so.rate_hz, "Display refresh rate [Hz]")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  show->add_option("--deadzone", deadzone, "Deadzone [0, 0.9]")->check(CLI::Range(0.0F, 0.9F));
  show->add_option("--deadzone-shape", shape, "radial or per_axis")
      ->check(CLI::IsMember({"radial", "per_axis"}));
  show->add_option("--deadman", deadman, "Deadman button (BTN_TR, BTN_TL, ...) or none");
  show->add_option("--trigger-deadman", trigger,
                   "Analog trigger holding the deadman (ABS_RZ, ABS_Z, ABS_GAS, ...) or none");
  bool no_invert_y = false;
  show->add_flag("--no-invert-y", no_invert_y, "Do not invert ABS_Y (stick up = -vy)");
  show->add_flag("--grab", so.grab, "Grab the device exclusively (EVIOCGRAB)");
  show->add_flag("--loop", so.loop, "evemu: replay the recording in a loop");
  show->add_flag("--all", so.all_samples,
                 "Plain output: print every refresh, not only new samples");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  if (list->parsed()) {
    return cmd_list(dir);
  }
  if (!so.mapping_file.empty()) {
    try {
      const auto root = cr10::config::YamlReader::from_file(so.mapping_file);
      const auto joystick = root.optional_map("joystick");
      const auto gamepad = joystick ? joystick->optional_map("gamepad") : std::nullopt;
      if (!gamepad) {
        std::fprintf(stderr, "cr10-joy: %s has no joystick.gamepad section; using defaults\n",
                     so.mapping_file.c_str());
      } else {
        mapping = cr10::config::load_gamepad_mapping(*gamepad);
      }
    } catch (const cr10::config::ConfigError& e) {
      std::fprintf(stderr, "cr10-joy: %s\n", e.what());
      return 2;
    }
  }
  if (show->count("--deadzone") > 0) {
    mapping.deadzone = deadzone;
  }
  const auto parse_code = [](const std::string& name, bool axis, int& code) {
    if (name == "none") {
      code = -1;
      return true;
    }
    return cr10::hal::gamepad_code_from_name(name, code) &&
           name.rfind(axis ? "ABS_" : "BTN_", 0) == 0;
  };
  if (!deadman.empty() && !parse_code(deadman, false, mapping.button_deadman)) {
    std::fprintf(stderr, "cr10-joy: --deadman: '%s' is not a button name (BTN_TR, ...)\n",
                 deadman.c_str());
    return 2;
  }
  if (!trigger.empty() && !parse_code(trigger, true, mapping.trigger_deadman)) {
    std::fprintf(stderr, "cr10-joy: --trigger-deadman: '%s' is not an axis name (ABS_RZ, ...)\n",
                 trigger.c_str());
    return 2;
  }
  if (shape == "per_axis") {
    mapping.deadzone_shape = cr10::hal::DeadzoneShape::kPerAxis;
  }
  if (no_invert_y) {
    mapping.invert_vy = false;
  }
  if (const char* why = cr10::hal::validate_mapping(mapping)) {
    std::fprintf(stderr, "cr10-joy: mapping: %s\n", why);
    return 2;
  }
  return cmd_show(so, mapping);
}
