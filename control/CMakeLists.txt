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
add_library(control_q16 STATIC src/q16.cpp src/shaping_q16.cpp src/path_shaping_q16.cpp)
target_include_directories(control_q16 SYSTEM PRIVATE ${LIBFIXMATH_INCLUDE_DIR})
target_link_libraries(control_q16 PUBLIC control PRIVATE ${LIBFIXMATH_LIBRARY})
cr10_set_warnings(control_q16)

# estimation: the offline estimators of the project's figures (beta of a path, Savitzky-Golay
# differentiation, the motion window, percentiles). Eigen only, like control, but offline code:
# it allocates and may throw std::bad_alloc, so firmware_core does not link it; the run summary
# (firmware_app) and the analysis tools share it, so a program and the analysis of its log agree.
add_library(estimation STATIC
  estimation/src/beta.cpp
  estimation/src/savitzky_golay.cpp
  estimation/src/motion_window.cpp
  estimation/src/percentile.cpp
)
target_include_directories(estimation PUBLIC estimation/include)
target_link_libraries(estimation PUBLIC Eigen3::Eigen)
cr10_set_warnings(estimation)
