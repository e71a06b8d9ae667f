# Unit tests of platform.
cr10_test(test_platform
  SOURCES test_clock_timer.cpp test_perf_counter.cpp test_spsc_seqlock.cpp test_realtime.cpp
  LIBS platform alloc_counter Threads::Threads)
