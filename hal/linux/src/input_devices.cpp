#include "hal_linux/input_devices.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <libevdev/libevdev.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "input_device_util.hpp"

namespace cr10::hal {

std::string input_open_error(const std::string& path, int err) {
  std::string msg = "cannot open " + path + ": " + std::strerror(err);
  if (err == EACCES || err == EPERM) {
    msg +=
        " (add the user to the 'input' group: sudo usermod -aG input $USER, then log in again;"
        " or install a udev rule granting access to the gamepad, see docs/gamepad.md)";
  } else if (err == ENOENT || err == ENODEV) {
    msg += " (is the gamepad plugged in? list devices with: cr10-joy list)";
  } else if (err == EBUSY) {
    msg += " (another program holds an exclusive grab on the device)";
  }
  return msg;
}

InputDeviceDescription describe_input_device(const std::string& path) {
  InputDeviceDescription d;
  d.path = path;
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    d.error = input_open_error(path, errno);
    d.reason = "cannot be opened";
    return d;
  }
  libevdev* dev = nullptr;
  const int rc = libevdev_new_from_fd(fd, &dev);
  if (rc < 0) {
    d.error = "cannot read " + path + " as an input device: " + std::strerror(-rc);
    d.reason = "not an evdev device";
    ::close(fd);
    return d;
  }
  d.opened = true;
  const char* s = libevdev_get_name(dev);
  d.name = s != nullptr ? s : "";
  s = libevdev_get_phys(dev);
  d.phys = s != nullptr ? s : "";
  s = libevdev_get_uniq(dev);
  d.uniq = s != nullptr ? s : "";
  d.bustype = libevdev_get_id_bustype(dev);
  d.vendor = libevdev_get_id_vendor(dev);
  d.product = libevdev_get_id_product(dev);
  d.version = libevdev_get_id_version(dev);
  d.axis_table = detail::read_axis_table(dev);
  for (unsigned code = 0; code < kAbsAxisCount; ++code) {
    if (libevdev_has_event_code(dev, EV_ABS, code) == 0) {
      continue;
    }
    const char* n = libevdev_event_code_get_name(EV_ABS, code);
    d.axes.push_back(InputAxisDescription{static_cast<int>(code), n != nullptr ? n : "ABS_?",
                                          d.axis_table[code],
                                          libevdev_get_event_value(dev, EV_ABS, code)});
  }
  for (unsigned code : detail::gamepad_key_codes()) {
    if (libevdev_has_event_code(dev, EV_KEY, code) != 0) {
      const char* n = libevdev_event_code_get_name(EV_KEY, code);
      d.buttons.push_back(InputButtonDescription{static_cast<int>(code), n != nullptr ? n : "?"});
    }
  }
  d.reason = detail::unsuitable_reason(dev);
  d.suitable = d.reason.empty();
  libevdev_free(dev);
  ::close(fd);
  return d;
}

std::vector<InputDeviceDescription> list_input_devices(const std::string& dir, std::string& error) {
  std::vector<InputDeviceDescription> out;
  std::vector<std::string> paths;
  if (!detail::event_nodes(dir, paths, error)) {
    return out;
  }
  out.reserve(paths.size());
  for (const std::string& p : paths) {
    out.push_back(describe_input_device(p));
  }
  return out;
}

namespace detail {

AxisTable read_axis_table(const libevdev* dev) {
  AxisTable t{};
  for (unsigned code = 0; code < kAbsAxisCount; ++code) {
    if (libevdev_has_event_code(dev, EV_ABS, code) == 0) {
      continue;
    }
    const input_absinfo* a = libevdev_get_abs_info(dev, code);
    if (a != nullptr) {
      t[code] = AxisInfo{a->minimum, a->maximum, a->flat, a->fuzz, a->resolution};
    }
  }
  return t;
}

const std::vector<unsigned>& gamepad_key_codes() {
  static const std::vector<unsigned> codes = [] {
    std::vector<unsigned> c;
    for (unsigned k = BTN_JOYSTICK; k <= BTN_THUMBR; ++k) {
      c.push_back(k);
    }
    for (unsigned k = BTN_DPAD_UP; k <= BTN_DPAD_RIGHT; ++k) {
      c.push_back(k);
    }
    for (unsigned k = BTN_TRIGGER_HAPPY1; k <= BTN_TRIGGER_HAPPY40; ++k) {
      c.push_back(k);
    }
    return c;
  }();
  return codes;
}

std::string unsuitable_reason(const libevdev* dev) {
  if (libevdev_has_property(dev, INPUT_PROP_ACCELEROMETER) != 0) {
    return "accelerometer";
  }
  if (libevdev_has_event_code(dev, EV_ABS, ABS_X) == 0 ||
      libevdev_has_event_code(dev, EV_ABS, ABS_Y) == 0) {
    return "no ABS_X/ABS_Y stick";
  }
  bool buttons = false;
  // Joystick (BTN_TRIGGER..) and gamepad (BTN_SOUTH..) ranges.
  for (unsigned k = BTN_JOYSTICK; k <= BTN_THUMBR && !buttons; ++k) {
    buttons = libevdev_has_event_code(dev, EV_KEY, k) != 0;
  }
  if (!buttons) {
    return "no gamepad or joystick buttons";
  }
  if (libevdev_has_event_code(dev, EV_KEY, BTN_TOUCH) != 0) {
    return "touch device";
  }
  return {};
}

bool event_nodes(const std::string& dir, std::vector<std::string>& paths, std::string& error) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) {
    error = "cannot read " + dir + ": " + std::strerror(errno) +
            (errno == ENOENT ? " (no input devices on this machine)" : "");
    return false;
  }
  std::vector<std::pair<long, std::string>> found;
  while (const dirent* e = ::readdir(d)) {
    if (std::strncmp(e->d_name, "event", 5) != 0) {
      continue;
    }
    char* end = nullptr;
    const long n = std::strtol(e->d_name + 5, &end, 10);
    if (end == e->d_name + 5 || *end != '\0') {
      continue;
    }
    found.emplace_back(n, dir + "/" + e->d_name);
  }
  ::closedir(d);
  std::sort(found.begin(), found.end());
  for (auto& f : found) {
    paths.push_back(std::move(f.second));
  }
  return true;
}

}  // namespace detail
}  // namespace cr10::hal
