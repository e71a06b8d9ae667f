#include "analysis/motion_set.hpp"

#include <array>
#include <string_view>

namespace cr10::analysis {
namespace {

// Sizes are path units (only the ratio matters); the stick command is scaled so that the nominal
// peak speed is `peak` stick units (0.8 = 0.16 m/s at k_v = 0.2 m/s). Tremor is RMS per axis in
// stick units (8-12 Hz band), speed_variation a slow (0.3 Hz) relative modulation of the pace.
constexpr std::array<MotionSpec, 10> kMotionSet{{
    {"Ellipse 1", "ellipse-1", "pattern:ellipse,size_x=1,size_y=0.5,period=4,duration=12,peak=0.8",
     "2:1 ellipse, 4 s per lap (about 26 x 13 cm), steady operator", true},
    {"Ellipse 2", "ellipse-2",
     "pattern:ellipse,size_x=1,size_y=0.35,period=3,duration=12,peak=0.6,tremor=0.01,"
     "speed_variation=0.1",
     "slim ellipse, 3 s per lap, slower stick (0.6), light tremor, 10 % pace variation", false},
    {"Ellipse 3", "ellipse-3",
     "pattern:ellipse,size_x=1,size_y=0.7,period=5,duration=15,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "round ellipse, 5 s per lap, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Infinity 1", "infinity-1",
     "pattern:figure-eight,size_x=1,size_y=0.5,period=6,duration=12,peak=0.8",
     "figure-eight (1:2 Lissajous), 6 s per lap, steady operator", true},
    {"Infinity 2", "infinity-2",
     "pattern:figure-eight,size_x=1,size_y=0.7,period=5,duration=15,peak=0.7,tremor=0.01,"
     "speed_variation=0.1",
     "tall figure-eight, 5 s per lap, stick 0.7, light tremor, 10 % pace variation", false},
    {"Infinity 3", "infinity-3",
     "pattern:figure-eight,size_x=1,size_y=0.4,period=8,duration=16,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "flat figure-eight, 8 s per lap, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Sinusoidal 1", "sinusoidal-1",
     "pattern:sinusoid,size_x=1,size_y=0.5,period=2,duration=6,peak=0.8",
     "sine wave along +x, 2 s per wave, three waves, steady operator", true},
    {"Sinusoidal 2", "sinusoidal-2",
     "pattern:sinusoid,size_x=1,size_y=0.8,period=2.5,duration=7.5,peak=0.7,tremor=0.01,"
     "speed_variation=0.1",
     "high sine wave, 2.5 s per wave, stick 0.7, light tremor, 10 % pace variation", false},
    {"Sinusoidal 3", "sinusoidal-3",
     "pattern:sinusoid,size_x=1,size_y=0.3,period=2,duration=6,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "flat sine wave, 2 s per wave, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Arbitrary 1", "arbitrary-1", "session:data/sessions/arbitrary-1.csv",
     "a human scribble (touch-screen recording, data/sessions/README.md) as stick commands", false},
}};

}  // namespace

std::span<const MotionSpec> paper_motion_set() noexcept {
  return kMotionSet;
}

std::string resolve_joystick_spec(const MotionSpec& spec, const std::string& source_dir) {
  const std::string_view s = spec.joystick;
  constexpr std::string_view kSession = "session:";
  if (s.starts_with(kSession) && s.size() > kSession.size() && s[kSession.size()] != '/' &&
      !source_dir.empty()) {
    std::string out(kSession);
    out.append(source_dir).append("/").append(s.substr(kSession.size()));
    return out;
  }
  return std::string(s);
}

}  // namespace cr10::analysis
