// Run metrics on synthetic data with known answers: torque-rate sums as the paper prints them,
// completion time, path fidelity, latency, the run-log reader, the study's Δ% and the
// tracing-to-session conversion.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "analysis/metrics.hpp"
#include "analysis/motion_set.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"
#include "analysis/tracing_session.hpp"

using namespace cr10::analysis;

namespace {

constexpr double kPi = std::numbers::pi;

std::vector<double> times(std::size_t n, double dt) {
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = static_cast<double>(k) * dt;
  }
  return t;
}

}  // namespace

TEST_CASE("torque-rate sums follow the paper's equations on sinusoidal torques", "[metrics]") {
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> amp(0.5, 5.0);
  const double omega = 2.0 * kPi * 0.5;
  const double dt = 0.001;
  const std::vector<double> t = times(8001, dt);  // 8 s: whole periods
  std::array<double, kLogJoints> a{};
  std::array<std::vector<double>, kLogJoints> tau;
  for (std::size_t j = 0; j < kLogJoints; ++j) {
    a[j] = amp(rng);
  }
  // Joints in pairs of opposite phase with equal amplitude: the signed sum of the rates is zero.
  for (std::size_t j = 1; j < kLogJoints; j += 2) {
    a[j] = a[j - 1];
  }
  for (std::size_t j = 0; j < kLogJoints; ++j) {
    const double phase =
        j % 2 == 0 ? 0.3 * static_cast<double>(j) : 0.3 * static_cast<double>(j - 1) + kPi;
    tau[j].resize(t.size());
    for (std::size_t k = 0; k < t.size(); ++k) {
      tau[j][k] = 10.0 + a[j] * std::sin(omega * t[k] + phase);
    }
  }
  const TorqueRateMetrics m = torque_rate_metrics(t, tau, 0, t.size() - 1);
  double sum_peak = 0.0;
  for (double x : a) {
    sum_peak += x * omega;
  }
  CHECK(m.sum_peak_abs_nmps == Approx(sum_peak).epsilon(1e-4));
  CHECK(m.sum_joint_rms_nmps == Approx(sum_peak / std::sqrt(2.0)).epsilon(1e-3));
  CHECK(m.rms_signed_sum_nmps < 1e-6 * sum_peak);
  CHECK(m.n == t.size());

  SECTION("in phase, the signed sum is the sum of the amplitudes") {
    for (std::size_t j = 0; j < kLogJoints; ++j) {
      for (std::size_t k = 0; k < t.size(); ++k) {
        tau[j][k] = a[j] * std::sin(omega * t[k]);
      }
    }
    const TorqueRateMetrics p = torque_rate_metrics(t, tau, 0, t.size() - 1);
    CHECK(p.rms_signed_sum_nmps == Approx(sum_peak / std::sqrt(2.0)).epsilon(1e-3));
    const TorqueRateMetrics sg = torque_rate_metrics(t, tau, 0, t.size() - 1, 21);
    CHECK(sg.rms_signed_sum_nmps == Approx(p.rms_signed_sum_nmps).epsilon(1e-3));
  }
}

TEST_CASE("completion time spans the samples above the motion threshold", "[metrics]") {
  const double dt = 0.008;
  const std::vector<double> t = times(1000, dt);
  std::vector<double> x(t.size(), 0.0);
  std::vector<double> y(t.size(), 0.0);
  // Rest 1 s, then 0.05 m/s along a diagonal for 3 s, then rest.
  const double v = 0.05;
  for (std::size_t k = 1; k < t.size(); ++k) {
    const bool moving = t[k] > 1.0 + 1e-9 && t[k] <= 4.0 + 1e-9;
    const double step = moving ? v * dt / std::sqrt(2.0) : 0.0;
    x[k] = x[k - 1] + step;
    y[k] = y[k - 1] + step;
  }
  const cr10::estimation::MotionWindow w =
      cr10::estimation::find_motion_window(t, x, y, cr10::estimation::kMotionThreshold_mps);
  REQUIRE(w.found);
  CHECK(w.start_s == Approx(1.0 + dt).margin(1e-9));
  CHECK(w.duration_s() == Approx(3.0 - dt).margin(1e-9));

  const cr10::estimation::MotionWindow slow = cr10::estimation::find_motion_window(t, x, y, 0.06);
  CHECK_FALSE(slow.found);
}

