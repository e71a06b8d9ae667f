#include "analysis/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>
#include <string_view>

#include "control/shaping.hpp"

namespace cr10::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kTarget = -1.0 / 3.0;

std::string fmt(double v, int precision) {
  if (!std::isfinite(v)) {
    return "nan";
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

std::string pm(const MeanStd& s, int precision) {
  if (s.n == 0) {
    return "n/a";
  }
  return fmt(s.mean, precision) + " ± " + fmt(s.std, precision);
}

std::string pct(double v) {
  if (!std::isfinite(v)) {
    return "n/a";
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.1f %%", v);
  return buf;
}

const ModeStats* find(const PatternStats& p, const char* mode) {
  const auto it = p.modes.find(mode);
  return it == p.modes.end() ? nullptr : &it->second;
}

double beta_value(const estimation::BetaResult& b) {
  return b.ok ? b.beta : kNaN;
}

}  // namespace

const std::vector<std::string>& run_columns() {
  static const std::vector<std::string> kColumns = {
      "name",
      "pattern",
      "mode",
      "rep",
      "completion_time_s",
      "mean_speed_mps",
      "beta",
      "beta_r2",
      "beta_n",
      "beta_nonlinear",
      "beta_input",
      "sum_peak_dtau_nmps",
      "rms_signed_sum_dtau_nmps",
      "sum_joint_rms_dtau_nmps",
      "fidelity_mean_m",
      "fidelity_max_m",
      "limit_active_fraction",
      "latency_median_ns",
      "latency_p99_ns",
      "latency_max_ns",
      "persona",
      "target_error_mean_m",
      "target_error_max_m",
      "target_progress",
      "effort_rate_rms_per_s",
      "effort_reversals",
      "lag_s",
      "lag_correlation",
      "stick_beta",
  };
  return kColumns;
}

std::vector<std::string> run_cells(const NamedRun& run) {
  const RunMetrics& m = run.metrics;
  const bool moved = m.motion.found;
  const auto moving = [moved](double v) { return moved ? v : kNaN; };
  return {
      run.name,
      run.pattern,
      run.mode,
      std::to_string(run.rep),
      fmt(moving(m.completion_time_s), 3),
      fmt(moving(m.mean_speed_mps), 4),
      fmt(beta_value(m.beta), 4),
      fmt(m.beta.ok ? m.beta.r2 : kNaN, 3),
      std::to_string(m.beta.n),
      fmt(m.beta.ok ? m.beta.beta_nonlinear : kNaN, 4),
      fmt(beta_value(m.beta_input), 4),
      fmt(moving(m.torque.sum_peak_abs_nmps), 3),
      fmt(moving(m.torque.rms_signed_sum_nmps), 3),
      fmt(moving(m.torque.sum_joint_rms_nmps), 3),
      fmt(m.fidelity.ok ? m.fidelity.mean_m : kNaN, 5),
      fmt(m.fidelity.ok ? m.fidelity.max_m : kNaN, 5),
      fmt(m.limit_active_fraction, 4),
      fmt(m.latency.n > 0 ? m.latency.median_ns : kNaN, 0),
      fmt(m.latency.n > 0 ? m.latency.p99_ns : kNaN, 0),
      fmt(m.latency.n > 0 ? m.latency.max_ns : kNaN, 0),
      run.persona,
      fmt(run.target.ok ? run.target.mean_m : kNaN, 5),
      fmt(run.target.ok ? run.target.max_m : kNaN, 5),
      fmt(run.target_progress >= 0.0 ? run.target_progress : kNaN, 4),
      fmt(m.effort.ok ? m.effort.rate_rms_per_s : kNaN, 4),
      m.effort.ok ? std::to_string(m.effort.reversals) : std::string("nan"),
      fmt(m.lag.ok ? m.lag.lag_s : kNaN, 4),
      fmt(m.lag.ok ? m.lag.correlation : kNaN, 4),
      fmt(beta_value(run.stick_beta), 4),
  };
}

void write_runs_text(std::ostream& out, const std::vector<NamedRun>& runs) {
  const std::vector<std::string>& cols = run_columns();
  std::vector<std::vector<std::string>> rows;
  rows.reserve(runs.size());
  std::vector<std::size_t> width(cols.size());
  for (std::size_t c = 0; c < cols.size(); ++c) {
    width[c] = cols[c].size();
  }
  for (const NamedRun& r : runs) {
    rows.push_back(run_cells(r));
    for (std::size_t c = 0; c < cols.size(); ++c) {
      width[c] = std::max(width[c], rows.back()[c].size());
    }
  }
  const auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      out << cells[c]
          << std::string(width[c] - cells[c].size() + (c + 1 < cells.size() ? 2 : 0), ' ');
    }
    out << '\n';
  };
  line(cols);
  for (const auto& r : rows) {
    line(r);
  }
}

