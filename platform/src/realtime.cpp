#include "platform/realtime.hpp"

#include <alloca.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace cr10::platform {

namespace {

constexpr std::size_t kPageBytes = 4096;
// Stack left untouched below the pre-faulted region, for the frames of the pre-fault itself.
constexpr std::size_t kStackMarginBytes = 64 * 1024;
constexpr int kCapIpcLock = 14;  // linux/capability.h
constexpr int kCapSysNice = 23;

std::string errno_text(int err) {
  char buf[256] = {};
  // GNU strerror_r (g++ defines _GNU_SOURCE): returns a pointer, possibly to a static string.
  const char* text = ::strerror_r(err, buf, sizeof(buf));
  return std::string(text) + " (errno " + std::to_string(err) + ")";
}

std::string bytes_text(std::size_t bytes) {
  if (bytes >= 1024 * 1024 && bytes % (1024 * 1024) == 0) {
    return std::to_string(bytes / (1024 * 1024)) + "MiB";
  }
  if (bytes >= 1024 && bytes % 1024 == 0) {
    return std::to_string(bytes / 1024) + "KiB";
  }
  return std::to_string(bytes) + "B";
}

bool read_first_line(const char* path, std::string& line) {
  std::ifstream in(path);
  if (!in) {
    return false;
  }
  std::getline(in, line);
  return true;
}

std::int64_t rlimit_value(rlim_t v) {
  return v == RLIM_INFINITY ? -1 : static_cast<std::int64_t>(v);
}

// Usable stack below the current frame of the calling thread [bytes]; 0 if unknown.
std::size_t stack_room_bytes() {
  pthread_attr_t attr;
  if (::pthread_getattr_np(::pthread_self(), &attr) != 0) {
    return 0;
  }
  void* base = nullptr;
  std::size_t size = 0;
  const int rc = ::pthread_attr_getstack(&attr, &base, &size);
  ::pthread_attr_destroy(&attr);
  if (rc != 0 || base == nullptr) {
    return 0;
  }
  volatile char here = 0;
  const auto low = reinterpret_cast<std::uintptr_t>(base);
  const auto sp = reinterpret_cast<std::uintptr_t>(&here);
  if (sp <= low + kStackMarginBytes) {
    return 0;
  }
  return static_cast<std::size_t>(sp - low) - kStackMarginBytes;
}

// Touches `bytes` of stack below the caller so that later deep calls do not page-fault.
// Volatile stores cannot be optimized away.
[[gnu::noinline]] void touch_stack(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(::alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += kPageBytes) {
    p[i] = 0;
  }
  p[bytes - 1] = 0;
}

bool touch_heap(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(std::malloc(bytes));
  if (p == nullptr) {
    return false;
  }
  for (std::size_t i = 0; i < bytes; i += kPageBytes) {
    p[i] = 1;
  }
  // With trimming and mmap disabled the pages stay in the arena, faulted in and locked.
  std::free(const_cast<unsigned char*>(p));
  return true;
}

bool effective_capability(int bit, bool& known) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("CapEff:", 0) == 0) {
      known = true;
      const unsigned long long mask = std::strtoull(line.c_str() + 7, nullptr, 16);
      return ((mask >> bit) & 1ULL) != 0ULL;
    }
  }
  known = false;
  return false;
}

}  // namespace

bool RealtimeReport::all_ok() const noexcept {
  const RealtimeRequest& r = requested;
  return (!r.tune_malloc || malloc_tuned) && (!r.lock_memory || memory_locked) &&
         (r.heap_reserve_bytes == 0 || heap_reserved) &&
         (r.stack_prefault_bytes == 0 || stack_prefaulted) && (r.cpu < 0 || affinity_set) &&
         (r.priority <= 0 || (sched_fifo && priority_got == r.priority));
}

std::string RealtimeReport::summary() const {
  std::ostringstream s;
  s << "mlock=" << (memory_locked ? "yes" : "no");
  s << " fifo=" << (sched_fifo ? std::to_string(priority_got) : std::string("no"));
  s << " cpu=" << (affinity_set ? std::to_string(cpu) : std::string("any"));
  s << " stack=" << (stack_prefaulted ? bytes_text(requested.stack_prefault_bytes) : "no");
  s << " heap=" << (heap_reserved ? bytes_text(requested.heap_reserve_bytes) : "no");
  s << " malloc=" << (malloc_tuned ? "tuned" : "default");
  return s.str();
}

