#include "simulation/run_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ptsim::simulation {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

RunRecorder::RunRecorder(RunResult& result, const std::vector<double>& times, Eigen::Index n,
                         Eigen::Index m, const std::vector<double>& epsilons, double window_start)
    : res_(result), times_(times), window_start_(window_start) {
  res_.epsilons = epsilons;
  res_.epsilon_settling_times.assign(epsilons.size(), kNaN);
  candidate_.assign(epsilons.size(), kNaN);
  // One column beyond the grid for an off-grid sample (the arrival instant).
  const auto k = times_.empty() ? Eigen::Index{0} : static_cast<Eigen::Index>(times_.size()) + 1;
  res_.t.resize(k);
  res_.x.resize(n, k);
  res_.x_measured.resize(n, k);
  res_.u.resize(m, k);
  res_.r.resize(k);
}

namespace {
// Writes column k of the samples (the arrays have at least k + 1 columns).
void write_sample(RunResult& res, Eigen::Index k, double t, const Eigen::Ref<const Vector>& x,
                  const Eigen::Ref<const Vector>& x_measured, const Eigen::Ref<const Vector>& u,
                  double r) {
  res.t[k] = t;
  res.x.col(k) = x;
  res.x_measured.col(k) = x_measured;
  res.u.col(k) = u;
  res.r[k] = r;
}
}  // namespace

void RunRecorder::emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
                       const Eigen::Ref<const Vector>& u, double r) {
  if (count_ == res_.t.size()) resize_samples(count_ + 1);
  write_sample(res_, count_, times_[next_], x, x_measured, u, r);
  record_state(res_.t[count_], res_.x.col(count_));
  record_control(u);
  ++count_;
  ++next_;
}

void RunRecorder::emit_off_grid(double t, const Eigen::Ref<const Vector>& x,
                                const Eigen::Ref<const Vector>& x_measured,
                                const Eigen::Ref<const Vector>& u, double r) {
  if (times_.empty() || (count_ > 0 && !(t > res_.t[count_ - 1]))) return;
  if (count_ == res_.t.size()) resize_samples(count_ + 1);
  write_sample(res_, count_, t, x, x_measured, u, r);
  record_state(t, x);
  record_control(u);
  ++count_;
}

void RunRecorder::resize_samples(Eigen::Index k) {
  const Eigen::Index n = res_.x.rows(), m = res_.u.rows();
  res_.t.conservativeResize(k);
  res_.x.conservativeResize(n, k);
  res_.x_measured.conservativeResize(n, k);
  res_.u.conservativeResize(m, k);
  res_.r.conservativeResize(k);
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
  if (direction < 0) candidate_[j] = t;
  if (direction > 0) candidate_[j] = kNaN;
}

void RunRecorder::all_levels_reached(double t) {
  for (double& c : candidate_)
    if (std::isnan(c)) c = t;
}

void RunRecorder::finish(double r_end) {
  if (count_ < res_.t.size()) resize_samples(count_);
  if (res_.status == RunStatus::solver_failure || res_.status == RunStatus::event_limit) return;
  for (std::size_t j = 0; j < res_.epsilons.size(); ++j)
    if (r_end <= res_.epsilons[j])
      res_.epsilon_settling_times[j] = std::isnan(candidate_[j]) ? 0.0 : candidate_[j];
}

}  // namespace ptsim::simulation
