// The runner: missing-run ranges and units; the dispenser (blocks, window), the assembler (rows
// in any order back into units in unit order), the pool (every fed run exactly once); a run's
// row depends only on (spec, x0, seed) -- bitwise, whatever the simulator ran before; 1 thread ==
// 2 == 3 threads with any chunk size, bitwise, also with uneven run costs and a single unit; a
// stop abandons units whole; delayed and sampled cells run once the simulators exist; the ETA's
// work estimate.
#include "sweep/runner.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <hdf5.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <utility>
#include <cmath>
#include <cstring>

#include "scenario/scenario_loader.hpp"
#include "sweep/execute.hpp"
#include "sweep_test_scenarios.hpp"

namespace ptsim::sweep {
namespace {

using testing::grid_of;

TEST(Runner, MissingRangesAndUnits) {
  std::uint64_t dup = 0;
  const auto r = missing_ranges(10, {7, 0, 1, 4, 4, 9}, &dup);
  ASSERT_EQ(r.size(), 3u);  // [2, 4), [5, 7), [8, 9)
  EXPECT_EQ(r[0].begin, 2u);
  EXPECT_EQ(r[0].end, 4u);
  EXPECT_EQ(r[1].begin, 5u);
  EXPECT_EQ(r[1].end, 7u);
  EXPECT_EQ(r[2].begin, 8u);
  EXPECT_EQ(r[2].end, 9u);
  EXPECT_EQ(dup, 1u);
  const auto all = missing_ranges(10, {});
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].size(), 10u);
  EXPECT_TRUE(missing_ranges(3, {2, 1, 0}).empty());
  EXPECT_THROW(missing_ranges(3, {3}), std::out_of_range);
  const auto u = make_units({{0, 5}, {8, 9}}, 2);
  ASSERT_EQ(u.size(), 4u);
  EXPECT_EQ(u[2].begin, 4u);
  EXPECT_EQ(u[2].end, 5u);
  EXPECT_EQ(u[3].begin, 8u);
}

TEST(Runner, TheDispenserHandsOutBlocksInIndexOrderWithinTheWindow) {
  RunDispenser d({{0, 5}, {5, 10}, {12, 14}}, 2);
  auto same = [](IndexRange r, std::uint64_t b, std::uint64_t e) { return r.begin == b && r.end == e; };
  EXPECT_TRUE(same(d.next(3, 0), 0, 3));
  EXPECT_TRUE(same(d.next(3, 0), 3, 5));  // a block never spans two units
  EXPECT_TRUE(same(d.next(1, 0), 5, 6));
  EXPECT_TRUE(same(d.next(9, 0), 6, 10));
  EXPECT_TRUE(d.next(3, 0).empty());      // unit 2 is beyond the window of 2 units after 0 written
  EXPECT_FALSE(d.exhausted());
  EXPECT_TRUE(same(d.next(3, 1), 12, 14));
  EXPECT_TRUE(d.exhausted());
  EXPECT_TRUE(d.next(3, 3).empty());
  RunDispenser stopped({{0, 5}}, 1);
  stopped.stop();
  EXPECT_TRUE(stopped.exhausted());
  EXPECT_TRUE(stopped.next(3, 0).empty());
}

io::SweepRow row_of(std::uint64_t index) {
  io::SweepRow r;
  r.index = index;
  r.x0 = math::Vector::Constant(2, static_cast<double>(index));
  return r;
}