void write_runs_csv(std::ostream& out, const std::vector<NamedRun>& runs) {
  const std::vector<std::string>& cols = run_columns();
  for (std::size_t c = 0; c < cols.size(); ++c) {
    out << (c ? "," : "") << cols[c];
  }
  out << '\n';
  for (const NamedRun& r : runs) {
    const std::vector<std::string> cells = run_cells(r);
    for (std::size_t c = 0; c < cells.size(); ++c) {
      out << (c ? "," : "") << cells[c];
    }
    out << '\n';
  }
}

void write_runs_json(std::ostream& out, const std::vector<NamedRun>& runs) {
  const std::vector<std::string>& cols = run_columns();
  out << "[\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::vector<std::string> cells = run_cells(runs[i]);
    out << "  {";
    for (std::size_t c = 0; c < cells.size(); ++c) {
      out << (c ? ", " : "") << '"' << cols[c] << "\": ";
      const bool text =
          cols[c] == "name" || cols[c] == "pattern" || cols[c] == "mode" || cols[c] == "persona";
      if (text) {
        out << '"';
        for (char ch : cells[c]) {
          if (ch == '"' || ch == '\\') {
            out << '\\';
          }
          out << ch;
        }
        out << '"';
      } else if (cells[c] == "nan") {
        out << "null";
      } else {
        out << cells[c];
      }
    }
    out << '}' << (i + 1 < runs.size() ? "," : "") << '\n';
  }
  out << "]\n";
}

std::string summary_line(const NamedRun& run) {
  const RunMetrics& m = run.metrics;
  char buf[512];
  if (!m.motion.found) {
    std::snprintf(buf, sizeof buf, "%s: mode %s, no motion above %.3f m/s", run.name.c_str(),
                  run.mode.c_str(), estimation::kMotionThreshold_mps);
    return buf;
  }
  std::snprintf(buf, sizeof buf,
                "%s: mode %s, T %.3f s, beta %s (R2 %.3f, N %zu, nonlinear %s), sum peak "
                "dtau/dt %.2f, RMS(sum dtau/dt) %.2f, sum joint RMS %.2f N m/s, fidelity mean "
                "%.1f max %.1f mm, limits %.1f %%, latency median %.3f ms",
                run.name.c_str(), run.mode.c_str(), m.completion_time_s,
                fmt(beta_value(m.beta), 4).c_str(), m.beta.r2, m.beta.n,
                fmt(m.beta.ok ? m.beta.beta_nonlinear : kNaN, 4).c_str(),
                m.torque.sum_peak_abs_nmps, m.torque.rms_signed_sum_nmps,
                m.torque.sum_joint_rms_nmps, m.fidelity.mean_m * 1e3, m.fidelity.max_m * 1e3,
                100.0 * m.limit_active_fraction, m.latency.median_ns * 1e-6);
  return buf;
}

MeanStd mean_std(const std::vector<double>& values) {
  MeanStd s;
  double sum = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) {
      sum += v;
      ++s.n;
    }
  }
  if (s.n == 0) {
    s.mean = kNaN;
    return s;
  }
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    double sq = 0.0;
    for (double v : values) {
      if (std::isfinite(v)) {
        sq += (v - s.mean) * (v - s.mean);
      }
    }
    s.std = std::sqrt(sq / static_cast<double>(s.n - 1));
  }
  return s;
}

