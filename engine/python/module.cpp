// ptsim._core: the engine behind the Python package ptsim (engine/python/ptsim/__init__.py wraps
// these functions with keyword arguments, docstrings and result objects).
//
//   design(A, B, T)                  -> dict: A B G0 Y0 Gd K0 A0 X Y K KT PT (numpy arrays, the
//                                       matrices of `ptsim design --json`), T, block_sizes,
//                                       certificate (dict, io::certificate_to_json's keys)
//   run(source, is_file, name, output, force, command_line)
//                                    -> list of dicts, one per initial state, keys as the
//                                       attributes and datasets of /runs/<i> (run_file.hpp)
//   sweep(source, is_file, name, output, force, threads, resume, chunk_size, quiet,
//         progress_interval, command_line)
// An output is checked as the command line checks it (cli/output_guard.hpp: not an input, an
// existing file replaced only with force, a sweep file continued with resume) and written under a
// temporary name that is renamed when complete.              -> dict: the sweep's outcome (execute.hpp SweepOutcome)
//
// source is a scenario file path (is_file) or YAML text, called `name` in messages. Errors: math::InputError (bad input,
// e.g. a scenario field, a matrix shape) raises ValueError with the CLI's message; other engine
// failures raise RuntimeError; Ctrl-C raises KeyboardInterrupt after stopping cleanly (a run: as
// `ptsim run` on SIGINT, the run in progress ends and is written with status interrupted; a
// sweep: as `ptsim sweep` on SIGINT, every completed chunk and the statistics written, the runs
// in progress dropped).
//
// The GIL is released while the engine computes. Signals: Python's own SIGINT handler only sets
// a flag while the GIL is released; PyErr_CheckSignals (main thread, GIL held) runs it. A run
// checks from its stop request (RunSimulator::set_stop, polled by the run on the calling thread
// at every step), at most every kSignalCheck (it takes the GIL then); a sweep checks from its
// progress callback, which the writer thread (the
// calling thread) calls after each chunk and at least every ~200 ms (runner.hpp), and turns a
// raised KeyboardInterrupt into the sweep's stop flag.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "cli/output_guard.hpp"
#include "cli/run_metadata.hpp"
#include "design/prescribed_time_design.hpp"
#include "io/design_report.hpp"
#include "io/run_file.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/seeds.hpp"
#include "sweep/execute.hpp"
#include "sweep/progress.hpp"

namespace py = pybind11;

