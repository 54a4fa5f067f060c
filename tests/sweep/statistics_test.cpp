// Statistics: known values (numpy's linear quantiles), and the per-cell statistics read from a
// sweep file checked against a direct computation written independently here (sort, interpolate).
#include "sweep/statistics.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "design/paper_example.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::sweep {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(Statistics, QuantilesInterpolateLinearlyAsNumpy) {
  // numpy.quantile([1, 2, 3, 4], [0, .25, .5, .95, 1]) = [1, 1.75, 2.5, 3.85, 4].
  const std::vector<double> x{1, 2, 3, 4};
  EXPECT_DOUBLE_EQ(quantile_of_sorted(x, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(quantile_of_sorted(x, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(quantile_of_sorted(x, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile_of_sorted(x, 0.95), 3.85);
  EXPECT_DOUBLE_EQ(quantile_of_sorted(x, 1.0), 4.0);
  EXPECT_EQ(quantile_of_sorted({7}, 0.3), 7.0);
  EXPECT_TRUE(std::isnan(quantile_of_sorted({}, 0.5)));
}

TEST(Statistics, DescribeSampleGivesMeanPopulationStdMinMax) {
  const auto s = describe_sample({4, 1, 3, 2});
  EXPECT_EQ(s.count, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // ddof = 0
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(s.quantiles[3], 2.5);
  const auto e = describe_sample({});
  EXPECT_EQ(e.count, 0);
  EXPECT_TRUE(std::isnan(e.mean) && std::isnan(e.std) && std::isnan(e.quantiles[0]));
}

TEST(Statistics, HistogramBinsAreHalfOpenWithTheLastClosed) {
  // horizon 2, 4 bins: [0, .5) [.5, 1) [1, 1.5) [1.5, 2]
  const auto h = histogram({0.0, 0.49, 0.5, 1.0, 1.0, 1.7, 2.0, -1.0, 2.5}, 2.0, 4);
  EXPECT_EQ(h, (std::vector<std::int64_t>{2, 1, 2, 2}));
  // Edges that are not exact binary fractions: 0.3 = 3 * (1/10) lands in bin 3, as its edge.
  const auto g = histogram({0.3, 0.7, 0.1 * 3}, 1.0, 10);
  EXPECT_EQ(g[3], 2);
  EXPECT_EQ(g[7], 1);
}

TEST(Statistics, DeviationHistogramIsLogScaleWithHalfOpenBinsAndOutOfRangeCounts) {
  const auto edges = deviation_histogram_edges();
  ASSERT_EQ(edges.size(), static_cast<std::size_t>(kDeviationBins) + 1);
  EXPECT_EQ(edges.front(), 1e-16);
  EXPECT_EQ(edges.back(), 1.0);
  EXPECT_DOUBLE_EQ(edges[2], 1e-15);  // two bins per decade
  // 0 and 1e-17 below; an edge opens its bin; 0.5 in the last bin; 1 and 3 above; NaN nowhere.
  const auto h = deviation_histogram({0.0, 1e-17, edges[0], edges[5], 3e-14, 0.5, 1.0, 3.0, kNaN});
  EXPECT_EQ(h.below, 2);
  EXPECT_EQ(h.above, 2);
  std::vector<std::int64_t> expected(kDeviationBins, 0);
  expected[0] = 1;
  expected[5] = 1;
  expected[4] = 1;   // 3e-14 in [10^-14, 10^-13.5)
  expected[kDeviationBins - 1] = 1;
  EXPECT_EQ(h.counts, expected);
}

// The direct computation: an independent implementation of the documented definitions.
double direct_quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double frac = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - frac) + v[i + 1] * frac : v[i];
}

TEST(Statistics, CellStatisticsFromAFileEqualADirectComputation) {
  const std::string path = "/tmp/ptsim_statistics_test_" + std::to_string(::getpid()) + ".h5";
  const auto design = design::paper_oscillator_design(1.0);
  io::SweepFileHeader h;
  h.designs = {design};
  h.epsilons = {1e-3};
  h.chunk_rows = 17;
  io::SweepFile file = io::SweepFile::create(path, h);
  // 3 cells; statuses cycle (length 7, prime to 3: every cell sees every status) settled,
  // settled, not_settled, solver_failure, settled, event_limit, settled.
  const simulation::RunStatus cycle[] = {
      simulation::RunStatus::settled, simulation::RunStatus::settled,
      simulation::RunStatus::not_settled, simulation::RunStatus::solver_failure,
      simulation::RunStatus::settled, simulation::RunStatus::event_limit,
      simulation::RunStatus::settled};
  const std::vector<double> T{1.0, 0.9, 1.2};
  std::vector<std::vector<double>> times(3), residuals(3), deviations(3), estimates(3);
  std::vector<std::int64_t> failed(3, 0), not_settled(3, 0), bounds(3, 0);
  std::vector<io::SweepRow> chunk;
  std::uint64_t state = 1;
  auto uniform = [&] { return static_cast<double>((state = simulation::mix_seed(state, 1)) >> 11) * 0x1.0p-53; };
  for (std::uint64_t i = 0; i < 300; ++i) {
    io::SweepRow r;
    r.index = 299 - i;  // written out of order: statistics must not depend on row order
    r.cell = r.index % 3;
    r.x0 = math::Vector::Ones(2);
    r.epsilon_settling_times = {kNaN};
    r.status = cycle[i % 7];
    // Settling times T (1 +- 10^-u), u uniform on [1, 15]: deviations over 14 decades; an
    // estimate on every other run, 10^(+-1) times the deviation.
    const double sign = uniform() < 0.5 ? -1.0 : 1.0;
    const double t = T[r.cell] * (1 + sign * std::pow(10.0, -1 - 14 * uniform()));
    r.settling_time = r.status == simulation::RunStatus::settled ? t : kNaN;
    r.settling_time_error_estimate =
        r.status == simulation::RunStatus::settled && i % 2 == 0
            ? std::abs(t - T[r.cell]) * std::pow(10.0, 2 * uniform() - 1)
            : kNaN;
    r.final_residual = uniform() * 1e-3;
    if (r.status == simulation::RunStatus::settled) {
      times[r.cell].push_back(r.settling_time);
      deviations[r.cell].push_back(std::abs(r.settling_time - T[r.cell]) / T[r.cell]);
      if (i % 2 == 0) {
        estimates[r.cell].push_back(r.settling_time_error_estimate / T[r.cell]);
        if (r.settling_time_error_estimate >= std::abs(r.settling_time - T[r.cell])) ++bounds[r.cell];
      }
    }
    if (r.status == simulation::RunStatus::settled || r.status == simulation::RunStatus::not_settled)
      residuals[r.cell].push_back(r.final_residual);
    if (r.status == simulation::RunStatus::not_settled) ++not_settled[r.cell];
    if (r.status == simulation::RunStatus::solver_failure || r.status == simulation::RunStatus::event_limit)
      ++failed[r.cell];
    chunk.push_back(r);
    if (chunk.size() == 17) {
      file.append_rows(chunk);
      chunk.clear();
    }
  }
  file.append_rows(chunk);
  const auto stats = compute_cell_statistics(file, T, 2.0, 20);
  ASSERT_EQ(stats.size(), 3u);
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& s = stats[c];
    EXPECT_EQ(s.runs, 100);
    EXPECT_EQ(s.settled, static_cast<std::int64_t>(times[c].size()));
    EXPECT_EQ(s.not_settled, not_settled[c]);
    EXPECT_EQ(s.failed, failed[c]);
    EXPECT_EQ(s.settling_time.count, static_cast<std::int64_t>(times[c].size()));
    double sum = 0, mn = 1e300, mx = -1e300;
    for (double t : times[c]) sum += t, mn = std::min(mn, t), mx = std::max(mx, t);
    const double mean = sum / times[c].size();
    double ss = 0;
    for (double t : times[c]) ss += (t - mean) * (t - mean);
    // Summation order differs (sorted vs row order): a few ulps of the sum of ~50 values near 1.
    EXPECT_NEAR(s.settling_time.mean, mean, 1e-14);
    EXPECT_NEAR(s.settling_time.std, std::sqrt(ss / times[c].size()), 1e-14);
    EXPECT_EQ(s.settling_time.min, mn);
    EXPECT_EQ(s.settling_time.max, mx);
    for (std::size_t k = 0; k < kQuantileLevels.size(); ++k) {
      EXPECT_NEAR(s.settling_time.quantiles[k], direct_quantile(times[c], kQuantileLevels[k]), 1e-15);
      EXPECT_NEAR(s.final_residual_quantiles[k], direct_quantile(residuals[c], kQuantileLevels[k]), 1e-18);
    }
    std::vector<std::int64_t> hist(20, 0);
    for (double t : times[c]) ++hist[std::min<std::size_t>(19, static_cast<std::size_t>(t / 0.1))];
    EXPECT_EQ(s.histogram, hist);
    // The accuracy statistics: the same definitions on |t_s - T|/T and estimate/T (quantiles of
    // the same sorted values: equal up to the interpolation's rounding, relative 1e-15).
    EXPECT_EQ(s.relative_deviation.count, static_cast<std::int64_t>(deviations[c].size()));
    EXPECT_EQ(s.relative_estimate.count, static_cast<std::int64_t>(estimates[c].size()));
    EXPECT_EQ(s.relative_deviation.max, *std::max_element(deviations[c].begin(), deviations[c].end()));
    EXPECT_EQ(s.relative_estimate.max, *std::max_element(estimates[c].begin(), estimates[c].end()));
    EXPECT_EQ(s.estimate_bounds, bounds[c]);
    EXPECT_GT(bounds[c], 0);  // the estimates straddle the deviations: both outcomes occur
    EXPECT_LT(bounds[c], s.relative_estimate.count);
    for (std::size_t k = 0; k < kQuantileLevels.size(); ++k) {
      const double d = direct_quantile(deviations[c], kQuantileLevels[k]);
      const double e = direct_quantile(estimates[c], kQuantileLevels[k]);
      EXPECT_NEAR(s.relative_deviation.quantiles[k], d, 1e-15 * d);
      EXPECT_NEAR(s.relative_estimate.quantiles[k], e, 1e-15 * e);
    }
    // Log bins counted directly: floor(2 (log10 x + 16)); deviations 1e-15..1e-1 (never below or
    // above the range, and a random value on an edge has probability 0).
    std::vector<std::int64_t> log_hist(kDeviationBins, 0);
    for (double x : deviations[c])
      ++log_hist[static_cast<std::size_t>(std::floor(kDeviationBinsPerDecade * (std::log10(x) - kDeviationDecadeMin)))];
    EXPECT_EQ(s.deviation_histogram.counts, log_hist);
    EXPECT_EQ(s.deviation_histogram.below + s.deviation_histogram.above, 0);
  }
  file.close();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace ptsim::sweep
