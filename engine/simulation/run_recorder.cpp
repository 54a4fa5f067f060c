#include "simulation/run_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "math/constants.hpp"

namespace ptsim::simulation {

RunRecorder::RunRecorder(RunResult& result, const std::vector<double>& times, const SampleRows& rows,
                         SampleStatistics statistics, const OutputSettings& output, double horizon)
    : res_(result),
      times_(times),
      statistics_(statistics),
      predictor_(rows.predictor),
      window_start_(horizon - output.final_window) {
  res_.epsilons = output.epsilons;
  res_.epsilon_settling_times.assign(output.epsilons.size(), kNaN);
  candidate_.assign(output.epsilons.size(), kNaN);
  above_.assign(output.epsilons.size(), true);
  // With log_to_T one column beyond the grid for an off-grid sample (the arrival instant).
  const bool off_grid = output.sampling == OutputSampling::log_to_T;
  const auto k = times_.empty() ? Eigen::Index{0}
                                : static_cast<Eigen::Index>(times_.size()) + (off_grid ? 1 : 0);
  res_.t.resize(k);
  res_.x.resize(rows.n, k);
  res_.x_measured.resize(rows.n, k);
  res_.u.resize(rows.m, k);
  res_.r.resize(k);
  if (rows.predictor) res_.y.resize(rows.n, k);
}

// Writes column count_ of the samples (growing the arrays if they are full) and its statistics.
void RunRecorder::write_sample(double t, const Eigen::Ref<const Vector>& x,
                               const Eigen::Ref<const Vector>& x_measured,
                               const Eigen::Ref<const Vector>& u, double r) {
  if (count_ == res_.t.size()) resize_samples(count_ + 1);
  res_.t[count_] = t;
  res_.x.col(count_) = x;
  res_.x_measured.col(count_) = x_measured;
  res_.u.col(count_) = u;
  res_.r[count_] = r;
  if (statistics_ != SampleStatistics::none) record_state(t, res_.x.col(count_));
  if (statistics_ == SampleStatistics::state_and_control) record_control(u);
}

void RunRecorder::emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
                       const Eigen::Ref<const Vector>& u, double r) {
  write_sample(times_[next_], x, x_measured, u, r);
  ++count_;
  ++next_;
}

void RunRecorder::emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
                       const Eigen::Ref<const Vector>& u, double r, const Eigen::Ref<const Vector>& y) {
  write_sample(times_[next_], x, x_measured, u, r);
  res_.y.col(count_) = y;
  ++count_;
  ++next_;
}

void RunRecorder::emit_off_grid(double t, const Eigen::Ref<const Vector>& x,
                                const Eigen::Ref<const Vector>& x_measured,
                                const Eigen::Ref<const Vector>& u, double r) {
  if (times_.empty() || (count_ > 0 && !(t > res_.t[count_ - 1]))) return;
  write_sample(t, x, x_measured, u, r);
  ++count_;
}

void RunRecorder::resize_samples(Eigen::Index k) {
  const Eigen::Index n = res_.x.rows(), m = res_.u.rows();
  res_.t.conservativeResize(k);
  res_.x.conservativeResize(n, k);
  res_.x_measured.conservativeResize(n, k);
  res_.u.conservativeResize(m, k);
  res_.r.conservativeResize(k);
  if (predictor_) res_.y.conservativeResize(n, k);
}

void RunRecorder::record_state(double t, const Eigen::Ref<const Vector>& x) {
  if (t >= window_start_) res_.final_residual = std::max(res_.final_residual, x.norm());
}

void RunRecorder::record_zero_state(double t) {
  if (t >= window_start_) res_.final_residual = std::max(res_.final_residual, 0.0);
}

void RunRecorder::record_control(const Eigen::Ref<const Vector>& u) {
  res_.max_abs_u = std::max(res_.max_abs_u, u.cwiseAbs().maxCoeff());
}

void RunRecorder::epsilon_crossing(std::size_t j, int direction, double t) {
  if (direction < 0) {
    candidate_[j] = t;
    above_[j] = false;
  }
  if (direction > 0) {
    candidate_[j] = kNaN;
    above_[j] = true;
  }
}

void RunRecorder::all_levels_reached(double t) {
  for (std::size_t j = 0; j < candidate_.size(); ++j)
    if (std::isnan(candidate_[j])) epsilon_crossing(j, -1, t);
}

void RunRecorder::finish(double r_end, Eigen::Index max_samples) {
  count_ = std::min(count_, max_samples);
  if (count_ < res_.t.size()) resize_samples(count_);
  if (!reached_horizon(res_.status)) return;  // failed or interrupted
  for (std::size_t j = 0; j < res_.epsilons.size(); ++j)
    if (r_end <= res_.epsilons[j])
      res_.epsilon_settling_times[j] = std::isnan(candidate_[j]) ? 0.0 : candidate_[j];
}

}  // namespace ptsim::simulation