std::vector<PatternStats> summarize(const std::vector<NamedRun>& runs,
                                    const std::vector<std::string>& patterns,
                                    const std::vector<std::string>& personas) {
  std::vector<PatternStats> out;
  for (const std::string& p : patterns) {
    for (const std::string& persona : personas) {
      PatternStats ps;
      ps.pattern = p;
      ps.persona = persona;
      std::map<std::string, std::vector<const NamedRun*>> by_run;
      std::map<std::string, std::vector<const RunMetrics*>> by_mode;
      for (const NamedRun& r : runs) {
        if (r.pattern == p && r.persona == persona) {
          by_mode[r.mode].push_back(&r.metrics);
          by_run[r.mode].push_back(&r);
        }
      }
      if (by_mode.empty()) {
        continue;
      }
      for (const auto& [mode, list] : by_mode) {
        const auto collect = [&list](auto getter) {
          std::vector<double> v;
          for (const RunMetrics* m : list) {
            v.push_back(getter(*m));
          }
          return mean_std(v);
        };
        const auto collect_run = [&by_run, &mode](auto getter) {
          std::vector<double> v;
          for (const NamedRun* r : by_run[mode]) {
            v.push_back(getter(*r));
          }
          return mean_std(v);
        };
        const auto moving = [](const RunMetrics& m, double v) { return m.motion.found ? v : kNaN; };
        ModeStats s;
        s.beta = collect([](const RunMetrics& m) { return beta_value(m.beta); });
        s.beta_nonlinear =
            collect([](const RunMetrics& m) { return m.beta.ok ? m.beta.beta_nonlinear : kNaN; });
        s.beta_input = collect([](const RunMetrics& m) { return beta_value(m.beta_input); });
        s.completion_s =
            collect([&](const RunMetrics& m) { return moving(m, m.completion_time_s); });
        s.sum_peak =
            collect([&](const RunMetrics& m) { return moving(m, m.torque.sum_peak_abs_nmps); });
        s.rms_signed =
            collect([&](const RunMetrics& m) { return moving(m, m.torque.rms_signed_sum_nmps); });
        s.sum_joint_rms =
            collect([&](const RunMetrics& m) { return moving(m, m.torque.sum_joint_rms_nmps); });
        s.fidelity_mean_m =
            collect([](const RunMetrics& m) { return m.fidelity.ok ? m.fidelity.mean_m : kNaN; });
        s.fidelity_max_m =
            collect([](const RunMetrics& m) { return m.fidelity.ok ? m.fidelity.max_m : kNaN; });
        s.mean_speed_mps =
            collect([&](const RunMetrics& m) { return moving(m, m.mean_speed_mps); });
        s.limit_fraction = collect([](const RunMetrics& m) { return m.limit_active_fraction; });
        s.effort_rms = collect(
            [](const RunMetrics& m) { return m.effort.ok ? m.effort.rate_rms_per_s : kNaN; });
        s.reversals = collect([](const RunMetrics& m) {
          return m.effort.ok ? static_cast<double>(m.effort.reversals) : kNaN;
        });
        s.lag_s = collect([](const RunMetrics& m) { return m.lag.ok ? m.lag.lag_s : kNaN; });
        s.target_mean_m =
            collect_run([](const NamedRun& r) { return r.target.ok ? r.target.mean_m : kNaN; });
        s.target_max_m =
            collect_run([](const NamedRun& r) { return r.target.ok ? r.target.max_m : kNaN; });
        s.target_progress = collect_run(
            [](const NamedRun& r) { return r.target_progress >= 0.0 ? r.target_progress : kNaN; });
        s.stick_beta = collect_run([](const NamedRun& r) { return beta_value(r.stick_beta); });
        ps.modes[mode] = s;
      }
      out.push_back(std::move(ps));
    }
  }
  return out;
}

double beta_deviation_reduction_pct(double beta_ref, double beta) {
  const double d_ref = std::abs(beta_ref - kTarget);
  if (!(d_ref > 0.0) || !std::isfinite(beta)) {
    return kNaN;
  }
  return 100.0 * (d_ref - std::abs(beta - kTarget)) / d_ref;
}

