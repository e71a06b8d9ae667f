#include "jitter_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "hal_codec/text.hpp"

namespace cr10::jitter {
namespace {

// Rank (1-based) of the nearest-rank q-quantile among n samples.
std::uint64_t nearest_rank(double q, std::uint64_t n) {
  if (!(q >= 0.0)) {
    q = 0.0;
  }
  q = std::min(q, 1.0);
  const double wanted = q * static_cast<double>(n);
  auto rank = static_cast<std::uint64_t>(wanted);
  if (static_cast<double>(rank) < wanted) {
    ++rank;
  }
  return std::clamp<std::uint64_t>(rank, 1, n);
}

using hal::text::trim;

// Parses the leading unsigned integer of s (after blanks); false if there is none.
bool leading_uint(std::string_view s, std::uint64_t& out) {
  s = trim(s);
  if (s.empty() || s.front() < '0' || s.front() > '9') {
    return false;
  }
  std::uint64_t v = 0;
  std::size_t i = 0;
  for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i) {
    v = v * 10U + static_cast<std::uint64_t>(s[i] - '0');
  }
  out = v;
  return true;
}

// Splits on blanks.
std::vector<std::string_view> fields(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) {
      ++i;
    }
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') {
      ++i;
    }
    if (i > b) {
      out.push_back(s.substr(b, i - b));
    }
  }
  return out;
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The value after "key:" in a "# key: v1 v2" histogram footer line (first thread's value).
bool footer_value(std::string_view line, std::string_view key, std::uint64_t& out) {
  const auto at = line.find(key);
  if (at == std::string_view::npos) {
    return false;
  }
  return leading_uint(line.substr(at + key.size()), out);
}

// Value of "Key:" in a "T: 0 ( 1234) P:80 I:1000 C: 1000 Min: 19 Act: 37 Avg: 39 Max: 2176" line.
bool summary_value(std::string_view line, std::string_view key, std::uint64_t& out) {
  std::size_t from = 0;
  for (;;) {
    const auto at = line.find(key, from);
    if (at == std::string_view::npos) {
      return false;
    }
    // A whole key: at the start or after a blank, e.g. "Max:" and not "xMax:".
    if (at == 0 || line[at - 1] == ' ' || line[at - 1] == '\t') {
      return leading_uint(line.substr(at + key.size()), out);
    }
    from = at + 1;
  }
}

}  // namespace

std::int64_t percentile_sorted(const std::vector<std::int64_t>& sorted, double q) {
  if (sorted.empty()) {
    return 0;
  }
  const std::uint64_t rank = nearest_rank(q, sorted.size());
  return sorted[static_cast<std::size_t>(rank - 1)];
}

SampleStats sample_stats(std::vector<std::int64_t> samples_ns) {
  SampleStats s;
  if (samples_ns.empty()) {
    return s;
  }
  std::sort(samples_ns.begin(), samples_ns.end());
  s.count = samples_ns.size();
  s.min_ns = samples_ns.front();
  s.max_ns = samples_ns.back();
  s.p50_ns = percentile_sorted(samples_ns, 0.50);
  s.p99_ns = percentile_sorted(samples_ns, 0.99);
  s.p999_ns = percentile_sorted(samples_ns, 0.999);
  double sum = 0.0;
  for (const std::int64_t v : samples_ns) {
    sum += static_cast<double>(v);
  }
  s.mean_ns = sum / static_cast<double>(samples_ns.size());
  return s;
}

Histogram::Histogram(std::size_t buckets, std::int64_t bucket_width_ns)
    : bucket_ns(bucket_width_ns > 0 ? bucket_width_ns : 1), counts(buckets, 0) {}

void Histogram::add(std::int64_t sample_ns) {
  const std::int64_t v = std::max<std::int64_t>(sample_ns, 0);
  const auto index = static_cast<std::uint64_t>(v / bucket_ns);
  if (index < counts.size()) {
    ++counts[static_cast<std::size_t>(index)];
  } else {
    ++overflow;
  }
  if (added == 0 || sample_ns < min_ns) {
    min_ns = sample_ns;
  }
  if (added == 0 || sample_ns > max_ns) {
    max_ns = sample_ns;
  }
  ++added;
}

std::uint64_t Histogram::total() const {
  std::uint64_t t = overflow;
  for (const std::uint64_t c : counts) {
    t += c;
  }
  return t;
}

