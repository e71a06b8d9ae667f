// libFuzzer harness: the session CSV reader of the replay joystick.
// Invariants: parse_session_csv either fails with "<source>:<line>: <what>" or returns at least
// one row, times relative to the first row (so the first is 0) and strictly increasing, axis
// values finite and within +-kReplayMaxAbsAxis; the rows written back as CSV parse to the same
// rows (exactly, for sessions shorter than 2^45 ns, where the t_s text keeps every nanosecond).
#include <cinttypes>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "hal_host/replay_joystick.hpp"

using namespace cr10::hal;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<ReplayRow> rows;
  std::string error;
  if (!parse_session_csv(text, "fuzz.csv", rows, error)) {
    CR10_FUZZ_CHECK(error.rfind("fuzz.csv:", 0) == 0);
    CR10_FUZZ_CHECK(error.find(": ", 9) != std::string::npos);
    return 0;
  }
  CR10_FUZZ_CHECK(!rows.empty() && rows.front().t_ns == 0);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const ReplayRow& r = rows[i];
    CR10_FUZZ_CHECK(i == 0 || r.t_ns > rows[i - 1].t_ns);
    CR10_FUZZ_CHECK(std::isfinite(r.vx) && std::isfinite(r.vy));
    CR10_FUZZ_CHECK(std::fabs(static_cast<double>(r.vx)) <= kReplayMaxAbsAxis &&
                    std::fabs(static_cast<double>(r.vy)) <= kReplayMaxAbsAxis);
  }
  if (rows.back().t_ns >= (std::int64_t{1} << 45)) {
    return 0;
  }
  // Written back in another column order, with a comment and CR line ends.
  std::string csv = "# written back\r\nbuttons,vy,t_s,vx\r\n";
  char line[160];
  for (const ReplayRow& r : rows) {
    std::snprintf(line, sizeof(line), "%" PRIu32 ",%.9g,%" PRId64 "e-9,%.9g\r\n", r.buttons,
                  static_cast<double>(r.vy), r.t_ns, static_cast<double>(r.vx));
    csv += line;
  }
  std::vector<ReplayRow> back;
  std::string error2;
  if (!parse_session_csv(csv, "back.csv", back, error2)) {
    std::fprintf(stderr, "re-parse failed: %s\n", error2.c_str());
    CR10_FUZZ_CHECK(false);
  }
  CR10_FUZZ_CHECK(back.size() == rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    CR10_FUZZ_CHECK(back[i].t_ns == rows[i].t_ns && back[i].vx == rows[i].vx &&
                    back[i].vy == rows[i].vy && back[i].buttons == rows[i].buttons);
  }
  return 0;
}
