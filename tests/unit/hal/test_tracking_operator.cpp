// Unit tests of the closed-loop simulated operator (TrackingJoystick), its target (TargetPath)
// and its spec, on a kinematic stand-in for the robot (an ideal rate-control plant); the loop on
// the whole core is in tests/functional/test_tracking_operator_loop.cpp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "estimation/beta.hpp"
#include "hal_host/target_path.hpp"
#include "hal_host/tracking_joystick.hpp"

namespace {

using cr10::hal::JoystickState;
using cr10::hal::TargetPath;
using cr10::hal::TrackingJoystick;
using cr10::hal::TrackingParams;

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kTickNs = 8'000'000;

//! An ideal rate-control plant: the TCP moves at k_v times the stick, after a first-order lag.
class KinematicPlant final : public cr10::hal::TcpObserver {
 public:
  double x = 0.6;
  double y = -0.19;
  bool tcp_xy(std::int64_t /*now_ns*/, double& x_m, double& y_m) const noexcept override {
    x_m = x;
    y_m = y;
    return true;
  }
  void step(const JoystickState& s, double dt) {
    const double a = 1.0 - std::exp(-dt / 0.05);
    vx_ += a * (0.2 * static_cast<double>(s.vx) - vx_);
    vy_ += a * (0.2 * static_cast<double>(s.vy) - vy_);
    x += vx_ * dt;
    y += vy_ * dt;
  }

 private:
  double vx_ = 0.0;
  double vy_ = 0.0;
};

TrackingParams parse(const std::string& spec) {
  TrackingParams p;
  std::string e;
  INFO(spec << ": " << e);
  REQUIRE(cr10::hal::parse_tracking_spec(spec, p, e));
  return p;
}

struct Trace {
  std::vector<double> t, vx, vy, x, y;
  std::vector<std::uint32_t> buttons;
};

//! Runs the operator on the kinematic plant for its whole session plus 0.5 s.
Trace run(TrackingJoystick& j, KinematicPlant& plant) {
  Trace tr;
  JoystickState st;
  const auto ticks = static_cast<int>((j.end_s() + 0.5) / 0.008);
  for (int k = 0; k < ticks; ++k) {
    REQUIRE(j.read(k * kTickNs, st) == cr10::hal::DeviceStatus::kOk);
    plant.step(st, 0.008);
    tr.t.push_back(k * 0.008);
    tr.vx.push_back(static_cast<double>(st.vx));
    tr.vy.push_back(static_cast<double>(st.vy));
    tr.x.push_back(plant.x);
    tr.y.push_back(plant.y);
    tr.buttons.push_back(st.buttons);
  }
  return tr;
}

//! Slope of ln v on ln C over the persona's table nodes (its own exponent).
double table_beta(const TrackingJoystick& j) {
  const auto& nodes = j.target().lap_nodes();
  std::vector<double> c;
  std::vector<double> v;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    c.push_back(nodes[i].curvature_1pm);
    v.push_back(j.persona_speed(j.target().node_spacing_m() * static_cast<double>(i)));
  }
  return cr10::estimation::fit_power_law(c, v, false).beta;
}

}  // namespace

TEST_CASE("the operator spec sets shape, persona and keys, and names bad items",
          "[hal][operator]") {
  const TrackingParams d = parse("ellipse");
  CHECK(d.shape == cr10::hal::TargetShape::kEllipse);
  CHECK(d.persona == cr10::hal::SpeedPersona::kConstant);
  CHECK(d.perception_delay_s == Approx(0.2));
  CHECK(d.preview_s >= 0.5);
  CHECK(d.preview_s <= 1.0);
  CHECK(d.feedback_gain_per_s >= 2.0);  // crossover range 2-5 rad/s
  CHECK(d.feedback_gain_per_s <= 5.0);
  const TrackingParams p =
      parse("figure-eight,persona=power:-0.33,laps=2,perception=0.25,preview=0.8,gain=3");
  CHECK(p.shape == cr10::hal::TargetShape::kFigureEight);
  CHECK(p.persona == cr10::hal::SpeedPersona::kPowerLaw);
  CHECK(p.persona_beta == Approx(-0.33));
  CHECK(p.laps == 2);
  CHECK(p.preview_s == Approx(0.8));
  const TrackingParams t = parse("tracing:some/file.txt,speed=0.1");
  CHECK(t.shape == cr10::hal::TargetShape::kTracing);
  CHECK(t.tracing_file == "some/file.txt");
  CHECK(cr10::hal::persona_name(p) == "power:-0.33");

  struct Bad {
    const char* spec;
    const char* names;
  };
  const Bad bad[] = {
      {"circle", "circle"},
      {"ellipse,wobble=1", "wobble"},
      {"ellipse,persona=power:-0.9", "beta"},
      {"ellipse,persona=fast", "persona"},
      {"ellipse,perception=0.9", "perception"},
      {"ellipse,laps=1.5", "laps"},
      {"ellipse,gain", "key=value"},
      {"tracing:x.txt,persona=min-jerk", "min-jerk"},
      {"tracing:x.txt,laps=2", "laps"},
  };
  for (const Bad& b : bad) {
    TrackingParams q;
    std::string e;
    INFO(b.spec);
    CHECK_FALSE(cr10::hal::parse_tracking_spec(b.spec, q, e));
    CHECK(e.find(b.names) != std::string::npos);
  }
}

