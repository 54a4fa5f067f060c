#include "simulation/erk_integrator.hpp"

#include <cstdio>  // FILE in arkode_butcher.h

#include <arkode/arkode_butcher.h>
#include <arkode/arkode_erkstep.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "simulation/sundials_state.hpp"

namespace ptsim::simulation {
namespace {

// kMaxErrorTestFailures (sundials_state.hpp): ARKODE cuts h by at least 0.3 per failure (its
// etamxf), so 30 failures allow ~15 decades.
constexpr int kDenseDegree = 3;
// The re-step to a root (ErkIntegrator::restep_to_root) is one step shorter than an accepted one;
// this only bounds its work should it be rejected (each rejection cuts h by >= 0.3).
constexpr long kMaxRootRestepSteps = 50;
// The band of proposed step growth in which ARKODE keeps the step unchanged (its fixed-step
// bounds, ERKStepSetFixedStepBounds; SUNDIALS 6.4's default [1, 1.5]): an upper bound of 1 makes
// the band empty, so DOP853's steps grow as its controller proposes. Such a band pays where a
// change of h costs work (CVODE's THRESH = 1.5: a Nordsieck rescaling, a Newton matrix); an
// explicit pair has none, and with it DOP853's steps stood at one size in runs of 4-8 steps while the controller
// asked for up to 1.5x more (the centred polar coordinates of the fast regime, fxt on the
// fast-mode plant, noise 1e-6 ||x0|| held 1e-2 T: plateaus of h = 0.152 x 8, 0.264 x 4, 0.406
// x 2 in sigma through one held value). Measured (tools/plant_audit.py, T = 1, the 270 noisy
// cells; default band -> none): steps 314,542 -> 277,008, no cell more than 5 % dearer, over the
// budget 16 -> 9 (fxt: spacecraft 7,331 -> 6,584, triple integrator 6,327 -> 5,455, ten-integrator
// chain 6,555 -> 4,886, fast-mode 11,130 -> 10,207 and 13,950 -> 11,541); the noise-fidelity
// tests at their bounds (noise_fidelity_plants_test.cpp). Dormand-Prince 5(4) keeps ARKODE's band:
// the same change there altered no audit cell (measured), so it is not made where unmeasured.
constexpr double kFreeStepGrowth = 1.0;

ARKODE_ERKTableID table_id(ErkTable table) {
  switch (table) {
    case ErkTable::verner_6_5: return ARKODE_VERNER_8_5_6;
    case ErkTable::fehlberg_8_7: return ARKODE_FEHLBERG_13_7_8;
    case ErkTable::dormand_prince_5_4: return ARKODE_DORMAND_PRINCE_7_4_5;
    case ErkTable::dormand_prince_8_5: break;  // a custom table (custom_table)
  }
  return ARKODE_ERK_NONE;
}

// DOP853's coefficients as printed in Hairer's code dop853.f (c_i, a_ij, b_i and the error
// weights e5_i = b_i - bhat_i of its 5th-order estimate; Hairer, Norsett and Wanner, sec. II.10),
// here in the transcription of scipy's integrate/_ivp/dop853_coefficients.py (30 digits).
constexpr double kDop853C[12] = {0.0,
                                 0.526001519587677318785587544488e-01,
                                 0.789002279381515978178381316732e-01,
                                 0.118350341907227396726757197510,
                                 0.281649658092772603273242802490,
                                 0.333333333333333333333333333333,
                                 0.25,
                                 0.307692307692307692307692307692,
                                 0.651282051282051282051282051282,
                                 0.6,
                                 0.857142857142857142857142857142,
                                 1.0};
constexpr double kDop853A[12][12] = {
    {},
    {5.26001519587677318785587544488e-2},
    {1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2},
    {2.95875854768068491816892993775e-2, 0, 8.87627564304205475450678981324e-2},
    {2.41365134159266685502369798665e-1, 0, -8.84549479328286085344864962717e-1,
     9.24834003261792003115737966543e-1},
    {3.7037037037037037037037037037e-2, 0, 0, 1.70828608729473871279604482173e-1,
     1.25467687566822425016691814123e-1},
    {3.7109375e-2, 0, 0, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2,
     -1.7578125e-2},
    {3.70920001185047927108779319836e-2, 0, 0, 1.70383925712239993810214054705e-1,
     1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2,
     8.27378916381402288758473766002e-3},
    {6.24110958716075717114429577812e-1, 0, 0, -3.36089262944694129406857109825,
     -8.68219346841726006818189891453e-1, 2.75920996994467083049415600797e1,
     2.01540675504778934086186788979e1, -4.34898841810699588477366255144e1},
    {4.77662536438264365890433908527e-1, 0, 0, -2.48811461997166764192642586468,
     -5.90290826836842996371446475743e-1, 2.12300514481811942347288949897e1,
     1.52792336328824235832596922938e1, -3.32882109689848629194453265587e1,
     -2.03312017085086261358222928593e-2},
    {-9.3714243008598732571704021658e-1, 0, 0, 5.18637242884406370830023853209,
     1.09143734899672957818500254654, -8.14978701074692612513997267357,
     -1.85200656599969598641566180701e1, 2.27394870993505042818970056734e1,
     2.49360555267965238987089396762, -3.0467644718982195003823669022},
    {2.27331014751653820792359768449, 0, 0, -1.05344954667372501984066689879e1,
     -2.00087205822486249909675718444, -1.79589318631187989172765950534e1,
     2.79488845294199600508499808837e1, -2.85899827713502369474065508674,
     -8.87285693353062954433549289258, 1.23605671757943030647266201528e1,
     6.43392746015763530355970484046e-1},
};
constexpr double kDop853B[12] = {5.42937341165687622380535766363e-2,
                                 0,
                                 0,
                                 0,
                                 0,
                                 4.45031289275240888144113950566,
                                 1.89151789931450038304281599044,
                                 -5.8012039600105847814672114227,
                                 3.1116436695781989440891606237e-1,
                                 -1.52160949662516078556178806805e-1,
                                 2.01365400804030348374776537501e-1,
                                 4.47106157277725905176885569043e-2};
constexpr double kDop853E5[12] = {0.1312004499419488073250102996e-1,
                                  0,
                                  0,
                                  0,
                                  0,
                                  -0.1225156446376204440720569753e+1,
                                  -0.4957589496572501915214079952,
                                  0.1664377182454986536961530415e+1,
                                  -0.3503288487499736816886487290,
                                  0.3341791187130174790297318841,
                                  0.8192320648511571246570742613e-1,
                                  -0.2235530786388629525884427845e-1};

// ARKODE's copy of a custom table, built once (ERKStepSetTable copies it into each memory).
// DOP853 is given with a 13th stage c = 1, a_13j = b_j (b_13 = d_13 = 0): the new solution
// itself, so that its right-hand side is f(t_n+1, y_n+1). Why: SUNDIALS 6.4.1's ERKStep takes a
// table whose last c is 1 for "first same as last" and reuses its last stage's right-hand side as
// the next step's first, which for DOP853's 12th stage (c = 1, a state of lower order than
// y_n+1) makes the method of order 5 (measured, Kepler over [0, 2] in N fixed steps: 3.6e-8 /
// 1.1e-9 at N = 32 / 64 against 3.0e-11 / 1.4e-13 of the table itself; erk_integrator_test.cpp).
// The extra stage is the evaluation ARKODE's interpolant needs at the step's end anyway: 12
// right-hand sides per accepted step either way (one more per rejected step).
ARKodeButcherTable custom_table(ErkTable table) {
  if (table != ErkTable::dormand_prince_8_5) return nullptr;
  static const std::unique_ptr<ARKodeButcherTableMem, void (*)(ARKodeButcherTable)> built(
      [] {
        const ButcherTable& t = dormand_prince_8_5_table();
        const int s = t.stages + 1;
        std::vector<double> c(s, 1.0), A(s * s, 0.0), b(s, 0.0), d(s, 0.0);
        for (int i = 0; i < t.stages; ++i) {
          c[i] = t.c[i];
          b[i] = t.b[i];
          d[i] = t.d[i];
          for (int j = 0; j < t.stages; ++j) A[s * i + j] = t.A[t.stages * i + j];
          A[s * t.stages + i] = t.b[i];
        }
        return ARKodeButcherTable_Create(s, t.q, t.p, c.data(), A.data(), b.data(), d.data());
      }(),
      ARKodeButcherTable_Free);
  if (!built) throw std::runtime_error("ARKODE: ARKodeButcherTable_Create failed");
  return built.get();
}

// The pair of the closed loops, chosen by measurement at rtol 1e-12 (README, "Phases"): the
// noise-fidelity reference (tests/simulation/noise_fidelity_test.cpp, u_ct under the paper's
// noise) agrees to 1.9e-11 ||x0|| with Dormand-Prince 5(4), but only to 9.8e-7 with Verner 6(5)
// and 3.3e-7 with Fehlberg 8(7) (tolerance 1e-7; cause not traced; a likely one: both tables end
// with c = 1 without being "first same as last", which SUNDIALS 6.4.1's ERKStep takes them for,
// reducing their order: custom_table above). Where the hold limits the step all three cost 1-2.6
// steps per held value; Verner 6(5) is never cheaper than Dormand-Prince, Fehlberg 8(7) is
// 1.8-2.3 times cheaper at holds >= 1e-2 T (bench_noise.cpp).
constexpr ErkTable kClosedLoopTable = ErkTable::dormand_prince_5_4;

}  // namespace

const ButcherTable& dormand_prince_8_5_table() {
  static const ButcherTable table = [] {
    ButcherTable t;
    t.stages = 12;
    t.q = 8;
    t.p = 5;
    t.c.assign(std::begin(kDop853C), std::end(kDop853C));
    t.A.assign(12 * 12, 0.0);
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j) t.A[12 * i + j] = kDop853A[i][j];
    t.b.assign(std::begin(kDop853B), std::end(kDop853B));
    t.d.resize(12);
    for (int i = 0; i < 12; ++i) t.d[i] = kDop853B[i] - kDop853E5[i];
    return t;
  }();
  return table;
}

