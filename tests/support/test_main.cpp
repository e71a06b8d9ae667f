// The project's Catch2 v2 main. Debian's prebuilt Catch2WithMain lacks BENCHMARK support, so the
// suites link this object instead. Benchmarks and timing checks are tagged hidden ([.bench],
// [.timing]) and run only when named, e.g. `test_bench "[.bench]"`.
#define CATCH_CONFIG_RUNNER
#define CATCH_CONFIG_ENABLE_BENCHMARKING
#include <catch2/catch.hpp>

int main(int argc, char* argv[]) {
  return Catch::Session().run(argc, argv);
}
