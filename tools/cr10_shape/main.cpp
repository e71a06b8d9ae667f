// cr10-shape: runs the shaping law offline on a recorded or scripted joystick session.
//
//   cr10-shape [options] [input.csv]     input CSV with columns t_s,vx,vy (others ignored); stdin
//                                        when no file or "-"; writes t_s,vx,vy,curvature,gain
//   cr10-shape --demo                    the three modes on the bundled constant-speed ellipse
//
// Exit codes: 0 ok, 2 bad arguments or bad input (nothing is written to stdout then), 1 I/O error.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/csv.hpp"
#include "analysis/reference_inputs.hpp"
#include "control/shaping.hpp"
#include "estimation/beta.hpp"

namespace {

namespace an = cr10::analysis;
namespace ctl = cr10::control;

constexpr int kExitBadInput = 2;

struct Session {
  std::vector<double> t_s;
  std::vector<double> vx;
  std::vector<double> vy;
};

// Reads and validates the whole session; returns false with a message naming the line.
bool read_session(std::istream& in, Session& s, std::string& error) {
  an::CsvError err;
  const auto table = an::read_csv(in, err);
  if (!table) {
    error = err.to_string();
    return false;
  }
  if (!an::numeric_column(*table, "t_s", s.t_s, err) ||
      !an::numeric_column(*table, "vx", s.vx, err) ||
      !an::numeric_column(*table, "vy", s.vy, err) ||
      !an::check_strictly_increasing(*table, s.t_s, "t_s", err)) {
    error = err.to_string();
    return false;
  }
  if (table->rows() == 0) {
    error = "line " + std::to_string(table->header_line()) + ": header but no data rows";
    return false;
  }
  return true;
}

void append_row(std::string& out, double t, double vx, double vy, double c, double g) {
  char buf[160];
  const int n = std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g\n", t, vx, vy, c, g);
  if (n > 0) {
    out.append(buf, static_cast<std::size_t>(n));
  }
}

std::string shape_session(const Session& s, const ctl::ShapingParams<double>& p) {
  ctl::Shaper<double> shaper(p);
  std::string out = "t_s,vx,vy,curvature,gain\n";
  out.reserve(out.size() + s.t_s.size() * 64);
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    // The first sample has no predecessor; its dt only matters for the dt guard.
    const double dt =
        k > 0 ? s.t_s[k] - s.t_s[k - 1] : (s.t_s.size() > 1 ? s.t_s[1] - s.t_s[0] : p.dt_max_s);
    const ctl::ShapingOutput<double> o = shaper.step(s.vx[k], s.vy[k], dt);
    append_row(out, s.t_s[k], o.vx, o.vy, o.curvature, o.gain);
  }
  return out;
}