// The runs a rank keeps queued with other ranks sharing the work (RunsAhead): ~5 ms of work per
// thread by the mean CPU cost of its runs, within 1 and kBlocksAheadPerThread blocks per thread;
// the expected counts are ceil(5 ms / mean) worked by hand. A rank with ~11 ms runs (the smoke
// study) keeps one per thread, not the 8 it kept before (which left a rank alone at the end).
TEST(Runner, RanksQueueAboutFiveMillisecondsOfWorkPerThread) {
  using ptsim::sweep::RunsAhead;
  const std::uint64_t most = ptsim::sweep::kBlocksAheadPerThread * ptsim::sweep::kRunsPerBlock;
  EXPECT_EQ(RunsAhead(2).runs(), 2 * most);  // nothing measured yet
  RunsAhead expensive(1);
  expensive.record(0.010);
  expensive.record(0.012);
  EXPECT_EQ(expensive.runs(), 1u);  // ceil(5 / 11) = 1
  RunsAhead medium(3);
  for (int k = 0; k < 4; ++k) medium.record(0.0012);
  EXPECT_EQ(medium.runs(), 3u * 5u);  // ceil(5 / 1.2) = 5 per thread
  RunsAhead cheap(1);
  cheap.record(0.0001);
  EXPECT_EQ(cheap.runs(), most);  // ceil(5 / 0.1) = 50, at most 8
}

TEST(Runner, TheAssemblerHandsOutUnitsInUnitOrderWhateverTheOrderOfTheRows) {
  ChunkAssembler a({{0, 3}, {3, 5}, {8, 9}});
  std::vector<io::SweepRow> rows;
  a.add(row_of(4));
  a.add(row_of(3));  // unit 1 complete, unit 0 not yet
  EXPECT_FALSE(a.pop_next(rows));
  a.add(row_of(2));
  a.add(row_of(0));
  EXPECT_THROW(a.add(row_of(0)), std::logic_error);  // twice
  EXPECT_THROW(a.add(row_of(6)), std::logic_error);  // in no unit
  EXPECT_FALSE(a.pop_next(rows));
  a.add(row_of(1));
  ASSERT_TRUE(a.pop_next(rows));
  ASSERT_EQ(rows.size(), 3u);
  for (std::uint64_t k = 0; k < 3; ++k) EXPECT_EQ(rows[k].index, k);
  ASSERT_TRUE(a.pop_next(rows));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].index, 3u);
  EXPECT_EQ(rows[1].index, 4u);
  EXPECT_FALSE(a.pop_next(rows));
  EXPECT_THROW(a.add(row_of(3)), std::logic_error);  // its unit was handed out
  a.skip_next();
  EXPECT_EQ(a.next(), a.units());
}

// Every fed run is computed exactly once, with the row a fresh simulator gives (independent
// recomputation with simulate_row), whatever thread took it.
TEST(Runner, ThePoolComputesEveryFedRunOnceAndDropsTheQueuedOnesOnAStop) {
  const Grid g = grid_of(testing::small_sweep(6));
  RunPool pool(g, 3, nullptr);
  pool.feed({2, 9});
  pool.feed({15, 20});
  pool.close();
  std::vector<ComputedRun> done;
  while (!pool.finished()) pool.drain(done, 1, 0, std::chrono::milliseconds(50));
  ASSERT_EQ(done.size(), 12u);
  std::sort(done.begin(), done.end(), [](const auto& a, const auto& b) { return a.row.index < b.row.index; });
  std::vector<std::uint64_t> expected;
  for (std::uint64_t i = 2; i < 9; ++i) expected.push_back(i);
  for (std::uint64_t i = 15; i < 20; ++i) expected.push_back(i);
  for (std::size_t k = 0; k < done.size(); ++k) {
    ASSERT_EQ(done[k].row.index, expected[k]);
    EXPECT_GT(done[k].seconds, 0.0);
    auto fresh = simulation::make_simulator(g.spec(g.cell_of_run(expected[k])));
    EXPECT_EQ(row_difference(done[k].row, simulate_row(g, *fresh, expected[k])), "") << expected[k];
  }
  EXPECT_EQ(pool.dropped(), 0u);

  std::atomic<int> polls{0};
  RunPool stopped(g, 2, [&] { return polls.fetch_add(1) >= 6; });  // a few polls, then a stop
  stopped.feed({0, 24});
  std::vector<ComputedRun> some;
  while (!stopped.finished()) stopped.drain(some, 1, 0, std::chrono::milliseconds(50));
  EXPECT_LT(some.size(), 24u);
  EXPECT_EQ(some.size() + stopped.dropped(), 24u);  // none lost, none twice
}