ErkSettings erk_settings(const ToleranceSettings& tolerances) {
  ErkSettings settings;
  static_cast<ToleranceSettings&>(settings) = tolerances;
  settings.table = kClosedLoopTable;
  return settings;
}

ErkIntegrator::ErkIntegrator(OdeSystem& system, const ErkSettings& settings)
    : Integrator(system, settings), settings_(settings) {
  create(0.0);
}

// A new ARKODE memory at s0 from the state vector, configured from settings_; the root
// functions only `with_roots`.
void* ErkIntegrator::configured_memory(double s0, bool with_roots) const {
  SundialsState& sun = *sun_;
  void* mem = ERKStepCreate(SundialsState::rhs, s0, sun.y, sun.ctx);
  if (!mem) throw std::runtime_error("ARKODE: ERKStepCreate failed");
  const ErkSettings& settings = settings_;
  check(ERKStepSetUserData(mem, &sun), "ERKStepSetUserData");
  if (system_.graded_tolerances())
    throw std::logic_error("ErkIntegrator: graded tolerances are CVODE's only");
  check(ERKStepSVtolerances(mem, settings.rtol, sun.atol), "ERKStepSVtolerances");
  check(ERKStepSetErrHandlerFn(mem, SundialsState::error_handler, &sun), "ERKStepSetErrHandlerFn");
  if (ARKodeButcherTable custom = custom_table(settings.table))
    check(ERKStepSetTable(mem, custom), "ERKStepSetTable");
  else
    check(ERKStepSetTableNum(mem, table_id(settings.table)), "ERKStepSetTableNum");
  // Cubic Hermite dense output: built from y and f at the ends of the step only. Degrees 4 and 5
  // evaluate f at interior points whenever the interpolant is evaluated, i.e. the loop's
  // right-hand side (and the controller's warm start) would run for every sample, and a run with
  // samples would no longer be bitwise the run without. Its error (~h^4, not controlled by rtol)
  // is why the state at a root is not taken from it (restep_to_root).
  check(ERKStepSetInterpolantDegree(mem, kDenseDegree), "ERKStepSetInterpolantDegree");
  // ptsim counts steps itself; in one-step mode this limit only bounds one call's internal work.
  check(ERKStepSetMaxNumSteps(mem, 100000), "ERKStepSetMaxNumSteps");
  check(ERKStepSetMaxHnilWarns(mem, -1), "ERKStepSetMaxHnilWarns");
  check(ERKStepSetMaxErrTestFails(mem, kMaxErrorTestFailures), "ERKStepSetMaxErrTestFails");
  if (settings.max_step > 0) check(ERKStepSetMaxStep(mem, settings.max_step), "ERKStepSetMaxStep");
  // DOP853: the step follows the controller's proposal whenever it grows (kFreeStepGrowth).
  if (settings.table == ErkTable::dormand_prince_8_5)
    check(ERKStepSetFixedStepBounds(mem, 1.0, kFreeStepGrowth), "ERKStepSetFixedStepBounds");
  const int nr = system_.root_count();
  if (with_roots && nr > 0) {
    check(ERKStepRootInit(mem, nr, SundialsState::roots), "ERKStepRootInit");
    std::vector<int> dirs = system_.root_directions();
    check(ERKStepSetRootDirection(mem, dirs.data()), "ERKStepSetRootDirection");
    check(ERKStepSetNoInactiveRootWarn(mem), "ERKStepSetNoInactiveRootWarn");
  }
  return mem;
}

