// End-to-end Monte Carlo sweep throughput: runs per second of a whole sweep into
// an HDF5 sweep file (sweep::execute_sweep: x0 sampling, simulation, ordered chunked writing with
// a flush per chunk, statistics at the end), with 1 and 2 threads measured in the same benchmark
// run (the speedup counter), for
//   continuous  the paper's oscillator under u_ct, continuous time, default rtol 1e-12;
//   consistent  the same loop as the paper simulates it (its section on the oscillator: ZOH and
//               the consistent discretization, h = 0.01), horizon 2 T;
//   smoke      scenarios/robustness_study_smoke.yaml (160 runs, 32 cells of 5: run costs from
//              ~0.5 ms to ~60,000 steps, the tv cells under noise), the sweep that shared work
//              per write chunk left on one thread;
//   uneven     160 continuous-time runs of uneven cost (noise 1e-3, ||x0|| up to 1.5: from ~300
//              to ~9,000 steps per run, measured 2026-12-18), fewer runs than one write chunk;
//   mpi        `mpirun -np 2 ptsim sweep --threads 1` against `ptsim sweep --threads 1` and
//              `--threads 2` (processes, start-up included) on the smoke study and on 400 runs of
//              the uneven kind, with and without the launch, and with the launch settings bench/README.md
//              "MPI start-up" recommends (median of five rounds; CPU time of each command too);
// and the peak-RSS growth between a 10^3- and a 10^4-run sweep (memory flat in the number of runs).
// No shortcut: every run is a full simulation from a random x0 (norms log-uniform in [1e-2, 1e2]).
// This machine is shared: each figure is the fastest of five alternating 1-thread / 2-thread
// sweeps, so that another process on a core in one of them does not decide the ratio.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include "scenario/scenario_loader.hpp"
#include "sweep/execute.hpp"
#include "sweep/runner.hpp"

namespace {

using namespace ptsim;

// frame: the continuous polar phase's integrator.frame (rotating_frame.hpp; "" the default).
std::string sweep_text(bool sampled, long runs, const std::string& frame = "") {
  std::string s =
      "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
      "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
      "controller:\n  kind: ct\ninitial_states:\n  - [0.2, 0]\nhorizon: 2.0\n"
      "output:\n  keep_samples: false\n"
      "sweep:\n  runs_per_cell: " + std::to_string(runs) + "\n  seed: 1\n"
      "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0e2}\n";
  if (sampled) s += "  grid:\n    sampling_scheme: [consistent]\n    sampling_period: [0.01]\n";
  if (!frame.empty()) s += "integrator:\n  frame: " + frame + "\n";
  return s;
}

std::string temp_file() { return "/tmp/ptsim_bench_sweep_" + std::to_string(::getpid()) + ".h5"; }

// Wall-clock seconds of one whole sweep; throws math::InputError if a cell is not accepted.
double time_sweep(const sweep::Grid& grid, unsigned threads) {
  sweep::SweepJob job;
  job.output = temp_file();
  job.threads = threads;
  job.metadata.scenario_text = grid.scenario().source_text;
  const auto t0 = std::chrono::steady_clock::now();
  const auto out = sweep::execute_sweep(grid, job);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::remove(job.output.c_str());
  if (out.present != grid.total_runs()) throw std::runtime_error("bench sweep incomplete");
  return s;
}

// Five alternating pairs of sweeps (1 thread, then 2 threads) per iteration; the fastest of each.
void sweep_speedup(benchmark::State& state, bool sampled, long runs, const std::string& frame = "") {
  const sweep::Grid grid(
      scenario::load_scenario_text(sweep_text(sampled, runs, frame), "bench_sweep.yaml"));
  try {
    simulation::make_simulator(grid.spec(0));
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("make_simulator does not accept the cell: ") + e.what()).c_str());
    return;
  }
  constexpr int kPairs = 5;
  double t1 = INFINITY, t2 = INFINITY;
  for (auto _ : state) {
    for (int p = 0; p < kPairs; ++p) {
      t1 = std::min(t1, time_sweep(grid, 1));
      t2 = std::min(t2, time_sweep(grid, 2));
    }
  }
  const double n = static_cast<double>(runs);
  state.counters["runs_per_s_1_thread"] = n / t1;
  state.counters["runs_per_s_2_threads"] = n / t2;
  state.counters["speedup_2_threads"] = t1 / t2;
}