// Rows of every run, in unit order.
std::vector<io::SweepRow> run_all(const Grid& g, unsigned threads, std::uint64_t chunk) {
  RunnerOptions o;
  o.threads = threads;
  std::vector<io::SweepRow> rows;
  const auto report = run_units(g, make_units({{0, g.total_runs()}}, chunk), o,
                                [&](const std::vector<io::SweepRow>& r) { rows.insert(rows.end(), r.begin(), r.end()); });
  EXPECT_EQ(report.runs_written, g.total_runs());
  EXPECT_FALSE(report.interrupted);
  return rows;
}

TEST(Runner, ARunDependsOnlyOnSpecX0AndSeedBitwise) {
  const Grid g = grid_of(testing::small_sweep(4));
  for (std::uint64_t i : {1u, 6u, 13u}) {  // cells 0, 1 and 3
    auto fresh = simulation::make_simulator(g.spec(g.cell_of_run(i)));
    const io::SweepRow a = simulate_row(g, *fresh, i);
    auto used = simulation::make_simulator(g.spec(g.cell_of_run(i)));
    for (std::uint64_t j = g.cell_of_run(i) * 4; j < g.cell_of_run(i) * 4 + 4; ++j)
      simulate_row(g, *used, j);  // the simulator has run other x0 and seeds before
    const io::SweepRow b = simulate_row(g, *used, i);
    EXPECT_EQ(row_difference(a, b), "") << "run " << i;
    EXPECT_FALSE(is_failure(a.status)) << a.message;
  }
}

TEST(Runner, OneThreadEqualsTwoAndThreeThreadsBitwise) {
  const Grid g = grid_of(testing::small_sweep(6));
  const auto serial = run_all(g, 1, 5);
  const auto two = run_all(g, 2, 5);
  const auto three = run_all(g, 3, 2);
  ASSERT_EQ(serial.size(), 24u);
  ASSERT_EQ(two.size(), 24u);
  ASSERT_EQ(three.size(), 24u);
  for (std::size_t k = 0; k < serial.size(); ++k) {
    EXPECT_EQ(serial[k].index, k);  // unit order = index order
    EXPECT_EQ(row_difference(serial[k], two[k]), "") << k;
    EXPECT_EQ(row_difference(serial[k], three[k]), "") << k;
  }
  // The noisy cells do not settle exactly (no sliding mode under noise), the exact ones do.
  EXPECT_EQ(serial[0].status, simulation::RunStatus::settled);
}

// Uneven run costs (noisy runs from large states take ~19x the steps of the others,
// sweep_test_scenarios.hpp) and units larger than the sweep: one unit, shared run by run between
// the threads; the rows are bitwise those of one thread, which computes them in index order.
TEST(Runner, UnevenRunCostsInASingleUnitGiveTheSameRowsForOneTwoAndThreeThreads) {
  const Grid g = grid_of(testing::uneven_sweep(6));
  const auto serial = run_all(g, 1, 1000);
  ASSERT_EQ(serial.size(), g.total_runs());
  const std::pair<unsigned, std::uint64_t> cases[] = {{2, 1000}, {2, 1}, {3, 7}};  // threads, chunk
  for (const auto& [threads, chunk] : cases) {
    const auto rows = run_all(g, threads, chunk);
    ASSERT_EQ(rows.size(), serial.size());
    for (std::size_t k = 0; k < rows.size(); ++k)
      EXPECT_EQ(row_difference(serial[k], rows[k]), "") << threads << " threads, chunk " << chunk << ", run " << k;
  }
  // The costs are uneven indeed (what the test is about): the most expensive run takes at least
  // 10x the steps of the cheapest (measured: 299 to 5,591 steps, 19x, since the rest points of
  // held values take the noisy runs' rest after T in one step; 298 to 20,587 before; 10x leaves
  // room for changes of the integrator that keep the costs uneven).
  std::int64_t lo = INT64_MAX, hi = 0;
  for (const auto& r : serial) lo = std::min(lo, r.steps), hi = std::max(hi, r.steps);
  EXPECT_GE(hi, 10 * lo) << "cheapest " << lo << " steps, most expensive " << hi;
}