// The run's memory and, for a system with root functions, the re-step's (advance). The re-step's
// controller is ARKODE's I controller: its step after a rejection depends on that step's error
// alone, not on the re-steps before it (a run depends on its own data only).
void ErkIntegrator::create(double s0) {
  if (mem_) ERKStepFree(&mem_);
  if (root_mem_) ERKStepFree(&root_mem_);
  mem_ = configured_memory(s0, true);
  if (system_.root_count() > 0) {
    root_mem_ = configured_memory(s0, false);
    check(ERKStepSetAdaptivityMethod(root_mem_, ARK_ADAPT_I, 1, 0, nullptr),
          "ERKStepSetAdaptivityMethod");
    check(ERKStepSetMaxNumSteps(root_mem_, kMaxRootRestepSteps), "ERKStepSetMaxNumSteps");
  }
}

ErkIntegrator::~ErkIntegrator() {
  if (mem_) ERKStepFree(&mem_);
  if (root_mem_) ERKStepFree(&root_mem_);
}

// A restart that keeps the step (initial_step > 0) is ERKStepReset: the step-size controller's
// error history carries over. A fresh start builds a new ARKODE memory: ERKStepReInit leaves
// some of the controller's state of the previous integration in place (measured: runs of a
// sweep then depended on the runs before them on the same thread), and a run must depend only on
// its spec, x0 and seed.
void ErkIntegrator::restart(double s0, double initial_step) {
  // ERKStepReset keeps the step controller's error history: within a run that is the point of a
  // restart at a jump; across runs it would make a run depend on the one before.
  if (initial_step > 0 && !fresh_)
    check(ERKStepReset(mem_, s0, sun_->y), "ERKStepReset");
  else
    create(s0);
  fresh_ = false;
  check(ERKStepSetInitStep(mem_, initial_step), "ERKStepSetInitStep");
  pending_s_ = s0;
  pending_y_ = Eigen::Map<const math::Vector>(N_VGetArrayPointer(sun_->y), y().size());
}

