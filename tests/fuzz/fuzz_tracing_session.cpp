// libFuzzer harness: the human-tracing reader, the tracing -> session conversion and the session
// CSV writer, checked end to end against the session CSV reader.
// Invariants: parse_tracing either fails with "<source>:..." or returns at least 8 finite samples
// with strictly increasing time; tracing_to_session on that refuses (std::invalid_argument,
// documented) exactly the tracings longer than max_span_s, and otherwise returns finite stick
// values of at most peak_deflection on a dt_s time grid; the CSV the writer makes is accepted by
// parse_session_csv with the same rows (to the writer's 1e-6 resolution) and the deadman held from
// deadman_from_s on.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/tracing_session.hpp"
#include "fuzz_check.hpp"
#include "hal/types.hpp"
#include "hal_host/replay_joystick.hpp"

using namespace cr10;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  analysis::PathSeries tracing;
  std::string error;
  if (!analysis::parse_tracing(in, "fuzz.txt", tracing, error)) {
    CR10_FUZZ_CHECK(error.rfind("fuzz.txt:", 0) == 0);
    return 0;
  }
  const std::size_t n = tracing.t_s.size();
  CR10_FUZZ_CHECK(n >= 8 && tracing.x.size() == n && tracing.y.size() == n);
  for (std::size_t i = 0; i < n; ++i) {
    CR10_FUZZ_CHECK(std::isfinite(tracing.t_s[i]) && std::isfinite(tracing.x[i]) &&
                    std::isfinite(tracing.y[i]));
    CR10_FUZZ_CHECK(i == 0 || tracing.t_s[i] > tracing.t_s[i - 1]);
  }

  // A shorter span limit than the default hour keeps each run fast; the rule tested is the same.
  analysis::TracingSessionOptions options;
  options.max_span_s = 60.0;
  analysis::VelocitySeries session;
  try {
    session = analysis::tracing_to_session(tracing, options);
  } catch (const std::invalid_argument&) {
    // The documented refusal; with 8 samples and valid options only the span can cause it.
    CR10_FUZZ_CHECK(!(tracing.t_s.back() - tracing.t_s.front() <= options.max_span_s));
    return 0;
  }
  const std::size_t m = session.t_s.size();
  CR10_FUZZ_CHECK(m > 0 && session.vx.size() == m && session.vy.size() == m);
  for (std::size_t k = 0; k < m; ++k) {
    CR10_FUZZ_CHECK(std::isfinite(session.vx[k]) && std::isfinite(session.vy[k]));
    CR10_FUZZ_CHECK(std::hypot(session.vx[k], session.vy[k]) <= options.peak_deflection + 1e-9);
    CR10_FUZZ_CHECK(std::fabs(session.t_s[k] - static_cast<double>(k) * options.dt_s) <= 1e-9);
  }

  // The writer's CSV goes through the replay reader unchanged (rounded to 1e-6).
  std::ostringstream csv;
  const double deadman_from_s = 0.1;
  analysis::write_session_csv(csv, session, "from fuzz.txt\nsecond line", deadman_from_s);
  std::vector<hal::ReplayRow> rows;
  std::string error2;
  if (!hal::parse_session_csv(csv.str(), "fuzz.csv", rows, error2)) {
    std::fprintf(stderr, "session CSV refused: %s\n", error2.c_str());
    CR10_FUZZ_CHECK(false);
  }
  CR10_FUZZ_CHECK(rows.size() == m);
  for (std::size_t k = 0; k < m; ++k) {
    CR10_FUZZ_CHECK(std::fabs(static_cast<double>(rows[k].t_ns) * 1e-9 - session.t_s[k]) <= 1e-6);
    CR10_FUZZ_CHECK(std::fabs(static_cast<double>(rows[k].vx) - session.vx[k]) <= 1e-6);
    CR10_FUZZ_CHECK(std::fabs(static_cast<double>(rows[k].vy) - session.vy[k]) <= 1e-6);
    const bool held = session.t_s[k] + 1e-9 >= deadman_from_s;
    CR10_FUZZ_CHECK(rows[k].buttons == (held ? hal::kButtonDeadman : 0U));
  }
  return 0;
}
