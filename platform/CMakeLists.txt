# platform: OS services for the tick. Links libc and pthread only.
add_library(platform STATIC
  src/clock.cpp
  src/realtime.cpp
  src/periodic_timer.cpp
  src/perf_counter.cpp
)
target_include_directories(platform PUBLIC include)
target_link_libraries(platform PRIVATE Threads::Threads)
cr10_set_warnings(platform)
