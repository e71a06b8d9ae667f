#pragma once
// LinkRuntime: the skeleton every real robot link shares (DobotTcpLink, CanopenLink), so that
// each backend adds only its protocol (framing, dashboard sequence, NMT/PDO, reconnect policy).
//
// It owns: the fault latch (cause and text latched together, first cause wins until a
// successful activation clears it), the diagnostics text, the armed and transport-up flags, the
// init-twice check, the I/O thread's start/stop/join, the activation state that
// request_activation() starts and read() reports, with the activation thread for a backend whose
// activation blocks (the Dobot dashboard sequence), and the status mapping from the latched
// fault and the feedback to DeviceStatus, and the send stamp: the newest (sequence, send time)
// the sender put out, which read() reports in RobotFeedback. Mailbox<T> is the newest-value slot
// for the feedback snapshot (read wait-free by read()), for the command (written wait-free by
// write()) and for the send stamp.
// An internal header of hal_linux (it includes platform/): the backends' public headers do not
// include it.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include "hal/status.hpp"
#include "hal/types.hpp"
#include "platform/seqlock.hpp"

namespace cr10::hal {

//! Newest-value mailbox: one writer publishes, one reader takes the newest complete value; a
//! value published while the previous one was not taken replaces it (newest wins, never a queue).
//! Torn reads are impossible (platform::Seqlock). No allocation; T trivially copyable.
template <typename T>
class Mailbox {
 public:
  //! Bounded attempts of read(): a writer that publishes this often during one copy makes
  //! read() fall back to the previous value rather than wait.
  static constexpr int kReadAttempts = 4;

  //! Publishes `value`. Writer thread only (one). Wait-free.
  void publish(const T& value) noexcept { slot_.store(value); }

  //! Copies the newest value into `out`. If every attempt raced a write, `out` is the newest
  //! value this reader took before (or T{}): returns false then. Reader thread only (one; it
  //! owns the fallback copy). Wait-free, no allocation.
  bool read(T& out) noexcept {
    for (int i = 0; i < kReadAttempts; ++i) {
      if (slot_.try_load(out)) {
        last_ = out;
        return true;
      }
    }
    out = last_;
    return false;
  }

  //! One attempt to copy the newest value, for a thread other than the reader (activation,
  //! diagnostics). False (out unchanged) if a write raced it.
  [[nodiscard]] bool peek(T& out) const noexcept { return slot_.try_load(out); }

  //! Values published so far (0: none). Any thread.
  [[nodiscard]] std::uint64_t published() const noexcept { return slot_.version(); }

 private:
  platform::Seqlock<T> slot_;
  T last_{};
};

class LinkRuntime {
 public:
  //! Capacity of a latched cause's text and of the diagnostics text [bytes]; longer texts are
  //! cut (no allocation on latching).
  static constexpr std::size_t kTextCapacity = 512;
  //! The text of a cause latched by latch_now() (no message of its own), from the cause and its
  //! backend-defined detail. Called by last_error() only, never on the tick; may allocate.
  //! Unset: describe(cause).
  using Describe = std::function<std::string(LinkFault cause, std::uint32_t detail)>;

  explicit LinkRuntime(Describe describe = {});
  //! Stops the I/O thread if the backend did not (it should: its body uses the backend's state).
  ~LinkRuntime();
  LinkRuntime(const LinkRuntime&) = delete;
  LinkRuntime& operator=(const LinkRuntime&) = delete;

  // ---- Lifecycle. ----

  //! init()'s first check: false with "init() called twice" once started. Main thread.
  [[nodiscard]] bool check_first_init(std::string& error) const;
  //! Marks init() done (true) or undone by shutdown() (false). Main thread.
  void set_started(bool started) noexcept { started_.store(started, std::memory_order_release); }
  [[nodiscard]] bool started() const noexcept { return started_.load(std::memory_order_acquire); }

  //! Starts the I/O thread running `body`, which loops while running(). Main thread; allocates.
  void start_io(std::function<void()> body);
  //! True from start_io() until stop_io(). The I/O thread's loop condition. Any thread.
  [[nodiscard]] bool running() const noexcept { return running_.load(std::memory_order_acquire); }
  //! Disarms, stops the activation thread (after the activation in progress, if any) and the
  //! I/O thread and joins them (within one pass of its loop). Idempotent. Main thread.
  void stop_io() noexcept;