double change_pct(double ref, double x) {
  if (ref == 0.0 || !std::isfinite(ref) || !std::isfinite(x)) {
    return kNaN;
  }
  return 100.0 * (x - ref) / ref;
}

void write_study_markdown(std::ostream& out, const std::vector<PatternStats>& stats,
                          std::size_t repetitions) {
  out << "### Table 1: beta of the executed TCP path (mean ± std over " << repetitions
      << " repetitions)\n\n"
      << "Δ%: reduction of the deviation from −1/3 against traditional (direct) teleoperation, "
         "100·(|β_direct + 1/3| − |β + 1/3|)/|β_direct + 1/3|; positive = closer to −1/3.\n\n"
      << "| Pattern | traditional (direct) | paper | humanized | path | Δ% paper | Δ% humanized | "
         "Δ% path | humanized, nonlinear fit | operator input |\n"
      << "|---|---|---|---|---|---|---|---|---|---|\n";
  int closer = 0;
  int within = 0;
  int counted = 0;
  double sum_reduction = 0.0;
  int closer_path = 0;
  int within_path = 0;
  int counted_path = 0;
  int path_near_humanized = 0;  // path at most 0.02 farther from -1/3 than humanized
  double sum_reduction_path = 0.0;
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    const ModeStats* pa = find(p, "paper");
    const ModeStats* h = find(p, "humanized");
    const ModeStats* q = find(p, "path");
    const double red_p = d && pa ? beta_deviation_reduction_pct(d->beta.mean, pa->beta.mean) : kNaN;
    const double red_h = d && h ? beta_deviation_reduction_pct(d->beta.mean, h->beta.mean) : kNaN;
    const double red_q = d && q ? beta_deviation_reduction_pct(d->beta.mean, q->beta.mean) : kNaN;
    if (std::isfinite(red_h)) {
      ++counted;
      sum_reduction += red_h;
      closer += red_h > 0.0 ? 1 : 0;
    }
    if (std::isfinite(red_q)) {
      ++counted_path;
      sum_reduction_path += red_q;
      closer_path += red_q > 0.0 ? 1 : 0;
    }
    if (h && h->beta.n > 0 && std::abs(h->beta.mean - kTarget) <= 0.02) {
      ++within;
    }
    if (q && q->beta.n > 0 && std::abs(q->beta.mean - kTarget) <= 0.02) {
      ++within_path;
    }
    if (h && q && h->beta.n > 0 && q->beta.n > 0 &&
        std::abs(q->beta.mean - kTarget) <= std::abs(h->beta.mean - kTarget) + 0.02) {
      ++path_near_humanized;
    }
    out << "| " << p.pattern << " | " << (d ? pm(d->beta, 3) : "n/a") << " | "
        << (pa ? pm(pa->beta, 3) : "n/a") << " | " << (h ? pm(h->beta, 3) : "n/a") << " | "
        << (q ? pm(q->beta, 3) : "n/a") << " | " << pct(red_p) << " | " << pct(red_h) << " | "
        << pct(red_q) << " | " << (h ? pm(h->beta_nonlinear, 3) : "n/a") << " | "
        << (h ? pm(h->beta_input, 3) : "n/a") << " |\n";
  }
  out << "\nHumanized closer to −1/3 than traditional on " << closer << "/" << counted
      << " patterns, mean Δ " << pct(counted > 0 ? sum_reduction / counted : kNaN)
      << "; within ±0.02 of −1/3 on " << within << "/" << stats.size() << ". Path closer on "
      << closer_path << "/" << counted_path << ", mean Δ "
      << pct(counted_path > 0 ? sum_reduction_path / counted_path : kNaN)
      << "; within ±0.02 of −1/3 on " << within_path << "/" << stats.size()
      << "; at most 0.02 farther from −1/3 than humanized on " << path_near_humanized << "/"
      << stats.size() << ".\n\n";

  out << "### Table 2: completion time and torque rates (mean ± std)\n\n"
      << "Δ%: change of humanized against traditional, 100·(x_humanized − x_direct)/x_direct; "
         "negative = lower. Σ peak = Σ_j max|dτ_j/dt|; Σ RMS = sqrt(mean((Σ_j dτ_j/dt)²)), "
         "as the paper prints it [N·m/s].\n\n"
      << "| Pattern | T direct [s] | T humanized [s] | Δ% T | T path [s] | ΔT path [s] | "
         "Σ peak direct | Σ peak humanized | Δ% Σ peak | Σ peak path | Δ% | Σ RMS direct | "
         "Σ RMS humanized | Δ% Σ RMS | Σ RMS path | Δ% |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  int t_ok = 0;
  int rms_lower = 0;
  int peak_lower = 0;
  int n2 = 0;
  int n_path = 0;
  int rms_lower_path = 0;
  double dt_path_max = 0.0;
  const char* na_text = "n/a";
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    const ModeStats* h = find(p, "humanized");
    const ModeStats* q = find(p, "path");
    if (d == nullptr || h == nullptr) {
      continue;
    }
    ++n2;
    const double dt_q = q ? q->completion_s.mean - d->completion_s.mean : kNaN;
    const double dp_q = q ? change_pct(d->sum_peak.mean, q->sum_peak.mean) : kNaN;
    const double dr_q = q ? change_pct(d->rms_signed.mean, q->rms_signed.mean) : kNaN;
    if (q != nullptr) {
      ++n_path;
      dt_path_max = std::max(dt_path_max, std::abs(dt_q));
      rms_lower_path += std::isfinite(dr_q) && dr_q < 0.0 ? 1 : 0;
    }
    const double dt = change_pct(d->completion_s.mean, h->completion_s.mean);
    const double dp = change_pct(d->sum_peak.mean, h->sum_peak.mean);
    const double dr = change_pct(d->rms_signed.mean, h->rms_signed.mean);
    t_ok += std::isfinite(dt) && std::abs(dt) <= 2.0 ? 1 : 0;
    rms_lower += std::isfinite(dr) && dr < 0.0 ? 1 : 0;
    peak_lower += std::isfinite(dp) && dp < 0.0 ? 1 : 0;
    const std::string na = "n/a";
    out << "| " << p.pattern << " | " << pm(d->completion_s, 2) << " | " << pm(h->completion_s, 2)
        << " | " << pct(dt) << " | " << (q ? pm(q->completion_s, 2) : na) << " | "
        << (q ? fmt(dt_q, 2) : na) << " | " << pm(d->sum_peak, 2) << " | " << pm(h->sum_peak, 2)
        << " | " << pct(dp) << " | " << (q ? pm(q->sum_peak, 2) : na) << " | " << pct(dp_q) << " | "
        << pm(d->rms_signed, 2) << " | " << pm(h->rms_signed, 2) << " | " << pct(dr) << " | "
        << (q ? pm(q->rms_signed, 2) : na) << " | " << pct(dr_q) << " |\n";
  }
  out << "\nCompletion time within ±2 % of traditional on " << t_ok << "/" << n2
      << "; Σ RMS dτ/dt lower on " << rms_lower << "/" << n2 << "; Σ peak lower on " << peak_lower
      << "/" << n2 << " (humanized). Path: completion time at most "
      << (n_path > 0 ? fmt(dt_path_max, 2) : na_text) << " s from traditional's (its lag bound "
      << "lets it finish up to lag_max_s later); Σ RMS dτ/dt lower on " << rms_lower_path << "/"
      << n_path << ".\n\n";

  out << "### Table 3: further metrics (mean over repetitions)\n\n"
      << "Σ joint RMS = Σ_j sqrt(mean((dτ_j/dt)²)) [N·m/s]; fidelity = distance of the executed "
         "path from the intended path (command × K_v, integrated) [mm]; mean speed [m/s]; limits "
         "= share of ACTIVE ticks with any limit flag.\n\n"
      << "| Pattern | mode | mean speed | Σ joint RMS | Δ% | fidelity mean | fidelity max | "
         "limits |\n"
      << "|---|---|---|---|---|---|---|---|\n";
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    for (const control::ShapingMode sm : control::kShapingModes) {
      const char* mode = control::to_string(sm);
      const ModeStats* s = find(p, mode);
      if (s == nullptr) {
        continue;
      }
      const double dj = d ? change_pct(d->sum_joint_rms.mean, s->sum_joint_rms.mean) : kNaN;
      out << "| " << p.pattern << " | " << mode << " | " << fmt(s->mean_speed_mps.mean, 3) << " | "
          << fmt(s->sum_joint_rms.mean, 2) << " | "
          << (std::string_view(mode) == "direct" ? std::string("—") : pct(dj)) << " | "
          << fmt(s->fidelity_mean_m.mean * 1e3, 1) << " | " << fmt(s->fidelity_max_m.mean * 1e3, 1)
          << " | " << fmt(100.0 * s->limit_fraction.mean, 1) << " % |\n";
    }
  }
  out << '\n';
}