RealtimeReport enter_realtime(const RealtimeRequest& request) {
  RealtimeReport rep;
  rep.requested = request;
  std::ostringstream msg;

  if (request.tune_malloc) {
    // mallopt returns 1 on success, 0 on error; it does not set errno.
    const bool trim = ::mallopt(M_TRIM_THRESHOLD, -1) == 1;
    const bool mmap = ::mallopt(M_MMAP_MAX, 0) == 1;
    rep.malloc_tuned = trim && mmap;
    if (!trim) {
      msg << "mallopt(M_TRIM_THRESHOLD, -1) failed\n";
    }
    if (!mmap) {
      msg << "mallopt(M_MMAP_MAX, 0) failed\n";
    }
  }

  if (request.lock_memory) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      rep.memory_locked = true;
    } else {
      const int err = errno;
      rlimit lim{};
      ::getrlimit(RLIMIT_MEMLOCK, &lim);
      msg << "mlockall(MCL_CURRENT|MCL_FUTURE): " << errno_text(err)
          << "; needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK (soft limit "
          << (lim.rlim_cur == RLIM_INFINITY ? std::string("unlimited")
                                            : bytes_text(static_cast<std::size_t>(lim.rlim_cur)))
          << ")\n";
    }
  }

  if (request.heap_reserve_bytes > 0) {
    if (!touch_heap(request.heap_reserve_bytes)) {
      msg << "heap reserve of " << bytes_text(request.heap_reserve_bytes) << ": malloc failed\n";
    } else if (!rep.malloc_tuned) {
      msg << "heap reserve touched but not kept: malloc is not tuned (it may be returned to "
             "the kernel)\n";
    } else {
      rep.heap_reserved = true;
    }
  }

  if (request.stack_prefault_bytes > 0) {
    const std::size_t room = stack_room_bytes();
    if (room == 0) {
      msg << "stack pre-fault: stack bounds of this thread are unknown; skipped\n";
    } else if (request.stack_prefault_bytes > room) {
      touch_stack(room);
      msg << "stack pre-fault clipped to " << bytes_text(room) << " of the "
          << bytes_text(request.stack_prefault_bytes)
          << " requested (thread stack too small; give the thread a larger stack)\n";
    } else {
      touch_stack(request.stack_prefault_bytes);
      rep.stack_prefaulted = true;
    }
  }

  if (request.cpu >= 0) {
    if (request.cpu >= CPU_SETSIZE) {
      msg << "CPU affinity: cpu " << request.cpu << " is out of range\n";
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(request.cpu), &set);
      const int rc = ::pthread_setaffinity_np(::pthread_self(), sizeof(set), &set);
      if (rc == 0) {
        rep.affinity_set = true;
        rep.cpu = request.cpu;
      } else {
        msg << "CPU affinity to cpu " << request.cpu << ": " << errno_text(rc) << " ("
            << ::sysconf(_SC_NPROCESSORS_ONLN) << " CPUs online)\n";
      }
    }
  }

  if (request.priority > 0) {
    const int lo = ::sched_get_priority_min(SCHED_FIFO);
    const int hi = ::sched_get_priority_max(SCHED_FIFO);
    int prio = request.priority;
    if (prio < lo || prio > hi) {
      prio = prio < lo ? lo : hi;
      msg << "SCHED_FIFO priority " << request.priority << " outside [" << lo << ", " << hi
          << "]; using " << prio << "\n";
    }
    sched_param sp{};
    sp.sched_priority = prio;
    const int rc = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp);
    if (rc != 0) {
      rlimit lim{};
      ::getrlimit(RLIMIT_RTPRIO, &lim);
      msg << "SCHED_FIFO priority " << prio << ": " << errno_text(rc)
          << "; needs CAP_SYS_NICE or RLIMIT_RTPRIO >= " << prio << " (soft limit "
          << (lim.rlim_cur == RLIM_INFINITY ? std::string("unlimited")
                                            : std::to_string(lim.rlim_cur))
          << ")\n";
    }
  }
  int policy = 0;
  sched_param now{};
  if (::pthread_getschedparam(::pthread_self(), &policy, &now) == 0) {
    rep.sched_fifo = policy == SCHED_FIFO;
    rep.priority_got = now.sched_priority;
  }

  rep.messages = msg.str();
  return rep;
}

bool is_preempt_rt_kernel() {
  std::string flag;
  if (read_first_line("/sys/kernel/realtime", flag) && flag.rfind('1', 0) == 0) {
    return true;
  }
  utsname u{};
  return ::uname(&u) == 0 && std::strstr(u.version, "PREEMPT_RT") != nullptr;
}

