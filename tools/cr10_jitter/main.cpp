// cr10-jitter: wake-up latency of the project's PeriodicTimer (the code the tick runs on), with
// the real-time set-up of platform::enter_realtime; optionally the whole control core ticking on
// the host HAL in real time, and cyclictest at the same period and priority for comparison.
//
// Exit status: 0 done (and within --max-latency-us), 1 the latency bar was exceeded, 2 bad
// arguments, 3 the measurement or cyclictest could not run.
#include <fcntl.h>
#include <spawn.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "app/backends.hpp"
#include "config/argument_checks.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "jitter_stats.hpp"
#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"
#include "platform/realtime.hpp"

extern char** environ;

namespace {

using cr10::jitter::Histogram;

struct Options {
  int period_us = 1000;
  int priority = 80;
  int cpu = -1;
  double duration_s = 10.0;
  bool core = false;
  bool stages = false;
  std::string joystick = "pattern:figure-eight";
  bool compare = false;
  std::string cyclictest = "cyclictest";
  int rounds = 2;
  double max_latency_us = 0.0;
  int histogram_us = 10000;
  bool pm_qos = true;
  std::uint64_t seed = 1;
};

//! Forwards a joystick with the deadman reported released for the first reads, so that the
//! core's restart interlock (release, then press) arms with a scripted operator too.
class StartReleased final : public cr10::hal::Joystick {
 public:
  explicit StartReleased(cr10::hal::Joystick& inner) : inner_(inner) {}
  bool init(std::string& error) override { return inner_.init(error); }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    const cr10::hal::DeviceStatus s = inner_.read(now_ns, out);
    if (reads_ < kReleasedReads) {
      ++reads_;
      out.buttons &= ~static_cast<std::uint32_t>(cr10::hal::kButtonDeadman);
    }
    return s;
  }
  void shutdown() noexcept override { inner_.shutdown(); }
  const char* name() const noexcept override { return inner_.name(); }

 private:
  static constexpr int kReleasedReads = 3;
  cr10::hal::Joystick& inner_;
  int reads_ = 0;
};

//! The devices and the core of one --core round, built outside the real-time thread.
struct CoreRig {
  cr10::config::TeleopConfig config;
  cr10::app::JoystickSource joystick;
  std::unique_ptr<StartReleased> start_released;
  cr10::app::LinkSource link;
  std::unique_ptr<cr10::firmware::RecordRing> ring;
  cr10::platform::MonotonicClock stage_clock;
  std::unique_ptr<cr10::firmware::ControlCore> core;
};

//! What one measurement round produced.
struct RoundResult {
  cr10::platform::RealtimeReport report;
  std::vector<std::int64_t> latency_ns;  // one per tick
  std::vector<std::int64_t> compute_ns;  // one per tick (--core)
  std::uint64_t overruns = 0;
  std::uint64_t missed = 0;
};

bool build_rig(const Options& o, double round_s, CoreRig& rig, std::string& error) {
  rig.config = cr10::config::default_teleop_config();
  rig.config.core.period_s = static_cast<double>(o.period_us) * 1e-6;
  if (const char* e = rig.config.core.validate(); e != nullptr) {
    error = std::string("--core: ") + e + " (choose --period-us in [1000, 50000])";
    return false;
  }
  // The scripted operator moves for the whole round (plus a margin), deadman held.
  std::string spec = o.joystick;
  if (spec.rfind("pattern:", 0) == 0 && spec.find("duration=") == std::string::npos) {
    spec += ",duration=" + std::to_string(round_s + 5.0);
  }
  if (!cr10::app::make_joystick(spec, rig.config, o.seed, rig.joystick, error)) {
    error = "--joystick " + spec + ": " + error;
    return false;
  }
  if (!cr10::app::make_link("sim", rig.config, o.seed, rig.link, error)) {
    return false;
  }
  if (!cr10::hal::activate_and_wait(*rig.link.link, error)) {
    return false;
  }
  rig.ring = std::make_unique<cr10::firmware::RecordRing>();
  rig.start_released = std::make_unique<StartReleased>(*rig.joystick.joystick);
  rig.core = std::make_unique<cr10::firmware::ControlCore>(
      rig.config.model, rig.config.core, *rig.start_released, *rig.link.link, *rig.ring,
      o.stages ? &rig.stage_clock : nullptr);
  return true;
}