TEST_CASE("a periodic target repeats its lap with the lap offset", "[hal][operator]") {
  std::vector<double> x;
  std::vector<double> y;
  for (int i = 0; i < 2000; ++i) {
    const double u = 2.0 * kPi * i / 2000.0;
    x.push_back(0.2 * u / (2.0 * kPi));
    y.push_back(0.05 * std::sin(u));
  }
  TargetPath t;
  std::string e;
  REQUIRE(t.build(x, y, false, 0.2, 0.0, 3, 1024, 0.0, e));
  double px = 0.0;
  double py = 0.0;
  t.point(t.lap_length_m(), px, py);
  CHECK(px == Approx(0.2).margin(1e-6));
  t.point(t.total_length_m(), px, py);
  CHECK(px == Approx(0.6).margin(1e-6));
  t.point(0.25 * t.lap_length_m(), px, py);
  CHECK(py > 0.04);
  double d = 0.0;
  const double s = t.project(0.3, 0.0, 0.0, t.total_length_m(), d);  // crossing of wave 2
  t.point(s, px, py);
  CHECK(px == Approx(0.3).margin(1e-3));
  CHECK(d < 1e-3);
}

TEST_CASE("the ellipse target is the 26 x 13 cm ellipse anchored at the TCP", "[hal][operator]") {
  KinematicPlant plant;
  TrackingJoystick j(parse("ellipse"), 1, plant);
  std::string e;
  REQUIRE(j.init(e));
  double x = 0.0;
  double y = 0.0;
  j.target().point(0.0, x, y);
  CHECK(x == Approx(0.6));
  CHECK(y == Approx(-0.19));
  // Ramanujan's perimeter of the 0.13 x 0.065 m semi-axes.
  const double a = 0.13;
  const double b = 0.065;
  const double perimeter = kPi * (3.0 * (a + b) - std::sqrt((3.0 * a + b) * (a + 3.0 * b)));
  CHECK(j.target().lap_length_m() == Approx(perimeter).epsilon(1e-4));
  CHECK(j.target().total_length_m() == Approx(3.0 * perimeter).epsilon(1e-4));
  CHECK(j.target().curvature(0.0) == Approx(a / (b * b)).epsilon(0.01));
  CHECK(j.lap_time_s() == Approx(perimeter / 0.12).epsilon(1e-3));
}

TEST_CASE("personas: power:beta has its exponent, min-jerk the two-thirds law on the ellipse",
          "[hal][operator]") {
  KinematicPlant plant;
  std::string e;
  TrackingJoystick power(parse("ellipse,persona=power:-0.33,speed=0.12"), 1, plant);
  REQUIRE(power.init(e));
  CHECK(table_beta(power) == Approx(-0.33).margin(0.005));
  TrackingJoystick constant(parse("ellipse,speed=0.12"), 1, plant);
  REQUIRE(constant.init(e));
  CHECK(table_beta(constant) == Approx(0.0).margin(1e-6));
  // Minimum jerk along an ellipse follows the two-thirds power law (Richardson & Flash 2002).
  TrackingJoystick mj(parse("ellipse,persona=min-jerk,speed=0.12"), 1, plant);
  REQUIRE(mj.init(e));
  CHECK(table_beta(mj) == Approx(-1.0 / 3.0).margin(0.02));
  // All three keep the lap time of the mean speed.
  CHECK(power.lap_time_s() == Approx(constant.lap_time_s()).epsilon(1e-3));
  CHECK(mj.lap_time_s() == Approx(constant.lap_time_s()).epsilon(0.01));
}

