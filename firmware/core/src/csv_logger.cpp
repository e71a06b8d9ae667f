#include "firmware/csv_logger.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>

#include "control/kinematics.hpp"
#include "control/shaping.hpp"

namespace cr10::firmware {
namespace {

// Fixed ('f') or shortest-of ('g') notation with the given precision.
void append(std::string& out, char notation, int precision, double v) {
  char buf[48];
  const int n = notation == 'f' ? std::snprintf(buf, sizeof buf, "%.*f", precision, v)
                                : std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  if (n > 0) {
    out.append(buf, static_cast<std::size_t>(std::min(n, static_cast<int>(sizeof buf) - 1)));
  }
}

void append_int(std::string& out, long long v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%lld", v);
  if (n > 0) {
    out.append(buf, static_cast<std::size_t>(n));
  }
}

control::Vec6 vec(const hal::JointArray& a) {
  control::Vec6 v;
  for (int i = 0; i < control::kJoints; ++i) {
    v[i] = a[static_cast<std::size_t>(i)];
  }
  return v;
}

}  // namespace

const char* csv_header() noexcept {
  return "t_s,tick,state,mode,faults,joy_vx,joy_vy,buttons,curvature,gain,cmd_vx_mps,cmd_vy_mps,"
         "shape_flags,limit_flags,lambda,"
         "q_cmd1_rad,q_cmd2_rad,q_cmd3_rad,q_cmd4_rad,q_cmd5_rad,q_cmd6_rad,"
         "qd_cmd1_radps,qd_cmd2_radps,qd_cmd3_radps,qd_cmd4_radps,qd_cmd5_radps,qd_cmd6_radps,"
         "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,"
         "tau1_nm,tau2_nm,tau3_nm,tau4_nm,tau5_nm,tau6_nm,"
         "tcp_x_m,tcp_y_m,tcp_z_m,tcp_cmd_x_m,tcp_cmd_y_m,tcp_cmd_z_m,"
         "input_t_s,cmd_seq,sent_seq,sent_t_s,latency_ns,compute_ns,missed,events,fault_causes,"
         "lag_m,lag_s,ref_s_m,ref_x_m,ref_y_m,intended_x_m,intended_y_m,path_curvature_per_m,"
         "path_flags";
}

std::string format_csv_row(const TickRecord& r, const control::Cr10Model& model) {
  std::string s;
  s.reserve(kCsvRowReserve);
  format_csv_row(r, model, s);
  return s;
}

void format_csv_row(const TickRecord& r, const control::Cr10Model& model, std::string& s) {
  s.clear();
  append(s, 'f', 6, static_cast<double>(r.t_ns) * 1e-9);
  s += ',';
  append_int(s, static_cast<long long>(r.tick));
  s += ',';
  s += to_string(r.state);
  s += ',';
  s += control::to_string(static_cast<control::ShapingMode>(r.mode));
  s += ',';
  append_int(s, r.faults);
  for (double v : {static_cast<double>(r.joy_vx), static_cast<double>(r.joy_vy)}) {
    s += ',';
    append(s, 'g', 7, v);
  }
  s += ',';
  append_int(s, r.buttons);
  for (double v : {r.curvature, r.gain, r.cmd_vx_mps, r.cmd_vy_mps}) {
    s += ',';
    append(s, 'g', 9, v);
  }
  s += ',';
  append_int(s, r.shape_flags);
  s += ',';
  append_int(s, r.limit_flags);
  s += ',';
  append(s, 'g', 6, r.lambda);
  for (const auto* arr : {&r.q_cmd_rad, &r.qd_cmd_radps, &r.q_rad, &r.tau_nm}) {
    for (double v : *arr) {
      s += ',';
      append(s, 'g', 10, v);
    }
  }
  const control::Vec3 p = control::tcp_pose(model, vec(r.q_rad)).translation();
  const control::Vec3 pc = control::tcp_pose(model, vec(r.q_cmd_rad)).translation();
  for (double v : {p.x(), p.y(), p.z(), pc.x(), pc.y(), pc.z()}) {
    s += ',';
    append(s, 'f', 9, v);
  }
  s += ',';
  append(s, 'f', 6, static_cast<double>(r.input_time_ns) * 1e-9);
  s += ',';
  append_int(s, static_cast<long long>(r.cmd_sequence));
  s += ',';
  append_int(s, static_cast<long long>(r.sent_sequence));
  s += ',';
  if (r.sent_time_ns >= 0) {
    append(s, 'f', 9, static_cast<double>(r.sent_time_ns) * 1e-9);
  } else {
    s += "-1";  // nothing sent since the previous tick
  }
  s += ',';
  append_int(s, r.latency_ns);
  s += ',';
  append_int(s, r.compute_ns);
  s += ',';
  append_int(s, r.missed);
  s += ',';
  append_int(s, r.events);
  s += ',';
  if (r.faults == 0U) {
    s += "none";
  }
  for (unsigned b = 0; b < kFaultBitCount; ++b) {
    const std::uint32_t bit = 1U << b;
    if ((r.faults & bit) != 0U) {
      if (s.back() != ',') {
        s += '+';
      }
      s += fault_name(bit);
    }
  }
  for (double v : {r.lag_m, r.lag_s, r.ref_s_m, r.ref_x_m, r.ref_y_m, r.intended_x_m,
                   r.intended_y_m, r.path_curvature_per_m}) {
    s += ',';
    append(s, 'g', 9, v);
  }
  s += ',';
  append_int(s, r.path_flags);
}

CsvLogger::CsvLogger(RecordRing& ring, const control::Cr10Model& model)
    : ring_(ring), model_(model) {
  line_.reserve(kCsvRowReserve);
}

CsvLogger::~CsvLogger() {
  stop();
}

void CsvLogger::fail(const char* what) {
  if (failed_) {
    return;
  }
  failed_ = true;
  const int err = errno;
  error_ = std::string(what) + " '" + path_ + "' failed after " + std::to_string(rows_) +
           " rows: " + (err != 0 ? std::strerror(err) : "unknown error");
}

bool CsvLogger::open(const std::string& path, std::string& error) {
  path_ = path == "-" ? std::string("stdout") : path;
  if (path == "-") {
    file_ = stdout;
    owns_file_ = false;
  } else {
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
      error = "cannot open log '" + path + "': " + std::strerror(errno);
      return false;
    }
    owns_file_ = true;
  }
  errno = 0;
  if (std::fprintf(file_, "%s\n", csv_header()) < 0) {
    fail("write to");
  }
  return true;
}

