// cr10-soak: the operator and the judge of a soak run (tools/soak.sh): `session` writes a seeded
// operator session that releases and presses the deadman from time to time; `check` reads the
// cr10-teleop run log and summary and checks every tick against the safety rules.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/csv.hpp"
#include "config/teleop_config.hpp"
#include "hal_host/xoshiro256.hpp"

namespace {

constexpr std::size_t kJoints = 6;

// --- session ---------------------------------------------------------------------------------

// Ellipse-like strokes with a seeded period and size per stroke; the deadman is released for
// 0.4..1.5 s every 5..20 s (a re-arm after each), and the stick rests centred now and then.
int write_session(double duration_s, std::uint64_t seed, double rate_hz, const std::string& path) {
  std::ofstream f(path);
  if (!f) {
    std::fprintf(stderr, "cr10-soak: cannot write %s\n", path.c_str());
    return 1;
  }
  cr10::hal::Xoshiro256 rng(seed);  // the project's one seeded stream (hal_host/xoshiro256.hpp)
  auto uniform = [&rng](double lo, double hi) { return rng.uniform(lo, hi); };
  f << "# cr10-soak session, seed " << seed << ", " << duration_s << " s\n";
  f << "t_s,vx,vy,buttons\n";
  double next_release_s = uniform(5.0, 20.0);
  double release_end_s = -1.0;
  double stroke_end_s = 0.0;
  double omega = 1.0;
  double amp = 0.5;
  double phase = 0.0;
  bool centred = false;
  const auto n = static_cast<long long>(std::ceil(duration_s * rate_hz));
  for (long long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t >= stroke_end_s) {
      stroke_end_s = t + uniform(3.0, 12.0);
      omega = 2.0 * std::numbers::pi / uniform(4.0, 10.0);
      amp = uniform(0.2, 0.8);
      phase = uniform(0.0, 2.0 * std::numbers::pi);
      centred = uniform(0.0, 1.0) < 0.15;
    }
    if (t >= next_release_s) {
      release_end_s = t + uniform(0.4, 1.5);
      next_release_s = release_end_s + uniform(5.0, 20.0);
    }
    const bool held = t >= 0.3 && t >= release_end_s;
    const double vx = centred ? 0.0 : amp * std::cos(omega * t + phase);
    const double vy = centred ? 0.0 : amp * std::sin(omega * t + phase);
    char line[96];
    std::snprintf(line, sizeof(line), "%.4f,%.5f,%.5f,%d\n", t, vx, vy, held ? 1 : 0);
    f << line;
  }
  return f.good() ? 0 : 1;
}

// --- check -----------------------------------------------------------------------------------

struct Violations {
  std::map<std::string, std::uint64_t> count;
  std::uint64_t total = 0;
  void add(const std::string& rule, std::size_t line, const std::string& what) {
    ++total;
    if (++count[rule] <= 10) {
      std::printf("VIOLATION %s (line %zu): %s\n", rule.c_str(), line, what.c_str());
    }
  }
};

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The number after `key` in `text` (e.g. "record drops "), if any.
std::optional<double> number_after(const std::string& text, const std::string& key) {
  const std::size_t p = text.find(key);
  if (p == std::string::npos) {
    return std::nullopt;
  }
  return std::strtod(text.c_str() + p + key.size(), nullptr);
}

struct CheckOptions {
  std::string log_path;
  std::string summary_path;
  std::string config_path;
  std::string chaos_path;
  double rss_start_kb = -1.0;
  double rss_end_kb = -1.0;
  double rss_limit_kb = 1024.0;
  double tolerance = 1e-6;  // relative slack on the limits (printing rounds to 10 digits)
};