int run_demo(const ctl::ShapingParams<double>& base) {
  // The bundled reference stroke: 0.4 x 0.2 units constant-speed ellipse, 3 s per loop, 4 ms, 6 s.
  const an::VelocitySeries in = an::constant_speed_ellipse(0.4, 0.2, 3.0, 6.0, 0.004);
  cr10::estimation::BetaOptions opt;
  opt.trim_fraction = 0.1;  // drop the start-up transient of the EMA and the filter edges
  std::printf("constant-speed ellipse 0.4 x 0.2 units, 3 s per loop, 4 ms samples, 6 s\n");
  std::printf("%-10s %8s %6s %10s %12s\n", "mode", "beta", "R2", "beta_nl", "mean_speed");
  double direct_mean = 0.0;
  for (ctl::ShapingMode m :
       {ctl::ShapingMode::kDirect, ctl::ShapingMode::kPaper, ctl::ShapingMode::kHumanized}) {
    ctl::ShapingParams<double> p = base;
    p.mode = m;
    ctl::Shaper<double> shaper(p);
    std::vector<double> ox(in.t_s.size());
    std::vector<double> oy(in.t_s.size());
    double sum = 0.0;
    for (std::size_t k = 0; k < in.t_s.size(); ++k) {
      const ctl::ShapingOutput<double> o = shaper.step(in.vx[k], in.vy[k], 0.004);
      ox[k] = o.vx;
      oy[k] = o.vy;
      sum += std::hypot(o.vx, o.vy);
    }
    const double mean = sum / static_cast<double>(in.t_s.size());
    if (m == ctl::ShapingMode::kDirect) {
      direct_mean = mean;
    }
    const an::PathSeries path = an::integrate_velocity(in.t_s, ox, oy);
    const cr10::estimation::BetaResult r =
        cr10::estimation::estimate_beta(path.t_s, path.x, path.y, opt);
    if (!r.ok) {
      std::printf("%-10s beta failed: %s\n", ctl::to_string(m), r.reason);
      continue;
    }
    std::printf("%-10s %8.4f %6.3f %10.4f %8.4f (x%.3f)\n", ctl::to_string(m), r.beta, r.r2,
                r.beta_nonlinear, mean, direct_mean > 0.0 ? mean / direct_mean : 0.0);
  }
  std::printf("targets on the executed path: direct 0, paper -1/4, humanized -1/3\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Shapes joystick velocities with the humanized power-law controller (offline).\n"
      "Input: CSV with columns t_s,vx,vy (joystick units, any order, other columns ignored,\n"
      "t_s strictly increasing). Output on stdout: t_s,vx,vy,curvature,gain.",
      "cr10-shape"};
  ctl::ShapingParams<double> p = ctl::default_shaping_params<double>();
  std::string mode_name = ctl::to_string(p.mode);
  std::string input = "-";
  bool demo = false;
  app.add_option("input", input, "input CSV file, '-' or nothing for stdin");
  app.add_option("--mode", mode_name, "shaping law: direct, paper or humanized")
      ->check(CLI::IsMember({"direct", "paper", "humanized"}))
      ->capture_default_str();
  app.add_option("--alpha", p.alpha, "EMA factor of the acceleration, (0, 1]")
      ->capture_default_str();
  app.add_option("--deadband", p.deadband, "speed deadband [units/s]")->capture_default_str();
  app.add_option("--curvature-min", p.curvature_min, "curvature clamp, low [1/unit]")
      ->capture_default_str();
  app.add_option("--curvature-max", p.curvature_max, "curvature clamp, high [1/unit]")
      ->capture_default_str();
  app.add_option("--curvature-ref", p.curvature_ref, "C_ref, curvature where gain = 1 [1/unit]")
      ->capture_default_str();
  app.add_option("--gain-min", p.gain_min, "gain clamp, low")->capture_default_str();
  app.add_option("--gain-max", p.gain_max, "gain clamp, high")->capture_default_str();
  app.add_option("--gain-rate-max", p.gain_rate_max, "gain rate limit [1/s]")
      ->capture_default_str();
  app.add_option("--speed-max", p.speed_max, "output speed cap [units/s]")->capture_default_str();
  app.add_option("--tau-k", p.tau_k_s, "time constant of the speed level [s], 0 = instantaneous")
      ->capture_default_str();
  app.add_option("--dt-min", p.dt_min_s, "dt guard, low [s]")->capture_default_str();
  app.add_option("--dt-max", p.dt_max_s, "dt guard, high [s]")->capture_default_str();
  app.add_option("--input-limit", p.input_limit, "|vx|,|vy| beyond this are rejected [units/s]")
      ->capture_default_str();
  app.add_flag("--demo", demo, "run the three modes on the bundled constant-speed ellipse");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "cr10-shape: " << e.what() << " (see --help)\n";
    return kExitBadInput;
  }
  if (!ctl::parse_shaping_mode(mode_name, p.mode)) {
    std::cerr << "cr10-shape: unknown mode '" << mode_name << "'\n";
    return kExitBadInput;
  }
  if (const char* why = p.validate()) {
    std::cerr << "cr10-shape: bad parameter: " << why << "\n";
    return kExitBadInput;
  }
  if (demo) {
    return run_demo(p);
  }

  Session session;
  std::string error;
  bool ok = false;
  if (input == "-") {
    ok = read_session(std::cin, session, error);
  } else {
    std::ifstream file(input);
    if (!file) {
      std::cerr << "cr10-shape: cannot open '" << input << "'\n";
      return kExitBadInput;
    }
    ok = read_session(file, session, error);
  }
  if (!ok) {
    std::cerr << "cr10-shape: " << (input == "-" ? std::string("stdin") : input) << ": " << error
              << "\n";
    return kExitBadInput;
  }
  const std::string out = shape_session(session, p);
  std::fwrite(out.data(), 1, out.size(), stdout);
  if (std::fflush(stdout) != 0) {
    std::cerr << "cr10-shape: write error\n";
    return 1;
  }
  return 0;
}
