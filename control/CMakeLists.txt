# control: pure math. Links Eigen and nothing else.
add_library(control STATIC
  src/shaping.cpp
  src/path_shaping.cpp
  src/kinematics.cpp
  src/ik.cpp
  src/limits.cpp
  src/dynamics.cpp
  src/cr10_model.cpp
)
target_include_directories(control PUBLIC include)
target_link_libraries(control PUBLIC Eigen3::Eigen)
cr10_set_warnings(control)

# control_q16: the shaper in Q16.16 on Debian's libfixmath-dev (static library and headers, no
# pkg-config or CMake file; tools/bootstrap.sh installs it, :arm64 too). A library of its own, so
# that control itself keeps linking Eigen only.
find_path(LIBFIXMATH_INCLUDE_DIR fix16.h PATH_SUFFIXES libfixmath REQUIRED)
find_library(LIBFIXMATH_LIBRARY NAMES libfixmath liblibfixmath.a REQUIRED)
add_library(control_q16 STATIC src/shaping_q16.cpp)
target_include_directories(control_q16 SYSTEM PRIVATE ${LIBFIXMATH_INCLUDE_DIR})
target_link_libraries(control_q16 PUBLIC control PRIVATE ${LIBFIXMATH_LIBRARY})
cr10_set_warnings(control_q16)