  // ---- Activation: requested without blocking, followed through read(). ----

  //! Where the last requested activation stands. Any thread; wait-free.
  [[nodiscard]] LinkActivation activation() const noexcept {
    return activation_.load(std::memory_order_acquire);
  }
  //! Sets it: the backend's activation machinery (kActivating when it starts one, kActive or
  //! kFailed when it ends, kInactive on deactivate). Publish kActive only after clear_fault()
  //! and arm(), kFailed only after the failure's text (set_diag()). Wait-free.
  void set_activation(LinkActivation a) noexcept {
    activation_.store(a, std::memory_order_release);
  }
  //! The activation thread's name (pthread_setname_np; shown by top -H, gdb, ps -L).
  static constexpr const char* kActivationThreadName = "cr10-activate";
  //! The activation thread, for a backend whose activation blocks on the network: `body` runs
  //! once per request on it and returns whether it succeeded (with its text in set_diag() when
  //! not); it must finish within its own timeouts. Main thread, at init; allocates.
  void start_activation_thread(std::function<bool()> body);
  //! Requests one activation on that thread: kActivating at once, then the body's result.
  //! While one runs, the same request. Without the thread (before init, after shutdown):
  //! kFailed. Tick or main thread (one requester at a time); wait-free, no allocation.
  void request_activation() noexcept;
  //! Waits until no activation runs on the activation thread (deactivate(), shutdown()).
  //! Main thread; blocks for at most the body's own timeouts.
  void wait_activation() noexcept;
  //! Activations finished on the activation thread so far. Any thread.
  [[nodiscard]] std::uint32_t activations_done() const noexcept {
    return act_done_.load(std::memory_order_acquire);
  }

  // ---- Fault latch. First cause wins; cause and text become visible together. ----

  //! Latches `cause` with `text` (copied, cut to kTextCapacity) and disarms. Returns true if
  //! this call latched (no cause was latched). Not the tick (a short lock); no allocation.
  bool latch(LinkFault cause, std::string_view text) noexcept;
  //! As latch(), the text formatted (vsnprintf into the latch's buffer; no allocation).
  __attribute__((format(printf, 3, 4))) bool latchf(LinkFault cause, const char* fmt, ...) noexcept;
  //! Latches `cause` without a message and disarms: last_error() then shows the Describe text
  //! of (cause, detail). Any thread, the tick included: wait-free (one CAS), no allocation.
  bool latch_now(LinkFault cause, std::uint32_t detail = 0) noexcept;
  //! Clears the latched cause and its text: a successful activation. Not the tick.
  void clear_fault() noexcept;
  //! The latched cause. Any thread, wait-free.
  [[nodiscard]] LinkFault fault() const noexcept;
  //! The latched cause's detail (latch_now(); 0 otherwise). Any thread, wait-free.
  [[nodiscard]] std::uint32_t fault_detail() const noexcept;
  //! Causes latched since construction. Any thread.
  [[nodiscard]] std::uint64_t faults_latched() const noexcept {
    return faults_latched_.load(std::memory_order_relaxed);
  }

  // ---- Diagnostics: the last connection or activation error (not a latched cause). ----

  //! Sets the diagnostics text (cut to kTextCapacity; empty clears it). Not the tick; no
  //! allocation.
  void set_diag(std::string_view text) noexcept;
  __attribute__((format(printf, 2, 3))) void set_diagf(const char* fmt, ...) noexcept;
  //! The latched cause's text, then "; " and the diagnostics text if any; without a cause the
  //! diagnostics text alone. Cause and text read under one lock. Not the tick (allocates).
  [[nodiscard]] std::string last_error() const;
  //! The latched cause and last_error() of that same cause, read together. Not the tick.
  LinkFault read_error(std::string& text) const;

  // ---- Armed (streaming accepted) and transport state. ----

