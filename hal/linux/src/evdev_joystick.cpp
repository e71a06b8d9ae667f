#include "hal_linux/evdev_joystick.hpp"

#include <fcntl.h>
#include <libevdev/libevdev.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <thread>

#include "hal_linux/input_devices.hpp"
#include "input_device_util.hpp"
#include "platform/clock.hpp"
#include "platform/seqlock.hpp"

namespace cr10::hal {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;

[[nodiscard]] std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

[[nodiscard]] std::string device_name_of(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    return {};
  }
  libevdev* dev = nullptr;
  std::string name;
  if (libevdev_new_from_fd(fd, &dev) == 0) {
    const char* n = libevdev_get_name(dev);
    name = n != nullptr ? n : "";
    libevdev_free(dev);
  }
  ::close(fd);
  return name;
}

// JoystickState without default member initializers: a trivial type for the seqlock's bytewise
// copy (JoystickState itself is trivially copyable but not trivial).
struct PlainState {
  float vx;
  float vy;
  std::uint32_t buttons;
  std::int64_t receive_time_ns;
  std::uint64_t sequence;
  bool connected;
};

[[nodiscard]] PlainState to_plain(const JoystickState& s) noexcept {
  return PlainState{s.vx, s.vy, s.buttons, s.receive_time_ns, s.sequence, s.connected};
}

[[nodiscard]] JoystickState from_plain(const PlainState& p) noexcept {
  JoystickState s;
  s.vx = p.vx;
  s.vy = p.vy;
  s.buttons = p.buttons;
  s.receive_time_ns = p.receive_time_ns;
  s.sequence = p.sequence;
  s.connected = p.connected;
  return s;
}

}  // namespace

struct EvdevJoystick::Impl {
  explicit Impl(EvdevOptions o) : options(std::move(o)), label("evdev:" + options.device) {}

  // Immutable after init().
  EvdevOptions options;
  std::string label;

  platform::Seqlock<PlainState> snapshot{PlainState{}};
  std::atomic<bool> stop{false};
  int wake_fd = -1;
  std::thread thread;

  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> sync_drops{0};
  std::atomic<std::uint64_t> heartbeats{0};
  std::atomic<std::uint64_t> disconnects{0};
  std::atomic<std::uint64_t> reconnects{0};

  // Owned by init(), then by the reader thread.
  int fd = -1;
  libevdev* dev = nullptr;
  std::string path;         // node currently (or last) open
  std::string device_name;  // name of the device first opened: reconnect identity
  bool monotonic_stamps = false;
  GamepadDecoder decoder;
  std::uint64_t sequence = 0;
  std::int64_t last_publish_ns = 0;
  JoystickState last{};

  bool open_path(const std::string& p, std::string& error);
  bool resolve_and_open(std::string& error);
  bool reopen();
  void close_device() noexcept;
  void seed_from_device() noexcept;
  void publish(JoystickState s) noexcept;
  void publish_disconnected() noexcept;
  bool drain() noexcept;  // false: the device is gone
  void run() noexcept;
  void sleep_for(std::int64_t ns) const noexcept;
};

