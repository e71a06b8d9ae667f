#include "hal_linux/link_runtime.hpp"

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
  running_.store(false, std::memory_order_release);
  if (io_.joinable()) {
    io_.join();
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