namespace ptsim::python {
namespace {

// nlohmann::json -> Python (numbers stay doubles or ints; NaN stays NaN).
py::object to_python(const nlohmann::json& j) {
  if (j.is_boolean()) return py::bool_(j.get<bool>());
  if (j.is_number_integer()) return py::int_(j.get<std::int64_t>());
  if (j.is_number()) return py::float_(j.get<double>());
  if (j.is_string()) return py::str(j.get<std::string>());
  if (j.is_array()) {
    py::list l;
    for (const auto& x : j) l.append(to_python(x));
    return std::move(l);
  }
  if (j.is_object()) {
    py::dict d;
    for (const auto& [k, v] : j.items()) d[py::str(k)] = to_python(v);
    return std::move(d);
  }
  return py::none();
}

py::dict design_dict(const design::PrescribedTimeDesign& d) {
  py::dict out;
  const std::pair<const char*, const math::Matrix*> matrices[] = {
      {"A", &d.A},   {"B", &d.B},   {"G0", &d.G0}, {"Y0", &d.Y0}, {"Gd", &d.Gd}, {"K0", &d.K0},
      {"A0", &d.A0}, {"X", &d.X},   {"Y", &d.Y},   {"K", &d.K},   {"KT", &d.KT}, {"PT", &d.PT},
  };
  for (const auto& [name, M] : matrices) out[name] = py::cast(*M);
  out["T"] = d.T;
  out["block_sizes"] = d.block_sizes;
  out["certificate"] = to_python(io::certificate_to_json(d.certificate));
  return out;
}

py::dict design(const math::Matrix& A, const math::Matrix& B, double T) {
  math::require_finite(A, "A");
  math::require_finite(B, "B");
  design::PrescribedTimeDesign d;
  {
    py::gil_scoped_release release;
    d = design::design_prescribed_time(A, B, T);
    // As `ptsim design`: the certificate also covers the coordinates the simulator integrates in.
    std::string rejection;
    simulation::HomogeneousCoordinates::certify_integrated(d, rejection);
  }
  return design_dict(d);
}

// A numpy view of `M`'s storage as the transpose (columns of M = rows of the array, as in the
// run file), owned by `owner`: no copy. Eigen stores an n x K matrix column by column, which is
// the K x n array row by row.
py::array samples_view(const math::Matrix& M, const py::object& owner) {
  if (M.size() == 0) return py::array_t<double>(std::vector<py::ssize_t>{0});
  const auto rows = static_cast<py::ssize_t>(M.cols()), cols = static_cast<py::ssize_t>(M.rows());
  return py::array_t<double>({rows, cols}, {cols * py::ssize_t(sizeof(double)), py::ssize_t(sizeof(double))},
                             M.data(), owner);
}
py::array vector_view(const math::Vector& v, const py::object& owner) {
  if (v.size() == 0) return py::array_t<double>(std::vector<py::ssize_t>{0});
  return py::array_t<double>({static_cast<py::ssize_t>(v.size())}, {py::ssize_t(sizeof(double))},
                             v.data(), owner);
}

// One run as a dict with the names of the run file (run_file.hpp, /runs/<i>); the arrays are
// views of the RunResult, which the dict keeps alive.
py::dict run_dict(std::size_t index, const math::Vector& x0, std::uint64_t seed,
                  simulation::RunResult&& r) {
  auto* owned = new simulation::RunResult(std::move(r));
  py::capsule owner(owned, [](void* p) { delete static_cast<simulation::RunResult*>(p); });
  const simulation::RunResult& s = *owned;
  py::dict d;
  d["index"] = index;
  d["x0"] = py::array(py::cast(x0));
  d["seed"] = seed;
  d["status"] = simulation::to_string(s.status);
  d["message"] = s.message;
  d["settling_time"] = s.settling_time;
  d["settling_time_error_bound"] = s.settling_time_error_bound;
  d["settling_time_error_estimate"] = s.settling_time_error_estimate;
  d["arrival_times"] = py::array(py::cast(s.arrival_times));
  d["exit_times"] = py::array(py::cast(s.exit_times));
  d["epsilons"] = py::array(py::cast(s.epsilons));
  d["epsilon_settling_times"] = py::array(py::cast(s.epsilon_settling_times));
  d["final_residual"] = s.final_residual;
  d["max_abs_u"] = s.max_abs_u;
  d["steps"] = static_cast<std::int64_t>(s.steps);
  d["rhs_evaluations"] = static_cast<std::int64_t>(s.rhs_evaluations);
  d["events"] = static_cast<std::int64_t>(s.events);
  d["reinitializations"] = static_cast<std::int64_t>(s.reinitializations);
  d["t"] = vector_view(s.t, owner);
  d["x"] = samples_view(s.x, owner);
  d["x_measured"] = samples_view(s.x_measured, owner);
  d["u"] = samples_view(s.u, owner);
  d["r"] = vector_view(s.r, owner);
  d["y"] = samples_view(s.y, owner);
  return d;
}

// A scenario file (is_file) or YAML text; `name` stands for the text in messages ("<dict>").
scenario::Scenario load(const std::string& source, bool is_file, const std::string& name) {
  return is_file ? scenario::load_scenario_file(source) : scenario::load_scenario_text(source, name);
}

// The output checks of the command line (cli/output_guard.hpp), before any work: the output is
// not the scenario file, and an existing output is replaced only with force (resume: continued).
void check_output(const std::string& output, const std::string& source, bool is_file, bool force) {
  if (output.empty()) return;
  std::vector<std::string> inputs;
  if (is_file) inputs.push_back(source);
  const std::string problem = cli::output_problem(output, inputs, force);
  if (!problem.empty()) throw math::InputError(problem);
}

// How often a run's stop request looks for Ctrl-C: it takes the GIL for it (a poll at every step,
// ~1 us apart, would contend for it; 50 ms is within a fraction of a second of a key press).
constexpr std::chrono::milliseconds kSignalCheck{50};

py::list run(const std::string& source, bool is_file, const std::string& name,
             const std::string& output, bool force, const std::string& command_line) {
  check_output(output, source, is_file, force);
  const scenario::Scenario sc = load(source, is_file, name);
  simulation::ClosedLoopSpec spec;
  std::unique_ptr<simulation::RunSimulator> simulator;
  {
    py::gil_scoped_release release;
    spec = scenario::closed_loop_spec(sc);
    if (!spec.integrator.error_estimate) spec.integrator.error_estimate = true;  // as ptsim run
    simulator = simulation::make_simulator(spec);
  }
  std::unique_ptr<io::RunFileWriter> writer;
  if (!output.empty())
    writer = std::make_unique<io::RunFileWriter>(
        output, cli::run_metadata(sc, command_line), spec.design, cli::existing_policy(force));
  // The KeyboardInterrupt a signal handler raised inside a run, re-raised once it is written.
  std::unique_ptr<py::error_already_set> interrupt;
  auto checked = std::chrono::steady_clock::now();
  simulator->set_stop([&interrupt, &checked] {
    if (interrupt) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now - checked < kSignalCheck) return false;
    checked = now;
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() == 0) return false;
    interrupt = std::make_unique<py::error_already_set>();
    return true;
  });
  py::list runs;
  for (std::size_t i = 0; i < sc.initial_states.size(); ++i) {
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // Ctrl-C between runs
    const auto& x0 = sc.initial_states[i];
    const std::uint64_t seed = simulation::run_seed(sc.seed, i);
    simulation::RunResult res;
    {
      py::gil_scoped_release release;
      try {
        res = simulator->run(x0, seed);
      } catch (const math::InputError& e) {
        throw math::InputError(sc.source_path + ": initial_states[" + std::to_string(i) +
                               "]: " + e.what());
      }
      if (writer) writer->write_run(i, x0, seed, res);
    }
    runs.append(run_dict(i, x0, seed, std::move(res)));
    if (interrupt) {  // the run is in the file with status interrupted
      if (writer) writer->close();
      interrupt->restore();
      throw py::error_already_set();
    }
  }
  if (writer) writer->close();
  return runs;
}

