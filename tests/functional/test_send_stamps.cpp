// The send stamps of the run log against the ServoJ arrivals cr10-sim records, over real TCP on
// loopback: cr10-teleop and cr10-sim as processes (ports 39860-39888), CLOCK_MONOTONIC shared by
// both. Each logged send (sent_seq, sent_t_s) is paired with the arrival of the same ServoJ (by
// order and joint values) and the orderings that hold by causality are checked: the command's
// tick <= its arrival, sample receipt <= send, and send <= the next ServoJ's arrival (the sender
// stamps before it takes the next command). send <= its own arrival is not guaranteed: the stamp
// is read after send() returned, and on a busy host the receiver may run (and stamp) first;
// those inversions are counted and printed. Never a duration: the distributions are printed
// (the [.timing] case measures joystick event -> arrival for docs/performance.md).
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "test_files.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

using cr10::test::Child;
using cr10::test::slurp;
using cr10::test::wait_listening;

//! What the pairing needs of one run-log row.
struct Row {
  double t_s = 0.0;
  std::uint64_t cmd_seq = 0;
  std::uint64_t sent_seq = 0;
  double input_t_s = 0.0;
  double sent_t_s = -1.0;
  std::int64_t latency_ns = -1;
  std::array<double, 6> q_cmd_deg{};
};

std::vector<Row> read_log(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<Row> rows;
  if (!std::getline(in, line)) {
    return rows;
  }
  const std::vector<std::string> h = cr10::test::split_csv(line);
  const auto col = [&h](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    REQUIRE(it != h.end());
    return static_cast<std::size_t>(it - h.begin());
  };
  const std::size_t c_t = col("t_s");
  const std::size_t c_cmd = col("cmd_seq");
  const std::size_t c_sent = col("sent_seq");
  const std::size_t c_in = col("input_t_s");
  const std::size_t c_st = col("sent_t_s");
  const std::size_t c_lat = col("latency_ns");
  const std::size_t c_q = col("q_cmd1_rad");
  while (std::getline(in, line)) {
    const std::vector<std::string> f = cr10::test::split_csv(line);
    if (f.size() != h.size()) {
      continue;
    }
    Row r;
    r.t_s = std::stod(f[c_t]);
    r.cmd_seq = std::stoull(f[c_cmd]);
    r.sent_seq = std::stoull(f[c_sent]);
    r.input_t_s = std::stod(f[c_in]);
    r.sent_t_s = std::stod(f[c_st]);
    r.latency_ns = std::stoll(f[c_lat]);
    for (std::size_t j = 0; j < 6; ++j) {
      r.q_cmd_deg[j] = std::stod(f[c_q + j]) * 180.0 / std::numbers::pi;
    }
    rows.push_back(r);
  }
  return rows;
}

struct Arrival {
  std::int64_t arrival_ns = 0;
  std::array<double, 6> q_deg{};
};

std::vector<Arrival> read_servoj_log(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<Arrival> out;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const std::vector<std::string> f = cr10::test::split_csv(line);
    REQUIRE(f.size() == 7U);
    Arrival a;
    a.arrival_ns = std::stoll(f[0]);
    for (std::size_t j = 0; j < 6; ++j) {
      a.q_deg[j] = std::stod(f[j + 1]);
    }
    out.push_back(a);
  }
  return out;
}

//! Joint values equal within the logs' printing (10 significant digits of rad, 6 decimals of
//! degrees) [deg].
constexpr double kSameJoints_deg = 1e-5;
//! Commands closer than this to a neighbour cannot be told apart by their joints [deg].
constexpr double kDistinct_deg = 1e-3;

double joint_distance(const std::array<double, 6>& a, const std::array<double, 6>& b) {
  double d = 0.0;
  for (std::size_t j = 0; j < 6; ++j) {
    d = std::max(d, std::abs(a[j] - b[j]));
  }
  return d;
}

//! "log time 0       CLOCK_MONOTONIC <ns> ns" of the run summary.
std::int64_t summary_t0_ns(const std::string& out) {
  const std::string key = "CLOCK_MONOTONIC ";
  const std::size_t p = out.find(key);
  REQUIRE(p != std::string::npos);
  return std::stoll(out.substr(p + key.size()));
}

std::uint64_t summary_count(const std::string& out, const std::string& after) {
  const std::size_t p = out.find(after);
  REQUIRE(p != std::string::npos);
  std::size_t b = p;
  while (b > 0 && std::isdigit(static_cast<unsigned char>(out[b - 1])) != 0) {
    --b;
  }
  return std::stoull(out.substr(b, p - b));
}