void write_study_csv(std::ostream& out, const std::vector<PatternStats>& stats) {
  out << "pattern,persona,mode,n,beta_mean,beta_std,beta_nonlinear_mean,beta_input_mean,"
         "beta_deviation_reduction_pct,completion_s_mean,completion_s_std,completion_change_pct,"
         "sum_peak_mean,sum_peak_std,sum_peak_change_pct,rms_signed_mean,rms_signed_std,"
         "rms_signed_change_pct,sum_joint_rms_mean,sum_joint_rms_change_pct,fidelity_mean_m,"
         "fidelity_max_m,mean_speed_mps,limit_fraction,target_error_mean_m,target_error_max_m,"
         "target_error_change_pct,target_progress,effort_rate_rms,effort_rate_rms_change_pct,"
         "effort_reversals,effort_reversals_change_pct,lag_s,stick_beta\n";
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    for (const control::ShapingMode sm : control::kShapingModes) {
      const char* mode = control::to_string(sm);
      const ModeStats* s = find(p, mode);
      if (s == nullptr) {
        continue;
      }
      const auto change = [d, s](const MeanStd ModeStats::*field) {
        return d ? change_pct((d->*field).mean, (s->*field).mean) : kNaN;
      };
      out << p.pattern << ',' << p.persona << ',' << mode << ',' << s->beta.n << ','
          << fmt(s->beta.mean, 5) << ',' << fmt(s->beta.std, 5) << ','
          << fmt(s->beta_nonlinear.mean, 5) << ',' << fmt(s->beta_input.mean, 5) << ','
          << fmt(d ? beta_deviation_reduction_pct(d->beta.mean, s->beta.mean) : kNaN, 2) << ','
          << fmt(s->completion_s.mean, 4) << ',' << fmt(s->completion_s.std, 4) << ','
          << fmt(change(&ModeStats::completion_s), 2) << ',' << fmt(s->sum_peak.mean, 4) << ','
          << fmt(s->sum_peak.std, 4) << ',' << fmt(change(&ModeStats::sum_peak), 2) << ','
          << fmt(s->rms_signed.mean, 4) << ',' << fmt(s->rms_signed.std, 4) << ','
          << fmt(change(&ModeStats::rms_signed), 2) << ',' << fmt(s->sum_joint_rms.mean, 4) << ','
          << fmt(change(&ModeStats::sum_joint_rms), 2) << ',' << fmt(s->fidelity_mean_m.mean, 6)
          << ',' << fmt(s->fidelity_max_m.mean, 6) << ',' << fmt(s->mean_speed_mps.mean, 5) << ','
          << fmt(s->limit_fraction.mean, 4) << ',' << fmt(s->target_mean_m.mean, 6) << ','
          << fmt(s->target_max_m.mean, 6) << ',' << fmt(change(&ModeStats::target_mean_m), 2) << ','
          << fmt(s->target_progress.mean, 4) << ',' << fmt(s->effort_rms.mean, 4) << ','
          << fmt(change(&ModeStats::effort_rms), 2) << ',' << fmt(s->reversals.mean, 2) << ','
          << fmt(change(&ModeStats::reversals), 2) << ',' << fmt(s->lag_s.mean, 4) << ','
          << fmt(s->stick_beta.mean, 5) << '\n';
    }
  }
}