TEST_CASE("path fidelity is zero for a perfect follower and the offset for a shifted one",
          "[metrics]") {
  const double dt = 0.008;
  const double k_v = 0.2;
  const std::vector<double> t = times(800, dt);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * kPi);
  const double ph = phase(rng);
  std::vector<double> jx(t.size(), 0.0);
  std::vector<double> jy(t.size(), 0.0);
  for (std::size_t k = 100; k < 700; ++k) {
    jx[k] = 0.6 * std::cos(1.3 * t[k] + ph);
    jy[k] = 0.6 * std::sin(1.3 * t[k] + ph);
  }
  std::vector<double> x(t.size(), 0.4);
  std::vector<double> y(t.size(), -0.2);
  for (std::size_t k = 1; k < t.size(); ++k) {
    x[k] = x[k - 1] + k_v * jx[k - 1] * dt;
    y[k] = y[k - 1] + k_v * jy[k - 1] * dt;
  }
  const cr10::estimation::MotionWindow w =
      cr10::estimation::find_motion_window(t, x, y, cr10::estimation::kMotionThreshold_mps);
  REQUIRE(w.found);
  const PathFidelity perfect = path_fidelity(t, x, y, jx, jy, k_v, w);
  REQUIRE(perfect.ok);
  CHECK(perfect.mean_m < 1e-12);
  CHECK(perfect.max_m < 1e-12);

  SECTION("a straight stroke executed 5 mm to the side") {
    std::fill(jx.begin(), jx.end(), 0.0);
    std::fill(jy.begin(), jy.end(), 0.0);
    for (std::size_t k = 100; k < 700; ++k) {
      jx[k] = 0.5;
    }
    x.assign(t.size(), 0.0);
    y.assign(t.size(), 0.0);
    for (std::size_t k = 1; k < t.size(); ++k) {
      x[k] = x[k - 1] + k_v * jx[k - 1] * dt;
      y[k] = k > 150 ? 0.005 : 0.005 * static_cast<double>(k > 100 ? k - 100 : 0) / 50.0;
    }
    const cr10::estimation::MotionWindow ws =
        cr10::estimation::find_motion_window(t, x, y, cr10::estimation::kMotionThreshold_mps);
    const PathFidelity f = path_fidelity(t, x, y, jx, jy, k_v, ws);
    REQUIRE(f.ok);
    CHECK(f.max_m == Approx(0.005).epsilon(1e-9));
    CHECK(f.mean_m > 0.004);
    CHECK(f.mean_m < 0.005);
  }
}

TEST_CASE("latency statistics skip unsent ticks and use nearest ranks", "[metrics]") {
  std::vector<double> lat;
  for (int i = 1; i <= 100; ++i) {
    lat.push_back(1000.0 * i);
    lat.push_back(-1.0);
  }
  const LatencyStats s = latency_stats(lat);
  CHECK(s.n == 100);
  CHECK(s.median_ns == 50000.0);
  CHECK(s.p99_ns == 99000.0);
  CHECK(s.max_ns == 100000.0);
}

TEST_CASE("a run log is read by column name and gives the metrics of its path", "[metrics]") {
  // A harmonic ellipse (beta = -1/3) commanded exactly, logged with reordered and extra columns.
  std::ostringstream csv;
  csv << "tick,t_s,state,mode,joy_vx,joy_vy,extra,curvature,gain,cmd_vx_mps,cmd_vy_mps,"
         "limit_flags,tau1_nm,tau2_nm,tau3_nm,tau4_nm,tau5_nm,tau6_nm,tcp_x_m,tcp_y_m,"
         "latency_ns\n";
  const double dt = 0.008;
  const double k_v = 0.2;
  double x = 0.5;
  double y = 0.0;
  const int n = 1500;
  const double w = 2.0 * kPi / 3.0;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const bool moving = k >= 50 && k < 1450;
    const double vx = moving ? -0.8 * std::sin(w * (t - 0.4)) : 0.0;
    const double vy = moving ? 0.4 * std::cos(w * (t - 0.4)) : 0.0;
    csv << k << ',' << t << ',' << (moving ? "ACTIVE" : "IDLE") << ",humanized," << vx << ',' << vy
        << ",7,1,1," << k_v * vx << ',' << k_v * vy << ',' << (k % 4 == 0 && moving ? 2 : 0);
    for (int j = 0; j < 6; ++j) {
      csv << ',' << std::sin(t + j);
    }
    char buf[96];
    std::snprintf(buf, sizeof buf, ",%.12f,%.12f,%d\n", x, y, moving ? 250000 : -1);
    csv << buf;
    x += k_v * vx * dt;
    y += k_v * vy * dt;
  }
  std::istringstream in(csv.str());
  RunLog log;
  CsvError err;
  REQUIRE(parse_run_log(in, log, err));
  CHECK(log.size() == static_cast<std::size_t>(n));
  CHECK(log.mode == "humanized");
  const RunMetrics m = compute_run_metrics(log, MetricsOptions{});
  REQUIRE(m.motion.found);
  CHECK(m.completion_time_s == Approx(1399 * dt).margin(2 * dt));
  REQUIRE(m.beta.ok);
  CHECK(m.beta.beta == Approx(-1.0 / 3.0).margin(0.01));
  CHECK(m.beta_input.beta == Approx(-1.0 / 3.0).margin(0.01));
  CHECK(m.fidelity.max_m < 1e-6);
  CHECK(m.limit_active_fraction == Approx(0.25).margin(0.001));
  CHECK(m.latency.median_ns == 250000.0);

  SECTION("a cut last line and rows with nan measurements are left out with warnings") {
    std::string text = csv.str();
    // Row 100 measured nothing valid (a FAULT with NaN feedback, as printf writes it).
    std::size_t pos = 0;
    for (int line = 0; line < 101; ++line) {
      pos = text.find('\n', pos) + 1;
    }
    const std::size_t end = text.find('\n', pos);
    std::string row = text.substr(pos, end - pos);
    const std::size_t last_comma = row.rfind(',');
    const std::size_t y_comma = row.rfind(',', last_comma - 1);
    const std::size_t x_comma = row.rfind(',', y_comma - 1);
    row = row.substr(0, x_comma) + ",nan,-nan" + row.substr(last_comma);
    text.replace(pos, end - pos, row);
    // A crash cut the last line mid-way (no line end).
    text += "1500,30.000,ACTIVE,humanized,0.1,0.2,7";
    std::istringstream cut(text);
    RunLog l;
    CsvError e;
    REQUIRE(parse_run_log(cut, l, e));
    CHECK(l.size() == static_cast<std::size_t>(n - 1));
    REQUIRE(l.warnings.size() == 2U);
    CHECK(l.warnings[0].find("last line cut") != std::string::npos);
    CHECK(l.warnings[1].find("1 rows with non-finite measured values") != std::string::npos);
    // A cut line that is not the last, or a nan in a column that is never allowed one, is an
    // error still.
    std::istringstream mid(csv.str().substr(0, 300) + "\n" + csv.str().substr(300));
    CHECK_FALSE(parse_run_log(mid, l, e));
    std::string bad_t = csv.str();
    bad_t.replace(bad_t.find("\n1,0.008,") + 3, 5, "nan");  // t_s of tick 1
    std::istringstream bt(bad_t);
    CHECK_FALSE(parse_run_log(bt, l, e));
  }
  SECTION("a missing column is named") {
    std::istringstream bad("t_s,joy_vx\n0,0\n0.1,0\n");
    RunLog l;
    CsvError e;
    CHECK_FALSE(parse_run_log(bad, l, e));
    CHECK(e.message.find("joy_vy") != std::string::npos);
  }
}

