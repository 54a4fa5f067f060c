#include "sweep/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace ptsim::sweep {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Rows read at a time from the table.
constexpr std::uint64_t kBlockRows = 65536;
}  // namespace

double quantile_of_sorted(const std::vector<double>& x, double q) {
  if (x.empty()) return kNaN;
  const double h = static_cast<double>(x.size() - 1) * q;
  const double lo = std::floor(h);
  const auto i = static_cast<std::size_t>(lo);
  if (i + 1 >= x.size()) return x.back();
  return x[i] + (h - lo) * (x[i + 1] - x[i]);
}

SampleStatistics describe_sample(std::vector<double> values) {
  SampleStatistics s;
  s.count = static_cast<std::int64_t>(values.size());
  if (values.empty()) {
    s.mean = s.std = s.min = s.max = kNaN;
    s.quantiles.fill(kNaN);
    return s;
  }
  std::sort(values.begin(), values.end());
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(values.size());
  double ss = 0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(ss / static_cast<double>(values.size()));
  s.min = values.front();
  s.max = values.back();
  for (std::size_t k = 0; k < kQuantileLevels.size(); ++k)
    s.quantiles[k] = quantile_of_sorted(values, kQuantileLevels[k]);
  return s;
}

std::vector<std::int64_t> histogram(const std::vector<double>& values, double horizon, int bins) {
  std::vector<std::int64_t> counts(static_cast<std::size_t>(bins), 0);
  for (double t : values) {
    if (!(t >= 0 && t <= horizon)) continue;
    auto k = static_cast<std::size_t>(std::floor(t / horizon * bins));
    if (k >= counts.size()) k = counts.size() - 1;  // t = horizon (or rounding just below it)
    // The bin edges are horizon k / bins: move by one if rounding put t on the wrong side.
    while (k > 0 && t < horizon * static_cast<double>(k) / bins) --k;
    while (k + 1 < counts.size() && t >= horizon * static_cast<double>(k + 1) / bins) ++k;
    ++counts[k];
  }
  return counts;
}

CellStatisticsAccumulator::CellStatisticsAccumulator(std::size_t cells, std::string source)
    : source_(std::move(source)), out_(cells), times_(cells), residuals_(cells) {}

void CellStatisticsAccumulator::add(const io::SweepRowSummary& r) {
  using simulation::RunStatus;
  if (r.cell >= out_.size())
    throw std::out_of_range(source_ + ": /runs row of run " + std::to_string(r.index) +
                            " has cell " + std::to_string(r.cell) + " of " + std::to_string(out_.size()));
  CellStatistics& c = out_[r.cell];
  ++c.runs;
  switch (r.status) {
    case RunStatus::settled:
      ++c.settled;
      if (std::isfinite(r.settling_time)) times_[r.cell].push_back(r.settling_time);
      residuals_[r.cell].push_back(r.final_residual);
      break;
    case RunStatus::not_settled:
      ++c.not_settled;
      residuals_[r.cell].push_back(r.final_residual);
      break;
    case RunStatus::solver_failure:
    case RunStatus::event_limit: ++c.failed; break;
  }
}

void CellStatisticsAccumulator::add_table(const io::SweepFile& file) {
  for (std::uint64_t begin = 0; begin < file.rows(); begin += kBlockRows)
    for (const auto& r : file.read_summaries(begin, std::min(kBlockRows, file.rows() - begin))) add(r);
}

std::vector<CellStatistics> CellStatisticsAccumulator::finish(double horizon, int bins) {
  const std::size_t cells = out_.size();
  for (std::size_t c = 0; c < cells; ++c) {
    out_[c].histogram = histogram(times_[c], horizon, bins);
    out_[c].settling_time = describe_sample(std::move(times_[c]));
    std::vector<double>& res = residuals_[c];
    std::sort(res.begin(), res.end());
    for (std::size_t k = 0; k < kQuantileLevels.size(); ++k)
      out_[c].final_residual_quantiles[k] = quantile_of_sorted(res, kQuantileLevels[k]);
  }
  std::vector<CellStatistics> out = std::move(out_);
  out_.assign(cells, CellStatistics{});
  times_.assign(cells, {});
  residuals_.assign(cells, {});
  return out;
}

std::vector<CellStatistics> compute_cell_statistics(const io::SweepFile& file, std::size_t cells,
                                                    double horizon, int bins) {
  CellStatisticsAccumulator acc(cells, file.path());
  acc.add_table(file);
  return acc.finish(horizon, bins);
}

io::SweepGroupData statistics_group(const std::vector<CellStatistics>& stats, double horizon,
                                    int bins, bool complete) {
  const std::uint64_t C = stats.size(), Q = kQuantileLevels.size();
  io::SweepGroupData g;
  g.attributes.push_back({"complete", std::int32_t{complete ? 1 : 0}});
  g.attributes.push_back({"quantile_levels", std::vector<double>(kQuantileLevels.begin(), kQuantileLevels.end())});
  g.attributes.push_back(
      {"quantile_method", std::string("linear interpolation between order statistics (numpy default 'linear', type 7)")});
  g.attributes.push_back({"std_ddof", std::int32_t{0}});
  g.attributes.push_back(
      {"histogram_range",
       std::string("equal-width bins on [0, horizon]; bin k: edges[k] <= t < edges[k+1], the last bin closed")});

  auto ints = [&](const char* name, auto get) {
    std::vector<std::int64_t> v;
    for (const auto& s : stats) v.push_back(get(s));
    g.datasets.push_back({name, C, 1, std::move(v), true});
  };
  auto doubles = [&](const char* name, auto get) {
    std::vector<double> v;
    for (const auto& s : stats) v.push_back(get(s));
    g.datasets.push_back({name, C, 1, std::move(v), true});
  };
  ints("runs", [](const CellStatistics& s) { return s.runs; });
  ints("settled", [](const CellStatistics& s) { return s.settled; });
  ints("not_settled", [](const CellStatistics& s) { return s.not_settled; });
  ints("failed", [](const CellStatistics& s) { return s.failed; });
  ints("count", [](const CellStatistics& s) { return s.settling_time.count; });
  doubles("mean", [](const CellStatistics& s) { return s.settling_time.mean; });
  doubles("std", [](const CellStatistics& s) { return s.settling_time.std; });
  doubles("min", [](const CellStatistics& s) { return s.settling_time.min; });
  doubles("max", [](const CellStatistics& s) { return s.settling_time.max; });
  std::vector<double> q, rq;
  std::vector<std::int64_t> h;
  for (const auto& s : stats) {
    q.insert(q.end(), s.settling_time.quantiles.begin(), s.settling_time.quantiles.end());
    rq.insert(rq.end(), s.final_residual_quantiles.begin(), s.final_residual_quantiles.end());
    h.insert(h.end(), s.histogram.begin(), s.histogram.end());
  }
  g.datasets.push_back({"quantiles", C, Q, std::move(q), false});
  g.datasets.push_back({"final_residual_quantiles", C, Q, std::move(rq), false});
  g.datasets.push_back({"histogram", C, static_cast<std::uint64_t>(bins), std::move(h), false});
  std::vector<double> e;
  for (int k = 0; k <= bins; ++k) e.push_back(horizon * k / bins);
  g.datasets.push_back({"histogram_edges", static_cast<std::uint64_t>(bins) + 1, 1, std::move(e), true});
  return g;
}

}  // namespace ptsim::sweep
