cmake_minimum_required(VERSION 3.25)
project(cr10_teleop VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Deterministic humanized teleoperation controller for the Dobot CR10")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CR10_BUILD_TESTS "Build the Catch2 test suites" ON)
option(CR10_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CR10_FUZZ "Build the libFuzzer harnesses (needs clang)" OFF)

include(cmake/warnings.cmake)

if(CR10_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBEVDEV REQUIRED IMPORTED_TARGET libevdev)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)

# Where data and configuration live in the source tree; tools use these as defaults.
set(CR10_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(control)
add_subdirectory(platform)
add_subdirectory(hal)
add_subdirectory(firmware)
add_subdirectory(tools)

# Installation rules and the Debian package (after every program is defined).
include(cmake/packaging.cmake)

if(CR10_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2.13 REQUIRED)
  include(Catch)
  add_subdirectory(tests)
endif()