TEST(Runner, AStopAbandonsUnitsWholeAndHandsOverTheCompletedOnes) {
  const Grid g = grid_of(testing::small_sweep(25));
  std::atomic<int> calls{0};
  RunnerOptions o;
  o.threads = 2;
  // Stops once 3 units were written (polled by the workers between runs).
  std::atomic<int> written{0};
  o.stop = [&] { return written.load() >= 3; };
  std::vector<io::SweepRow> rows;
  const auto units = make_units({{0, g.total_runs()}}, 4);
  const auto report = run_units(g, units, o, [&](const std::vector<io::SweepRow>& r) {
    EXPECT_EQ(r.size(), 4u);  // whole units only
    rows.insert(rows.end(), r.begin(), r.end());
    ++written;
    ++calls;
  });
  EXPECT_TRUE(report.interrupted);
  EXPECT_GE(calls.load(), 3);
  EXPECT_LT(rows.size(), g.total_runs());
  EXPECT_EQ(report.runs_written, rows.size());
}

// tau and sampled schemes only set spec fields; the cells run once their simulators exist.
TEST(Runner, DelayedAndSampledCellsRunIfTheSimulatorAcceptsThem) {
  const Grid g = grid_of(testing::oscillator_header() +
                         "sweep:\n  runs_per_cell: 2\n  grid:\n    sampling_scheme: [continuous, consistent]\n"
                         "    sampling_period: [0.01]\n    tau: [0, 0.1]\n");
  ASSERT_EQ(g.cells(), 4u);
  EXPECT_EQ(g.spec(3).delay.tau, 0.1);
  EXPECT_EQ(g.spec(3).sampling.period, 0.01);
  for (std::size_t c = 1; c < 4; ++c) {
    std::unique_ptr<simulation::RunSimulator> sim;
    try {
      sim = simulation::make_simulator(g.spec(c));
    } catch (const math::InputError& e) {
      ADD_FAILURE() << "make_simulator refuses cell " << c << " (" << g.describe(c) << "): " << e.what();
      continue;
    }
    const auto row = simulate_row(g, *sim, c * 2);
    EXPECT_FALSE(is_failure(row.status)) << g.describe(c) << ": " << row.message;
  }
}

TEST(SweepFile, RowsRoundTripBitwiseAndAReopenedFileContinues) {
  const Grid g = grid_of(testing::small_sweep(3));
  const std::string path = "/tmp/ptsim_sweep_file_test_" + std::to_string(::getpid()) + ".h5";
  io::RunFileMetadata meta;
  meta.scenario_text = g.scenario().source_text;
  const auto rows = run_all(g, 2, 4);
  {
    io::SweepFile f = io::SweepFile::create(path, sweep_file_header(g, meta, 4));
    f.append_rows({rows.begin(), rows.begin() + 5});
    f.close();
  }
  {
    io::SweepFile f = io::SweepFile::open(path, true);
    EXPECT_EQ(f.rows(), 5u);
    EXPECT_EQ(f.state_size(), 2u);
    EXPECT_EQ(f.epsilon_count(), 3u);
    EXPECT_EQ(f.scenario_attribute("yaml"), g.scenario().source_text);
    f.append_rows({rows.begin() + 5, rows.end()});
    f.record_resume("2030-01-01T00:00:00Z", "ptsim sweep --resume");
  }
  const io::SweepFile f = io::SweepFile::open(path, false);
  ASSERT_EQ(f.rows(), rows.size());
  const auto back = f.read_rows(0, f.rows());
  for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(row_difference(rows[k], back[k]), "") << k;
  EXPECT_EQ(f.cells_attribute_uint64("total_runs"), 12u);
  EXPECT_EQ(f.read_indices().size(), 12u);
  EXPECT_THROW(f.read_rows(10, 5), std::out_of_range);
  std::remove(path.c_str());
  EXPECT_THROW(io::SweepFile::open(path, false), math::InputError);
}