// The measured loop: the same PeriodicTimer and MonotonicClock the run loop of the controller
// uses. Runs on its own thread so that the main thread keeps its normal scheduling.
void measure(const Options& o, std::uint64_t ticks, CoreRig* rig, RoundResult& out) {
  cr10::platform::RealtimeRequest req;
  req.priority = o.priority;
  req.cpu = o.cpu;
  out.report = cr10::platform::enter_realtime(req);
  cr10::platform::MonotonicClock clock;
  const std::int64_t period_ns = static_cast<std::int64_t>(o.period_us) * 1000;
  cr10::platform::PeriodicTimer timer(clock, period_ns);
  std::int64_t* lat = out.latency_ns.data();
  std::int64_t* comp = out.compute_ns.empty() ? nullptr : out.compute_ns.data();
  cr10::firmware::TickRecord record;
  timer.start(clock.now_ns() + period_ns);
  for (std::uint64_t i = 0; i < ticks; ++i) {
    const cr10::platform::TickInfo info = timer.wait_next();
    lat[i] = info.latency_ns;
    if (rig != nullptr) {
      const std::int64_t t0 = clock.now_ns();
      rig->core->tick(info.wake_ns, static_cast<std::uint32_t>(info.missed));
      const std::int64_t t1 = clock.now_ns();
      comp[i] = t1 - t0;
      while (rig->ring->try_pop(record)) {
      }
    }
  }
  out.overruns = timer.overruns();
  out.missed = timer.missed_total();
}

// Holds /dev/cpu_dma_latency at 0 us while open, as cyclictest does by default, so that both
// measurements run under the same power-management request.
class PmQosRequest {
 public:
  explicit PmQosRequest(bool enable) {
    if (!enable) {
      return;
    }
    fd_ = ::open("/dev/cpu_dma_latency", O_RDWR | O_CLOEXEC);
    if (fd_ < 0) {
      status_ = std::string("not set (") + std::strerror(errno) + ")";
      return;
    }
    const std::int32_t zero = 0;
    if (::write(fd_, &zero, sizeof(zero)) != static_cast<ssize_t>(sizeof(zero))) {
      status_ = std::string("not set (") + std::strerror(errno) + ")";
      ::close(fd_);
      fd_ = -1;
      return;
    }
    status_ = "0 us";
  }
  ~PmQosRequest() {
    if (fd_ >= 0) {
      ::close(fd_);
    }
  }
  PmQosRequest(const PmQosRequest&) = delete;
  PmQosRequest& operator=(const PmQosRequest&) = delete;
  [[nodiscard]] const std::string& status() const { return status_; }

 private:
  int fd_ = -1;
  std::string status_ = "off";
};

// Runs argv, returns its standard output; stderr passes through. False with a message if it
// could not be started or did not exit with status 0.
bool run_capture(const std::vector<std::string>& args, std::string& out, std::string& error) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    error = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const std::string& a : args) {
    argv.push_back(const_cast<char*>(a.c_str()));
  }
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    error = "cannot start " + args[0] + ": " + std::strerror(rc) +
            " (install rt-tests: tools/bootstrap.sh --jitter, or pass --cyclictest PATH)";
    return false;
  }
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof(buf));
    if (n > 0) {
      out.append(buf, static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    error = args[0] + " failed (status " + std::to_string(status) + ")";
    return false;
  }
  return true;
}

std::vector<std::string> cyclictest_args(const Options& o, std::uint64_t loops) {
  std::vector<std::string> a{o.cyclictest,
                             "--mlockall",
                             "--quiet",
                             "--threads=1",
                             "--interval=" + std::to_string(o.period_us),
                             "--loops=" + std::to_string(loops),
                             "--histogram=" + std::to_string(o.histogram_us)};
  if (o.priority > 0) {
    a.push_back("--priority=" + std::to_string(o.priority));
    a.push_back("--policy=fifo");
  } else {
    a.push_back("--policy=other");
  }
  if (o.cpu >= 0) {
    a.push_back("--affinity=" + std::to_string(o.cpu));
  }
  if (!o.pm_qos) {
    a.push_back("--default-system");
  }
  return a;
}