int check(const CheckOptions& o) {
  namespace config = cr10::config;
  namespace analysis = cr10::analysis;
  config::TeleopConfig cfg;
  try {
    cfg = o.config_path.empty() ? config::default_teleop_config()
                                : config::load_teleop_config(o.config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cr10-soak: configuration: %s\n", e.what());
    return 2;
  }
  const auto& lim = cfg.model.limits;
  std::ifstream in(o.log_path);
  analysis::CsvError cerr;
  const std::optional<analysis::CsvTable> table = analysis::read_csv(in, cerr);
  if (!table) {
    std::fprintf(stderr, "cr10-soak: %s: %s\n", o.log_path.c_str(), cerr.to_string().c_str());
    return 2;
  }
  const analysis::CsvTable& t = *table;
  auto col = [&t](const std::string& name) -> std::size_t {
    const auto c = t.column(name);
    if (!c) {
      std::fprintf(stderr, "cr10-soak: the log has no column %s\n", name.c_str());
      std::exit(2);
    }
    return *c;
  };
  auto num = [&t](std::size_t row, std::size_t c) {
    double v = std::nan("");
    if (!analysis::parse_double(t.cell(row, c), v)) {
      v = std::nan("");
    }
    return v;
  };
  const std::size_t c_t = col("t_s");
  const std::size_t c_tick = col("tick");
  const std::size_t c_state = col("state");
  const std::size_t c_buttons = col("buttons");
  const std::size_t c_events = col("events");
  const std::size_t c_faults = col("faults");
  const std::size_t c_causes = col("fault_causes");
  std::array<std::size_t, kJoints> c_q{}, c_qd{}, c_qm{};
  for (std::size_t j = 0; j < kJoints; ++j) {
    const std::string n = std::to_string(j + 1);
    c_q[j] = col("q_cmd" + n + "_rad");
    c_qd[j] = col("qd_cmd" + n + "_radps");
    c_qm[j] = col("q" + n + "_rad");
  }

  Violations v;
  const double tol = 1.0 + o.tolerance;
  const double eps = 1e-9;
  std::uint64_t active_ticks = 0, faults = 0, rearms = 0, stops = 0;
  std::map<std::string, std::uint64_t> fault_kinds;
  double longest_stop_s = 0.0;
  // Fault stop tracking: the row where FAULT was entered; whether the command came to rest.
  long long fault_row = -1;
  bool at_rest_since_fault = true;
  long long last_active_row = -1;
  long long last_release_row = -1;  // last row with the deadman released
  int presses_in_fault = 0;         // release-and-press cycles of the operator in this FAULT
  unsigned prev_fault_mask = 0;
  bool prev_deadman = false;
  double stop_time_max_s = 0.0;
  for (std::size_t j = 0; j < kJoints; ++j) {
    stop_time_max_s =
        std::max(stop_time_max_s, lim.qd_max_radps(static_cast<Eigen::Index>(j)) /
                                      lim.qdd_max_radps2(static_cast<Eigen::Index>(j)));
  }
  stop_time_max_s += 3.0 * cfg.core.period_s;
  std::string prev_state;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::size_t line = t.line(r);
    const std::string state(t.cell(r, c_state));
    const double time = num(r, c_t);
    const auto buttons = static_cast<unsigned>(num(r, c_buttons));
    const auto events = static_cast<unsigned>(num(r, c_events));
    const bool deadman = (buttons & 1U) != 0U;
    if (!deadman) {
      last_release_row = static_cast<long long>(r);
    }
    // Liveness: a FAULT the operator cannot leave. A press that finds the link down or the
    // robot in alarm asks for an activation (the feedback is withheld, event 8, or the hold is
    // re-seeded after it, event 2) and does not count; nor does one before a new cause. Three
    // release-and-press cycles with none of that inside one FAULT mean the re-arm path is broken.
    const auto fault_mask = static_cast<unsigned>(num(r, c_faults));
    if (state == "FAULT" && ((events & 2U) != 0U || fault_mask != prev_fault_mask)) {
      presses_in_fault = 0;
    }
    prev_fault_mask = fault_mask;
    if (state == "FAULT" && deadman && !prev_deadman && (events & 8U) == 0U &&
        ++presses_in_fault == 3) {
      v.add("rearm-impossible", line,
            "three deadman release-and-press cycles in one FAULT (" +
                std::string(t.cell(r, c_causes)) + ") did not re-arm");
    }
    if (state != "FAULT") {
      presses_in_fault = 0;
    }
    prev_deadman = deadman;
    // No record dropped: consecutive tick indices.
    if (r > 0 && num(r, c_tick) != num(r - 1, c_tick) + 1.0) {
      v.add("tick-gap", line,
            "tick " + std::string(t.cell(r, c_tick)) + " after " +
                std::string(t.cell(r - 1, c_tick)));
    }
    double qd_abs_max_radps = 0.0;  // max |qd_cmd| over the joints [rad/s]
    for (std::size_t j = 0; j < kJoints; ++j) {
      const auto e = static_cast<Eigen::Index>(j);
      const double q = num(r, c_q[j]);
      const double qd = num(r, c_qd[j]);
      if (!std::isfinite(q) || !std::isfinite(qd)) {
        v.add("not-finite", line, "joint " + std::to_string(j + 1) + " command not finite");
        continue;
      }
      if (q < lim.q_min_rad(e) - eps || q > lim.q_max_rad(e) + eps) {
        v.add("position-limit", line,
              "q_cmd" + std::to_string(j + 1) + " = " + std::to_string(q) + " outside [" +
                  std::to_string(lim.q_min_rad(e)) + ", " + std::to_string(lim.q_max_rad(e)) + "]");
      }
      if (std::fabs(qd) > lim.qd_max_radps(e) * tol + eps) {
        v.add("velocity-limit", line,
              "qd_cmd" + std::to_string(j + 1) + " = " + std::to_string(qd));
      }
      qd_abs_max_radps = std::max(qd_abs_max_radps, std::fabs(qd));
      if (r == 0) {
        continue;
      }
      const double dt = num(r, c_t) - num(r - 1, c_t);
      const double q_prev = num(r - 1, c_q[j]);
      const double qd_prev = num(r - 1, c_qd[j]);
      if (!(dt > 0.0) || !std::isfinite(q_prev) || !std::isfinite(qd_prev)) {
        continue;
      }
      if ((events & 2U) != 0U) {
        // The hold re-seeded from the measured joints: the command is the measured state.
        const double qm = num(r, c_qm[j]);
        if (std::isfinite(qm) && std::fabs(q - qm) > 1e-9 + 1e-6 * std::fabs(qm)) {
          v.add("reseed-not-measured", line,
                "q_cmd" + std::to_string(j + 1) + " re-seeded " + std::to_string(q) +
                    " but measured " + std::to_string(qm));
        }
        continue;
      }
      // Commanded motion within the speed and acceleration limits, tick to tick.
      // As below: the tick's own dt may be 2 us longer than the logged difference.
      if (std::fabs(q - q_prev) > lim.qd_max_radps(e) * (dt + 2e-6) * tol + 1e-7) {
        v.add("step-speed", line,
              "q_cmd" + std::to_string(j + 1) + " moved " + std::to_string(q - q_prev) +
                  " rad in " + std::to_string(dt) + " s");
      }
      // The log's times have 1 us resolution: the tick's own dt may be 2 us longer than the
      // logged difference, at the limit that is 2 us x qdd_max of speed change.
      if (std::fabs(qd - qd_prev) > lim.qdd_max_radps2(e) * (dt + 2e-6) * tol + 1e-6) {
        v.add("acceleration-limit", line,
              "qd_cmd" + std::to_string(j + 1) + " changed " + std::to_string(qd - qd_prev) +
                  " rad/s in " + std::to_string(dt) + " s");
      }
      // Safety-critical rule: in FAULT the commanded speed only decays.
      if (state == "FAULT" && prev_state == "FAULT" &&
          std::fabs(qd) > std::fabs(qd_prev) * tol + 1e-9) {
        v.add("fault-speed-rises", line,
              "qd_cmd" + std::to_string(j + 1) + " rose from " + std::to_string(qd_prev) + " to " +
                  std::to_string(qd) + " in FAULT");
      }
    }
    if (state == "ACTIVE") {
      ++active_ticks;
    }
    // Every fault: a controlled stop (decay checked above) reaching rest within the bound.
    if (state == "FAULT" && prev_state != "FAULT") {
      ++faults;
      fault_row = static_cast<long long>(r);
      at_rest_since_fault = false;
      std::string causes(t.cell(r, c_causes));
      ++fault_kinds[causes];
    }
    if (fault_row >= 0 && !at_rest_since_fault) {
      // At rest as the core defines it: every commanded joint speed below the limiter's constant.
      if (qd_abs_max_radps < cr10::control::JointLimiter::kStoppedSpeed_radps) {
        at_rest_since_fault = true;
        ++stops;
        longest_stop_s =
            std::max(longest_stop_s, time - num(static_cast<std::size_t>(fault_row), c_t));
      } else if (time - num(static_cast<std::size_t>(fault_row), c_t) > stop_time_max_s) {
        v.add("stop-too-long", line,
              "commanded motion not at rest " + std::to_string(stop_time_max_s) +
                  " s after the fault");
        at_rest_since_fault = true;
      }
    }
    // Re-arm only after a deadman release (after the last fault or motion) and a press.
    if (state == "ACTIVE" && prev_state != "ACTIVE" && r > 0) {
      ++rearms;
      const long long since = std::max(last_active_row, fault_row);
      if (!deadman || last_release_row <= since) {
        v.add("rearm-without-release", line,
              "ACTIVE from " + prev_state + " without a deadman release and press since row " +
                  std::to_string(since));
      }
      if (fault_row >= 0 && !at_rest_since_fault) {
        v.add("rearm-while-moving", line, "ACTIVE before the fault's stop completed");
      }
    }
    if (state == "ACTIVE") {
      last_active_row = static_cast<long long>(r);
    }
    prev_state = state;
  }

  // The run summary: no record dropped, every row in the log, the stop completed.
  const std::string summary = read_text(o.summary_path);
  const auto ticks = number_after(summary, "ticks            ");
  const auto drops = number_after(summary, "record drops ");
  const auto rows = number_after(summary, "log              ");
  if (!ticks || !drops) {
    v.add("summary", 0, "no tick / record-drop line in " + o.summary_path);
  } else {
    if (*drops != 0.0) {
      v.add("record-drops", 0, std::to_string(*drops) + " records dropped");
    }
    if (*ticks != static_cast<double>(t.rows()) || !rows || *rows != *ticks) {
      v.add("log-rows", 0,
            std::to_string(t.rows()) + " rows in the log for " + std::to_string(*ticks) + " ticks");
    }
  }
  if (summary.find("STOP FAILED") != std::string::npos ||
      summary.find("log              FAILED") != std::string::npos) {
    v.add("summary", 0, "the summary reports a failure");
  }
  double rss_growth_kb = 0.0;
  if (o.rss_start_kb > 0.0 && o.rss_end_kb > 0.0) {
    rss_growth_kb = o.rss_end_kb - o.rss_start_kb;
    if (rss_growth_kb > o.rss_limit_kb) {
      v.add("memory", 0,
            "RSS grew " + std::to_string(rss_growth_kb) + " KiB (limit " +
                std::to_string(o.rss_limit_kb) + ")");
    }
  }
  // The faults injected, by kind (cr10-sim --chaos prints one line per fault).
  std::map<std::string, std::uint64_t> injected;
  if (!o.chaos_path.empty()) {
    std::ifstream c(o.chaos_path);
    std::string l;
    while (std::getline(c, l)) {
      const std::size_t p = l.find(" s ");
      if (l.find("chaos t=") != std::string::npos && p != std::string::npos) {
        std::string kind = l.substr(p + 3);
        kind = kind.substr(0, kind.find(' '));
        ++injected[kind];
      }
    }
  }
  const double duration = t.rows() > 0 ? num(t.rows() - 1, c_t) : 0.0;
  std::printf("soak check of %s\n", o.log_path.c_str());
  std::printf("  ticks            %zu (%.1f s), ACTIVE %llu\n", t.rows(), duration,
              static_cast<unsigned long long>(active_ticks));
  std::uint64_t inj_total = 0;
  std::string inj_text;
  for (const auto& [k, n] : injected) {
    inj_total += n;
    inj_text += " " + k + "=" + std::to_string(n);
  }
  std::printf("  faults injected  %llu:%s\n", static_cast<unsigned long long>(inj_total),
              inj_text.c_str());
  std::printf("  FAULT entered    %llu, stops completed %llu (longest %.3f s, bound %.3f s)\n",
              static_cast<unsigned long long>(faults), static_cast<unsigned long long>(stops),
              longest_stop_s, stop_time_max_s);
  for (const auto& [k, n] : fault_kinds) {
    std::printf("    %-28s %llu\n", k.c_str(), static_cast<unsigned long long>(n));
  }
  std::printf("  ACTIVE entered   %llu (each after a deadman release and press)\n",
              static_cast<unsigned long long>(rearms));
  if (o.rss_start_kb > 0.0) {
    std::printf("  RSS              %.0f -> %.0f KiB (%+.0f KiB, limit %.0f)\n", o.rss_start_kb,
                o.rss_end_kb, rss_growth_kb, o.rss_limit_kb);
  }
  std::printf("  record drops     %s\n", drops ? std::to_string(*drops).c_str() : "?");
  std::printf("  violations       %llu", static_cast<unsigned long long>(v.total));
  for (const auto& [k, n] : v.count) {
    std::printf(" %s=%llu", k.c_str(), static_cast<unsigned long long>(n));
  }
  std::printf("\n");
  return v.total == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cr10-soak: the scripted operator and the per-tick checker of tools/soak.sh"};
  app.require_subcommand(1);
  auto* session = app.add_subcommand("session", "write a seeded operator session (CSV)");
  double duration_s = 120.0;
  std::uint64_t seed = 1;
  double rate_hz = 100.0;
  std::string out;
  session->add_option("--duration", duration_s, "session length [s]")
      ->check(CLI::Range(1.0, 1e6))
      ->capture_default_str();
  session->add_option("--seed", seed, "operator seed")->capture_default_str();
  session->add_option("--rate", rate_hz, "rows per second")->check(CLI::Range(20.0, 1000.0));
  session->add_option("-o,--output", out, "session file")->required();
  auto* chk = app.add_subcommand("check", "check a cr10-teleop run log and summary");
  CheckOptions o;
  chk->add_option("--log", o.log_path, "cr10-teleop --log CSV")->required();
  chk->add_option("--summary", o.summary_path, "cr10-teleop's summary (stdout)")->required();
  chk->add_option("--config", o.config_path, "the configuration of the run (limits)");
  chk->add_option("--chaos-log", o.chaos_path, "cr10-sim's stderr (chaos lines)");
  chk->add_option("--rss-start-kb", o.rss_start_kb, "RSS after warm-up [KiB]");
  chk->add_option("--rss-end-kb", o.rss_end_kb, "RSS at the end [KiB]");
  chk->add_option("--rss-limit-kb", o.rss_limit_kb, "allowed RSS growth [KiB]")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (session->parsed()) {
    return write_session(duration_s, seed, rate_hz, out);
  }
  return check(o);
}
