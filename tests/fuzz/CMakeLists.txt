# libFuzzer harnesses of the Dobot codec. Built only with -DCR10_FUZZ=ON and clang:
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCR10_FUZZ=ON -DCR10_BUILD_TESTS=ON
#   cmake --build build-fuzz --target fuzz_frame_parser fuzz_reply_parser
#   build-fuzz/bin/fuzz_frame_parser -max_total_time=300
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CR10_FUZZ=ON needs clang (CC=clang-14 CXX=clang++-14)")
endif()

# The codec sources are compiled into each harness so that they carry the fuzzer's coverage
# instrumentation (the hal_codec library itself is built without it).
set(CR10_FUZZ_CODEC_SOURCES
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_command.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_reply.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_request.cpp
  ${CR10_SOURCE_DIR}/hal/codec/src/dobot_frame.cpp
)

function(cr10_fuzz name)
  add_executable(${name} ${name}.cpp ${CR10_FUZZ_CODEC_SOURCES})
  target_include_directories(${name} PRIVATE ${CR10_SOURCE_DIR}/hal/codec/include
                                             ${CR10_SOURCE_DIR}/hal/include)
  target_compile_options(${name} PRIVATE -g -fsanitize=fuzzer,address,undefined
                                         -fno-sanitize-recover=all)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  cr10_set_warnings(${name})
  # GCC-only warning names in the shared set are unknown to clang.
  target_compile_options(${name} PRIVATE -Wno-unknown-warning-option)
endfunction()

cr10_fuzz(fuzz_frame_parser)
cr10_fuzz(fuzz_reply_parser)
