#pragma once
// The output sample times of a run: the instants at which t, x, x_measured, u, r (and y with an
// input delay) are stored (engine/io/run_file.hpp), for the settings `output` of a scenario.
//
// Why a grid that follows the dynamics. Near the prescribed time the state's components shrink
// like (T - t)^{lambda_i}, lambda_i the eigenvalues of G_d, and r = ||x/||x0|| ||_d falls like
// (T - t)/T (proof of Theorem thm:PT_hom_control); the control rotates by a fixed angle per decade
// of T - t. A uniform grid of period h sees none of it: its last sample before T has
// T - t >= h, and the next one is past the arrival. `log_to_T` adds samples that are uniform in
// log(T - t), so every decade of the approach gets the same number of samples.
//
// Contract of output_sample_times(output, T, horizon). T is the instant at which the run is
// designed to reach the origin (the prescribed time T; T + tau with an input delay tau). The
// result t_0 < t_1 < ... < t_{K-1} is strictly increasing, t_0 = 0 and t_{K-1} = horizon.
//
//  * sampling = uniform: t_k = min(k h, horizon), k = 0..floor(horizon/h + 1e-6), h =
//    output.sample_period (integer indices, no accumulated sums), then the horizon itself if the
//    last multiple of h lies below it. For a horizon that is a multiple of h (every shipped
//    scenario) this is exactly the grid the simulators used before this function existed.
//  * sampling = log_to_T, with f = output.log_start, phi = output.log_floor and
//    N = output.samples_per_decade:
//      - uniform before f T:  k h for every k with k h < f T;
//      - geometric in T - t:  t = T - (1 - f) T 10^{-j/N}, j = 0..J, J the largest j with
//        (1 - f) T 10^{-j/N} >= phi T: N samples per decade of T - t, from T - t = (1 - f) T down
//        to the floor phi T (not below it);
//      - T itself;
//      - uniform after T:     k h for every k with T < k h <= horizon, as in `uniform`;
//      - the horizon.
//    Instants beyond the horizon are left out (a horizon before T cuts the geometric part).
//    The arrival instant t_s of a run (the engine's settling time, in general not on this grid)
//    is not known in advance: the delay-free simulator adds it to the samples it writes, with
//    x = 0 and r = 0 exactly at t = t_s (RunRecorder::emit_off_grid; once per arrival).
//
// Why the floor. t is stored as a double: near t = T, T - t is resolved to ulp(T) ~ 2.2e-16 T,
// so at T - t = 1e-14 T the relative error of T - t read back from the file is already ~2 %.
// The default floor 1e-12 T (the default arrival_threshold, where the simulator's arrival event
// fires) keeps that error below 2.2e-4; floors below kMinLogFloor are rejected.
//
// Memory and file size per run. A sample holds t, r (2 doubles), x, x_measured (2n), u (m) and,
// with an input delay, y (n): 8 (2 + 2n + m) bytes, 56 bytes for the oscillator (n = 2, m = 1).
// With log_to_T and T <= horizon, K = ceil(f T/h) + (J + 1) + 1 + #{k : T < k h <= horizon}
// (+ 1 if the horizon is not a multiple of h), J = floor(N log10((1 - f)/phi)): the geometric
// part replaces the ~(1 - f) T/h uniform samples of [f T, T] by J + 1 = N log10((1 - f)/phi) + 1
// samples. Defaults (f = 0.9, phi = 1e-12, N = 20; J = 220), T = 1, horizon = 2, h = 0.001:
// K = 900 + 221 + 1 + 1000 = 2122 samples, + 1 for the arrival instant = 2123 instead of 2001:
// 119 KB instead of 112 KB in memory per run (the file's datasets are deflate-compressed,
// run_file.hpp: a run file of the oscillator is about 100 KB either way). output_sample_times()
// reserves an upper bound of K first, so it allocates once; the run's sample arrays hold K + 1
// (one arrival) and grow only for a run that arrives again after leaving the origin.
//
// Errors: SpecError (closed_loop_spec.hpp) naming the field ("output.log_floor: expected ...,
// got ...") if the settings are outside the rules below, T <= 0 or horizon <= 0.
// validate_output_grid() states each rule of the grid once; validate_settings() calls it, and the
// scenario loader adds the file position.

#include <vector>

#include "simulation/closed_loop_spec.hpp"

namespace ptsim::simulation {

// The smallest output.log_floor (a fraction of T): see "Why the floor" above.
inline constexpr double kMinLogFloor = 1e-14;
// The most samples per decade of T - t (1000 per decade is already far below any plotting use;
// the bound keeps K within the loader's sample-count limit for every valid floor).
inline constexpr int kMaxSamplesPerDecade = 1000;

// Throws SpecError naming the field unless: sample_period > 0; log_start in (0, 1);
// log_floor in [kMinLogFloor, 1 - log_start) (at least one sample below the uniform part);
// samples_per_decade in [1, kMaxSamplesPerDecade]; T > 0; horizon > 0. The log_* fields are
// checked for sampling = log_to_T only.
void validate_output_grid(const OutputSettings& output, double T, double horizon);

// The sample times described above. Validates first (validate_output_grid).
std::vector<double> output_sample_times(const OutputSettings& output, double T, double horizon);

}  // namespace ptsim::simulation
