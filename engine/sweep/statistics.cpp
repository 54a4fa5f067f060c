#include "sweep/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "math/constants.hpp"

namespace ptsim::sweep {
namespace {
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

std::vector<double> deviation_histogram_edges() {
  std::vector<double> e;
  for (int k = 0; k <= kDeviationBins; ++k)
    e.push_back(std::pow(10.0, kDeviationDecadeMin + static_cast<double>(k) / kDeviationBinsPerDecade));
  return e;
}

DeviationHistogram deviation_histogram(const std::vector<double>& deviations) {
  static const std::vector<double> edges = deviation_histogram_edges();
  DeviationHistogram h;
  h.counts.assign(kDeviationBins, 0);
  for (double x : deviations) {
    if (std::isnan(x)) continue;
    if (x < edges.front()) { ++h.below; continue; }
    if (x >= edges.back()) { ++h.above; continue; }
    // The first edge > x, so edges[k] <= x < edges[k + 1] with the edges as stored.
    const auto k = std::upper_bound(edges.begin(), edges.end(), x) - edges.begin() - 1;
    ++h.counts[static_cast<std::size_t>(k)];
  }
  return h;
}

CellStatisticsAccumulator::CellStatisticsAccumulator(std::vector<double> prescribed_times,
                                                     std::string source)
    : source_(std::move(source)),
      out_(prescribed_times.size()),
      T_(std::move(prescribed_times)),
      times_(T_.size()),
      residuals_(T_.size()),
      deviations_(T_.size()),
      estimates_(T_.size()) {}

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
      if (std::isfinite(r.settling_time)) {
        const double T = T_[r.cell];
        const double deviation = std::abs(r.settling_time - T);
        times_[r.cell].push_back(r.settling_time);
        deviations_[r.cell].push_back(deviation / T);
        if (std::isfinite(r.settling_time_error_estimate)) {
          estimates_[r.cell].push_back(r.settling_time_error_estimate / T);
          if (r.settling_time_error_estimate >= deviation) ++c.estimate_bounds;
        }
      }
      residuals_[r.cell].push_back(r.final_residual);
      break;
    case RunStatus::not_settled:
      ++c.not_settled;
      residuals_[r.cell].push_back(r.final_residual);
      break;
    case RunStatus::solver_failure:
    case RunStatus::event_limit: ++c.failed; break;
    case RunStatus::interrupted:  // never a row (runner.hpp: the run is recomputed)
      throw std::logic_error("sweep statistics: an interrupted run as a row");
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
    out_[c].deviation_histogram = deviation_histogram(deviations_[c]);
    out_[c].relative_deviation = describe_sample(std::move(deviations_[c]));
    out_[c].relative_estimate = describe_sample(std::move(estimates_[c]));
    std::vector<double>& res = residuals_[c];
    std::sort(res.begin(), res.end());
    for (std::size_t k = 0; k < kQuantileLevels.size(); ++k)
      out_[c].final_residual_quantiles[k] = quantile_of_sorted(res, kQuantileLevels[k]);
  }
  std::vector<CellStatistics> out = std::move(out_);
  out_.assign(cells, CellStatistics{});
  times_.assign(cells, {});
  residuals_.assign(cells, {});
  deviations_.assign(cells, {});
  estimates_.assign(cells, {});
  return out;
}

std::vector<CellStatistics> compute_cell_statistics(const io::SweepFile& file,
                                                    std::vector<double> prescribed_times,
                                                    double horizon, int bins) {
  CellStatisticsAccumulator acc(std::move(prescribed_times), file.path());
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

  // The settling-time accuracy: |t_s - T| / T and settling_time_error_estimate / T.
  g.attributes.push_back(
      {"deviation_histogram_range",
       std::string("|t_s - T|/T, log scale: bin k: edges[k] <= x < edges[k+1]; below: x < edges[0] "
                   "(0 included), above: x >= edges[last]")});
  const auto sample = [&](const std::string& prefix, auto get) {
    ints((prefix + "_count").c_str(), [&](const CellStatistics& s) { return get(s).count; });
    doubles((prefix + "_max").c_str(), [&](const CellStatistics& s) { return get(s).max; });
    std::vector<double> v;
    for (const auto& s : stats) v.insert(v.end(), get(s).quantiles.begin(), get(s).quantiles.end());
    g.datasets.push_back({prefix + "_quantiles", C, Q, std::move(v), false});
  };
  sample("relative_deviation", [](const CellStatistics& s) -> const SampleStatistics& { return s.relative_deviation; });
  sample("relative_estimate", [](const CellStatistics& s) -> const SampleStatistics& { return s.relative_estimate; });
  ints("estimate_bounds", [](const CellStatistics& s) { return s.estimate_bounds; });
  ints("deviation_below", [](const CellStatistics& s) { return s.deviation_histogram.below; });
  ints("deviation_above", [](const CellStatistics& s) { return s.deviation_histogram.above; });
  std::vector<std::int64_t> dh;
  for (const auto& s : stats) dh.insert(dh.end(), s.deviation_histogram.counts.begin(), s.deviation_histogram.counts.end());
  g.datasets.push_back({"deviation_histogram", C, static_cast<std::uint64_t>(kDeviationBins), std::move(dh), false});
  g.datasets.push_back({"deviation_histogram_edges", static_cast<std::uint64_t>(kDeviationBins) + 1, 1,
                        deviation_histogram_edges(), true});
  return g;
}

}  // namespace ptsim::sweep