bool Histogram::merge(const Histogram& other) {
  if (other.bucket_ns != bucket_ns) {
    return false;
  }
  const bool mine_empty = total() == 0;
  const bool theirs_empty = other.total() == 0;
  if (other.counts.size() > counts.size()) {
    counts.resize(other.counts.size(), 0);
  }
  for (std::size_t i = 0; i < other.counts.size(); ++i) {
    counts[i] += other.counts[i];
  }
  overflow += other.overflow;
  if (!theirs_empty) {
    min_ns = mine_empty ? other.min_ns : std::min(min_ns, other.min_ns);
    max_ns = mine_empty ? other.max_ns : std::max(max_ns, other.max_ns);
  }
  added += other.added;
  return true;
}

std::int64_t histogram_percentile_ns(const Histogram& h, double q) {
  const std::uint64_t n = h.total();
  if (n == 0) {
    return 0;
  }
  const std::uint64_t rank = nearest_rank(q, n);
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < h.counts.size(); ++i) {
    cumulative += h.counts[i];
    if (cumulative >= rank) {
      return static_cast<std::int64_t>(i) * h.bucket_ns;
    }
  }
  return h.max_ns;
}

std::string render_histogram(const Histogram& h, int bar_width) {
  // Row edges [us]: 0, 1, 2, 5, 10, 20, 50, ... up to the range, then the overflow row.
  const double range_us =
      static_cast<double>(h.counts.size()) * static_cast<double>(h.bucket_ns) * 1e-3;
  std::vector<double> edges{0.0};
  for (double decade = 1.0; decade < range_us; decade *= 10.0) {
    for (const double m : {1.0, 2.0, 5.0}) {
      if (decade * m < range_us) {
        edges.push_back(decade * m);
      }
    }
  }
  edges.push_back(range_us);
  const std::uint64_t n = h.total();
  std::string out;
  char line[160];
  auto row = [&](const char* label, std::uint64_t c) {
    const double share = n > 0 ? static_cast<double>(c) / static_cast<double>(n) : 0.0;
    int bars = static_cast<int>(std::lround(share * bar_width));
    if (c > 0 && bars == 0) {
      bars = 1;
    }
    std::snprintf(line, sizeof(line), "  %-22s %10llu %7.3f%% ", label,
                  static_cast<unsigned long long>(c), 100.0 * share);
    out += line;
    out.append(static_cast<std::size_t>(bars), '#');
    out += '\n';
  };
  for (std::size_t r = 0; r + 1 < edges.size(); ++r) {
    std::uint64_t c = 0;
    for (std::size_t i = 0; i < h.counts.size(); ++i) {
      const double lo_us = static_cast<double>(static_cast<std::int64_t>(i) * h.bucket_ns) * 1e-3;
      if (lo_us >= edges[r] && lo_us < edges[r + 1]) {
        c += h.counts[i];
      }
    }
    char label[64];
    std::snprintf(label, sizeof(label), "[%g, %g) us", edges[r], edges[r + 1]);
    row(label, c);
  }
  char label[64];
  std::snprintf(label, sizeof(label), ">= %g us", range_us);
  row(label, h.overflow);
  return out;
}

