#pragma once
// SimTcpObserver: the measured TCP of a SimRobotLink's plant (sensor noise included), through the
// model's forward kinematics.
#include "control/cr10_model.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "hal_host/tcp_observer.hpp"

namespace cr10::hal {

//! TcpObserver over the simulated CR10. Holds a reference to `link` (it must outlive this
//! object) and a copy of the model. Real-time safety: tcp_xy() is one forward kinematics
//! evaluation with fixed-size Eigen types: no allocation, no exception.
class SimTcpObserver final : public TcpObserver {
 public:
  SimTcpObserver(const SimRobotLink& link, const control::Cr10Model& model);

  //! The plant's measured joint positions (as its last step() sampled them) through
  //! control::tcp_pose(). Always true; false only if the result is not finite.
  [[nodiscard]] bool tcp_xy(std::int64_t now_ns, double& x_m, double& y_m) const noexcept override;

 private:
  const SimRobotLink& link_;
  control::Cr10Model model_;
};

}  // namespace cr10::hal