// A right-hand side that fails recoverably (> 0: a stage left the region where the loop is
// finite, e.g. e^rho of a wild trial stage) ends ERKStep 6.4's step with ARK_UNREC_RHSFUNC_ERR:
// unlike CVODE it does not retry. The retry is done here as CVODE does it (cvode.c: at most
// MXNCF = 10 times, the step times ETACF = 0.25): from the last accepted state, kept by the
// base class, with the failed step shrunk. Measured: 25 of the robustness study's 32,000 runs
// (fxt, noise 1e-4, rtol 1e-9; the fast regime's DOP853 steps) and the fast-mode plant under fxt
// and noise at T = 1 ended there; each now completes after one to a few retries.
Integrator::Advance ErkIntegrator::advance(double s_limit, double& s_out) {
  constexpr int kMaxRhsRetries = 10;
  constexpr double kRetryShrink = 0.25;
  check(ERKStepSetStopTime(mem_, s_limit), "ERKStepSetStopTime");
  realtype s_ret = s_out;
  Advance a;
  a.flag = ERKStepEvolve(mem_, s_limit, sun_->y, &s_ret, ARK_ONE_STEP);
  for (int retry = 0; a.flag == ARK_UNREC_RHSFUNC_ERR && retry < kMaxRhsRetries; ++retry) {
    realtype h = 0;
    check(ERKStepGetCurrentStep(mem_, &h), "ERKStepGetCurrentStep");
    double* data = N_VGetArrayPointer(sun_->y);
    for (Eigen::Index i = 0; i < y().size(); ++i) data[i] = y()[i];
    check(ERKStepReset(mem_, s(), sun_->y), "ERKStepReset");
    pending_s_ = s();
    pending_y_ = y();
    check(ERKStepSetInitStep(mem_, kRetryShrink * h), "ERKStepSetInitStep");
    check(ERKStepSetStopTime(mem_, s_limit), "ERKStepSetStopTime");
    s_ret = s_out;
    a.flag = ERKStepEvolve(mem_, s_limit, sun_->y, &s_ret, ARK_ONE_STEP);
  }
  // A stop time within ~2 ulps of the start of a fresh or reset integration (ARKODE's
  // ARK_TOO_CLOSE: |s_limit - s| < 2 uround max(|s|, |s_limit|)): the limit is reached where the
  // state is, a shift of s by those ulps (the reason in integrator.hpp, advance()).
  if (a.flag == ARK_TOO_CLOSE) {
    s_out = s_limit;
    a.flag = ARK_TSTOP_RETURN;
    a.stop_time = true;
    return a;
  }
  if (a.flag < 0) return a;
  s_out = s_ret;
  a.stop_time = a.flag == ARK_TSTOP_RETURN;
  a.root = a.flag == ARK_ROOT_RETURN;
  track_step_start(a.root);
  if (a.root) {
    check(ERKStepGetRootInfo(mem_, roots_found_.data()), "ERKStepGetRootInfo");
    restep_to_root(s_out);
  }
  return a;
}

