# Timing tests: hidden behind [.timing] / [.bench], run by tag on the target.
cr10_test(test_platform_timing
  SOURCES test_platform_timing.cpp
  LIBS platform Threads::Threads)