CyclictestResult parse_cyclictest_output(std::string_view text, bool nanoseconds) {
  CyclictestResult r;
  const std::int64_t unit_ns = nanoseconds ? 1 : 1000;
  r.histogram = Histogram(0, unit_ns);
  bool have_summary = false;
  std::uint64_t summary_count = 0;
  std::uint64_t summary_min = 0;
  std::uint64_t summary_avg = 0;
  std::uint64_t summary_max = 0;
  bool footer_min = false;
  bool footer_avg = false;
  bool footer_max = false;
  std::uint64_t fmin = 0;
  std::uint64_t favg = 0;
  std::uint64_t fmax = 0;
  std::uint64_t foverflow = 0;
  bool have_overflow = false;

  std::size_t pos = 0;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    const std::string_view line = trim(raw);
    if (line.empty()) {
      continue;
    }
    if (line.front() == '#') {
      std::uint64_t v = 0;
      if (footer_value(line, "Min Latencies:", v)) {
        fmin = v;
        footer_min = true;
      } else if (footer_value(line, "Avg Latencies:", v)) {
        favg = v;
        footer_avg = true;
      } else if (footer_value(line, "Max Latencies:", v)) {
        fmax = v;
        footer_max = true;
      } else if (footer_value(line, "Histogram Overflows:", v)) {
        foverflow = v;
        have_overflow = true;
      }
      continue;
    }
    if (line.rfind("T:", 0) == 0) {
      if (!have_summary) {
        std::uint64_t c = 0;
        std::uint64_t mn = 0;
        std::uint64_t av = 0;
        std::uint64_t mx = 0;
        if (summary_value(line, "C:", c) && summary_value(line, "Min:", mn) &&
            summary_value(line, "Avg:", av) && summary_value(line, "Max:", mx)) {
          have_summary = true;
          summary_count = c;
          summary_min = mn;
          summary_avg = av;
          summary_max = mx;
        }
      }
      continue;
    }
    // A histogram row: "<bucket> <count thread 0> [<count thread 1> ...]", all digits.
    const auto f = fields(line);
    if (f.size() >= 2 && all_digits(f[0]) && all_digits(f[1])) {
      std::uint64_t bucket = 0;
      std::uint64_t count = 0;
      (void)leading_uint(f[0], bucket);
      (void)leading_uint(f[1], count);
      if (bucket < 100'000'000U) {  // a sane histogram range; larger is garbage
        const auto b = static_cast<std::size_t>(bucket);
        if (b >= r.histogram.counts.size()) {
          r.histogram.counts.resize(b + 1, 0);
        }
        r.histogram.counts[b] += count;
        r.have_histogram = true;
      }
    }
  }

  if (r.have_histogram) {
    r.histogram.overflow = have_overflow ? foverflow : 0;
    r.overflows = r.histogram.overflow;
    // Exact extremes come from the footer; without it, from the non-empty buckets.
    std::int64_t lo = -1;
    std::int64_t hi = -1;
    for (std::size_t i = 0; i < r.histogram.counts.size(); ++i) {
      if (r.histogram.counts[i] > 0) {
        if (lo < 0) {
          lo = static_cast<std::int64_t>(i);
        }
        hi = static_cast<std::int64_t>(i);
      }
    }
    r.histogram.min_ns = footer_min ? static_cast<std::int64_t>(fmin) * unit_ns
                                    : std::max<std::int64_t>(lo, 0) * unit_ns;
    r.histogram.max_ns = footer_max ? static_cast<std::int64_t>(fmax) * unit_ns
                                    : std::max<std::int64_t>(hi, 0) * unit_ns;
    r.histogram.added = r.histogram.total();
    r.count = r.histogram.total();
    r.min_ns = r.histogram.min_ns;
    r.max_ns = r.histogram.max_ns;
    r.avg_ns = footer_avg ? static_cast<std::int64_t>(favg) * unit_ns : 0;
    if (r.count == 0) {
      r.error = "cyclictest histogram is empty";
      return r;
    }
    if (r.histogram.overflow > 0 && !footer_max) {
      r.error = "cyclictest histogram overflowed and no '# Max Latencies' line was found";
      return r;
    }
    r.ok = true;
    return r;
  }
  if (have_summary) {
    r.count = summary_count;
    r.min_ns = static_cast<std::int64_t>(summary_min) * unit_ns;
    r.avg_ns = static_cast<std::int64_t>(summary_avg) * unit_ns;
    r.max_ns = static_cast<std::int64_t>(summary_max) * unit_ns;
    r.ok = summary_count > 0;
    if (!r.ok) {
      r.error = "cyclictest summary line reports no cycles";
    }
    return r;
  }
  r.error = "no cyclictest histogram and no 'T:' summary line in the output";
  return r;
}

ComparedFigures compared_figures(const Histogram& h) {
  ComparedFigures f;
  f.p50_ns = histogram_percentile_ns(h, 0.50);
  f.p99_ns = histogram_percentile_ns(h, 0.99);
  f.p999_ns = histogram_percentile_ns(h, 0.999);
  // Truncated to the bucket width like the percentiles (cyclictest prints whole us).
  f.max_ns = (h.max_ns / h.bucket_ns) * h.bucket_ns;
  return f;
}

double latency_ratio(std::int64_t ours_ns, std::int64_t theirs_ns) {
  if (theirs_ns <= 0) {
    return -1.0;
  }
  return static_cast<double>(ours_ns) / static_cast<double>(theirs_ns);
}

bool exceeds_max_latency(std::int64_t max_ns, double limit_us) {
  if (!std::isfinite(limit_us) || limit_us <= 0.0) {
    return false;
  }
  return static_cast<double>(max_ns) > limit_us * 1e3;
}

}  // namespace cr10::jitter