// Where mem_'s last step began: after a step mem_ has taken, the (s, y) it had before it. mem_'s
// new state is the returned one, except after a root inside the step (then its step's end, which
// the cubic Hermite interpolant at its right end gives exactly).
void ErkIntegrator::track_step_start(bool root) {
  const double s_now = current_time();
  if (s_now == pending_s_) return;  // the rest of a step that ended at an earlier root
  step_start_s_ = pending_s_;
  step_start_y_.swap(pending_y_);
  pending_s_ = s_now;
  if (root) check(ERKStepGetDky(mem_, s_now, 0, sun_->scratch), "ERKStepGetDky");
  pending_y_ = Eigen::Map<const math::Vector>(N_VGetArrayPointer(root ? sun_->scratch : sun_->y),
                                              y().size());
}

// The state at a root found inside a step. ARKODE locates the root on its cubic Hermite
// interpolant and returns the interpolant's state there, whose error ~h^4 rtol does not control
// (kDenseDegree); a run restarts from it at every jump of a held input found as a root
// (simulator.hpp, "The method"), and the snap of t onto the known time (Simulator::polar_events)
// turns the interpolant's error in t into one of the state. Measured: 1.3e-7-3.9e-7 ||x0|| off the
// physical-time reference on the cart-pole, dc motor and triple integrator under noise, not
// shrinking with rtol; 3.2e-9-1.7e-8 with the re-step below, 3.2e-9-2.3e-8 without its Newton
// correction (tests/simulation/noise_fidelity_plants_test.cpp). Here the state at the root is
// recomputed by the method itself: a step from the step's start to the root (root_mem_,
// without root functions; a shorter step from the same accepted state, so within the accepted
// step's error), then one Newton correction of the root's location on that state, along the
// flow y' = f at the root, for a single root function g: ds = -g / (dg/ds), the slope by a
// difference over kSlopeFraction of the step, the state moved by ds f (its error ~ds^2 |y''|, ds
// ~ the interpolant's error). mem_ is untouched: its steps, its step-size history and its dense
// output inside the step stay those of the run without the re-step, which costs one step's
// evaluations of f (and one more at the step's start) per root. Where the re-step fails (a
// right-hand side error, a span below rounding), the interpolant's state stays.
void ErkIntegrator::restep_to_root(double& s_root) {
  constexpr double kSlopeFraction = 1e-3;
  constexpr double kMaxCorrection = 1e-3;  // of the span: the interpolant's error is far smaller
  const double span = s_root - step_start_s_;
  const double rounding = 64 * std::numeric_limits<double>::epsilon() *
                          std::max(std::abs(s_root), std::abs(step_start_s_));
  if (!root_mem_ || !(std::abs(span) > rounding)) return;
  const Eigen::Index n = y().size();
  double* data = N_VGetArrayPointer(sun_->y);
  Eigen::Map<math::Vector> state(data, n);
  if (!step_from_start(s_root, sun_->y)) {
    check(ERKStepGetDky(mem_, s_root, 0, sun_->y), "ERKStepGetDky");
    return;
  }
  int root = -1, found = 0;
  for (std::size_t i = 0; i < roots_found_.size(); ++i)
    if (roots_found_[i] != 0) {
      root = static_cast<int>(i);
      ++found;
    }
  if (found != 1) return;
  // f at the root: the interpolant's derivative at its right end is the step's last f.
  check(ERKStepGetDky(root_mem_, s_root, 1, sun_->scratch), "ERKStepGetDky");
  slope_ = Eigen::Map<const math::Vector>(N_VGetArrayPointer(sun_->scratch), n);
  g_.resize(static_cast<std::size_t>(system_.root_count()));
  if (system_.roots(s_root, data, g_.data()) != 0) return;
  const double g0 = g_[root];
  const double ds_trial = kSlopeFraction * span;
  trial_ = state + ds_trial * slope_;
  if (system_.roots(s_root + ds_trial, trial_.data(), g_.data()) != 0) return;
  const double ds = -g0 * ds_trial / (g_[root] - g0);
  if (!(std::abs(ds) <= kMaxCorrection * std::abs(span)) || s_root + ds > current_time()) return;
  state += ds * slope_;
  s_root += ds;
}

