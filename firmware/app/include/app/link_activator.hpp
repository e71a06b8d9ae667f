#pragma once
// LinkActivator: re-activates a robot link on a thread of its own, so that the tick keeps its
// period while activate() waits on the network (connect timeouts, EnableRobot() and the wait for
// the enabled state: seconds on a Dobot controller) or on drives (the CANopen bring-up).
//
// The tick thread only requests and polls (wait-free, no allocation, no lock); the activation
// thread calls the blocking RobotLink::activate() and publishes its result through atomics.
// While it runs the core keeps ticking in FAULT, so it sends nothing but a hold, and the link
// refuses that until it is armed again. One activation at a time; a request while one runs is
// the same request.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

#include "hal/robot_link.hpp"

namespace cr10::app {

class LinkActivator {
 public:
  enum class Result : std::uint8_t {
    kIdle,       //!< nothing requested since the last result was taken
    kBusy,       //!< an activation runs
    kSucceeded,  //!< the last activation succeeded (reported once)
    kFailed,     //!< the last activation failed (reported once; see error())
  };

  //! Starts the activation thread (allocates: call at init). `notices` (may be nullptr) gets one
  //! line per activation result, written by the activation thread, never by the tick.
  LinkActivator(hal::RobotLink& link, std::FILE* notices);
  //! Waits for an activation in progress (bounded by the link's own timeouts), then joins.
  ~LinkActivator();
  LinkActivator(const LinkActivator&) = delete;
  LinkActivator& operator=(const LinkActivator&) = delete;

  //! Starts one activation unless one runs already. Tick thread; wait-free, no allocation.
  void request() noexcept;
  //! The state of the last request. kSucceeded and kFailed are returned once, then kIdle.
  //! Tick thread; wait-free, no allocation.
  [[nodiscard]] Result poll() noexcept;
  //! Activations started and finished so far (for tests and the summary).
  [[nodiscard]] std::uint32_t started() const noexcept {
    return requested_.load(std::memory_order_acquire);
  }
  //! Text of the last failed activation. Valid after poll() returned kFailed and before the next
  //! request(); read it only from the thread that polls.
  [[nodiscard]] const std::string& last_error() const noexcept { return error_; }

 private:
  void run();

  hal::RobotLink& link_;
  std::FILE* notices_;
  std::atomic<std::uint32_t> requested_{0};  //!< activations requested (tick thread writes)
  std::atomic<std::uint32_t> done_{0};       //!< activations finished (activation thread writes)
  std::atomic<bool> ok_{false};              //!< result of activation number done_
  std::atomic<bool> quit_{false};
  std::uint32_t taken_ = 0;  //!< results already returned by poll() (tick thread only)
  std::string error_;        //!< written by the activation thread before done_ is published
  std::thread thread_;
};

}  // namespace cr10::app