// The same, for a grid given by its scenario text; `pairs` alternating pairs.
void speedup_of(benchmark::State& state, const sweep::Grid& grid, int pairs) {
  double t1 = INFINITY, t2 = INFINITY;
  for (auto _ : state) {
    for (int p = 0; p < pairs; ++p) {
      t1 = std::min(t1, time_sweep(grid, 1));
      t2 = std::min(t2, time_sweep(grid, 2));
    }
  }
  const double n = static_cast<double>(grid.total_runs());
  state.counters["runs"] = n;
  state.counters["seconds_1_thread"] = t1;
  state.counters["seconds_2_threads"] = t2;
  state.counters["speedup_2_threads"] = t1 / t2;
}

// Arg 0: the polar phase in the rotating frame (the default; 20,000 runs), 1: in the fixed frame,
// the method before it (1000 runs).
void BM_SweepContinuousNominal(benchmark::State& state) {
  if (state.range(0) == 0) {
    sweep_speedup(state, false, 20000);
  } else {
    sweep_speedup(state, false, 1000, "fixed");
  }
}
BENCHMARK(BM_SweepContinuousNominal)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

void BM_SweepConsistentSampled(benchmark::State& state) { sweep_speedup(state, true, 40000); }
BENCHMARK(BM_SweepConsistentSampled)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

void BM_SweepSmokeStudy(benchmark::State& state) {
  const sweep::Grid grid(scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) +
                                                      "/scenarios/robustness_study_smoke.yaml"));
  speedup_of(state, grid, 2);
}
BENCHMARK(BM_SweepSmokeStudy)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

std::string uneven_text(long runs_per_cell) {
  return "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n"
         "noise:\n  kind: random\n  amplitude: 0.001\n  period: 0.01\n"
         "output:\n  keep_samples: false\n"
         "sweep:\n  runs_per_cell: " + std::to_string(runs_per_cell) + "\n  seed: 5\n"
         "  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.5}\n"
         "  grid:\n    controller: [ct, fxt]\n    noise_amplitude: [0, 1.0e-3]\n";
}

void BM_SweepUnevenCosts(benchmark::State& state) {
  const sweep::Grid grid(scenario::load_scenario_text(uneven_text(40), "bench_sweep.yaml"));
  speedup_of(state, grid, 3);
}
BENCHMARK(BM_SweepUnevenCosts)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

// The speed-up the schedule allows with 2 workers, from the CPU cost of every run (one thread):
// runs taken in index order by whichever worker is free first, one at a time (this runner) or in
// 256-run chunks (work shared per write chunk), makespan against the sum of the costs. A property
// of the schedule alone, so it can be measured on a loaded machine where the wall-clock ratios
// above cannot; the writing thread's share is not in it.
double makespan(const std::vector<double>& costs, std::size_t grain, int workers) {
  std::vector<double> free_at(static_cast<std::size_t>(workers), 0.0);
  for (std::size_t b = 0; b < costs.size(); b += grain) {
    double c = 0;
    for (std::size_t k = b; k < std::min(costs.size(), b + grain); ++k) c += costs[k];
    *std::min_element(free_at.begin(), free_at.end()) += c;
  }
  return *std::max_element(free_at.begin(), free_at.end());
}

void schedule_of(benchmark::State& state, const sweep::Grid& grid) {
  constexpr std::size_t kChunk = 256;
  std::vector<double> cost(grid.total_runs(), 0.0);
  for (auto _ : state) {
    sweep::RunPool pool(grid, 1, nullptr);
    pool.feed({0, grid.total_runs()});
    pool.close();
    std::vector<sweep::ComputedRun> done;
    while (!pool.finished()) pool.drain(done, 1, 0, std::chrono::milliseconds(50));
    for (const auto& d : done) cost[d.row.index] = d.seconds;
  }
  double total = 0;
  for (double c : cost) total += c;
  state.counters["cpu_seconds"] = total;
  state.counters["max_run_share"] = *std::max_element(cost.begin(), cost.end()) / total;
  state.counters["schedule_speedup_per_run"] = total / makespan(cost, 1, 2);
  state.counters["schedule_speedup_per_chunk"] = total / makespan(cost, kChunk, 2);
}