namespace {

// "v (+d %)" against the direct value of the same cell; "v" for direct itself.
std::string with_change(const ModeStats* d, const ModeStats* s, const MeanStd ModeStats::*field,
                        double scale, int precision, bool is_direct) {
  if (s == nullptr || (s->*field).n == 0) {
    return "n/a";
  }
  std::string text = fmt((s->*field).mean * scale, precision);
  if (!is_direct && d != nullptr) {
    text += " (" + pct(change_pct((d->*field).mean, (s->*field).mean)) + ")";
  }
  return text;
}

}  // namespace

void write_tracking_markdown(std::ostream& out, const std::vector<PatternStats>& stats,
                             const std::vector<PatternStats>& noise, std::size_t repetitions) {
  std::vector<const char*> modes;
  for (const control::ShapingMode m : control::kShapingModes) {
    modes.push_back(control::to_string(m));
  }
  const auto header = [&](const char* first_cols, const char* rule) {
    out << first_cols;
    for (const char* m : modes) {
      out << " " << m << " |";
    }
    out << '\n' << rule;
    for (std::size_t i = 0; i < modes.size(); ++i) {
      out << "---|";
    }
    out << '\n';
  };

  out << "### Table T1: beta of the executed TCP path, closed-loop operator (mean ± std over "
      << repetitions << " seeds)\n\n"
      << "stick β: the operator's own input (Savitzky–Golay 41 samples, tremor out), direct "
         "mode. Bold: the mode closest to −1/3.\n\n";
  header("| Pattern | persona | stick β |", "|---|---|---|");
  std::map<std::string, int> beta_best;
  std::map<std::string, int> target_best;
  std::map<std::string, int> effort_best;
  std::map<std::string, int> reversal_best;
  std::map<std::string, std::vector<double>> target_rel;
  std::map<std::string, std::vector<double>> effort_rel;
  std::map<std::string, std::vector<double>> reversal_rel;
  const auto best_of = [&](const PatternStats& p, auto score) {
    const char* best = nullptr;
    double best_v = std::numeric_limits<double>::infinity();
    for (const char* m : modes) {
      const ModeStats* s = find(p, m);
      const double v = s ? score(*s) : kNaN;
      if (std::isfinite(v) && v < best_v) {
        best_v = v;
        best = m;
      }
    }
    return best;
  };
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    const char* bb = best_of(p, [](const ModeStats& s) { return std::abs(s.beta.mean - kTarget); });
    out << "| " << p.pattern << " | " << p.persona << " | " << (d ? pm(d->stick_beta, 3) : "n/a")
        << " |";
    for (const char* m : modes) {
      const ModeStats* s = find(p, m);
      const bool bold = bb != nullptr && std::string_view(bb) == m;
      out << ' ' << (bold ? "**" : "") << (s ? pm(s->beta, 3) : "n/a") << (bold ? "**" : "")
          << " |";
    }
    out << '\n';
    if (bb) {
      ++beta_best[bb];
    }
    if (const char* b = best_of(p, [](const ModeStats& s) { return s.target_mean_m.mean; })) {
      ++target_best[b];
    }
    if (const char* b = best_of(p, [](const ModeStats& s) { return s.effort_rms.mean; })) {
      ++effort_best[b];
    }
    if (const char* b = best_of(p, [](const ModeStats& s) { return s.reversals.mean; })) {
      ++reversal_best[b];
    }
    for (const char* m : modes) {
      const ModeStats* s = find(p, m);
      if (d && s) {
        target_rel[m].push_back(change_pct(d->target_mean_m.mean, s->target_mean_m.mean));
        effort_rel[m].push_back(change_pct(d->effort_rms.mean, s->effort_rms.mean));
        reversal_rel[m].push_back(change_pct(d->reversals.mean, s->reversals.mean));
      }
    }
  }
  out << '\n';

  out << "### Table T2: target error, mean [mm] (Δ% against direct), and the worst case\n\n"
      << "Distance of each executed TCP sample of the motion window from the displayed target "
         "(`hal::TargetPath`, the operator's own); max = mean over seeds of the per-run maximum; "
         "progress = least share of the target's length the executed path got through, in "
         "order.\n\n";
  header("| Pattern | persona | max direct | progress |", "|---|---|---|---|");
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    double progress = std::numeric_limits<double>::infinity();
    for (const char* m : modes) {
      if (const ModeStats* s = find(p, m); s && s->target_progress.n > 0) {
        progress = std::min(progress, s->target_progress.mean);
      }
    }
    out << "| " << p.pattern << " | " << p.persona << " | "
        << (d ? fmt(d->target_max_m.mean * 1e3, 1) : "n/a") << " | "
        << (std::isfinite(progress) ? fmt(100.0 * progress, 1) + " %" : "n/a") << " |";
    for (const char* m : modes) {
      out << ' '
          << with_change(d, find(p, m), &ModeStats::target_mean_m, 1e3, 1,
                         std::string_view(m) == "direct")
          << " |";
    }
    out << '\n';
  }
  out << '\n';

  out << "### Table T3: operator effort, RMS stick rate [1/s] / corrective reversals (Δ% "
         "against direct)\n\n"
      << "RMS of |du/dt| of the smoothed stick over the motion window; reversals: sign changes "
         "(hysteresis 0.05 1/s) of the stick's rate normal to its own direction "
         "(`analysis/operator_metrics.hpp`).\n\n";
  header("| Pattern | persona |", "|---|---|");
  for (const PatternStats& p : stats) {
    const ModeStats* d = find(p, "direct");
    out << "| " << p.pattern << " | " << p.persona << " |";
    for (const char* m : modes) {
      const bool is_d = std::string_view(m) == "direct";
      out << ' ' << with_change(d, find(p, m), &ModeStats::effort_rms, 1.0, 3, is_d) << " / "
          << with_change(d, find(p, m), &ModeStats::reversals, 1.0, 1, is_d) << " |";
    }
    out << '\n';
  }
  out << '\n';

  out << "### Table T4: completion time [s] / lag [s] / Σ RMS dτ/dt [N·m/s] (mean)\n\n"
      << "Completion: the motion window (TCP faster than 0.01 m/s). Lag: the delay that "
         "maximizes the correlation of K_v·stick with the executed TCP velocity.\n\n";
  header("| Pattern | persona |", "|---|---|");
  for (const PatternStats& p : stats) {
    out << "| " << p.pattern << " | " << p.persona << " |";
    for (const char* m : modes) {
      const ModeStats* s = find(p, m);
      out << ' '
          << (s ? fmt(s->completion_s.mean, 2) + " / " + fmt(s->lag_s.mean, 3) + " / " +
                      fmt(s->rms_signed.mean, 1)
                : std::string("n/a"))
          << " |";
    }
    out << '\n';
  }
  out << '\n';

  out << "### Noise-only controls (`operator:noise`: the operator's noise, no shape)\n\n"
      << "Noise alone obeys the power law (Maoz et al. 2005): read every beta above against "
         "these.\n\n"
      << "| mode | stick β | executed β | seeds |\n|---|---|---|---|\n";
  for (const PatternStats& p : noise) {
    for (const char* m : modes) {
      if (const ModeStats* s = find(p, m)) {
        out << "| " << m << " | " << pm(s->beta_input, 3) << " | " << pm(s->beta, 3) << " | "
            << s->beta.n << " |\n";
      }
    }
  }
  out << '\n';

  out << "### Tally over the " << stats.size() << " pattern × persona cells\n\n"
      << "| mode | β closest to −1/3 | least target error | least RMS stick rate | fewest "
         "reversals | median Δ% target error | median Δ% RMS stick rate | median Δ% "
         "reversals |\n|---|---|---|---|---|---|---|---|\n";
  const auto median = [](std::vector<double> v) {
    v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }),
            v.end());
    if (v.empty()) {
      return kNaN;
    }
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  for (const char* m : modes) {
    const bool is_d = std::string_view(m) == "direct";
    out << "| " << m << " | " << beta_best[m] << " | " << target_best[m] << " | " << effort_best[m]
        << " | " << reversal_best[m] << " | "
        << (is_d ? std::string("—") : pct(median(target_rel[m]))) << " | "
        << (is_d ? std::string("—") : pct(median(effort_rel[m]))) << " | "
        << (is_d ? std::string("—") : pct(median(reversal_rel[m]))) << " |\n";
  }
  out << '\n';
}

}  // namespace cr10::analysis