void CsvLogger::set_observer(std::function<void(const TickRecord&)> observer) {
  observer_ = std::move(observer);
}

std::size_t CsvLogger::drain() {
  std::size_t n = 0;
  TickRecord r;
  while (ring_.try_pop(r)) {
    if (file_ != nullptr && !failed_) {
      format_csv_row(r, model_, line_);  // into the reserved buffer: no allocation per row
      line_ += '\n';
      errno = 0;
      if (std::fwrite(line_.data(), 1, line_.size(), file_) != line_.size()) {
        fail("write to");
      } else {
        ++rows_;
      }
    } else if (file_ == nullptr) {
      ++rows_;
    }
    if (failed_) {
      ++write_errors_;
    }
    if (observer_) {
      observer_(r);
    }
    ++n;
  }
  return n;
}

void CsvLogger::start_thread(int interval_ms) {
  if (running_.exchange(true)) {
    return;
  }
  thread_ = std::thread([this, interval_ms] {
    while (running_.load(std::memory_order_acquire)) {
      if (drain() > 0 && file_ != nullptr && !failed_) {
        errno = 0;
        if (std::fflush(file_) != 0) {
          fail("write to");
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(interval_ms));
    }
  });
}

void CsvLogger::stop() {
  if (running_.exchange(false) && thread_.joinable()) {
    thread_.join();
  }
  drain();
  if (file_ != nullptr) {
    errno = 0;
    if (!failed_ && (std::fflush(file_) != 0 || std::ferror(file_) != 0)) {
      fail("write to");
    }
    if (owns_file_) {
      errno = 0;
      if (std::fclose(file_) != 0) {
        fail("closing");
      }
    }
    file_ = nullptr;
  }
}

}  // namespace cr10::firmware
