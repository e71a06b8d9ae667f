#include "app/runner.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "app/status_line.hpp"
#include "control/kinematics.hpp"
#include "estimation/beta.hpp"
#include "estimation/motion_window.hpp"
#include "estimation/percentile.hpp"
#include "firmware/csv_logger.hpp"
#include "hal/link_activation.hpp"
#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"

namespace cr10::app {
namespace {

//! The samples of one figure within a fixed memory: every sample until the capacity is reached,
//! then every second one (the stored ones thinned in place), then every fourth, ...: a uniform
//! subsample of the whole run for its percentiles, however long it runs. The maximum is exact.
class DecimatingSamples {
 public:
  explicit DecimatingSamples(std::size_t capacity) : capacity_(capacity) { v_.reserve(capacity); }
  void add(double x) {
    max_ = n_ == 0 ? x : std::max(max_, x);
    const std::uint64_t i = n_++;
    if (i % stride_ != 0) {
      return;
    }
    if (v_.size() == capacity_) {
      // Sample k of v_ is sample k * stride_ of the run: keep the even ones.
      std::size_t j = 0;
      for (std::size_t k = 0; k < v_.size(); k += 2) {
        v_[j++] = v_[k];
      }
      v_.resize(j);
      stride_ *= 2;
      if (i % stride_ != 0) {
        return;
      }
    }
    v_.push_back(x);
  }
  [[nodiscard]] double percentile(double q) const { return estimation::nearest_rank(v_, q); }
  [[nodiscard]] double max() const { return n_ == 0 ? 0.0 : max_; }