std::string cpu_model() {
  std::FILE* f = std::fopen("/proc/cpuinfo", "r");
  if (f == nullptr) {
    return "unknown CPU";
  }
  char line[512];
  std::string model = "unknown CPU";
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::strncmp(line, "model name", 10) == 0) {
      const char* colon = std::strchr(line, ':');
      model = colon != nullptr ? colon + 2 : line;
      while (!model.empty() && (model.back() == '\n' || model.back() == ' ')) {
        model.pop_back();
      }
      break;
    }
  }
  std::fclose(f);
  return model;
}

double us(std::int64_t ns) {
  return static_cast<double>(ns) * 1e-3;
}

void print_stats(const char* what, const cr10::jitter::SampleStats& s) {
  std::printf(
      "%-28s p50 %9.2f us  p99 %9.2f us  p99.9 %9.2f us  max %9.2f us  (min %.2f, mean "
      "%.2f, n %llu)\n",
      what, us(s.p50_ns), us(s.p99_ns), us(s.p999_ns), us(s.max_ns), us(s.min_ns), s.mean_ns * 1e-3,
      static_cast<unsigned long long>(s.count));
}

void print_ratio(const char* what, std::int64_t ours, std::int64_t theirs) {
  const double r = cr10::jitter::latency_ratio(ours, theirs);
  if (r < 0.0) {
    std::printf("  %-8s ours %9.1f us  cyclictest %9.1f us  ratio n/a\n", what, us(ours),
                us(theirs));
  } else {
    std::printf("  %-8s ours %9.1f us  cyclictest %9.1f us  ratio %.3f %s\n", what, us(ours),
                us(theirs), r, r <= 1.2 ? "(<= 1.2)" : "(> 1.2)");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cr10-jitter: wake-up latency of the controller's periodic timer (PeriodicTimer on "
      "CLOCK_MONOTONIC, absolute deadlines, skip on overrun) under the real-time set-up of "
      "the controller; optionally with the whole control core ticking on the host HAL, and "
      "compared with cyclictest at the same period and priority."};
  Options o;
  app.add_option("--period-us", o.period_us, "tick period [us]")
      ->check(CLI::Range(50, 1000000))
      ->capture_default_str();
  app.add_option("--priority", o.priority, "SCHED_FIFO priority (0 = SCHED_OTHER)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--cpu", o.cpu, "CPU to pin the measuring thread to (-1 = any)")
      ->check(CLI::Range(-1, 4095))
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "measurement length [s] (split over --rounds)")
      ->check(CLI::Validator(
          [](const std::string& s) { return cr10::config::check_number_text(s, 0.01, 86400.0); },
          "in [0.01, 86400]"))
      ->capture_default_str();
  app.add_flag("--core", o.core,
               "tick the whole control core (scripted joystick + simulated CR10) in real time "
               "and report the tick compute distribution (period 1000..50000 us)");
  app.add_flag("--stages", o.stages, "with --core: time the stages too (per-stage table)");
  app.add_option("--joystick", o.joystick,
                 "with --core: joystick spec (pattern:NAME[,key=value...]; see cr10-teleop)")
      ->capture_default_str();
  app.add_flag("--compare-cyclictest", o.compare,
               "also run cyclictest with the same period, priority, CPU and cycle count, "
               "sequentially in interleaved rounds, and print the ratios ours/cyclictest");
  app.add_option("--cyclictest", o.cyclictest, "cyclictest executable")->capture_default_str();
  app.add_option("--rounds", o.rounds,
                 "with --compare-cyclictest: alternate ours/cyclictest this many times")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--histogram-us", o.histogram_us, "histogram range [us] (1 us buckets)")
      ->check(CLI::Range(10, 1000000))
      ->capture_default_str();
  app.add_option("--max-latency-us", o.max_latency_us,
                 "fail (exit 1) if the maximum wake-up latency exceeds this [us]; 0 = no check")
      ->check(CLI::Range(0.0, 1e9));
  app.add_flag("!--no-pm-qos", o.pm_qos,
               "do not hold /dev/cpu_dma_latency at 0 (passes --default-system to cyclictest)");
  app.add_option("--seed", o.seed, "seed of the scripted operator and the plant (--core)")
      ->check(CLI::Validator(cr10::config::check_uint64_text, "in [0, 2^64-1]"))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    (void)app.exit(e);
    return 2;
  }
  if (o.stages && !o.core) {
    std::fprintf(stderr, "cr10-jitter: --stages needs --core\n");
    return 2;
  }
  const std::int64_t period_ns = static_cast<std::int64_t>(o.period_us) * 1000;
  const auto total_ticks =
      static_cast<std::uint64_t>(std::llround(o.duration_s * 1e9 / static_cast<double>(period_ns)));
  const int rounds = o.compare ? o.rounds : 1;
  const std::uint64_t ticks_per_round =
      std::max<std::uint64_t>(1, total_ticks / static_cast<std::uint64_t>(rounds));
  const double round_s =
      static_cast<double>(ticks_per_round) * static_cast<double>(period_ns) * 1e-9;

  const cr10::platform::RealtimeCapabilities caps = cr10::platform::probe_realtime();
  utsname uts{};
  ::uname(&uts);
  std::printf("machine: %s, %d CPUs online\nkernel: %s, %s\n", cpu_model().c_str(),
              caps.online_cpus, uts.release, caps.preemption.c_str());
  std::printf("period %d us, priority %d, cpu %d, %llu ticks%s%s\n", o.period_us, o.priority, o.cpu,
              static_cast<unsigned long long>(ticks_per_round * static_cast<std::uint64_t>(rounds)),
              o.core ? ", whole control core on the host HAL" : "",
              o.compare ? ", compared with cyclictest" : "");
  if (o.compare) {
    std::printf(
        "comparison: sequential on the same CPU, %d interleaved rounds of %llu cycles "
        "(ours, cyclictest, ours, ...)\n",
        rounds, static_cast<unsigned long long>(ticks_per_round));
  }

  PmQosRequest pm_qos(o.pm_qos);
  std::printf("pm qos (/dev/cpu_dma_latency): %s\n", pm_qos.status().c_str());

  Histogram ours_hist(static_cast<std::size_t>(o.histogram_us), 1000);
  Histogram theirs_hist(0, 1000);
  std::vector<std::int64_t> all_latency;
  std::vector<std::int64_t> all_compute;
  all_latency.reserve(ticks_per_round * static_cast<std::uint64_t>(rounds));
  std::uint64_t overruns = 0;
  std::uint64_t missed = 0;
  std::uint64_t theirs_overflows = 0;
  bool theirs_have_hist = true;
  std::int64_t theirs_max_summary = 0;
  std::array<cr10::platform::PerfStats, cr10::firmware::kStageCount> stage_stats{};

  for (int r = 0; r < rounds; ++r) {
    RoundResult res;
    res.latency_ns.assign(ticks_per_round, 0);  // allocated and touched before the loop
    std::unique_ptr<CoreRig> rig;
    if (o.core) {
      res.compute_ns.assign(ticks_per_round, 0);
      rig = std::make_unique<CoreRig>();
      std::string error;
      if (!build_rig(o, round_s, *rig, error)) {
        std::fprintf(stderr, "cr10-jitter: %s\n", error.c_str());
        return error.rfind("--", 0) == 0 ? 2 : 3;
      }
    }
    std::thread worker(measure, std::cref(o), ticks_per_round, rig.get(), std::ref(res));
    worker.join();
    if (r == 0) {
      std::printf("realtime set-up: %s%s\n", res.report.summary().c_str(),
                  res.report.all_ok() ? "" : " (incomplete; figures are not representative)");
      if (!res.report.messages.empty()) {
        std::printf("%s", res.report.messages.c_str());
      }
    }
    for (const std::int64_t v : res.latency_ns) {
      ours_hist.add(v);
    }
    all_latency.insert(all_latency.end(), res.latency_ns.begin(), res.latency_ns.end());
    all_compute.insert(all_compute.end(), res.compute_ns.begin(), res.compute_ns.end());
    overruns += res.overruns;
    missed += res.missed;
    if (rig && o.stages) {
      for (std::size_t s = 0; s < cr10::firmware::kStageCount; ++s) {
        const cr10::platform::PerfStats p = rig->core->stats().stage_ns[s].snapshot();
        cr10::platform::PerfStats& acc = stage_stats[s];
        if (p.count > 0) {
          acc.mean_ns = (acc.mean_ns * static_cast<double>(acc.count) +
                         p.mean_ns * static_cast<double>(p.count)) /
                        static_cast<double>(acc.count + p.count);
          acc.max_ns = std::max(acc.max_ns, p.max_ns);
          acc.count += p.count;
        }
      }
    }
    if (rig) {
      rig->link.link->deactivate();
    }

    if (o.compare) {
      std::string out;
      std::string error;
      if (!run_capture(cyclictest_args(o, ticks_per_round), out, error)) {
        std::fprintf(stderr, "cr10-jitter: %s\n", error.c_str());
        return 3;
      }
      const cr10::jitter::CyclictestResult ct = cr10::jitter::parse_cyclictest_output(out);
      if (!ct.ok) {
        std::fprintf(stderr, "cr10-jitter: cyclictest output not understood: %s\n",
                     ct.error.c_str());
        return 3;
      }
      if (ct.have_histogram) {
        theirs_hist.merge(ct.histogram);
      } else {
        theirs_have_hist = false;
      }
      theirs_overflows += ct.overflows;
      theirs_max_summary = std::max(theirs_max_summary, ct.max_ns);
    }
  }

  std::printf("\nwake-up latency (deadline -> return from clock_nanosleep):\n");
  print_stats("  PeriodicTimer", cr10::jitter::sample_stats(all_latency));
  std::printf("  overruns %llu (missed periods %llu), above %d us: %llu\n",
              static_cast<unsigned long long>(overruns), static_cast<unsigned long long>(missed),
              o.histogram_us, static_cast<unsigned long long>(ours_hist.overflow));
  std::printf("histogram:\n%s", cr10::jitter::render_histogram(ours_hist).c_str());

  if (o.core) {
    std::printf("\ntick compute (core.tick() between two clock reads):\n");
    print_stats("  ControlCore::tick", cr10::jitter::sample_stats(all_compute));
    if (o.stages) {
      std::printf("  stages (stage clock on):\n");
      for (std::size_t s = 0; s < cr10::firmware::kStageCount; ++s) {
        std::printf("    %-10s mean %8.3f us  max %9.2f us\n",
                    cr10::firmware::to_string(static_cast<cr10::firmware::Stage>(s)),
                    stage_stats[s].mean_ns * 1e-3, us(stage_stats[s].max_ns));
      }
    }
  }

  if (o.compare) {
    const cr10::jitter::ComparedFigures ours = cr10::jitter::compared_figures(ours_hist);
    std::printf("\ncomparison with cyclictest (both from 1 us histograms, nearest rank):\n");
    if (theirs_have_hist) {
      const cr10::jitter::ComparedFigures theirs = cr10::jitter::compared_figures(theirs_hist);
      print_ratio("p50", ours.p50_ns, theirs.p50_ns);
      print_ratio("p99", ours.p99_ns, theirs.p99_ns);
      print_ratio("p99.9", ours.p999_ns, theirs.p999_ns);
      print_ratio("max", ours.max_ns, theirs.max_ns);
      if (theirs_overflows > 0) {
        std::printf(
            "  cyclictest: %llu samples above %d us (their percentiles there are its "
            "max)\n",
            static_cast<unsigned long long>(theirs_overflows), o.histogram_us);
      }
      std::printf("cyclictest histogram:\n%s", cr10::jitter::render_histogram(theirs_hist).c_str());
    } else {
      print_ratio("max", ours.max_ns, theirs_max_summary);
    }
  }

  const std::int64_t max_ns =
      all_latency.empty() ? 0 : cr10::jitter::sample_stats(all_latency).max_ns;
  if (cr10::jitter::exceeds_max_latency(max_ns, o.max_latency_us)) {
    std::printf("\nFAIL: max wake-up latency %.1f us > %.1f us\n", us(max_ns), o.max_latency_us);
    return 1;
  }
  if (o.max_latency_us > 0.0) {
    std::printf("\nPASS: max wake-up latency %.1f us <= %.1f us\n", us(max_ns), o.max_latency_us);
  }
  return 0;
}