// The state at s inside mem_'s last step, to the method's own accuracy: as restep_to_root, a
// step of the method from the step's start (root_mem_, into the scratch vector; mem_ untouched).
// Why: DOP853's steps in the noisy fixed-frame polar phase (simulator.cpp, kPolarLooseningDop853)
// are long enough that the cubic Hermite interpolant between them was up to 1.1e-6 ||x0|| off
// the reference at samples (DC motor ct, noise 1e-3 held 1e-2; the steps' ends within 3e-10),
// over the noise-fidelity bound 1e-7 (tests/simulation/noise_fidelity_plants_test.cpp).
// Dormand-Prince 5(4)'s shorter steps keep the interpolant (false).
bool ErkIntegrator::accurate_state(double s, Eigen::Ref<math::Vector> out) const {
  if (settings_.table != ErkTable::dormand_prince_8_5 || !root_mem_) return false;
  const double tn = current_time();
  const double span = s - step_start_s_;
  const double rounding = 64 * std::numeric_limits<double>::epsilon() *
                          std::max(std::abs(s), std::abs(step_start_s_));
  if (!(span > rounding) || !(s < tn)) return false;  // at an end the interpolant is exact
  const Eigen::Index n = y().size();
  if (!step_from_start(s, sun_->scratch)) return false;
  out = Eigen::Map<const math::Vector>(N_VGetArrayPointer(sun_->scratch), n);
  return true;
}

