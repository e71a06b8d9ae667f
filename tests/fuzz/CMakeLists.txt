# libFuzzer harnesses of every parser of the product, one per input format (tests/README.md).
# Built only with -DCR10_FUZZ=ON and clang; tools/run-fuzzers.sh configures, builds and runs them
# all for a bounded time on copies of their seed corpora (tests/fuzz/corpus/<harness>/):
#   tools/run-fuzzers.sh 30
# By hand (the corpus copied first, since libFuzzer adds the inputs it finds to it):
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCR10_FUZZ=ON -DCR10_SANITIZE=ON
#   cmake --build build-fuzz --target cr10_fuzzers
#   cp -r tests/fuzz/corpus/fuzz_frame_parser /tmp/corpus
#   build-fuzz/bin/fuzz_frame_parser -max_total_time=300 -timeout=5 /tmp/corpus
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CR10_FUZZ=ON needs clang (CC=clang-14 CXX=clang++-14)")
endif()

# The sources a harness parses with are compiled into it, so that they carry the fuzzer's
# coverage instrumentation (the libraries themselves are built without it). Libraries a harness
# only needs at the edges (control, firmware_core, yaml-cpp) are linked as they are.
set(CR10_FUZZ_DOBOT_SOURCES
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_command.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_reply.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_request.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_frame.cpp
)
set(CR10_FUZZ_CODEC_INCLUDES ${CR10_SOURCE_DIR}/hal/codec/include ${CR10_SOURCE_DIR}/hal/include)

# cr10_fuzz(<name> SOURCES ... INCLUDES ... LIBS ...): harness <name>.cpp plus the sources under
# test, with ASan, UBSan and libFuzzer.
add_custom_target(cr10_fuzzers)
function(cr10_fuzz name)
  cmake_parse_arguments(F "" "" "SOURCES;INCLUDES;LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR} ${F_INCLUDES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_compile_definitions(${name} PRIVATE CR10_SOURCE_DIR="${CR10_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE -g -fsanitize=fuzzer,address,undefined
                                         -fno-sanitize-recover=all)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  cr10_set_warnings(${name})
  target_compile_options(${name} PRIVATE ${CR10_FUZZ_CLANG_WARNINGS})
  add_dependencies(cr10_fuzzers ${name})
endfunction()

# Clang builds here what GCC builds everywhere else: the GCC-only warning names of the shared set
# are unknown to it, and its -Wdouble-promotion also flags float -> double in calls, which GCC
# does not; both stay warnings so the fuzz build does not fail on them. Applied to every library
# of the project, so a new dependency of a linked library needs no change here.
set(CR10_FUZZ_CLANG_WARNINGS -Wno-unknown-warning-option -Wno-error=double-promotion)
function(cr10_fuzz_relax_warnings dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "STATIC_LIBRARY" OR type STREQUAL "OBJECT_LIBRARY")
      target_compile_options(${t} PRIVATE ${CR10_FUZZ_CLANG_WARNINGS})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(d IN LISTS subdirs)
    cr10_fuzz_relax_warnings(${d})
  endforeach()
endfunction()
cr10_fuzz_relax_warnings(${CR10_SOURCE_DIR})

cr10_fuzz(fuzz_frame_parser SOURCES ${CR10_FUZZ_DOBOT_SOURCES} INCLUDES ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_reply_parser SOURCES ${CR10_FUZZ_DOBOT_SOURCES} INCLUDES ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_canopen
  SOURCES ${CR10_SOURCE_DIR}/hal/codec/src/canopen.cpp ${CR10_SOURCE_DIR}/hal/codec/src/canopen_config.cpp
  INCLUDES ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_gamepad_decoder
  SOURCES ${CR10_SOURCE_DIR}/hal/codec/src/gamepad_decoder.cpp
  INCLUDES ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_evemu_parser
  SOURCES ${CR10_SOURCE_DIR}/hal/host/src/evemu_joystick.cpp
          ${CR10_SOURCE_DIR}/hal/codec/src/gamepad_decoder.cpp
  INCLUDES ${CR10_SOURCE_DIR}/hal/host/include ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_session_csv
  SOURCES ${CR10_SOURCE_DIR}/hal/host/src/replay_joystick.cpp
  INCLUDES ${CR10_SOURCE_DIR}/hal/host/include ${CR10_FUZZ_CODEC_INCLUDES})
cr10_fuzz(fuzz_tracing_session
  SOURCES ${CR10_SOURCE_DIR}/tools/analysis/src/tracing_session.cpp
          ${CR10_SOURCE_DIR}/control/estimation/src/savitzky_golay.cpp
          ${CR10_SOURCE_DIR}/tools/analysis/src/reference_inputs.cpp
          ${CR10_SOURCE_DIR}/hal/host/src/replay_joystick.cpp
  INCLUDES ${CR10_SOURCE_DIR}/tools/analysis/include ${CR10_SOURCE_DIR}/hal/host/include
           ${CR10_SOURCE_DIR}/control/estimation/include ${CR10_FUZZ_CODEC_INCLUDES}
  LIBS control Eigen3::Eigen)
cr10_fuzz(fuzz_run_log
  SOURCES ${CR10_SOURCE_DIR}/tools/analysis/src/run_log.cpp
          ${CR10_SOURCE_DIR}/tools/analysis/src/csv.cpp
  INCLUDES ${CR10_SOURCE_DIR}/tools/analysis/include)
# The configuration loaders are instrumented; yaml-cpp is the system library.
cr10_fuzz(fuzz_yaml_config
  SOURCES ${CR10_SOURCE_DIR}/firmware/config/src/yaml_reader.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/model_config.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/teleop_config.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/gamepad_config.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/can_config.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/dobot_config.cpp
          ${CR10_SOURCE_DIR}/firmware/config/src/parameters.cpp
          ${CR10_SOURCE_DIR}/hal/codec/src/dobot_config.cpp
  INCLUDES ${CR10_SOURCE_DIR}/firmware/config/include
  LIBS yaml-cpp control firmware_core hal_codec)
