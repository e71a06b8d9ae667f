#include "hal_host/sim_tcp_observer.hpp"

#include <cmath>

#include "control/kinematics.hpp"

namespace cr10::hal {

SimTcpObserver::SimTcpObserver(const SimRobotLink& link, const control::Cr10Model& model)
    : link_(link), model_(model) {
  if (!model_.prepared()) {
    model_.prepare();
  }
}

bool SimTcpObserver::tcp_xy(std::int64_t now_ns, double& x_m, double& y_m) const noexcept {
  const RobotFeedback fb = link_.plant().measured(now_ns);
  control::Vec6 q;
  for (int i = 0; i < control::kJoints; ++i) {
    q[i] = fb.q_rad[static_cast<std::size_t>(i)];
  }
  const control::Vec3 p = control::tcp_pose(model_, q).translation();
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
    return false;
  }
  x_m = p.x();
  y_m = p.y();
  return true;
}

}  // namespace cr10::hal
