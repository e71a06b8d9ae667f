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