struct Percentiles {
  double median = 0.0, p99 = 0.0, max = 0.0, min = 0.0;
  std::size_t n = 0;
};

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) {
    return p;
  }
  std::sort(v.begin(), v.end());
  const auto rank = [&v](double q) {
    return v[std::min(v.size() - 1,
                      static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1)];
  };
  p.median = rank(0.5);
  p.p99 = rank(0.99);
  p.max = v.back();
  p.min = v.front();
  return p;
}

std::string describe(const char* what, const Percentiles& p) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%s: n %zu, min %.1f us, median %.1f us, p99 %.1f us, max %.1f us", what, p.n,
                p.min * 1e-3, p.median * 1e-3, p.p99 * 1e-3, p.max * 1e-3);
  return buf;
}

//! One run of cr10-teleop against cr10-sim on loopback, paired.
struct Run {
  std::vector<Row> rows;
  std::vector<Arrival> arrivals;
  std::int64_t t0_ns = 0;
  std::string summary;
  // Paired sends: send -> arrival, and the command's joystick sample receipt -> arrival [ns].
  std::vector<double> send_to_arrival_ns;
  std::vector<double> sample_to_arrival_ns;
  std::vector<double> latency_ns;  //!< the log's sample receipt -> send
  // The same for the first command sent that carries a new joystick sample (the others repeat
  // a held sample, whose age grows until the next event): event -> send, event -> arrival.
  std::vector<double> first_latency_ns;
  std::vector<double> first_to_arrival_ns;
  std::size_t paired = 0;
  std::size_t distinct_sent = 0;        //!< logged sends whose joints tell them apart
  std::size_t arrival_before_send = 0;  //!< pairs whose arrival stamp precedes the send stamp
  std::size_t superseded_distinct = 0;  //!< never-sent commands whose joints tell them apart
  std::size_t superseded_arrived = 0;   //!< ... of which one arrived (must be 0)
};

