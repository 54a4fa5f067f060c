#pragma once
// Seeds of random signals. Every run's seed is derived from (master seed, run index), and every
// random signal of a run from (run seed, stream), with the SplitMix64 finaliser (a bijective
// 64-bit mixer), so that any run can be replayed alone and runs are independent of execution order.
#include <cstdint>

#include "plant/signal.hpp"

namespace ptsim::simulation {

inline std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
// Seed of run `index` of a scenario or sweep with master seed `master`.
inline std::uint64_t run_seed(std::uint64_t master, std::uint64_t index) { return mix_seed(master, index); }
// Streams of one run.
enum class SeedStream : std::uint64_t { noise = 1, disturbance = 2, initial_offset = 3 };
inline std::uint64_t stream_seed(std::uint64_t run, SeedStream s) {
  return mix_seed(run, static_cast<std::uint64_t>(s));
}
// A copy of a signal spec seeded for `stream` of the run with seed `run`.
inline plant::SignalSpec seeded(plant::SignalSpec spec, std::uint64_t run, SeedStream stream) {
  spec.seed = stream_seed(run, stream);
  return spec;
}
// A run's signal q(t) = map s(t): s from `spec` seeded for `stream` of the run with seed `run`,
// its random samples prepared up to `horizon`. Every simulator builds its signals so at the start
// of a run.
inline plant::MappedSignal run_signal(const math::Matrix& map, const plant::SignalSpec& spec,
                                      std::uint64_t run, SeedStream stream, double horizon) {
  plant::MappedSignal q(map, plant::Signal(seeded(spec, run, stream), map.cols()));
  q.prepare(horizon);
  return q;
}

}  // namespace ptsim::simulation
