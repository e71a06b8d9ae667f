#include "analysis/motion_set.hpp"

#include <array>
#include <string_view>

namespace cr10::analysis {
namespace {

// Sizes are path units (only the ratio matters); the stick command is scaled so that the nominal
// peak speed is `peak` stick units (0.8 = 0.16 m/s at k_v = 0.2 m/s). Tremor is RMS per axis in
// stick units (8-12 Hz band), speed_variation a slow (0.3 Hz) relative modulation of the pace.
// The closed-loop operator's shapes have the scripted shape's size in metres (the path unit is
// peak x K_v x period / lap length: 0.132 m for Ellipse 1) and its laps; Sinusoidal 3 runs two
// waves, not three (three would leave the workspace box at x = 1.27 m). The scribble is as small
// and slow as the scripted one (its path is 44 times its width: 3 cm wide, 1.3 m at 0.06 m/s).
constexpr std::array<MotionSpec, 10> kMotionSet{{
    {"Ellipse 1", "ellipse-1", "pattern:ellipse,size_x=1,size_y=0.5,period=4,duration=12,peak=0.8",
     "operator:ellipse,size_x=0.132,size_y=0.066,laps=3",
     "2:1 ellipse, 4 s per lap (about 26 x 13 cm), steady operator", true},
    {"Ellipse 2", "ellipse-2",
     "pattern:ellipse,size_x=1,size_y=0.35,period=3,duration=12,peak=0.6,tremor=0.01,"
     "speed_variation=0.1",
     "operator:ellipse,size_x=0.080,size_y=0.028,laps=4",
     "slim ellipse, 3 s per lap, slower stick (0.6), light tremor, 10 % pace variation", false},
    {"Ellipse 3", "ellipse-3",
     "pattern:ellipse,size_x=1,size_y=0.7,period=5,duration=15,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "operator:ellipse,size_x=0.167,size_y=0.117,laps=3",
     "round ellipse, 5 s per lap, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Infinity 1", "infinity-1",
     "pattern:figure-eight,size_x=1,size_y=0.5,period=6,duration=12,peak=0.8",
     "operator:figure-eight,size_x=0.157,size_y=0.079,laps=2",
     "figure-eight (1:2 Lissajous), 6 s per lap, steady operator", true},
    {"Infinity 2", "infinity-2",
     "pattern:figure-eight,size_x=1,size_y=0.7,period=5,duration=15,peak=0.7,tremor=0.01,"
     "speed_variation=0.1",
     "operator:figure-eight,size_x=0.095,size_y=0.067,laps=3",
     "tall figure-eight, 5 s per lap, stick 0.7, light tremor, 10 % pace variation", false},
    {"Infinity 3", "infinity-3",
     "pattern:figure-eight,size_x=1,size_y=0.4,period=8,duration=16,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "operator:figure-eight,size_x=0.261,size_y=0.104,laps=2",
     "flat figure-eight, 8 s per lap, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Sinusoidal 1", "sinusoidal-1",
     "pattern:sinusoid,size_x=1,size_y=0.5,period=2,duration=6,peak=0.8",
     "operator:sinusoid,size_x=0.139,size_y=0.069,laps=3",
     "sine wave along +x, 2 s per wave, three waves, steady operator", true},
    {"Sinusoidal 2", "sinusoidal-2",
     "pattern:sinusoid,size_x=1,size_y=0.8,period=2.5,duration=7.5,peak=0.7,tremor=0.01,"
     "speed_variation=0.1",
     "operator:sinusoid,size_x=0.102,size_y=0.082,laps=3",
     "high sine wave, 2.5 s per wave, stick 0.7, light tremor, 10 % pace variation", false},
    {"Sinusoidal 3", "sinusoidal-3",
     "pattern:sinusoid,size_x=1,size_y=0.3,period=2,duration=6,peak=0.9,tremor=0.02,"
     "speed_variation=0.2",
     "operator:sinusoid,size_x=0.222,size_y=0.067,laps=2",
     "flat sine wave, 2 s per wave, fast stick (0.9), tremor, 20 % pace variation", false},
    {"Arbitrary 1", "arbitrary-1", "session:data/sessions/arbitrary-1.csv",
     "operator:tracing:data/human-tracing/scribble-1.txt,size_x=0.015,speed=0.06,smooth=0.0005",
     "a human scribble (touch-screen recording, data/sessions/README.md) as stick commands", false},
}};

}  // namespace

std::span<const MotionSpec> paper_motion_set() noexcept {
  return kMotionSet;
}

std::string resolve_joystick_spec(const MotionSpec& spec, const std::string& source_dir) {
  return resolve_spec_path(spec.joystick, source_dir);
}

std::string resolve_spec_path(const std::string& spec, const std::string& source_dir) {
  const std::string_view s = spec;
  for (const std::string_view prefix :
       {std::string_view("session:"), std::string_view("operator:tracing:")}) {
    if (s.starts_with(prefix) && s.size() > prefix.size() && s[prefix.size()] != '/' &&
        !source_dir.empty()) {
      std::string out(prefix);
      out.append(source_dir).append("/").append(s.substr(prefix.size()));
      return out;
    }
  }
  return spec;
}

}  // namespace cr10::analysis