//! Runs cr10-teleop with `teleop_args` against cr10-sim on base port `base` (dashboard; motion
//! base + 1, feedback base + 2) or, if those are taken, base + 9 or base + 18.
Run run_loopback(int base, const std::vector<std::string>& teleop_args,
                 const std::string& extra_yaml, const std::string& tag) {
  Run run;
  const std::string servoj_path = tag + "_servoj.csv";
  const std::string log_path = tag + ".csv";
  const std::string cfg_path = tag + ".yaml";
  // A port of the range may be in use as another connection's ephemeral port (the range is
  // inside ip_local_port_range): the simulator then exits at once, and the next ports are tried.
  Child sim;
  bool listening = false;
  int port = base;
  for (int attempt = 0; attempt < 6 && !listening; ++attempt) {
    port = base + 9 * (attempt % 3);
    sim = cr10::test::spawn_child({CR10_SIM_BIN, "--dashboard-port", std::to_string(port),
                                   "--motion-port", std::to_string(port + 1), "--feedback-port",
                                   std::to_string(port + 2), "--servoj-log", servoj_path},
                                  tag + "_sim");
    listening = wait_listening(port, 5.0);
    int st = 0;
    if (!listening || waitpid(sim.pid, &st, WNOHANG) == sim.pid) {
      listening = false;
      kill(sim.pid, SIGKILL);
      waitpid(sim.pid, &st, 0);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }
  INFO(slurp(sim.err_path));
  REQUIRE(listening);
  {
    std::ofstream f(cfg_path);
    f << "model_file: " << CR10_SOURCE_DIR << "/config/cr10_model.yaml\n"
      << "link:\n  dobot:\n    dashboard_port: " << port << "\n    motion_port: " << port + 1
      << "\n    feedback_port: " << port + 2 << "\n"
      << extra_yaml;
  }
  std::vector<std::string> args{CR10_TELEOP_BIN, "--config", cfg_path, "--link", "tcp:127.0.0.1",
                                "--allow-no-rt", "--quiet",  "--log",  log_path};
  args.insert(args.end(), teleop_args.begin(), teleop_args.end());
  Child teleop = cr10::test::spawn_child(args, tag);
  const int status = cr10::test::wait_child(teleop, 60.0);
  kill(sim.pid, SIGTERM);
  const int sim_status = cr10::test::wait_child(sim, 10.0);
  run.summary = slurp(teleop.out_path);
  INFO(run.summary << slurp(teleop.err_path) << slurp(sim.err_path));
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  REQUIRE(sim_status != -1);
  REQUIRE(WIFEXITED(sim_status));
  REQUIRE(WEXITSTATUS(sim_status) == 0);
  run.rows = read_log(log_path);
  run.arrivals = read_servoj_log(servoj_path);
  run.t0_ns = summary_t0_ns(run.summary);
  for (const std::string& p : {servoj_path, log_path, cfg_path, teleop.out_path, teleop.err_path,
                               sim.out_path, sim.err_path}) {
    std::remove(p.c_str());
  }

  // The command each sequence is, from the row that wrote it.
  std::map<std::uint64_t, std::size_t> written;
  for (std::size_t k = 0; k < run.rows.size(); ++k) {
    if (run.rows[k].cmd_seq != 0) {
      written[run.rows[k].cmd_seq] = k;
    }
  }
  const auto distinct = [&](std::uint64_t seq) {
    const Row& r = run.rows[written.at(seq)];
    for (const std::uint64_t n : {seq - 1, seq + 1}) {
      const auto it = written.find(n);
      if (it != written.end() &&
          joint_distance(run.rows[it->second].q_cmd_deg, r.q_cmd_deg) < kDistinct_deg) {
        return false;
      }
    }
    return true;
  };
  // Merge: sends and arrivals are both in sequence order (one connection, no reconnect).
  std::size_t next_arrival = 0;
  std::uint64_t prev_sent = 0;
  double prev_sent_input_t_s = -1e300;
  for (std::size_t k = 0; k < run.rows.size(); ++k) {
    const Row& r = run.rows[k];
    CHECK((r.latency_ns >= 0 || r.latency_ns == -1));
    if (r.sent_seq == 0) {
      CHECK(r.latency_ns == -1);
      CHECK(r.sent_t_s == -1.0);
      continue;
    }
    // Sent after the write that made it returned: written by an earlier row, newer than the
    // previous send, with its sample received before it was sent.
    const auto w = written.find(r.sent_seq);
    REQUIRE(w != written.end());
    CHECK(w->second < k);
    CHECK(r.sent_seq > prev_sent);
    REQUIRE(r.latency_ns >= 0);  // the scripted operator is valid on every tick
    const Row& cmd = run.rows[w->second];
    const auto send_ns = run.t0_ns + std::llround(r.sent_t_s * 1e9);
    const auto input_ns = run.t0_ns + std::llround(cmd.input_t_s * 1e9);
    CHECK(std::llabs(send_ns - input_ns - r.latency_ns) <= 1000);  // input_t_s: 1 us
    run.latency_ns.push_back(static_cast<double>(r.latency_ns));
    const bool first_of_sample = cmd.input_t_s != prev_sent_input_t_s;
    prev_sent_input_t_s = cmd.input_t_s;
    if (first_of_sample) {
      run.first_latency_ns.push_back(static_cast<double>(r.latency_ns));
    }
    // Superseded commands between the previous send and this one never arrive.
    for (std::uint64_t s = prev_sent + 1; s < r.sent_seq; ++s) {
      if (written.count(s) == 0 || !distinct(s)) {
        continue;
      }
      ++run.superseded_distinct;
      for (std::size_t a = next_arrival; a < run.arrivals.size(); ++a) {
        if (joint_distance(run.arrivals[a].q_deg, run.rows[written.at(s)].q_cmd_deg) <
            kSameJoints_deg) {
          ++run.superseded_arrived;
          break;
        }
        if (run.arrivals[a].arrival_ns > send_ns + 1'000'000'000) {
          break;
        }
      }
    }
    prev_sent = r.sent_seq;
    if (!distinct(r.sent_seq)) {
      continue;
    }
    ++run.distinct_sent;
    for (std::size_t a = next_arrival; a < run.arrivals.size(); ++a) {
      if (joint_distance(run.arrivals[a].q_deg, cmd.q_cmd_deg) < kSameJoints_deg) {
        const std::int64_t arrival = run.arrivals[a].arrival_ns;
        ++run.paired;
        CHECK(run.t0_ns + std::llround(cmd.t_s * 1e9) <= arrival);  // t_s: 1 us, before write()
        if (a + 1 < run.arrivals.size()) {
          CHECK(send_ns <= run.arrivals[a + 1].arrival_ns);
        }
        run.send_to_arrival_ns.push_back(static_cast<double>(arrival - send_ns));
        run.sample_to_arrival_ns.push_back(static_cast<double>(arrival - input_ns));
        if (first_of_sample) {
          run.first_to_arrival_ns.push_back(static_cast<double>(arrival - input_ns));
        }
        CHECK(input_ns <= send_ns);
        if (arrival < send_ns) {
          ++run.arrival_before_send;
        }
        next_arrival = a + 1;
        break;
      }
    }
  }
  return run;
}

void print(const Run& run, const char* title) {
  std::printf(
      "%s\n  %s\n  %s\n  %s\n  paired %zu of %zu distinct sends; arrival stamp before the "
      "send stamp: %zu\n",
      title, describe("send -> arrival", percentiles(run.send_to_arrival_ns)).c_str(),
      describe("sample receipt -> send (latency_ns)", percentiles(run.latency_ns)).c_str(),
      describe("sample receipt -> arrival", percentiles(run.sample_to_arrival_ns)).c_str(),
      run.paired, run.distinct_sent, run.arrival_before_send);
}

}  // namespace

