# Test support: the project's own Catch2 main (with BENCHMARK enabled) and the allocation counter.
add_library(test_main OBJECT support/test_main.cpp)
target_link_libraries(test_main PUBLIC Catch2::Catch2)

add_library(alloc_counter STATIC support/alloc_counter.cpp)
target_include_directories(alloc_counter PUBLIC support)
# Wrap the C allocator too, so Eigen's aligned malloc and any malloc in the tick are counted.
target_link_options(alloc_counter INTERFACE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)

# Builds that run the same code about ten to a hundred times slower (sanitizers, Debug) define
# CR10_SLOW_BUILD=1; property tests then draw a tenth of their cases (the optimized build runs them
# all), so the sanitizer step of CI checks the same properties in minutes, not quarter-hours.
if(CR10_SANITIZE OR CMAKE_BUILD_TYPE STREQUAL "Debug")
  set(CR10_SLOW_BUILD 1)
else()
  set(CR10_SLOW_BUILD 0)
endif()

# cr10_test(<name> SOURCES ... LIBS ...): one Catch2 executable, each TEST_CASE a CTest test.
# Tests tagged [.] (timing, benchmarks) are hidden and not registered.
function(cr10_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:test_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${T_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support)
  target_compile_definitions(${name} PRIVATE CR10_SOURCE_DIR="${CR10_SOURCE_DIR}"
                             CATCH_CONFIG_ENABLE_BENCHMARKING
                             CR10_SLOW_BUILD=${CR10_SLOW_BUILD})
  cr10_set_warnings(${name})
  catch_discover_tests(${name} TEST_PREFIX "${name}:" DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(unit)
add_subdirectory(functional)
add_subdirectory(timing)

if(CR10_FUZZ)
  add_subdirectory(fuzz)
endif()