// execute_sweep accumulates the statistics from the rows as it writes them (after the rows a
// resumed file already holds); ground truth: the same statistics recomputed from the table read
// back (compute_cell_statistics, itself checked against a direct computation in
// statistics_test.cpp). Bitwise: both see the rows in the file's order. For a sweep interrupted
// after a few units and resumed, and for the result of the resume.
TEST(ExecuteSweep, StatisticsEqualTheTableReadBackBitwiseAlsoAfterAResume) {
  const Grid g = grid_of(testing::small_sweep(6));
  const std::string path = "/tmp/ptsim_execute_stats_test_" + std::to_string(::getpid()) + ".h5";
  auto same = [](const std::vector<CellStatistics>& a, const std::vector<CellStatistics>& b) {
    ASSERT_EQ(a.size(), b.size());
    auto bits = [](double x) {
      std::uint64_t u;
      std::memcpy(&u, &x, 8);
      return u;
    };
    for (std::size_t c = 0; c < a.size(); ++c) {
      EXPECT_EQ(a[c].runs, b[c].runs) << c;
      EXPECT_EQ(a[c].settled, b[c].settled) << c;
      EXPECT_EQ(a[c].not_settled, b[c].not_settled) << c;
      EXPECT_EQ(a[c].failed, b[c].failed) << c;
      EXPECT_EQ(a[c].histogram, b[c].histogram) << c;
      EXPECT_EQ(a[c].deviation_histogram.counts, b[c].deviation_histogram.counts) << c;
      EXPECT_EQ(a[c].estimate_bounds, b[c].estimate_bounds) << c;
      EXPECT_EQ(a[c].relative_estimate.count, b[c].relative_estimate.count) << c;
      EXPECT_EQ(a[c].settling_time.count, b[c].settling_time.count) << c;
      for (double SampleStatistics::*m : {&SampleStatistics::mean, &SampleStatistics::std,
                                          &SampleStatistics::min, &SampleStatistics::max})
        EXPECT_EQ(bits(a[c].settling_time.*m), bits(b[c].settling_time.*m)) << c;
      for (std::size_t k = 0; k < kQuantileLevels.size(); ++k) {
        EXPECT_EQ(bits(a[c].settling_time.quantiles[k]), bits(b[c].settling_time.quantiles[k])) << c;
        EXPECT_EQ(bits(a[c].final_residual_quantiles[k]), bits(b[c].final_residual_quantiles[k])) << c;
        EXPECT_EQ(bits(a[c].relative_deviation.quantiles[k]), bits(b[c].relative_deviation.quantiles[k])) << c;
        EXPECT_EQ(bits(a[c].relative_estimate.quantiles[k]), bits(b[c].relative_estimate.quantiles[k])) << c;
      }
    }
  };
  SweepJob job;
  job.output = path;
  job.chunk_size = 3;
  job.threads = 2;
  job.metadata.scenario_text = g.scenario().source_text;
  // A few runs, then a stop (the runs poll it too, so it cannot count polls): once 7 runs are
  // done, of which at most 2 in flight are missing from the first 9, so that one of their 3
  // units is complete and written.
  std::atomic<bool> enough{false};
  job.progress = [&](std::uint64_t, std::uint64_t done, std::uint64_t, const WorkEstimate&) {
    if (done >= 7) enough = true;
  };
  job.stop = [&] { return enough.load(); };
  const SweepOutcome first = execute_sweep(g, job);
  ASSERT_TRUE(first.interrupted);
  ASSERT_GT(first.present, 0u);
  ASSERT_LT(first.present, g.total_runs());
  {
    const io::SweepFile f = io::SweepFile::open(path, false);
    same(first.statistics, compute_cell_statistics(f, cell_prescribed_times(g), g.scenario().horizon, g.spec().histogram_bins));
  }
  job.resume = true;
  job.stop = nullptr;
  const SweepOutcome second = execute_sweep(g, job);
  ASSERT_TRUE(second.complete);
  EXPECT_EQ(second.present_before, first.present);
  {
    const io::SweepFile f = io::SweepFile::open(path, false);
    same(second.statistics, compute_cell_statistics(f, cell_prescribed_times(g), g.scenario().horizon, g.spec().histogram_bins));
  }
  std::remove(path.c_str());
}