TEST_CASE("each logged send is the ServoJ cr10-sim received, after its sample, before arrival",
          "[process][latency][tcp]") {
  const Run run =
      run_loopback(39860, {"--joystick", "pattern:ellipse,duration=100", "--duration", "4"}, "",
                   "proc_send_stamps");
  print(run, "V4, ServoJ every tick (8 ms)");
  REQUIRE(run.rows.size() > 300U);
  REQUIRE(run.distinct_sent > 200U);
  CHECK(run.paired == run.distinct_sent);  // every logged send arrived
  // Every command the link sent arrived; the summary counts those the log reported.
  const std::uint64_t out = summary_count(run.summary, " sent,");
  CHECK(run.arrivals.size() >= out);
  CHECK(run.arrivals.size() <= out + 3);  // sent after the last tick's read
}

TEST_CASE(
    "with a tick faster than the send period the superseded commands log -1 and never "
    "arrive",
    "[process][latency][tcp]") {
  const Run run =
      run_loopback(39863, {"--joystick", "pattern:ellipse,duration=100", "--duration", "4"},
                   "    servo_every_n_ticks: 2\n", "proc_send_stamps_n2");
  print(run, "V4, ServoJ every 2nd tick (16 ms)");
  REQUIRE(run.rows.size() > 300U);
  std::size_t none = 0;
  for (const Row& r : run.rows) {
    none += r.sent_seq == 0 ? 1U : 0U;
  }
  // Every other tick sends nothing: about half the rows log -1.
  CHECK(none >= run.rows.size() * 4 / 10);
  CHECK(run.superseded_distinct > 100U);
  CHECK(run.superseded_arrived == 0U);
  CHECK(run.paired == run.distinct_sent);
  const std::uint64_t dropped = summary_count(run.summary, " dropped");
  const std::uint64_t sent = summary_count(run.summary, " sent,");
  CHECK(dropped + 2 >= sent);  // as many superseded as sent, give or take the ends
  CHECK(run.arrivals.size() >= sent);
  CHECK(run.arrivals.size() <= sent + 3);
}

TEST_CASE("timing: joystick event -> ServoJ received, evemu replay at 8 ms in real time",
          "[.timing][latency]") {
  // The evemu source stamps each sample with its event's time on the tick clock (t0 + its
  // offset in the recording): a wall-clock replay, so sample receipt = the event.
  std::vector<double> first_to_arrival, first_latency, held_latency, send_to_arrival;
  std::size_t before = 0, paired = 0;
  for (int k = 0; k < 3; ++k) {
    const Run run = run_loopback(
        39866,
        {"--joystick", std::string("evemu:") + CR10_SOURCE_DIR + "/data/gamepad/xbox_ellipse.evemu",
         "--realtime"},
        "", "timing_send_stamps");
    print(run, ("evemu replay, run " + std::to_string(k + 1)).c_str());
    const auto append = [](std::vector<double>& to, const std::vector<double>& from) {
      to.insert(to.end(), from.begin(), from.end());
    };
    append(first_to_arrival, run.first_to_arrival_ns);
    append(first_latency, run.first_latency_ns);
    append(held_latency, run.latency_ns);
    append(send_to_arrival, run.send_to_arrival_ns);
    before += run.arrival_before_send;
    paired += run.paired;
  }
  constexpr double kGoal_ns = 8'000'000.0 + 50'000.0;  // one tick + 50 us
  const auto within = [](const std::vector<double>& v, double limit) {
    return v.empty() ? 0.0
                     : static_cast<double>(std::count_if(
                           v.begin(), v.end(), [limit](double x) { return x <= limit; })) /
                           static_cast<double>(v.size());
  };
  std::printf(
      "all runs (first command sent with each new sample)\n  %s\n  %s\n  within one tick + 50 us: "
      "%.1f %% (event -> arrival), %.1f %% (event -> send)\n"
      "every logged send (a held sample's age included)\n  %s\n  %s\n  arrival stamp before "
      "the send stamp: %zu of %zu\n",
      describe("event -> arrival", percentiles(first_to_arrival)).c_str(),
      describe("event -> send (latency_ns)", percentiles(first_latency)).c_str(),
      100.0 * within(first_to_arrival, kGoal_ns), 100.0 * within(first_latency, kGoal_ns),
      describe("sample receipt -> send (latency_ns)", percentiles(held_latency)).c_str(),
      describe("send -> arrival", percentiles(send_to_arrival)).c_str(), before, paired);
}