 private:
  std::size_t capacity_;
  std::vector<double> v_;
  std::uint64_t n_ = 0;
  std::uint64_t stride_ = 1;
  double max_ = 0.0;
};

struct PathCollector {
  // The executed TCP path for the summary's beta: the first kSummaryPathSamples samples.
  std::vector<double> t_s, x_m, y_m;
  DecimatingSamples compute_ns{kSummaryStatSamples};
  DecimatingSamples latency_ns{kSummaryStatSamples};
  // Completion time over the whole run, streaming: first and last sample above the threshold.
  bool have_prev = false;
  double prev_t_s = 0.0, prev_x_m = 0.0, prev_y_m = 0.0;
  double first_move_s = -1.0, last_move_s = -1.0;
  std::uint64_t path_samples = 0;
  std::uint64_t active_ticks = 0;
  std::uint64_t limited_ticks = 0;
  std::uint32_t faults_seen = 0;
  std::uint32_t faults_prev = 0;
  bool refused_prev = false;
  PathCollector() {
    t_s.reserve(kSummaryPathSamples);
    x_m.reserve(kSummaryPathSamples);
    y_m.reserve(kSummaryPathSamples);
  }
};

}  // namespace

RunSummary run_session(const config::TeleopConfig& config, hal::Joystick& joystick,
                       hal::RobotLink& link, const RunOptions& options) {
  RunSummary summary;
  std::string error;
  // The first activation, before the loop: the only one the run waits for. A re-arm during
  // the run is requested by the core from its tick and followed through read().
  if (!hal::activate_and_wait(link, error, options.stop_flag)) {
    summary.error = std::string("robot link ") + link.name() + ": " + error;
    link.deactivate();
    return summary;
  }

  // The ring is large (about 1.3 MB): keep it off the stack.
  auto ring = std::make_unique<firmware::RecordRing>();
  std::unique_ptr<platform::Clock> clock;
  platform::ManualClock* manual = nullptr;
  if (options.realtime) {
    clock = std::make_unique<platform::MonotonicClock>();
  } else {
    auto m = std::make_unique<platform::ManualClock>(1'000'000'000);
    manual = m.get();
    clock = std::move(m);
  }
  platform::MonotonicClock stage_clock;
  // A live device (no known end) gets the restart interlock; a scripted or recorded operator
  // holds the deadman from its first sample by design.
  firmware::CoreConfig core_config = config.core;
  core_config.startup_release_required = options.session_end_s < 0.0;
  firmware::ControlCore core(config.model, core_config, joystick, link, *ring,
                             options.measure_compute ? &stage_clock : nullptr);

  firmware::CsvLogger logger(*ring, config.model);
  summary.log_path = options.log_path;
  if (!options.log_path.empty() && !logger.open(options.log_path, error)) {
    summary.error = error;
    link.deactivate();
    return summary;
  }
  // Telemetry and the status line hang off the logger's observer: never the tick's thread.
  std::unique_ptr<TelemetrySender> telemetry;
  if (options.telemetry.enabled()) {
    telemetry = std::make_unique<TelemetrySender>(config.model, options.telemetry);
    if (!telemetry->open(error)) {
      summary.error = error;
      link.deactivate();
      return summary;
    }
  }
  TelemetrySender* tele = telemetry.get();
  StatusLine status(options.status_line, config.model);
  PathCollector path;
  const control::Cr10Model& model = config.model;
  std::FILE* notices = options.notices;
  logger.set_observer([&path, &model, notices, tele, &status,
                       &link](const firmware::TickRecord& r) {
    if (tele != nullptr) {
      tele->offer(r);
    }
    // Operator notices: each new fault cause once, and a refused re-arm once per refusal.
    if (notices != nullptr) {
      const double t = static_cast<double>(r.t_ns) * 1e-9;
      const std::uint32_t new_faults = r.faults & ~path.faults_prev;
      for (unsigned b = 0; b < firmware::kFaultBitCount; ++b) {
        const std::uint32_t bit = 1U << b;
        if ((new_faults & bit) != 0U) {
          status.interrupt();
          // The link's own words for a link or robot fault (RobotLink::last_error(): this is the
          // logger's side, never the tick's).
          std::string why;
          if ((bit & (firmware::kFaultLink | firmware::kFaultRobot)) != 0U) {
            why = link.last_error();
          }
          std::fprintf(notices, "cr10-teleop: %.3f s: FAULT %s: %s%s%s%s\n", t,
                       firmware::fault_name(bit), firmware::fault_text(bit),
                       why.empty() ? "" : " (link: ", why.c_str(), why.empty() ? "" : ")");
        }
      }
      const bool refused = (r.events & firmware::kEventRearmRefused) != 0U;
      if (refused && !path.refused_prev) {
        status.interrupt();
        std::fprintf(notices,
                     "cr10-teleop: %.3f s: re-arm refused: the arm moves or is off its hold "
                     "(measured); release and press the deadman again once it is still\n",
                     t);
      }
      path.refused_prev = refused;
      // The re-activations the core asked for (they run on the link's side, the tick does
      // not wait): their result, in the link's words.
      if ((r.events & firmware::kEventActivationSucceeded) != 0U) {
        status.interrupt();
        std::fprintf(notices,
                     "cr10-teleop: %.3f s: robot link %s active again; press the deadman to arm\n",
                     t, link.name());
      }
      if ((r.events & firmware::kEventActivationFailed) != 0U) {
        status.interrupt();
        const std::string why = link.last_error();
        std::fprintf(notices,
                     "cr10-teleop: %.3f s: re-activation of robot link %s failed: %s; release "
                     "and press the deadman to try again\n",
                     t, link.name(), why.c_str());
      }
    }
    status.update(r);
    path.faults_prev = r.faults;
    control::Vec6 q;
    for (int i = 0; i < control::kJoints; ++i) {
      q[i] = r.q_rad[static_cast<std::size_t>(i)];
    }
    if (!q.allFinite()) {
      path.faults_seen |= r.faults;
      return;  // invalid feedback (a FAULT): no path sample
    }
    const control::Vec3 p = control::tcp_pose(model, q).translation();
    const double t_s = static_cast<double>(r.t_ns) * 1e-9;
    if (path.have_prev) {
      if (estimation::is_moving(path.prev_x_m, path.prev_y_m, p.x(), p.y(), t_s - path.prev_t_s)) {
        if (path.first_move_s < 0.0) {
          path.first_move_s = t_s;  // as the stored-path window: the later sample of the pair
        }
        path.last_move_s = t_s;
      }
    }
    path.have_prev = true;
    path.prev_t_s = t_s;
    path.prev_x_m = p.x();
    path.prev_y_m = p.y();
    ++path.path_samples;
    if (path.t_s.size() < kSummaryPathSamples) {
      path.t_s.push_back(t_s);
      path.x_m.push_back(p.x());
      path.y_m.push_back(p.y());
    }
    path.compute_ns.add(static_cast<double>(r.compute_ns));
    if (r.latency_ns >= 0) {
      path.latency_ns.add(static_cast<double>(r.latency_ns));
    }
    if (r.state == firmware::CoreState::kActive) {
      ++path.active_ticks;
      if (r.limit_flags != 0U) {
        ++path.limited_ticks;
      }
    }
    path.faults_seen |= r.faults;
  });

  const auto period_ns = static_cast<std::int64_t>(config.core.period_s * 1e9);
  const double end_s = options.duration_s > 0.0       ? options.duration_s
                       : options.session_end_s >= 0.0 ? options.session_end_s + options.settle_s
                                                      : 1e18;
  double next_progress_s = 1.0;
  double stop_request_s = -1.0;  // when the stop request reached the core [s]

  if (options.realtime) {
    if (options.enter_realtime) {
      const platform::RealtimeReport rep = platform::enter_realtime(options.realtime_request);
      if (!rep.all_ok()) {
        std::fprintf(stderr, "warning: realtime set-up incomplete:\n%s", rep.messages.c_str());
      }
    }
    logger.start_thread();
  }
  platform::PeriodicTimer timer(*clock, period_ns);
  timer.start(clock->now_ns() + period_ns);
  const std::int64_t t_start_ns = clock->now_ns();
  for (;;) {
    platform::TickInfo info;
    if (manual != nullptr) {
      manual->advance_ns(period_ns);
      info.wake_ns = manual->now_ns();
    } else {
      info = timer.wait_next();
    }
    if (core.stats().ticks == 0) {
      summary.t0_ns = info.wake_ns;
    }
    core.tick(info.wake_ns, static_cast<std::uint32_t>(info.missed));
    if (manual != nullptr && ring->size_approx() > firmware::kRecordRingCapacity / 2) {
      logger.drain();
    }
    const double t_s = static_cast<double>(info.wake_ns - t_start_ns) * 1e-9;
    if (options.progress && t_s >= next_progress_s) {
      options.progress(t_s);
      next_progress_s += 1.0;
    }
    // SAFETY-CRITICAL: every way a run ends is a stop request that the core acts on like a
    // deadman release (controlled stop within the deceleration limits); the loop is left only
    // when the commanded motion is at rest, never while the arm moves.
    if (!core.stop_requested()) {
      if (options.stop_flag != nullptr && options.stop_flag->load()) {
        summary.stop_reason = "stop request (signal)";
      } else if (t_s >= end_s) {
        summary.stop_reason = options.duration_s > 0.0 ? "end of --duration" : "end of input";
      }
      if (!summary.stop_reason.empty()) {
        core.request_stop();
        stop_request_s = t_s;
      }
    } else if (core.at_rest()) {
      summary.stop_time_s = t_s - stop_request_s;
      break;
    } else if (t_s - stop_request_s > kStopTimeout_s) {
      // Unreachable with a working limiter (a stop takes well under a second); reported as a
      // run-time failure, never taken silently.
      summary.stop_time_s = t_s - stop_request_s;
      summary.stop_error =
          "the controlled stop did not complete within " + std::to_string(kStopTimeout_s) + " s";
      break;
    }
  }
  logger.stop();
  if (telemetry) {
    telemetry->stop();
    summary.telemetry = telemetry->stats();
  }
  status.finish();  // the summary starts on a line of its own
  link.deactivate();
  if (const hal::LinkFault f = link.fault(); f != hal::LinkFault::kNone) {
    summary.link_fault = std::string(hal::to_string(f)) + ": " + link.last_error();
  }
  summary.log_rows = logger.rows_written();
  summary.log_error = logger.error();

  const firmware::CoreStats& st = core.stats();
  summary.ticks = st.ticks;
  summary.missed_periods = st.missed_periods;
  summary.overruns = options.realtime ? timer.overruns() : 0;
  summary.record_drops = st.record_drops;
  summary.faults_entered = st.faults_entered;
  summary.commands_sent = st.commands_sent;
  summary.realtime = options.realtime;
  summary.commands_out = st.commands_out;
  summary.commands_dropped = st.commands_dropped;
  summary.final_state = core.state();
  summary.faults = core.faults();
  summary.fault_causes_seen = path.faults_seen;
  summary.compute_median_ns = path.compute_ns.percentile(0.5);
  summary.compute_p99_ns = path.compute_ns.percentile(0.99);
  summary.compute_max_ns = path.compute_ns.max();
  summary.latency_median_ns = path.latency_ns.percentile(0.5);
  summary.latency_max_ns = path.latency_ns.max();
  summary.limit_active_fraction = path.active_ticks > 0 ? static_cast<double>(path.limited_ticks) /
                                                              static_cast<double>(path.active_ticks)
                                                        : 0.0;

  // Completion time: first to last sample whose TCP speed exceeds the motion threshold (the
  // whole run); beta: over the same window within the stored path (its first samples).
  if (path.first_move_s >= 0.0 && path.last_move_s > path.first_move_s) {
    summary.completion_time_s = path.last_move_s - path.first_move_s;
  }
  summary.path_samples_total = path.path_samples;
  summary.path_samples_used = path.t_s.size();
  const estimation::MotionWindow w = estimation::find_motion_window(path.t_s, path.x_m, path.y_m);
  if (w.found && w.last > w.first) {
    const auto b = static_cast<std::ptrdiff_t>(w.first);
    const auto e = static_cast<std::ptrdiff_t>(w.last + 1);
    const std::vector<double> t(path.t_s.begin() + b, path.t_s.begin() + e);
    const std::vector<double> x(path.x_m.begin() + b, path.x_m.begin() + e);
    const std::vector<double> y(path.y_m.begin() + b, path.y_m.begin() + e);
    estimation::BetaOptions bo;
    bo.speed_threshold = estimation::kMotionThreshold_mps;
    bo.trim_fraction = estimation::kBetaTrim;
    bo.nonlinear = false;
    const estimation::BetaResult br = estimation::estimate_beta(t, x, y, bo);
    summary.beta_ok = br.ok;
    summary.beta = br.beta;
    summary.beta_r2 = br.r2;
    summary.beta_n = br.n;
  }
  return summary;
}

void print_summary(const RunSummary& s, std::FILE* out) {
  std::fprintf(
      out, "ticks            %llu (overruns %llu, missed periods %llu, record drops %llu)\n",
      static_cast<unsigned long long>(s.ticks), static_cast<unsigned long long>(s.overruns),
      static_cast<unsigned long long>(s.missed_periods),
      static_cast<unsigned long long>(s.record_drops));
  std::fprintf(out, "compute          median %.2f us, p99 %.2f us, max %.2f us\n",
               s.compute_median_ns * 1e-3, s.compute_p99_ns * 1e-3, s.compute_max_ns * 1e-3);
  std::fprintf(out,
               "latency          median %.3f ms, max %.3f ms (joystick sample -> command sent)\n",
               s.latency_median_ns * 1e-6, s.latency_max_ns * 1e-6);
  std::fprintf(out,
               "commands         %llu written and accepted, %llu sent, %llu dropped (superseded "
               "or never sent)\n",
               static_cast<unsigned long long>(s.commands_sent),
               static_cast<unsigned long long>(s.commands_out),
               static_cast<unsigned long long>(s.commands_dropped));
  if (s.realtime) {
    std::fprintf(out, "log time 0       CLOCK_MONOTONIC %lld ns (the first tick)\n",
                 static_cast<long long>(s.t0_ns));
  }
  std::fprintf(out, "completion time  %.3f s (TCP speed > %.3f m/s)\n", s.completion_time_s,
               estimation::kMotionThreshold_mps);
  if (s.beta_ok) {
    std::fprintf(out, "beta             %.4f (R2 %.3f, N %zu) of the executed TCP path%s\n", s.beta,
                 s.beta_r2, s.beta_n,
                 s.path_samples_used < s.path_samples_total ? " (its first samples)" : "");
  } else {
    std::fprintf(out, "beta             n/a (not enough motion)\n");
  }
  std::fprintf(out, "limits active    %.1f %% of ACTIVE ticks\n", 100.0 * s.limit_active_fraction);
  std::fprintf(out, "final state      %s, faults 0x%x (seen 0x%x), faults entered %llu\n",
               firmware::to_string(s.final_state), s.faults, s.fault_causes_seen,
               static_cast<unsigned long long>(s.faults_entered));
  for (unsigned b = 0; b < firmware::kFaultBitCount; ++b) {
    const std::uint32_t bit = 1U << b;
    if ((s.fault_causes_seen & bit) != 0U) {
      std::fprintf(out, "fault cause      %s: %s%s\n", firmware::fault_name(bit),
                   firmware::fault_text(bit),
                   (s.faults & bit) != 0U ? " (latched at the end)" : "");
    }
  }
  if (!s.link_fault.empty()) {
    std::fprintf(out, "link fault       %s (latched at the end)\n", s.link_fault.c_str());
  }
  if (!s.stop_reason.empty()) {
    std::fprintf(out, "stopped by       %s, at rest %.3f s later\n", s.stop_reason.c_str(),
                 s.stop_time_s);
  }
  if (!s.stop_error.empty()) {
    std::fprintf(out, "STOP FAILED      %s\n", s.stop_error.c_str());
  }
  if (s.telemetry.enabled) {
    const TelemetryStats& t = s.telemetry;
    std::fprintf(
        out, "telemetry        %s: %llu sent of %llu (ring drops %llu, send errors %llu)\n",
        t.target.c_str(), static_cast<unsigned long long>(t.sent),
        static_cast<unsigned long long>(t.offered), static_cast<unsigned long long>(t.ring_drops),
        static_cast<unsigned long long>(t.send_errors));
  }
  if (!s.log_path.empty()) {
    if (s.log_error.empty()) {
      std::fprintf(out, "log              %llu rows to %s\n",
                   static_cast<unsigned long long>(s.log_rows), s.log_path.c_str());
    } else {
      std::fprintf(out, "log              FAILED: %s\n", s.log_error.c_str());
    }
  }
}

}  // namespace cr10::app
