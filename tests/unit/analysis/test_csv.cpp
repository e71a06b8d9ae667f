// CSV table reader: header mapping, line numbers in errors, numeric validation.
#include <catch2/catch.hpp>

#include <sstream>
#include <string>
#include <vector>

#include "analysis/csv.hpp"

namespace an = cr10::analysis;

namespace {

std::optional<an::CsvTable> parse(const std::string& text, an::CsvError& err) {
  std::istringstream in(text);
  return an::read_csv(in, err);
}

}  // namespace

TEST_CASE("csv columns are found by name in any order, comments and CRLF are skipped",
          "[analysis][csv]") {
  an::CsvError err;
  const auto t = parse(
      "# session\r\nbuttons, vy ,t_s,vx\r\n\r\n1,0.5,0.000,-0.25\r\n1,0.6,0.004,-0.2\r\n", err);
  REQUIRE(t);
  CHECK(t->rows() == 2u);
  CHECK(t->header_line() == 2u);
  CHECK(t->line(0) == 4u);
  CHECK(t->line(1) == 5u);
  REQUIRE(t->column("vy"));
  CHECK(*t->column("vy") == 1u);
  CHECK_FALSE(t->column("VY"));
  std::vector<double> vx;
  REQUIRE(an::numeric_column(*t, "vx", vx, err));
  CHECK(vx == std::vector<double>{-0.25, -0.2});
  std::vector<double> ts;
  REQUIRE(an::numeric_column(*t, "t_s", ts, err));
  CHECK(an::check_strictly_increasing(*t, ts, "t_s", err));
}

TEST_CASE("csv errors name the offending line", "[analysis][csv]") {
  an::CsvError err;
  SECTION("empty input") {
    CHECK_FALSE(parse("", err));
    CHECK(err.to_string().find("empty") != std::string::npos);
  }
  SECTION("wrong field count") {
    CHECK_FALSE(parse("t_s,vx,vy\n0,1,2\n0.1,1\n", err));
    CHECK(err.line == 3u);
    CHECK(err.to_string().rfind("line 3:", 0) == 0);
  }
  SECTION("duplicate header") {
    CHECK_FALSE(parse("t_s,vx,vx\n", err));
    CHECK(err.line == 1u);
  }
  SECTION("missing column") {
    const auto t = parse("t_s,vx\n0,1\n", err);
    REQUIRE(t);
    std::vector<double> v;
    CHECK_FALSE(an::numeric_column(*t, "vy", v, err));
    CHECK(err.message.find("'vy'") != std::string::npos);
  }
  SECTION("non-numeric, NaN and Inf fields") {
    for (const char* bad : {"abc", "nan", "inf", "-Inf", "1.0x", ""}) {
      const auto t = parse(std::string("t_s,vx\n0,1\n0.1,") + bad + "\n", err);
      REQUIRE(t);
      std::vector<double> v;
      INFO("field '" << bad << "'");
      CHECK_FALSE(an::numeric_column(*t, "vx", v, err));
      CHECK(err.line == 3u);
    }
  }
  SECTION("time not increasing") {
    const auto t = parse("t_s\n0\n0.1\n0.1\n", err);
    REQUIRE(t);
    std::vector<double> v;
    REQUIRE(an::numeric_column(*t, "t_s", v, err));
    CHECK_FALSE(an::check_strictly_increasing(*t, v, "t_s", err));
    CHECK(err.line == 4u);
  }
}

TEST_CASE("parse_double accepts plain decimals and rejects the rest", "[analysis][csv]") {
  double v = 0.0;
  CHECK(an::parse_double("1e-3", v));
  CHECK(v == 1e-3);
  CHECK(an::parse_double(" +2.5 ", v));
  CHECK(v == 2.5);
  CHECK_FALSE(an::parse_double("1e999", v));
  CHECK_FALSE(an::parse_double("0x10", v));
  CHECK_FALSE(an::parse_double("1,5", v));
}
