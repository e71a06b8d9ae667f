# Timing tests: hidden behind [.timing] / [.bench], run by tag on the target.
cr10_test(test_platform_timing
  SOURCES test_platform_timing.cpp
  LIBS platform Threads::Threads)

# Compute benchmarks of the tick, per stage and whole, with same-run baselines:
#   test_bench "[.bench]"   (docs/performance.md)
cr10_test(test_bench
  SOURCES test_bench.cpp
  LIBS firmware_core firmware_config hal_host control platform)

# Instruction counts of one shaper step, double / float / Q16.16 (docs/performance.md section 5):
#   shaper-bench double|float|q16 N   under callgrind, or qemu-aarch64's exec log. Not a test.
add_executable(shaper-bench shaper_bench.cpp)
target_link_libraries(shaper-bench PRIVATE control_q16 control)
cr10_set_warnings(shaper-bench)
