#include "hal_linux/link_runtime.hpp"

#include <pthread.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace cr10::hal {
namespace {

void copy_text(char (&dst)[LinkRuntime::kTextCapacity], std::string_view src) noexcept {
  const std::size_t n = std::min(src.size(), LinkRuntime::kTextCapacity - 1);
  if (n > 0) {
    std::memcpy(dst, src.data(), n);  // an empty view may have a null data()
  }
  dst[n] = '\0';
}

LinkFault cause_of(std::uint64_t word) noexcept {
  return static_cast<LinkFault>(word & 0xFFU);
}

}  // namespace

LinkRuntime::LinkRuntime(Describe describe) : describe_(std::move(describe)) {}

LinkRuntime::~LinkRuntime() {
  stop_io();
}

bool LinkRuntime::check_first_init(std::string& error) const {
  if (started()) {
    error = "init() called twice";
    return false;
  }
  return true;
}

void LinkRuntime::start_io(std::function<void()> body) {
  running_.store(true, std::memory_order_release);
  io_ = std::thread(std::move(body));
}

void LinkRuntime::stop_io() noexcept {
  disarm();
  if (act_.joinable()) {
    act_quit_.store(true, std::memory_order_release);
    // Wake the thread whether it waits for a request or not: act_quit_ is checked after every
    // wake, and an activation in progress ends first (its own timeouts).
    act_requested_.fetch_add(1, std::memory_order_acq_rel);
    act_requested_.notify_one();
    act_.join();
  }
  running_.store(false, std::memory_order_release);
  if (io_.joinable()) {
    io_.join();
  }
  if (activation_.load(std::memory_order_acquire) == LinkActivation::kActivating) {
    activation_.store(LinkActivation::kFailed, std::memory_order_release);
  }
}

void LinkRuntime::start_activation_thread(std::function<bool()> body) {
  act_body_ = std::move(body);
  act_quit_.store(false, std::memory_order_release);
  // The requests counted before the thread exists are not its own: a request made before the
  // thread first runs must still wake it.
  const std::uint32_t before = act_requested_.load(std::memory_order_acquire);
  act_ = std::thread([this, before] {
    (void)::pthread_setname_np(::pthread_self(), kActivationThreadName);  // before any allocation
    std::uint32_t served = before;
    for (;;) {
      act_requested_.wait(served, std::memory_order_acquire);
      if (act_quit_.load(std::memory_order_acquire)) {
        return;
      }
      served = act_requested_.load(std::memory_order_acquire);
      const bool ok = act_body_();
      // The body published its text and, on success, cleared the fault and armed first.
      activation_.store(ok ? LinkActivation::kActive : LinkActivation::kFailed,
                        std::memory_order_release);
      act_done_.store(served, std::memory_order_release);
      act_done_.notify_all();
    }
  });
}

// SAFETY-CRITICAL: a request is taken by the activation thread exactly once, and its result is
// visible only after the body has finished (cleared the fault and armed, or set its text): a
// reader of activation() never sees kActive for an activation that has not succeeded.
void LinkRuntime::request_activation() noexcept {
  if (!act_.joinable() || act_quit_.load(std::memory_order_acquire)) {
    activation_.store(LinkActivation::kFailed, std::memory_order_release);
    return;
  }
  if (activation_.load(std::memory_order_acquire) == LinkActivation::kActivating) {
    return;  // one runs (or was just requested): the same request
  }
  activation_.store(LinkActivation::kActivating, std::memory_order_release);
  act_requested_.fetch_add(1, std::memory_order_acq_rel);
  act_requested_.notify_one();  // a futex wake: does not block
}

void LinkRuntime::wait_activation() noexcept {
  if (!act_.joinable()) {
    return;
  }
  for (;;) {
    const std::uint32_t done = act_done_.load(std::memory_order_acquire);
    if (done == act_requested_.load(std::memory_order_acquire)) {
      return;
    }
    act_done_.wait(done, std::memory_order_acquire);
  }
}

