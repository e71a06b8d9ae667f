#pragma once
// activate_and_wait(): the blocking form of RobotLink::request_activation(), for the main
// thread before the tick loop starts (the first activation of a run, tools, tests). During a
// run the control core requests activations from its tick and follows them through read(): it
// never waits.
#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "hal/robot_link.hpp"

namespace cr10::hal {

//! Requests an activation and waits until it ends (looking every millisecond; a lockstep link
//! has finished when the request returns). True when the link is active. False with `error`
//! set to the link's message when it failed, or to "cancelled" as soon as `*cancel` is true
//! (the activation itself then runs to its end; deactivate() waits for it). The wait is bounded
//! by the link's own activation timeouts. Main thread; allocates.
[[nodiscard]] inline bool activate_and_wait(RobotLink& link, std::string& error,
                                            const std::atomic<bool>* cancel = nullptr) {
  link.request_activation();
  for (;;) {
    const LinkActivation a = link.activation();
    if (a == LinkActivation::kActive) {
      error.clear();
      return true;
    }
    if (a != LinkActivation::kActivating) {
      error = link.last_error();
      if (error.empty()) {
        error = std::string("activation ") + to_string(a);
      }
      return false;
    }
    if (cancel != nullptr && cancel->load(std::memory_order_acquire)) {
      error = "cancelled";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace cr10::hal