TEST_CASE("the study's percentages compare against traditional teleoperation", "[report]") {
  CHECK(beta_deviation_reduction_pct(0.0, -1.0 / 3.0) == Approx(100.0));
  CHECK(beta_deviation_reduction_pct(0.0, -1.0 / 6.0) == Approx(50.0));
  CHECK(beta_deviation_reduction_pct(-0.2, -0.5) < 0.0);
  CHECK(std::isnan(beta_deviation_reduction_pct(-1.0 / 3.0, -0.3)));
  CHECK(change_pct(20.0, 15.0) == Approx(-25.0));
  const MeanStd s = mean_std({1.0, 2.0, 3.0, std::nan("")});
  CHECK(s.n == 3);
  CHECK(s.mean == Approx(2.0));
  CHECK(s.std == Approx(1.0));
}

TEST_CASE("the motion set holds the paper's ten patterns", "[report]") {
  const auto set = paper_motion_set();
  REQUIRE(set.size() == 10);
  CHECK(std::string(set.front().name) == "Ellipse 1");
  CHECK(std::string(set.back().name) == "Arbitrary 1");
  CHECK(resolve_joystick_spec(set.back(), "/src") == "session:/src/data/sessions/arbitrary-1.csv");
  CHECK(resolve_joystick_spec(set.front(), "/src") == set.front().joystick);
}

TEST_CASE("a tracing becomes a session with the peak speed at the requested deflection",
          "[tracing]") {
  // A circle drawn at 12 ms with jitter-free stamps, pixels, y down.
  PathSeries p;
  for (int k = 0; k < 800; ++k) {
    const double t = k * 0.012;
    p.t_s.push_back(t);
    p.x.push_back(500.0 + 200.0 * std::cos(1.5 * t));
    p.y.push_back(500.0 + 200.0 * std::sin(1.5 * t));
  }
  TracingSessionOptions o;
  o.peak_deflection = 0.7;
  const VelocitySeries s = tracing_to_session(p, o);
  REQUIRE(s.t_s.size() > 1000);
  double peak = 0.0;
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    peak = std::max(peak, std::hypot(s.vx[k], s.vy[k]));
  }
  CHECK(peak == Approx(0.7).epsilon(1e-3));
  CHECK(peak <= 0.7 + 1e-12);
  CHECK(s.vx.front() == 0.0);
  CHECK(s.vy.back() == 0.0);
  CHECK(s.t_s[1] - s.t_s[0] == Approx(0.008));
  // y flipped: the screen circle turns clockwise on the stick (counter-clockwise on screen).
  const std::size_t mid = s.t_s.size() / 2;
  const double cross = s.vx[mid] * s.vy[mid + 10] - s.vy[mid] * s.vx[mid + 10];
  CHECK(cross < 0.0);
  std::ostringstream out;
  write_session_csv(out, s, "test");
  CHECK(out.str().rfind("# test\nt_s,vx,vy,buttons\n0.000000,0.000000,0.000000,0\n", 0) == 0);
  CHECK(out.str().find("\n0.104000,0.000000,0.000000,1\n") != std::string::npos);
}