std::string kernel_preemption_model() {
  utsname u{};
  const bool have_uname = ::uname(&u) == 0;
  const std::string version = have_uname ? u.version : "";
  std::string model;
  if (is_preempt_rt_kernel()) {
    model = "PREEMPT_RT";
  } else if (version.find("PREEMPT_DYNAMIC") != std::string::npos) {
    std::string mode;
    std::string line;
    // debugfs lists all modes with the active one in parentheses: "none voluntary (full)".
    if (read_first_line("/sys/kernel/debug/sched/preempt", line)) {
      const auto open = line.find('(');
      const auto close = line.find(')', open == std::string::npos ? 0 : open);
      if (open != std::string::npos && close != std::string::npos) {
        mode = line.substr(open + 1, close - open - 1);
      }
    }
    if (mode.empty() && read_first_line("/proc/cmdline", line)) {
      const auto at = line.find("preempt=");
      if (at != std::string::npos) {
        const auto end = line.find(' ', at);
        mode = line.substr(at + 8, end == std::string::npos ? std::string::npos : end - at - 8);
        mode += ", boot parameter";
      }
    }
    model = "PREEMPT_DYNAMIC (" + (mode.empty() ? std::string("mode unknown") : mode) + ")";
  } else if (version.find("PREEMPT") != std::string::npos) {
    model = "PREEMPT";
  } else {
    model = "none/voluntary";
  }
  return model + " | uname -v: " + (have_uname ? version : std::string("unavailable"));
}

RealtimeCapabilities probe_realtime() {
  RealtimeCapabilities caps;
  std::ostringstream msg;
  rlimit lim{};
  if (::getrlimit(RLIMIT_RTPRIO, &lim) == 0) {
    caps.rtprio_soft = rlimit_value(lim.rlim_cur);
    caps.rtprio_hard = rlimit_value(lim.rlim_max);
  } else {
    msg << "getrlimit(RLIMIT_RTPRIO): " << errno_text(errno) << "\n";
  }
  if (::getrlimit(RLIMIT_MEMLOCK, &lim) == 0) {
    caps.memlock_soft = rlimit_value(lim.rlim_cur);
    caps.memlock_hard = rlimit_value(lim.rlim_max);
  } else {
    msg << "getrlimit(RLIMIT_MEMLOCK): " << errno_text(errno) << "\n";
  }
  bool known = false;
  caps.cap_sys_nice = effective_capability(kCapSysNice, known);
  caps.cap_ipc_lock = effective_capability(kCapIpcLock, known);
  if (!known) {
    msg << "capabilities unknown: no CapEff line in /proc/self/status\n";
  }
  caps.fifo_priority_min = ::sched_get_priority_min(SCHED_FIFO);
  caps.fifo_priority_max = ::sched_get_priority_max(SCHED_FIFO);
  caps.online_cpus = static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN));

  // The attempt runs on a throw-away thread so the caller's own policy is never changed.
  int got = 0;
  int last_error = 0;
  std::thread probe([&caps, &got, &last_error]() {
    int candidates[2] = {caps.fifo_priority_max, 0};
    if (caps.rtprio_soft > 0 && caps.rtprio_soft < caps.fifo_priority_max) {
      candidates[1] = static_cast<int>(caps.rtprio_soft);
    }
    for (const int prio : candidates) {
      if (prio <= 0) {
        continue;
      }
      sched_param sp{};
      sp.sched_priority = prio;
      const int rc = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp);
      if (rc == 0) {
        got = prio;
        break;
      }
      last_error = rc;
    }
    sched_param normal{};
    ::pthread_setschedparam(::pthread_self(), SCHED_OTHER, &normal);
  });
  probe.join();
  caps.sched_fifo_possible = got > 0;
  caps.sched_fifo_max = got;
  if (!caps.sched_fifo_possible) {
    msg << "SCHED_FIFO not permitted";
    if (last_error != 0) {
      msg << ": " << errno_text(last_error);
    }
    msg << "; grant CAP_SYS_NICE or set 'rtprio 98' in /etc/security/limits.d\n";
  }
  if (caps.memlock_soft >= 0 && !caps.cap_ipc_lock) {
    msg << "RLIMIT_MEMLOCK is limited and CAP_IPC_LOCK is missing: mlockall(MCL_FUTURE) may "
           "fail; set 'memlock unlimited' in /etc/security/limits.d\n";
  }
  caps.preemption = kernel_preemption_model();
  caps.messages = msg.str();
  return caps;
}

std::string RealtimeCapabilities::describe() const {
  auto limit = [](std::int64_t v) { return v < 0 ? std::string("unlimited") : std::to_string(v); };
  std::ostringstream s;
  s << "kernel preemption: " << preemption << "\n";
  s << "online CPUs: " << online_cpus << "\n";
  s << "RLIMIT_RTPRIO: soft " << limit(rtprio_soft) << ", hard " << limit(rtprio_hard) << "\n";
  s << "RLIMIT_MEMLOCK [bytes]: soft " << limit(memlock_soft) << ", hard " << limit(memlock_hard)
    << "\n";
  s << "CAP_SYS_NICE: " << (cap_sys_nice ? "yes" : "no")
    << ", CAP_IPC_LOCK: " << (cap_ipc_lock ? "yes" : "no") << "\n";
  s << "SCHED_FIFO range [" << fifo_priority_min << ", " << fifo_priority_max
    << "], obtained: " << (sched_fifo_possible ? std::to_string(sched_fifo_max) : std::string("no"))
    << "\n";
  s << messages;
  return s.str();
}

}  // namespace cr10::platform
