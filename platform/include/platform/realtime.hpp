#pragma once
// Real-time setup of the calling thread and process, with a report of what was obtained.
//
// Everything here runs at start-up, outside the tick: these functions may allocate and make
// system calls. None of them throws or aborts; each step reports success or the errno text.
#include <cstddef>
#include <cstdint>
#include <string>

namespace cr10::platform {

//! What enter_realtime() should try.
struct RealtimeRequest {
  int priority = 80;        //!< SCHED_FIFO priority (1..99); <= 0 keeps the current policy
  int cpu = -1;             //!< CPU to pin the calling thread to; < 0 leaves the affinity alone
  bool lock_memory = true;  //!< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t stack_prefault_bytes = 512 * 1024;  //!< stack to touch now [bytes]; 0 = skip
  std::size_t heap_reserve_bytes =
      8 * 1024 * 1024;      //!< heap to allocate, touch, keep [bytes]; 0 = skip
  bool tune_malloc = true;  //!< mallopt(M_TRIM_THRESHOLD, -1) and mallopt(M_MMAP_MAX, 0)
};

//! What enter_realtime() obtained. A step that was not requested reports false and is not a
//! failure for all_ok().
struct RealtimeReport {
  RealtimeRequest requested;      //!< the request this report answers
  bool memory_locked = false;     //!< mlockall succeeded
  bool sched_fifo = false;        //!< the thread runs under SCHED_FIFO
  int priority_got = 0;           //!< the thread's priority afterwards (0 under SCHED_OTHER)
  bool affinity_set = false;      //!< the thread is pinned to `cpu`
  int cpu = -1;                   //!< the CPU pinned to, or -1
  bool stack_prefaulted = false;  //!< the requested stack depth was touched
  bool heap_reserved = false;     //!< the heap reserve was touched and kept in the arena
  bool malloc_tuned = false;      //!< both mallopt calls succeeded
  std::string messages;           //!< one line per failed or clipped step: what and why (errno)

  //! True if every requested step succeeded.
  [[nodiscard]] bool all_ok() const noexcept;
  //! One line, e.g. "mlock=yes fifo=80 cpu=2 stack=512KiB heap=8MiB malloc=tuned".
  [[nodiscard]] std::string summary() const;
};

//! Prepares the calling thread (and the process memory) for real-time work, in this order:
//! malloc tuning, mlockall, heap reserve touch, stack pre-fault, CPU affinity, SCHED_FIFO.
//! Never aborts: a failed step is recorded in the report and the next step is still tried.
[[nodiscard]] RealtimeReport enter_realtime(const RealtimeRequest& request);

//! What the process may do, for a preflight check (nothing is changed permanently).
struct RealtimeCapabilities {
  std::int64_t rtprio_soft = 0;      //!< RLIMIT_RTPRIO soft limit (-1 = unlimited)
  std::int64_t rtprio_hard = 0;      //!< RLIMIT_RTPRIO hard limit (-1 = unlimited)
  std::int64_t memlock_soft = 0;     //!< RLIMIT_MEMLOCK soft limit [bytes] (-1 = unlimited)
  std::int64_t memlock_hard = 0;     //!< RLIMIT_MEMLOCK hard limit [bytes] (-1 = unlimited)
  bool cap_sys_nice = false;         //!< CAP_SYS_NICE in the effective set (/proc/self/status)
  bool cap_ipc_lock = false;         //!< CAP_IPC_LOCK in the effective set
  bool sched_fifo_possible = false;  //!< a probe thread could switch to SCHED_FIFO
  int sched_fifo_max = 0;            //!< highest SCHED_FIFO priority the probe obtained
  int fifo_priority_min = 0;         //!< sched_get_priority_min(SCHED_FIFO)
  int fifo_priority_max = 0;         //!< sched_get_priority_max(SCHED_FIFO)
  int online_cpus = 0;               //!< CPUs online
  std::string preemption;            //!< kernel_preemption_model()
  std::string messages;              //!< what could not be determined, and hints

  //! Multi-line human-readable report.
  [[nodiscard]] std::string describe() const;
};

//! Probes limits and capabilities. Starts and joins one short-lived thread for the SCHED_FIFO
//! attempt, so the caller's scheduling is untouched.
[[nodiscard]] RealtimeCapabilities probe_realtime();

//! The kernel's preemption model: "PREEMPT_RT", "PREEMPT_DYNAMIC (full)" / "(voluntary)" /
//! "(none)" / "(mode unknown)", "PREEMPT", or "none/voluntary", followed by " | uname -v: ...".
//! Sources: /sys/kernel/realtime, uname -v, /sys/kernel/debug/sched/preempt (if readable),
//! the preempt= boot parameter in /proc/cmdline.
[[nodiscard]] std::string kernel_preemption_model();

//! True if the running kernel is PREEMPT_RT (/sys/kernel/realtime is 1, or uname -v says so).
[[nodiscard]] bool is_preempt_rt_kernel();

}  // namespace cr10::platform
