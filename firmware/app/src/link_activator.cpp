#include "app/link_activator.hpp"

namespace cr10::app {

LinkActivator::LinkActivator(hal::RobotLink& link, std::FILE* notices)
    : link_(link), notices_(notices) {
  error_.reserve(256);
  thread_ = std::thread([this] { run(); });
}

LinkActivator::~LinkActivator() {
  quit_.store(true, std::memory_order_release);
  // Wake the thread whether it waits for a request or not: quit_ is checked after every wake.
  requested_.fetch_add(1, std::memory_order_acq_rel);
  requested_.notify_one();
  if (thread_.joinable()) {
    thread_.join();
  }
}

void LinkActivator::request() noexcept {
  const std::uint32_t req = requested_.load(std::memory_order_acquire);
  if (done_.load(std::memory_order_acquire) != req || taken_ != req) {
    return;  // one runs, or its result was not taken yet: the same request
  }
  requested_.store(req + 1, std::memory_order_release);
  requested_.notify_one();  // a futex wake: does not block
}

LinkActivator::Result LinkActivator::poll() noexcept {
  const std::uint32_t req = requested_.load(std::memory_order_acquire);
  const std::uint32_t done = done_.load(std::memory_order_acquire);
  if (done != req) {
    return Result::kBusy;
  }
  if (taken_ == done) {
    return Result::kIdle;
  }
  taken_ = done;
  return ok_.load(std::memory_order_acquire) ? Result::kSucceeded : Result::kFailed;
}

void LinkActivator::run() {
  std::uint32_t served = 0;
  for (;;) {
    requested_.wait(served, std::memory_order_acquire);
    if (quit_.load(std::memory_order_acquire)) {
      return;
    }
    const std::uint32_t req = requested_.load(std::memory_order_acquire);
    std::string error;
    const bool ok = link_.activate(error);
    if (notices_ != nullptr) {
      if (ok) {
        std::fprintf(notices_,
                     "cr10-teleop: robot link %s active again; press the deadman to arm\n",
                     link_.name());
      } else {
        std::fprintf(notices_,
                     "cr10-teleop: re-activation of robot link %s failed: %s; release and press "
                     "the deadman to try again\n",
                     link_.name(), error.c_str());
      }
    }
    error_ = error;
    ok_.store(ok, std::memory_order_release);
    served = req;
    done_.store(req, std::memory_order_release);
  }
}

}  // namespace cr10::app
