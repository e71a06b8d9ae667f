# Timing tests: hidden behind [.timing] / [.bench], run by tag on the target.
cr10_test(test_platform_timing
  SOURCES test_platform_timing.cpp
  LIBS platform Threads::Threads)

# Compute benchmarks of the tick, per stage and whole, with same-run baselines:
#   test_bench "[.bench]"   (docs/performance.md)
cr10_test(test_bench
  SOURCES test_bench.cpp
  LIBS firmware_core firmware_config hal_host control platform)