// SAFETY-CRITICAL: the latch. A cause is claimed by one CAS on word_ from 0, so the first cause
// wins and a later one never overwrites it. A cause with a text is claimed under mu_ and its text
// written before mu_ is released; every reader of a text takes mu_. So a reader that saw the
// cause (fault(), lock-free) and then asks for its text (read_error(), under mu_) cannot get the
// lock before the text is in, and a word without the text flag is always described from itself.
bool LinkRuntime::latch_locked(LinkFault cause) noexcept {
  disarm();
  std::uint64_t none = 0;
  const std::uint64_t word = static_cast<std::uint64_t>(cause) | kHasText;
  if (!word_.compare_exchange_strong(none, word, std::memory_order_acq_rel)) {
    return false;
  }
  faults_latched_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool LinkRuntime::latch(LinkFault cause, std::string_view text) noexcept {
  const std::lock_guard<std::mutex> lock(mu_);
  if (!latch_locked(cause)) {
    return false;
  }
  copy_text(text_, text);
  return true;
}

bool LinkRuntime::latchf(LinkFault cause, const char* fmt, ...) noexcept {
  const std::lock_guard<std::mutex> lock(mu_);
  if (!latch_locked(cause)) {
    return false;
  }
  std::va_list args;
  va_start(args, fmt);
  std::vsnprintf(text_, sizeof(text_), fmt, args);
  va_end(args);
  return true;
}

bool LinkRuntime::latch_now(LinkFault cause, std::uint32_t detail) noexcept {
  disarm();
  std::uint64_t none = 0;
  const std::uint64_t word =
      static_cast<std::uint64_t>(cause) | (static_cast<std::uint64_t>(detail) << 32);
  if (!word_.compare_exchange_strong(none, word, std::memory_order_acq_rel)) {
    return false;
  }
  faults_latched_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void LinkRuntime::clear_fault() noexcept {
  const std::lock_guard<std::mutex> lock(mu_);
  word_.store(0, std::memory_order_release);
  text_[0] = '\0';
}

LinkFault LinkRuntime::fault() const noexcept {
  return cause_of(word_.load(std::memory_order_acquire));
}

std::uint32_t LinkRuntime::fault_detail() const noexcept {
  return static_cast<std::uint32_t>(word_.load(std::memory_order_acquire) >> 32);
}

void LinkRuntime::set_diag(std::string_view text) noexcept {
  const std::lock_guard<std::mutex> lock(mu_);
  copy_text(diag_, text);
}

void LinkRuntime::set_diagf(const char* fmt, ...) noexcept {
  const std::lock_guard<std::mutex> lock(mu_);
  std::va_list args;
  va_start(args, fmt);
  std::vsnprintf(diag_, sizeof(diag_), fmt, args);
  va_end(args);
}

std::string LinkRuntime::describe_word(std::uint64_t word) const {
  const LinkFault cause = cause_of(word);
  const auto detail = static_cast<std::uint32_t>(word >> 32);
  std::string text = describe_ ? describe_(cause, detail) : std::string();
  return text.empty() ? std::string(describe(cause)) : text;
}

LinkFault LinkRuntime::read_error(std::string& text) const {
  std::uint64_t word = 0;
  std::string diag;
  {
    const std::lock_guard<std::mutex> lock(mu_);
    word = word_.load(std::memory_order_acquire);
    diag = diag_;
    if ((word & kHasText) != 0U) {
      text = text_;
    }
  }
  const LinkFault cause = cause_of(word);
  if (cause == LinkFault::kNone) {
    text = std::move(diag);
    return cause;
  }
  if ((word & kHasText) == 0U) {
    // Described from the word alone: no lock needed, and no text of another cause can apply.
    text = describe_word(word);
  }
  if (!diag.empty()) {
    text += "; ";
    text += diag;
  }
  return cause;
}

std::string LinkRuntime::last_error() const {
  std::string text;
  (void)read_error(text);
  return text;
}

DeviceStatus LinkRuntime::status_for(LinkFault f) const noexcept {
  if (f == LinkFault::kNone) {
    return DeviceStatus::kOk;
  }
  return link_down(f) || !transport_up() ? DeviceStatus::kDisconnected : DeviceStatus::kFault;
}

DeviceStatus LinkRuntime::feedback_status(RobotFeedback& out, bool ready, bool alarm) noexcept {
  report_sent(out);
  out.activation = activation();
  const LinkFault f = fault();
  out.link_fault = f;
  if (f != LinkFault::kNone) {
    return status_for(f);
  }
  if (out.sequence == 0) {
    return DeviceStatus::kNoData;
  }
  if (!ready) {
    return alarm ? DeviceStatus::kFault : DeviceStatus::kNotReady;
  }
  return DeviceStatus::kOk;
}

DeviceStatus LinkRuntime::command_status() const noexcept {
  const LinkFault f = fault();
  if (f != LinkFault::kNone) {
    return status_for(f);
  }
  return armed() ? DeviceStatus::kOk : DeviceStatus::kNotReady;
}

void LinkRuntime::publish_sent(std::uint64_t sequence, std::int64_t sent_ns) noexcept {
  const std::uint64_t count = sent_count_.load(std::memory_order_relaxed) + 1;
  sent_count_.store(count, std::memory_order_relaxed);
  sent_.publish(SentStamp{sequence, sent_ns, count});
}

void LinkRuntime::report_sent(RobotFeedback& out) noexcept {
  SentStamp s;
  (void)sent_.read(s);  // a publish that raced every attempt: the previous stamp
  out.sent_sequence = s.sequence;
  out.sent_time_ns = s.time_ns;
  out.sent_count = s.count;
}

}  // namespace cr10::hal
