#pragma once
// The study-pattern fixture of the Q16 tests: the stick input of the ten study patterns
// (analysis::paper_motion_set(), seed 1: Ellipse 1-3, Infinity 1-3, Sinusoidal 1-3 as scripted
// operators with their tremor and pace variation, and Arbitrary 1, the human scribble session)
// as the core samples it every 8 ms, in Q16.16 integers
// (tests/unit/control/data/study_patterns_q16.txt). A fixture, so that the control tests link
// nothing but control; tests/functional/test_q16_core.cpp checks it is the study's input and
// regenerates it. Format: "pattern <id> <rows>", then one "<vx> <vy>" line per tick.
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace cr10::test {

struct StudyPatternQ16 {
  std::string id;
  std::vector<std::pair<std::int32_t, std::int32_t>> stick;  //!< value * 65536 per axis
};

//! The fixture, or an empty vector if the file is missing or malformed (the callers' REQUIREs
//! on the count then fail).
inline std::vector<StudyPatternQ16> load_study_patterns_q16(const std::string& path) {
  std::ifstream f(path);
  std::vector<StudyPatternQ16> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') {
      continue;
    }
    std::istringstream ss(line);
    if (line.rfind("pattern ", 0) == 0) {
      std::string word;
      StudyPatternQ16 p;
      std::size_t rows = 0;
      ss >> word >> p.id >> rows;
      p.stick.reserve(rows);
      out.push_back(std::move(p));
      continue;
    }
    long long vx = 0;
    long long vy = 0;
    ss >> vx >> vy;
    if (!ss || out.empty()) {
      return {};
    }
    out.back().stick.emplace_back(static_cast<std::int32_t>(vx), static_cast<std::int32_t>(vy));
  }
  return out;
}

}  // namespace cr10::test
