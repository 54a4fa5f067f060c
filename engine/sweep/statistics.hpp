#pragma once
// Per-cell statistics of a sweep, computed from the sweep file's /runs table (so that a resumed
// sweep recomputes them from every row, old and new), and their /cells/statistics group.
//
// The sample of a cell: the settling times of its runs with status settled. A settled run always
// has a finite settling time; a non-finite one (not expected) is left out of the sample (runs
// counts it, count does not). NaN settling times of runs that did not settle or failed are never
// part of a sample: those runs are counted in not_settled and failed instead.
//  * mean: the sum of the sorted sample (ascending, so independent of row order) over count;
//    std: the population standard deviation (ddof = 0, numpy's default), two-pass;
//    min, max; all NaN if count = 0.
//  * quantiles at kQuantileLevels by linear interpolation between order statistics (numpy's
//    default method "linear", Hyndman & Fan type 7): with the sorted sample x_0 <= ... <= x_{n-1},
//    h = (n - 1) q, Q(q) = x_floor(h) + (h - floor(h)) (x_floor(h)+1 - x_floor(h)).
//  * histogram: `bins` equal-width bins on [0, horizon], edges e_k = horizon k / bins
//    (k = 0..bins); bin k holds e_k <= t < e_{k+1}, the last bin also t = horizon; times outside
//    [0, horizon] (not expected) are not counted.
//  * final_residual_quantiles: the same quantiles of final_residual over the settled and not
//    settled runs (failed runs excluded).
//  * relative_deviation: |t_s - T| / T over the sample of the settling time, with T the cell's
//    prescribed time (the settling-time accuracy of the run: T is the exact settling time of the
//    nominal closed loop, Theorem 1); same statistics as above.
//  * relative_estimate: settling_time_error_estimate / T over the settled runs whose estimate is
//    finite (none when integrator.error_estimate is off); estimate_bounds: the runs of that
//    sample with settling_time_error_estimate >= |t_s - T|.
//  * deviation_histogram: |t_s - T| / T on a log scale, kDeviationBinsPerDecade bins per decade
//    on [10^kDeviationDecadeMin, 10^kDeviationDecadeMax), edges
//    d_k = 10^(kDeviationDecadeMin + k / kDeviationBinsPerDecade); bin k holds d_k <= x < d_{k+1};
//    deviation_below counts x < d_0 (x = 0 included), deviation_above x >= d_last. (The
//    settling-time histogram on [0, horizon] puts every nominal u_ct run in the bin of T.)

#include <array>
#include <string>
#include <cstdint>
#include <vector>

#include "io/sweep_file.hpp"

namespace ptsim::sweep {

inline constexpr std::array<double, 7> kQuantileLevels{0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99};
// The log-scale histogram of |t_s - T| / T. Below 1e-16 a deviation is under the spacing of
// doubles near T (2.2e-16 T): it is 0 to the precision of t_s. At 1 (t_s = 0 or 2T) a run is no
// longer a question of accuracy. Two bins per decade resolve a factor 3.2, finer than the
// spread between an estimate and the error it bounds.
inline constexpr int kDeviationDecadeMin = -16, kDeviationDecadeMax = 0, kDeviationBinsPerDecade = 2;
inline constexpr int kDeviationBins = (kDeviationDecadeMax - kDeviationDecadeMin) * kDeviationBinsPerDecade;
// d_0 .. d_kDeviationBins (definition above).
std::vector<double> deviation_histogram_edges();

// Q(q) of a sorted, non-empty sample (definition above). q in [0, 1].
double quantile_of_sorted(const std::vector<double>& sorted, double q);

struct SampleStatistics {
  std::int64_t count = 0;
  double mean, std, min, max;  // NaN if count = 0
  std::array<double, 7> quantiles;
};
// Sorts `values` (every value finite) and describes them.
SampleStatistics describe_sample(std::vector<double> values);

// Counts of `values` in the bins defined above.
std::vector<std::int64_t> histogram(const std::vector<double>& values, double horizon, int bins);

struct DeviationHistogram {
  std::vector<std::int64_t> counts;   // kDeviationBins
  std::int64_t below = 0, above = 0;
};
// The log-scale histogram of `deviations` (each >= 0; NaN not counted).
DeviationHistogram deviation_histogram(const std::vector<double>& deviations);

struct CellStatistics {
  std::int64_t runs = 0, settled = 0, not_settled = 0, failed = 0;
  SampleStatistics settling_time;
  std::vector<std::int64_t> histogram;
  std::array<double, 7> final_residual_quantiles;
  SampleStatistics relative_deviation, relative_estimate;
  std::int64_t estimate_bounds = 0;
  DeviationHistogram deviation_histogram;
};

// The statistics of `cells` cells, accumulated row by row: from a file's table, or from the rows
// as a sweep writes them (so that the sweep need not read its table back at the end). Rows added
// in the file's order give bitwise the statistics of compute_cell_statistics. Memory: the
// settling time and the final residual of each run (the samples), never trajectories.
class CellStatisticsAccumulator {
 public:
  // prescribed_times[c]: T of cell c (one per cell); `source` names the table in error messages.
  CellStatisticsAccumulator(std::vector<double> prescribed_times, std::string source);
  // Throws std::out_of_range for a row whose cell is >= cells.
  void add(const io::SweepRowSummary& row);
  // Every row of the file's /runs table, in blocks.
  void add_table(const io::SweepFile& file);
  // The statistics of the rows added; leaves the accumulator empty.
  std::vector<CellStatistics> finish(double horizon, int bins);

 private:
  std::string source_;
  std::vector<CellStatistics> out_;
  std::vector<double> T_;
  std::vector<std::vector<double>> times_, residuals_, deviations_, estimates_;
};

// Reads every row of the file's /runs table (in blocks) and computes the statistics of each
// cell, prescribed_times[c] the T of cell c (a CellStatisticsAccumulator over the table).
std::vector<CellStatistics> compute_cell_statistics(const io::SweepFile& file,
                                                    std::vector<double> prescribed_times,
                                                    double horizon, int bins);

// The /cells/statistics group (sweep_file.hpp) of these statistics. complete: every run present.
io::SweepGroupData statistics_group(const std::vector<CellStatistics>& statistics, double horizon,
                                    int bins, bool complete);

}  // namespace ptsim::sweep