// root_mem_ from (step_start_s_, step_start_y_) to s in one step (more after a rejection), the
// state left in `into`; false where it failed or stopped short.
bool ErkIntegrator::step_from_start(double s, N_Vector into) const {
  Eigen::Map<math::Vector>(N_VGetArrayPointer(into), y().size()) = step_start_y_;
  check(ERKStepReset(root_mem_, step_start_s_, into), "ERKStepReset");
  check(ERKStepSetInitStep(root_mem_, s - step_start_s_), "ERKStepSetInitStep");
  check(ERKStepSetStopTime(root_mem_, s), "ERKStepSetStopTime");
  realtype s_ret = step_start_s_;
  const int flag = ERKStepEvolve(root_mem_, s, into, &s_ret, ARK_NORMAL);
  return flag >= 0 && s_ret == s;
}

// create() reads settings_.rtol and sun_->atol: a fresh memory keeps the scaled tolerances.
void ErkIntegrator::apply_tolerances(double rtol) {
  settings_.rtol = rtol;
  check(ERKStepSVtolerances(mem_, rtol, sun_->atol), "ERKStepSVtolerances");
  if (root_mem_) check(ERKStepSVtolerances(root_mem_, rtol, sun_->atol), "ERKStepSVtolerances");
}

std::string ErkIntegrator::flag_name(int flag) const {
  return SundialsState::take_name(ERKStepGetReturnFlagName(flag));
}

double ErkIntegrator::current_time() const {
  realtype t = 0;
  check(ERKStepGetCurrentTime(mem_, &t), "ERKStepGetCurrentTime");
  return t;
}

void ErkIntegrator::dense(double s, Eigen::Ref<math::Vector> out, int derivative) const {
  check(ERKStepGetDky(mem_, s, derivative, sun_->scratch), "ERKStepGetDky");
  const double* data = N_VGetArrayPointer(sun_->scratch);
  for (int i = 0; i < out.size(); ++i) out[i] = data[i];
}

double ErkIntegrator::last_step() const {
  realtype h = 0;
  ERKStepGetLastStep(mem_, &h);
  return h;
}

double ErkIntegrator::next_step() const {
  realtype h = 0;
  ERKStepGetCurrentStep(mem_, &h);
  return h;
}

// Steps are those that advance the run (mem_'s); a re-step to a root (restep_to_root) evaluates
// the state at a point inside one of them, as a dense output would, and its evaluations of f
// count in rhs (7-8 per root with Dormand-Prince 5(4)).
Integrator::Counters ErkIntegrator::counters() const {
  Counters c;
  ERKStepGetNumSteps(mem_, &c.steps);
  ERKStepGetNumRhsEvals(mem_, &c.rhs);
  if (root_mem_) {
    long rhs = 0;
    ERKStepGetNumRhsEvals(root_mem_, &rhs);
    c.rhs += rhs;
  }
  return c;
}

}  // namespace ptsim::simulation