void BM_SweepScheduleSmokeStudy(benchmark::State& state) {
  schedule_of(state, sweep::Grid(scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) +
                                                              "/scenarios/robustness_study_smoke.yaml")));
}
BENCHMARK(BM_SweepScheduleSmokeStudy)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

void BM_SweepScheduleUnevenCosts(benchmark::State& state) {
  schedule_of(state, sweep::Grid(scenario::load_scenario_text(uneven_text(40), "bench_sweep.yaml")));
}
BENCHMARK(BM_SweepScheduleUnevenCosts)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

double children_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Wall-clock seconds of a shell command; throws if it fails. With cpu, adds the CPU seconds (user
// + system) of every process it started (the shell, mpirun, the ranks: all waited for).
double time_command(const std::string& command, std::vector<double>* cpu = nullptr) {
  const double c0 = children_cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  // Exit 1 with "N of M runs failed" is a complete sweep (an outcome, timed like any other).
  const int status = std::system((command + " >/dev/null 2>&1").c_str());
  if (!WIFEXITED(status) || WEXITSTATUS(status) > 1) throw std::runtime_error("bench_sweep: failed: " + command);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (cpu) cpu->push_back(children_cpu_seconds() - c0);
  return wall;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Arg 0: scenarios/robustness_study_smoke.yaml (160 runs), 1: 400 runs of the uneven kind. Five
// rounds of: one thread, two threads, `mpirun -np 2` (one thread per rank), and the launch alone
// (`ptsim --version` and `mpirun -np 2 ptsim --version`: process start and mpirun's own cost,
// which no change to ptsim can cut); medians. speedup_2_ranks is the wall of the whole mpirun
// command against the one-thread process (the measure); ..._without_launch subtracts
// each command's launch alone from it (on one machine the ranks do not initialise MPI: sockets,
// mpi_runner.hpp). ..._recommended: the same mpirun with the launch settings bench/README.md "MPI
// start-up" recommends (mpirun's own: no hwloc I/O discovery, session directory on tmpfs).
// speedup_2_ranks_floor(_recommended): the best mpirun -np 2 can do on these cores, the two-thread
// sweep plus what mpirun's own launch adds to a process start (its launch minus ptsim --version's),
// against one thread. speedup_2_ranks_vs_1_rank: `mpirun -np 2` against `mpirun -np 1` (the same
// launcher on both sides: how the sweep scales with ranks, the usual strong-scaling figure).
// cpu_seconds_*: CPU time (user + system) of each whole command, medians: what the ranks' cores
// spend, load or not.
void BM_SweepMpiTwoRanks(benchmark::State& state) {
#ifndef PTSIM_MPIEXEC
  state.SkipWithError("ptsim was built without MPI (PTSIM_WITH_MPI=OFF)");
#else
  const std::string base = "/tmp/ptsim_bench_mpi_" + std::to_string(::getpid());
  const std::string scenario =
      state.range(0) == 0 ? std::string(PTSIM_SOURCE_DIR) + "/scenarios/robustness_study_smoke.yaml" : base + ".yaml";
  if (state.range(0) != 0) std::ofstream(scenario) << uneven_text(100);
  // --force: each sweep replaces the previous one's file.
  const std::string sweep = std::string(PTSIM_EXE) + " sweep " + scenario + " -o " + base + ".h5 -q --force ";
  const std::string mpirun = std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ") +
                             PTSIM_MPIEXEC + " -np 2 --oversubscribe --mca btl self,vader,tcp " +
                             "--mca btl_tcp_if_include lo --mca oob_tcp_if_include lo ";
  std::string one_rank = mpirun;
  one_rank.replace(one_rank.find(" -np 2 "), 7, " -np 1 ");
  const std::string recommended = "HWLOC_COMPONENTS=-linux:pci,-linux:io "
                                  "HWLOC_PLUGINS_BLACKLIST=hwloc_gl,hwloc_opencl,hwloc_pci,hwloc_xml_libxml " +
                                  mpirun + "--mca orte_tmpdir_base /dev/shm ";
  const std::string version = std::string(PTSIM_EXE) + " --version";
  constexpr int kRounds = 5;
  std::vector<double> t1, t2, tm, tm1, tr, l1, lm, lr, c1, cm, cr;
  for (auto _ : state) {
    for (int p = 0; p < kRounds; ++p) {
      t1.push_back(time_command(sweep + "--threads 1", &c1));
      t2.push_back(time_command(sweep + "--threads 2"));
      tm.push_back(time_command(mpirun + sweep + "--threads 1", &cm));
      tm1.push_back(time_command(one_rank + sweep + "--threads 1"));
      tr.push_back(time_command(recommended + sweep + "--threads 1", &cr));
      l1.push_back(time_command(version));
      lm.push_back(time_command(mpirun + version));
      lr.push_back(time_command(recommended + version));
    }
  }
  if (state.range(0) != 0) std::remove(scenario.c_str());
  std::remove((base + ".h5").c_str());
  const double s1 = median(t1), s2 = median(t2), sm = median(tm), launch1 = median(l1), launchm = median(lm);
  state.counters["seconds_1_thread"] = s1;
  state.counters["seconds_2_threads"] = s2;
  state.counters["seconds_2_ranks"] = sm;
  state.counters["seconds_launch_1_process"] = launch1;
  state.counters["seconds_launch_mpirun_2_ranks"] = launchm;
  state.counters["speedup_2_threads"] = s1 / s2;
  state.counters["speedup_2_ranks"] = s1 / sm;
  state.counters["seconds_1_rank"] = median(tm1);
  state.counters["speedup_2_ranks_vs_1_rank"] = median(tm1) / sm;
  state.counters["speedup_2_ranks_without_launch"] = (s1 - launch1) / (sm - launchm);
  state.counters["seconds_2_ranks_recommended"] = median(tr);
  state.counters["speedup_2_ranks_recommended"] = s1 / median(tr);
  state.counters["seconds_launch_mpirun_2_ranks_recommended"] = median(lr);
  state.counters["speedup_2_ranks_floor"] = s1 / (s2 + launchm - launch1);
  state.counters["speedup_2_ranks_floor_recommended"] = s1 / (s2 + median(lr) - launch1);
  state.counters["cpu_seconds_1_thread"] = median(c1);
  state.counters["cpu_seconds_2_ranks"] = median(cm);
  state.counters["cpu_seconds_2_ranks_recommended"] = median(cr);
#endif
}
BENCHMARK(BM_SweepMpiTwoRanks)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;  // KiB on Linux
}

// Peak RSS after a 10^3-run sweep and after a 10^4-run sweep (2 threads): the growth is what
// the sweep holds per run (one double per settled run for the statistics pass, nothing else).
void BM_SweepMemoryFlat(benchmark::State& state) {
  const bool sampled = [] {
    try {
      const sweep::Grid g(scenario::load_scenario_text(sweep_text(true, 1), "bench_sweep.yaml"));
      simulation::make_simulator(g.spec(0));
      return true;
    } catch (const std::exception&) {
      return false;
    }
  }();
  for (auto _ : state) {
    const sweep::Grid small(scenario::load_scenario_text(sweep_text(sampled, 1000), "bench_sweep.yaml"));
    const sweep::Grid large(scenario::load_scenario_text(sweep_text(sampled, 10000), "bench_sweep.yaml"));
    time_sweep(small, 2);
    const long after_small = peak_rss_kib();
    time_sweep(large, 2);
    const long after_large = peak_rss_kib();
    state.counters["peak_rss_kib_1e3_runs"] = static_cast<double>(after_small);
    state.counters["peak_rss_kib_1e4_runs"] = static_cast<double>(after_large);
    state.counters["growth_kib"] = static_cast<double>(after_large - after_small);
    state.counters["sampled_consistent"] = sampled ? 1 : 0;
  }
}
BENCHMARK(BM_SweepMemoryFlat)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