bool EvdevJoystick::Impl::open_path(const std::string& p, std::string& error) {
  const int f = ::open(p.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (f < 0) {
    error = input_open_error(p, errno);
    return false;
  }
  libevdev* d = nullptr;
  const int rc = libevdev_new_from_fd(f, &d);
  if (rc < 0) {
    error = "cannot read " + p + " as an input device: " + std::strerror(-rc);
    ::close(f);
    return false;
  }
  const char* why = nullptr;
  const AxisTable axes = detail::read_axis_table(d);
  if (!decoder.configure(options.mapping, axes, &why)) {
    const char* n = libevdev_get_name(d);
    error = p + " (" + (n != nullptr ? n : "?") + "): mapping does not fit the device: " + why;
    libevdev_free(d);
    ::close(f);
    return false;
  }
  if (options.grab) {
    const int g = libevdev_grab(d, LIBEVDEV_GRAB);
    if (g < 0) {
      error = "cannot grab " + p + ": " + std::strerror(-g) +
              " (another program holds the device; run without grab or close it)";
      libevdev_free(d);
      ::close(f);
      return false;
    }
  }
  // Kernel event stamps on CLOCK_MONOTONIC, the clock of the tick.
  monotonic_stamps = libevdev_set_clock_id(d, CLOCK_MONOTONIC) == 0;
  fd = f;
  dev = d;
  path = p;
  const char* n = libevdev_get_name(d);
  if (device_name.empty()) {
    device_name = n != nullptr ? n : "";
  }
  seed_from_device();
  decoder.commit(platform::monotonic_ns());
  publish(decoder.state());
  return true;
}

bool EvdevJoystick::Impl::resolve_and_open(std::string& error) {
  const std::string& spec = options.device;
  if (spec != "auto" && !spec.starts_with("name=")) {
    return open_path(spec, error);
  }
  std::vector<std::string> nodes;
  if (!detail::event_nodes(options.input_dir, nodes, error)) {
    return false;
  }
  const bool by_name = spec.starts_with("name=");
  const std::string want = by_name ? lower(spec.substr(5)) : std::string{};
  std::string first_error;
  std::size_t unreadable = 0;
  for (const std::string& p : nodes) {
    const InputDeviceDescription d = describe_input_device(p);
    if (!d.opened) {
      ++unreadable;
      if (first_error.empty()) {
        first_error = d.error;
      }
      continue;
    }
    if (!d.suitable || (by_name && lower(d.name).find(want) == std::string::npos)) {
      continue;
    }
    std::string e;
    if (open_path(p, e)) {
      return true;
    }
    if (first_error.empty()) {
      first_error = e;
    }
  }
  error =
      by_name
          ? "no gamepad whose name contains '" + spec.substr(5) + "' in " + options.input_dir
          : "no gamepad found in " + options.input_dir + " (needs ABS_X/ABS_Y and gamepad buttons)";
  if (!first_error.empty()) {
    error += "; " + std::to_string(unreadable) + " device(s) could not be read: " + first_error;
  }
  return false;
}

bool EvdevJoystick::Impl::reopen() {
  std::string e;
  // Same node first (if it still carries the same device), then any node with the same name.
  if (!path.empty() && ::access(path.c_str(), F_OK) == 0 && device_name_of(path) == device_name) {
    if (open_path(path, e)) {
      return true;
    }
  }
  std::vector<std::string> nodes;
  if (!detail::event_nodes(options.input_dir, nodes, e)) {
    return false;
  }
  for (const std::string& p : nodes) {
    if (device_name_of(p) == device_name && open_path(p, e)) {
      return true;
    }
  }
  return false;
}

void EvdevJoystick::Impl::close_device() noexcept {
  if (dev != nullptr) {
    if (options.grab) {
      (void)libevdev_grab(dev, LIBEVDEV_UNGRAB);
    }
    libevdev_free(dev);
    dev = nullptr;
  }
  if (fd >= 0) {
    ::close(fd);
    fd = -1;
  }
}

void EvdevJoystick::Impl::seed_from_device() noexcept {
  for (unsigned code = 0; code < kAbsAxisCount; ++code) {
    if (libevdev_has_event_code(dev, EV_ABS, code) != 0) {
      decoder.seed_axis(static_cast<std::uint16_t>(code),
                        libevdev_get_event_value(dev, EV_ABS, code));
    }
  }
  for (unsigned code = 0; code < kKeyCodeCount; ++code) {
    if (libevdev_has_event_code(dev, EV_KEY, code) != 0) {
      decoder.seed_key(static_cast<std::uint16_t>(code),
                       libevdev_get_event_value(dev, EV_KEY, code) != 0);
    }
  }
}

void EvdevJoystick::Impl::publish(JoystickState s) noexcept {
  s.sequence = ++sequence;
  last = s;
  last_publish_ns = platform::monotonic_ns();
  snapshot.store(to_plain(s));
}

void EvdevJoystick::Impl::publish_disconnected() noexcept {
  JoystickState s{};
  s.connected = false;
  s.receive_time_ns = platform::monotonic_ns();
  publish(s);
}

bool EvdevJoystick::Impl::drain() noexcept {
  const auto handle = [this](const input_event& e) {
    const std::int64_t t = monotonic_stamps
                               ? static_cast<std::int64_t>(e.input_event_sec) * 1'000'000'000 +
                                     static_cast<std::int64_t>(e.input_event_usec) * 1000
                               : platform::monotonic_ns();
    if (decoder.feed(InputEvent{t, e.type, e.code, e.value}) == FeedResult::kCommitted) {
      frames.fetch_add(1, std::memory_order_relaxed);
      publish(decoder.state());
      return true;
    }
    return false;
  };
  for (;;) {
    input_event ev{};
    int rc = libevdev_next_event(dev, LIBEVDEV_READ_FLAG_NORMAL, &ev);
    if (rc == LIBEVDEV_READ_STATUS_SUCCESS) {
      handle(ev);
      continue;
    }
    if (rc == LIBEVDEV_READ_STATUS_SYNC) {
      // SYN_DROPPED: the pending frame is lost; libevdev hands out the state deltas.
      sync_drops.fetch_add(1, std::memory_order_relaxed);
      decoder.discard_frame();
      bool committed = false;
      while (rc == LIBEVDEV_READ_STATUS_SYNC) {
        rc = libevdev_next_event(dev, LIBEVDEV_READ_FLAG_SYNC, &ev);
        if (rc == LIBEVDEV_READ_STATUS_SYNC) {
          committed = handle(ev) || committed;
        }
      }
      if (!committed) {
        // libevdev's own state is correct even if the deltas did not close a frame.
        decoder.discard_frame();
        seed_from_device();
        decoder.commit(platform::monotonic_ns());
        publish(decoder.state());
      }
      if (rc == -EAGAIN) {
        continue;
      }
    }
    if (rc == -EAGAIN) {
      return true;
    }
    return false;  // -ENODEV (unplugged) or another read error: reopen
  }
}

void EvdevJoystick::Impl::sleep_for(std::int64_t ns) const noexcept {
  pollfd p{wake_fd, POLLIN, 0};
  (void)::poll(&p, 1, static_cast<int>(std::max<std::int64_t>(1, ns / kNsPerMs)));
}

void EvdevJoystick::Impl::run() noexcept {
  const std::int64_t heartbeat_ns =
      std::clamp<std::int64_t>(options.heartbeat_ns, 5 * kNsPerMs, 1000 * kNsPerMs);
  const std::int64_t retry_ns =
      std::clamp<std::int64_t>(options.reconnect_period_ns, 10 * kNsPerMs, 10'000 * kNsPerMs);
  while (!stop.load(std::memory_order_acquire)) {
    if (dev == nullptr) {
      bool ok = false;
      try {
        ok = reopen();
      } catch (...) {
        ok = false;  // allocation failure while scanning: retry later
      }
      if (ok) {
        reconnects.fetch_add(1, std::memory_order_relaxed);
      } else {
        sleep_for(retry_ns);
      }
      continue;
    }
    const std::int64_t since = platform::monotonic_ns() - last_publish_ns;
    const std::int64_t wait_ns = std::max<std::int64_t>(kNsPerMs, heartbeat_ns - since);
    pollfd p[2] = {{fd, POLLIN, 0}, {wake_fd, POLLIN, 0}};
    const int n = ::poll(p, 2, static_cast<int>(wait_ns / kNsPerMs));
    if (n < 0 && errno != EINTR) {
      sleep_for(kNsPerMs);
      continue;
    }
    if ((p[1].revents & POLLIN) != 0) {
      break;
    }
    bool alive = true;
    if ((p[0].revents & (POLLIN | POLLERR | POLLHUP)) != 0) {
      alive = drain();
    }
    if (!alive) {
      disconnects.fetch_add(1, std::memory_order_relaxed);
      close_device();
      publish_disconnected();
      continue;
    }
    if (platform::monotonic_ns() - last_publish_ns >= heartbeat_ns) {
      // Liveness: the device is open and silent because nothing moved.
      JoystickState s = last;
      s.receive_time_ns = platform::monotonic_ns();
      heartbeats.fetch_add(1, std::memory_order_relaxed);
      publish(s);
    }
  }
}

EvdevJoystick::EvdevJoystick(EvdevOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}

EvdevJoystick::~EvdevJoystick() {
  shutdown();
}

bool EvdevJoystick::init(std::string& error) {
  if (impl_->thread.joinable()) {
    error = "evdev joystick already initialized";
    return false;
  }
  if (const char* why = validate_mapping(impl_->options.mapping)) {
    error = std::string("gamepad mapping: ") + why;
    return false;
  }
  if (!impl_->resolve_and_open(error)) {
    return false;
  }
  impl_->label = "evdev:" + impl_->path + " (" + impl_->device_name + ")";
  impl_->wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (impl_->wake_fd < 0) {
    error = std::string("eventfd: ") + std::strerror(errno);
    impl_->close_device();
    return false;
  }
  impl_->stop.store(false, std::memory_order_release);
  impl_->thread = std::thread([this] { impl_->run(); });
  return true;
}

DeviceStatus EvdevJoystick::read(std::int64_t /*now_ns*/, JoystickState& out) noexcept {
  out = from_plain(impl_->snapshot.load());
  if (out.sequence == 0) {
    return DeviceStatus::kNoData;
  }
  return out.connected ? DeviceStatus::kOk : DeviceStatus::kDisconnected;
}

void EvdevJoystick::shutdown() noexcept {
  if (!impl_) {
    return;
  }
  if (impl_->thread.joinable()) {
    impl_->stop.store(true, std::memory_order_release);
    const std::uint64_t one = 1;
    (void)!::write(impl_->wake_fd, &one, sizeof one);
    impl_->thread.join();
  }
  impl_->close_device();
  if (impl_->wake_fd >= 0) {
    ::close(impl_->wake_fd);
    impl_->wake_fd = -1;
  }
}

const char* EvdevJoystick::name() const noexcept {
  return impl_->label.c_str();
}

EvdevStats EvdevJoystick::stats() const noexcept {
  EvdevStats s;
  s.frames = impl_->frames.load(std::memory_order_relaxed);
  s.sync_drops = impl_->sync_drops.load(std::memory_order_relaxed);
  s.heartbeats = impl_->heartbeats.load(std::memory_order_relaxed);
  s.disconnects = impl_->disconnects.load(std::memory_order_relaxed);
  s.reconnects = impl_->reconnects.load(std::memory_order_relaxed);
  return s;
}

std::unique_ptr<Joystick> make_evdev_joystick(std::string_view spec, const GamepadMapping& mapping,
                                              std::string& error, bool grab) {
  std::string_view device;
  if (spec == "auto") {
    device = "auto";
  } else if (spec.starts_with("evdev:")) {
    device = spec.substr(6);
  } else {
    error = "not an evdev joystick spec: '" + std::string(spec) +
            "' (expected evdev:/dev/input/eventN, evdev:name=TEXT, evdev:auto or auto)";
    return nullptr;
  }
  if (device.empty() || device == "name=") {
    error = "empty evdev device in '" + std::string(spec) + "'";
    return nullptr;
  }
  if (const char* why = validate_mapping(mapping)) {
    error = std::string("gamepad mapping: ") + why;
    return nullptr;
  }
  EvdevOptions o;
  o.device = std::string(device);
  o.mapping = mapping;
  o.grab = grab;
  return std::make_unique<EvdevJoystick>(std::move(o));
}

}  // namespace cr10::hal
