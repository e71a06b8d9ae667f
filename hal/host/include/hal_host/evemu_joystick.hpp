#pragma once
// EvemuJoystick: replays an evemu-record file of a real gamepad as a Joystick, with its timing,
// through the same GamepadDecoder as the live evdev backend.
#include <cstdint>
#include <istream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hal/joystick.hpp"
#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::hal {

//! Device description and events of an evemu recording.
struct EvemuRecording {
  std::string name;                //!< N: device name
  int bustype = 0;                 //!< I: bus type (hex in the file)
  int vendor = 0;                  //!< I: vendor id
  int product = 0;                 //!< I: product id
  int version = 0;                 //!< I: version
  AxisTable axes{};                //!< A: absinfo lines, by axis code
  std::vector<int> keys;           //!< key codes set in the B: 01 (EV_KEY) bit lines
  std::vector<InputEvent> events;  //!< E: lines; time_ns relative to the file's zero [ns]
};

//! Parses the evemu text format (evemu-record / evemu-describe, file versions 1.0 to 1.3):
//! '#' comments (whole lines, and trailing ones except on N:), N:, I:, P:, B:, A: (5 or 6
//! fields), L:, S: description lines, then E: sec.usec type code value event lines.
//! Returns false with "<source>:<line>: <reason>" in `error` on the first malformed line, a
//! missing N:/I: line, time going backwards, or a file without events.
[[nodiscard]] bool parse_evemu(std::istream& in, const std::string& source, EvemuRecording& out,
                               std::string& error);

//! Reads and parses an evemu file. Same errors as parse_evemu, plus "cannot open".
[[nodiscard]] bool load_evemu_file(const std::string& path, EvemuRecording& out,
                                   std::string& error);

//! Replay options.
struct EvemuReplayOptions {
  GamepadMapping mapping{};  //!< same mapping as for the live device
  bool loop = false;         //!< restart from the beginning after the last event
  //! Republish the unchanged state after this much silence [ns], as EvdevJoystick does, so the
  //! core's input-age watchdog behaves as with the live pad. 0 disables.
  std::int64_t heartbeat_ns = 50'000'000;
};

//! Joystick that replays a recording (see hal::Joystick for the contract).
//!
//! Time: the first read() defines t0; read(now_ns) feeds every event whose time relative to the
//! first event is <= now_ns - t0, so the recording plays back with its original timing at any
//! tick rate. Samples carry receive_time_ns = t0 + (their SYN_REPORT time - first event time).
//! After the last event the final state is held (kOk) unless `loop` is set.
//! Threads: everything on the caller's thread; read() is real-time safe (no allocation).
class EvemuJoystick final : public Joystick {
 public:
  //! Replays the file at `path` (loaded by init()).
  EvemuJoystick(std::string path, EvemuReplayOptions options);
  //! Replays an already parsed recording; `label` is used by name().
  EvemuJoystick(EvemuRecording recording, std::string label, EvemuReplayOptions options);

  //! Loads the file (if constructed with a path) and configures the decoder with its absinfo.
  //! Fails with a message naming the file and line, or the mapping field that does not fit.
  [[nodiscard]] bool init(std::string& error) override;

  //! Feeds the events due at `now_ns` [ns] and copies the latest sample. No allocation.
  //! kNoData before the first SYN_REPORT has played; kOk afterwards.
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept override;

  //! Nothing to release; idempotent.
  void shutdown() noexcept override {}

  //! "evemu:<path> (<device name>)".
  [[nodiscard]] const char* name() const noexcept override { return label_.c_str(); }

  //! True once every event has been fed (never with `loop`).
  [[nodiscard]] bool finished() const noexcept;

  //! Time from the first to the last event [ns].
  [[nodiscard]] std::int64_t duration_ns() const noexcept;

  //! The parsed recording (after init()).
  [[nodiscard]] const EvemuRecording& recording() const noexcept { return rec_; }

  //! The decoder (for its normalized per-axis values, e.g. in cr10-joy show).
  [[nodiscard]] const GamepadDecoder& decoder() const noexcept { return decoder_; }

 private:
  std::string path_;
  std::string label_;
  EvemuReplayOptions options_;
  EvemuRecording rec_;
  bool loaded_ = false;
  GamepadDecoder decoder_;
  std::size_t next_ = 0;
  bool started_ = false;
  std::int64_t t0_ns_ = 0;     // tick time of the first event
  std::int64_t first_ns_ = 0;  // file time of the first event
  std::uint64_t sequence_ = 0;
  JoystickState last_{};
};

//! Builds an (uninitialized) EvemuJoystick from "evemu:FILE". Returns nullptr and sets `error`
//! if the spec is not an evemu spec or the mapping is invalid. Call init() on the result.
[[nodiscard]] std::unique_ptr<Joystick> make_evemu_joystick(std::string_view spec,
                                                            const GamepadMapping& mapping,
                                                            std::string& error, bool loop = false);

}  // namespace cr10::hal
