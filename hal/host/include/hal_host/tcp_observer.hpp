#pragma once
// TcpObserver: what a simulated operator sees of the robot, the measured TCP position in the
// motion plane. Host-HAL only: it closes a simulated operator's loop on the simulated plant, so
// the control core never sees it (the core sees nothing but hal::Joystick).
#include <cstdint>

namespace cr10::hal {

//! Contract of a TCP position source for simulated operators.
//!
//! Threads: the tick thread only (a simulated joystick calls it from its read()).
//! Real-time safety: non-blocking, no allocation, no exception.
class TcpObserver {
 public:
  virtual ~TcpObserver() = default;

  //! The latest measured TCP position in base_link as of `now_ns` [ns] (monotonic): x_m, y_m
  //! [m]. The sample may be up to one tick older than now_ns (the link is read after the
  //! joystick in a tick). Returns false, leaving x_m and y_m unchanged, when there is none.
  [[nodiscard]] virtual bool tcp_xy(std::int64_t now_ns, double& x_m,
                                    double& y_m) const noexcept = 0;
};

}  // namespace cr10::hal
