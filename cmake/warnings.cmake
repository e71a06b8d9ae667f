# Strict warning set, treated as errors, for every target of the project.
# Third-party headers (Eigen, Catch2, yaml-cpp, CLI11) come in as SYSTEM and are not checked.
function(cr10_set_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Werror
    -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wconversion -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough -Wnull-dereference
    -Wmisleading-indentation -Wduplicated-cond -Wlogical-op)
endfunction()