  void arm() noexcept { armed_.store(true, std::memory_order_release); }
  //! Returns whether it was armed. Any thread.
  bool disarm() noexcept { return armed_.exchange(false, std::memory_order_acq_rel); }
  [[nodiscard]] bool armed() const noexcept { return armed_.load(std::memory_order_acquire); }
  void set_transport_up(bool up) noexcept { transport_up_.store(up, std::memory_order_release); }
  [[nodiscard]] bool transport_up() const noexcept {
    return transport_up_.load(std::memory_order_acquire);
  }

  // ---- Status mapping (read() and write()). Wait-free, no allocation. ----

  //! The status a latched cause gives: kOk without one; kDisconnected for a transport fact
  //! (link_down()) or while the transport is down; else kFault.
  [[nodiscard]] DeviceStatus fault_status() const noexcept { return status_for(fault()); }
  //! read()'s status for the feedback in `out` (sets out.link_fault, out.activation, and
  //! out.sent_* from the newest send stamp: report_sent()): a latched cause first,
  //! then kNoData before the first frame (out.sequence == 0), then, when the robot does not
  //! accept commands (!ready), kFault if it reports an alarm else kNotReady; else kOk. Never
  //! judges the feedback's age.
  DeviceStatus feedback_status(RobotFeedback& out, bool ready, bool alarm) noexcept;
  //! write()'s status before handing a command on: a latched cause, then kNotReady when not
  //! armed, else kOk.
  [[nodiscard]] DeviceStatus command_status() const noexcept;

  // ---- Send stamps: which command went out, and when (sender -> read()). ----

  //! The newest command that went out: its ServoCommand::sequence, its send time [ns,
  //! CLOCK_MONOTONIC or the lockstep clock] and the commands sent until then.
  struct SentStamp {
    std::uint64_t sequence = 0;  //!< 0: none yet
    std::int64_t time_ns = -1;   //!< -1: none yet
    std::uint64_t count = 0;
  };
  //! Records that command `sequence` went out at `sent_ns` [ns]: call it right after the
  //! transport took it. The sender only (one thread: the I/O thread, or the tick in a lockstep
  //! mode). Wait-free, no allocation.
  void publish_sent(std::uint64_t sequence, std::int64_t sent_ns) noexcept;
  //! Copies the newest send stamp into out.sent_sequence / sent_time_ns / sent_count. read()'s
  //! thread only (done by feedback_status()). Wait-free, no allocation.
  void report_sent(RobotFeedback& out) noexcept;
  //! Commands sent so far (publish_sent() calls). Any thread.
  [[nodiscard]] std::uint64_t sent_count() const noexcept {
    return sent_count_.load(std::memory_order_relaxed);
  }

 private:
  // The latch word: cause (bits 0-7), has-text flag (bit 8), detail (bits 32-63). 0: no cause.
  static constexpr std::uint64_t kHasText = 1ULL << 8;
  [[nodiscard]] DeviceStatus status_for(LinkFault f) const noexcept;
  bool latch_locked(LinkFault cause) noexcept;  // mu_ held; CAS with kHasText
  [[nodiscard]] std::string describe_word(std::uint64_t word) const;

  Describe describe_;
  std::atomic<std::uint64_t> word_{0};
  std::atomic<std::uint64_t> faults_latched_{0};
  std::atomic<bool> armed_{false};
  std::atomic<bool> transport_up_{false};
  std::atomic<bool> started_{false};
  std::atomic<bool> running_{false};
  std::thread io_;
  std::atomic<LinkActivation> activation_{LinkActivation::kInactive};
  // The activation thread: requests and results counted (the requester writes act_requested_,
  // the activation thread act_done_); act_quit_ ends it.
  std::function<bool()> act_body_;
  std::thread act_;
  std::atomic<std::uint32_t> act_requested_{0};
  std::atomic<std::uint32_t> act_done_{0};
  std::atomic<bool> act_quit_{false};
  Mailbox<SentStamp> sent_;                   // sender -> read()
  std::atomic<std::uint64_t> sent_count_{0};  // written by the sender only

  // Guards text_ and diag_ (and orders every text-carrying latch). Never taken on the tick.
  mutable std::mutex mu_;
  char text_[kTextCapacity] = {};
  char diag_[kTextCapacity] = {};
};

}  // namespace cr10::hal