py::dict sweep(const std::string& source, bool is_file, const std::string& name,
               const std::string& output, bool force, unsigned threads,
               bool resume, std::uint64_t chunk_size, bool quiet, double progress_interval,
               const std::string& command_line) {
  check_output(output, source, is_file, force || resume);
  if (chunk_size < 1) throw math::InputError("chunk_size: expected >= 1, got 0");
  if (!(progress_interval > 0))
    throw math::InputError("progress_interval: expected > 0 seconds, got " +
                           std::to_string(progress_interval));
  const scenario::Scenario sc = load(source, is_file, name);
  if (!sc.sweep)
    throw math::InputError(sc.source_path + ": no sweep block (a `sweep:` mapping with "
                           "runs_per_cell, initial_state, grid; scenarios/README.md)");
  std::unique_ptr<sweep::Grid> grid;
  {
    py::gil_scoped_release release;
    grid = std::make_unique<sweep::Grid>(sc);
    // Every cell must be accepted by the simulator before anything is written (as ptsim sweep).
    for (std::size_t c = 0; c < grid->cells(); ++c) {
      try {
        simulation::make_simulator(grid->spec(c));
      } catch (const math::InputError& e) {
        throw math::InputError(sc.source_path + ": sweep cell " + std::to_string(c) + " (" +
                               grid->describe(c) + "): " + e.what());
      }
    }
  }

  sweep::SweepJob job;
  job.output = output;
  job.resume = resume;
  job.chunk_size = chunk_size;
  job.threads = threads ? threads : std::max(1u, std::thread::hardware_concurrency());
  job.metadata = cli::run_metadata(sc, command_line);
  std::atomic<bool> stop{false};
  job.stop = [&stop] { return stop.load(); };
  // The KeyboardInterrupt (or other exception) a signal handler raised, re-raised at the end.
  std::unique_ptr<py::error_already_set> interrupt;
  std::unique_ptr<sweep::Progress> progress;
  job.progress = [&](std::uint64_t before, std::uint64_t done, std::uint64_t total,
                     const sweep::WorkEstimate& work) {
    if (!progress)
      progress = std::make_unique<sweep::Progress>(total, before, quiet, progress_interval);
    progress->update(done, work);
    if (stop.load()) return;
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) {
      interrupt = std::make_unique<py::error_already_set>();
      stop.store(true);
    }
  };
  sweep::SweepOutcome out;
  {
    py::gil_scoped_release release;
    out = sweep::execute_sweep(*grid, job);
    if (progress) progress->finish(out.written);
  }
  if (interrupt) {
    if (!quiet)
      py::print("ptsim.sweep: interrupted with", out.present, "of", out.total, "runs in", output,
                "(every completed chunk; finish with resume=True)",
                py::arg("file") = py::module_::import("sys").attr("stderr"));
    interrupt->restore();
    throw py::error_already_set();
  }
  py::dict d;
  d["total"] = out.total;
  d["present_before"] = out.present_before;
  d["written"] = out.written;
  d["present"] = out.present;
  d["failed"] = out.failed;
  d["interrupted"] = out.interrupted;
  d["complete"] = out.complete;
  d["cells"] = grid->cells();
  return d;
}

}  // namespace
}  // namespace ptsim::python

PYBIND11_MODULE(_core, m) {
  using namespace ptsim::python;
  m.doc() = "The ptsim engine (C++); use the package ptsim, which wraps these functions.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ptsim::math::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.def("design", &design, py::arg("A"), py::arg("B"), py::arg("T"));
  m.def("run", &run, py::arg("source"), py::arg("is_file"), py::arg("name"), py::arg("output"),
        py::arg("force"), py::arg("command_line"));
  m.def("sweep", &sweep, py::arg("source"), py::arg("is_file"), py::arg("name"), py::arg("output"),
        py::arg("force"), py::arg("threads"), py::arg("resume"), py::arg("chunk_size"), py::arg("quiet"),
        py::arg("progress_interval"), py::arg("command_line"));
}