// The group values are std::variant alternatives; each must land in the HDF5 type the layout
// documents (sweep_file.hpp: uint64 counts, int32 arrays and flags, float64, variable-length
// strings, int64 datasets), which is what readers of format_version 2 files rely on.
TEST(SweepFile, GroupValuesHaveTheDocumentedHdf5Types) {
  const Grid g = grid_of(testing::small_sweep(2));
  const std::string path = "/tmp/ptsim_sweep_types_test_" + std::to_string(::getpid()) + ".h5";
  io::RunFileMetadata meta;
  meta.scenario_text = g.scenario().source_text;
  {
    io::SweepFile f = io::SweepFile::create(path, sweep_file_header(g, meta, 4));
    finish_statistics(f, g);
  }
  const hid_t fid = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(fid, 0);
  struct Expected {
    const char* object;
    const char* attribute;  // nullptr: the dataset itself
    H5T_class_t type_class;
    std::size_t size;       // bytes of one element (0: variable-length string)
    H5T_sign_t sign;        // for integers
  };
  const Expected expected[] = {
      {"/cells", "cells", H5T_INTEGER, 8, H5T_SGN_NONE},
      {"/cells", "master_seed", H5T_INTEGER, 8, H5T_SGN_NONE},
      {"/cells", "axis_sizes", H5T_INTEGER, 4, H5T_SGN_2},
      {"/cells", "magnitude_min", H5T_FLOAT, 8, H5T_SGN_ERROR},
      {"/cells", "direction", H5T_STRING, 0, H5T_SGN_ERROR},
      {"/cells", "axes", H5T_STRING, 0, H5T_SGN_ERROR},
      {"/cells/design", nullptr, H5T_INTEGER, 8, H5T_SGN_2},
      {"/cells/T", nullptr, H5T_FLOAT, 8, H5T_SGN_ERROR},
      {"/cells/controller", nullptr, H5T_STRING, 0, H5T_SGN_ERROR},
      {"/cells/statistics", "complete", H5T_INTEGER, 4, H5T_SGN_2},
      {"/cells/statistics", "quantile_levels", H5T_FLOAT, 8, H5T_SGN_ERROR},
      {"/cells/statistics/histogram", nullptr, H5T_INTEGER, 8, H5T_SGN_2},
      {"/cells/statistics/quantiles", nullptr, H5T_FLOAT, 8, H5T_SGN_ERROR},
  };
  for (const auto& e : expected) {
    const std::string what = std::string(e.object) + (e.attribute ? std::string(" @") + e.attribute : "");
    hid_t obj = -1, type = -1;
    if (e.attribute) {
      obj = H5Oopen(fid, e.object, H5P_DEFAULT);
      ASSERT_GE(obj, 0) << what;
      const hid_t attr = H5Aopen(obj, e.attribute, H5P_DEFAULT);
      ASSERT_GE(attr, 0) << what;
      type = H5Aget_type(attr);
      H5Aclose(attr);
    } else {
      obj = H5Dopen2(fid, e.object, H5P_DEFAULT);
      ASSERT_GE(obj, 0) << what;
      type = H5Dget_type(obj);
    }
    EXPECT_EQ(H5Tget_class(type), e.type_class) << what;
    if (e.type_class == H5T_STRING) {
      EXPECT_TRUE(H5Tis_variable_str(type) > 0) << what;
    } else {
      EXPECT_EQ(H5Tget_size(type), e.size) << what;
      if (e.type_class == H5T_INTEGER) {
        EXPECT_EQ(H5Tget_sign(type), e.sign) << what;
      }
    }
    H5Tclose(type);
    H5Oclose(obj);
  }
  H5Fclose(fid);
  std::remove(path.c_str());
}