TEST_CASE("on an ideal plant the operator traces every lap of the ellipse near the target",
          "[hal][operator]") {
  KinematicPlant plant;
  TrackingJoystick j(parse("ellipse"), 3, plant);
  std::string e;
  REQUIRE(j.init(e));
  const Trace tr = run(j, plant);
  double sum = 0.0;
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    if (tr.t[i] < 0.5) {
      continue;
    }
    sum += j.target().distance_to(tr.x[i], tr.y[i]);
    ++n;
    double d = 0.0;
    s = j.target().project(tr.x[i], tr.y[i], s - 0.005, s + 0.02, d);
  }
  CHECK(sum / static_cast<double>(n) < 0.015);
  CHECK(s > j.target().total_length_m() - 0.003);
  CHECK(std::hypot(tr.x.back() - 0.6, tr.y.back() + 0.19) < 0.01);
}

TEST_CASE("the stick stays in range, the deadman is held for the session, then released",
          "[hal][operator]") {
  KinematicPlant plant;
  TrackingJoystick j(parse("ellipse,gain=5,persona=power:-0.6"), 1, plant);
  JoystickState st;
  CHECK(j.read(0, st) == cr10::hal::DeviceStatus::kNoData);
  std::string e;
  REQUIRE(j.init(e));
  const Trace tr = run(j, plant);
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    REQUIRE(std::abs(tr.vx[i]) <= 1.0);
    REQUIRE(std::abs(tr.vy[i]) <= 1.0);
    const bool held = (tr.buttons[i] & cr10::hal::kButtonDeadman) != 0U;
    REQUIRE(held == (tr.t[i] < j.end_s()));
    if (tr.t[i] < j.params().start_delay_s) {
      REQUIRE(tr.vx[i] == 0.0);
      REQUIRE(tr.vy[i] == 0.0);
    }
  }
  CHECK(tr.vx.back() == 0.0);  // let go at the end
  j.shutdown();
  CHECK(j.read(0, st) == cr10::hal::DeviceStatus::kDisconnected);
}

TEST_CASE("the operator is a pure function of its seed and what it sees", "[hal][operator]") {
  const auto sticks = [](std::uint64_t seed) {
    KinematicPlant plant;
    TrackingJoystick j(parse("figure-eight,intermittent=0.28"), seed, plant);
    std::string e;
    REQUIRE(j.init(e));
    const Trace tr = run(j, plant);
    std::vector<double> out(tr.vx);
    out.insert(out.end(), tr.vy.begin(), tr.vy.end());
    return out;
  };
  const std::vector<double> a = sticks(5);
  CHECK(a == sticks(5));
  CHECK(a != sticks(6));
}

TEST_CASE("read() neither allocates nor throws", "[hal][operator][noalloc]") {
  KinematicPlant plant;
  TrackingJoystick j(parse("ellipse,persona=min-jerk,intermittent=0.28"), 1, plant);
  std::string e;
  REQUIRE(j.init(e));
  JoystickState st;
  STATIC_REQUIRE(noexcept(j.read(0, st)));
  const cr10::test::AllocationScope scope;
  for (int k = 0; k < 2500; ++k) {
    (void)j.read(k * kTickNs, st);
    plant.step(st, 0.008);
  }
  CHECK(scope.allocations() == 0);
}

TEST_CASE("a bundled human tracing becomes the target, scaled to the shape size",
          "[hal][operator]") {
  KinematicPlant plant;
  const std::string path = std::string(CR10_SOURCE_DIR) + "/data/human-tracing/tracing-ellipse.txt";
  TrackingJoystick j(parse("tracing:" + path + ",size_x=0.1,speed=0.12"), 1, plant);
  std::string e;
  INFO(e);
  REQUIRE(j.init(e));
  double xmin = 1e9;
  double xmax = -1e9;
  double ymin = 1e9;
  double ymax = -1e9;
  for (const auto& n : j.target().lap_nodes()) {
    xmin = std::min(xmin, n.x_m);
    xmax = std::max(xmax, n.x_m);
    ymin = std::min(ymin, n.y_m);
    ymax = std::max(ymax, n.y_m);
  }
  CHECK(std::max(xmax - xmin, ymax - ymin) == Approx(0.2).epsilon(0.05));
  TrackingJoystick missing(parse("tracing:/nonexistent/tracing.txt"), 1, plant);
  CHECK_FALSE(missing.init(e));
  CHECK(e.find("nonexistent") != std::string::npos);
}
