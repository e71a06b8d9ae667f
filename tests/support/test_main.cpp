// The project's Catch2 v2 main. Debian's prebuilt Catch2WithMain lacks BENCHMARK support, so the
// suites link this object instead. Benchmarks and timing checks are tagged hidden ([.bench],
// [.timing]) and run only when named, e.g. `test_bench "[.bench]"`.
//
// A test spec that matches no test case is an error (exit code 2), never a pass: CTest runs each
// TEST_CASE by its name, and a name it cannot pass through whole (CMake splits a list at ';') or
// a mistyped name would otherwise "pass" without running anything.
#define CATCH_CONFIG_RUNNER
#define CATCH_CONFIG_ENABLE_BENCHMARKING
#include <catch2/catch.hpp>

int main(int argc, char* argv[]) {
  Catch::Session session;
  if (const int rc = session.applyCommandLine(argc, argv); rc != 0) {
    return rc;
  }
  Catch::ConfigData& config = session.configData();
  config.warnings =
      static_cast<Catch::WarnAbout::What>(config.warnings | Catch::WarnAbout::NoTests);
  return session.run();
}