// Messages live in /messages (only the failed runs have one), written with their chunk: they
// come back with their rows, across a reopen, and a row without a message reads back "".
// A file of another format_version is refused with the version named, not misread.
TEST(SweepFile, MessagesRoundTripWithTheirRowsAndOtherFormatVersionsAreRefused) {
  const Grid g = grid_of(testing::small_sweep(3));
  const std::string path = "/tmp/ptsim_sweep_messages_test_" + std::to_string(::getpid()) + ".h5";
  io::RunFileMetadata meta;
  meta.scenario_text = g.scenario().source_text;
  auto rows = run_all(g, 1, 4);
  rows[1].message = "CVODE failed at t = 0.25: the corrector convergence test failed";
  rows[6].message = "max_steps (50000) reached at t = 1.4";
  rows[11].message = std::string(3000, 'x');  // long: a variable-length string, not truncated
  {
    io::SweepFile f = io::SweepFile::create(path, sweep_file_header(g, meta, 4));
    f.append_rows({rows.begin(), rows.begin() + 4});
    f.append_rows({rows.begin() + 4, rows.begin() + 8});
  }
  {
    io::SweepFile f = io::SweepFile::open(path, true);
    ASSERT_EQ(f.read_rows(0, 8)[1].message, rows[1].message);  // loaded before the append
    f.append_rows({rows.begin() + 8, rows.end()});
    EXPECT_EQ(f.read_rows(11, 1)[0].message, rows[11].message);  // and kept up to date
  }
  {
    const io::SweepFile f = io::SweepFile::open(path, false);
    const auto back = f.read_rows(0, f.rows());
    ASSERT_EQ(back.size(), rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(row_difference(rows[k], back[k]), "") << k;
    EXPECT_EQ(back[0].message, "");
  }
  {  // the same file, relabelled as format_version 1
    const hid_t fid = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(fid, 0);
    const int old_version = 1;
    const hid_t attr = H5Aopen(fid, "format_version", H5P_DEFAULT);
    ASSERT_GE(H5Awrite(attr, H5T_NATIVE_INT, &old_version), 0);
    H5Aclose(attr);
    H5Fclose(fid);
  }
  try {
    io::SweepFile::open(path, false);
    ADD_FAILURE() << "a format_version 1 file was opened";
  } catch (const math::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("format_version 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

// The ETA's estimate against its closed form: cell 0 (4 runs to do) has runs of 1 s and 3 s
// done (2 s each), cell 1 (4 to do) one of 10 s, cell 2 (2 to do) none, so the mean over every
// run done, 14/3 s: W_rem = 2 * 2 + 3 * 10 + 2 * 14/3 = 43.33 s; after 7 s of wall clock for 14 s
// of work, ETA = 43.33 * 7 / 14 = 21.67 s (by runs it would be 7 runs / (3 runs / 7 s) = 16.3 s).
// Doubles of small integers and thirds: exact up to a few ulps, hence 1e-12.
TEST(Progress, TheEtaFollowsTheMeasuredWorkPerCellNotTheRunCount) {
  WorkEstimate w({4, 4, 2});
  EXPECT_TRUE(std::isnan(eta_seconds(1.0, w)));  // nothing done: unknown
  w.record(0, 1.0);
  w.record(0, 3.0);
  w.record(1, 10.0);
  EXPECT_EQ(w.runs(), 3u);
  EXPECT_DOUBLE_EQ(w.done(), 14.0);
  EXPECT_NEAR(w.remaining(), 4.0 + 30.0 + 28.0 / 3.0, 1e-12);
  EXPECT_NEAR(eta_seconds(7.0, w), (4.0 + 30.0 + 28.0 / 3.0) * 7.0 / 14.0, 1e-12);
  for (int k = 0; k < 2; ++k) w.record(0, 2.0);
  for (int k = 0; k < 3; ++k) w.record(1, 10.0);
  for (int k = 0; k < 2; ++k) w.record(2, 0.5);
  EXPECT_EQ(w.remaining(), 0.0);
  EXPECT_EQ(eta_seconds(7.0, w), 0.0);
}

}  // namespace
}  // namespace ptsim::sweep
