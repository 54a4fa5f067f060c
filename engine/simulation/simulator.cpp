#include "simulation/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "math/constants.hpp"
#include "simulation/centred_polar_integrator.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/erk_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/linear_segment_propagator.hpp"
#include "simulation/physical_closed_loop.hpp"
#include "simulation/polar_closed_loop.hpp"
#include "simulation/rotating_frame.hpp"
#include "simulation/output_grid.hpp"
#include "simulation/rest_point.hpp"
#include "simulation/run_recorder.hpp"
#include "simulation/seeds.hpp"
#include "simulation/tail_turn.hpp"

namespace ptsim::simulation {
namespace {

// A switch-surface root within this fraction of T after a restart is the rounding of the
// surface's function at the restart point, not a crossing (Simulator::Run::polar_events).
constexpr double kSwitchRepeatWindow = 1e-9;
// Steps of the non-stiff method within one held value of the noise beyond which the physical
// phase switches to BDF (Simulator::Run::switch_to_stiff). Measured on the paper's oscillator,
// x0 = (0.2, 0), rtol 1e-12, horizon 2: Adams needs ~20 steps per held value where the loop is
// not stiff (noise 1e-4 held 1e-4: 395,857 steps for 20,000 values, BDF throughout 631,015), and
// thousands in the fast regime (noise 1e-6 held 1e-2: over 2,000,000 steps before t = 1.35;
// with the switch 202,989). Thresholds 200 / 500 / 1000 give fxt under the paper's noise 10,885 /
// 10,670 / 7,526 steps (switching where BDF is not cheaper), and the fast-regime runs within 1 %.
// The switch is for the laws without rest points (rest_point.hpp: lin, linear under noise); pt,
// ct and fxt stay with Adams, whose cost in a held value is its transient once the rest point
// takes the rest of it in one step (ct, noise 1e-6 held 1e-2: 95,053 steps, 208,245 with BDF
// after 1,000 Adams steps, whose steps through a transient are ~2x Adams').
constexpr long kStiffSegmentSteps = 1000;

// The accuracy of noisy runs (Simulator::Run::reset_physical). Centred on x_hat = 0 the physical
// phase's state w = x_hat / S is O(1) at the scale S ~ ||x_hat|| of the measurement, which under
// noise is the noise's size and, at the rest points after T (rest_point.hpp), far below it: rtol
// relative to w is there an absolute accuracy ~rtol S in x, 1e-18 ||x0|| at noise 1e-6 ||x0||,
// where the measurement itself is wrong by 1e-6 ||x0||. Under noise the phase integrates instead
// to the absolute accuracy of the run's start, rtol ||x0|| (||.|| the P_T norm of xi, N0): its
// rtol and atol in w are the run's times clamp(||x0|| / S, 1, kNoisyToleranceCap / rtol), never
// tighter than the run's and at most this cap relative to x_hat (six digits of the measurement's
// distance from the law's singular point). Why it is safe: after T each held value's transient
// ends at the certified stable rest point of that value (rest_point.hpp), which depends on the
// held inputs only, so a transient's errors decay there and do not carry into the next held value;
// before T and where no rest point is reached they are ~rtol ||x0|| per step, as at the start.
// Measured on the paper's oscillator from (0.2, 0), horizon 2 T, noise 1e-6 ||x0|| held 1e-2
// (tests/simulation/rest_point_test.cpp, the measurement-centred reference): trajectory error after
// T ~30 cap ||x0|| (cap 1e-7 / 1e-6: 4.2e-9 / 2.7e-8 ||x0|| for ct, 3.3e-9 / 2.1e-8 for fxt;
// before T the polar phase's 5e-9 / 1.2e-8), steps ct 24,734 / 19,542 and fxt 42,908 / 37,365
// (86,021 and 128,909 at rtol relative to w); the noise_fidelity_test cases (noise >= 1e-3, the
// cap not reached) agree with their reference as before (ct 5.4e-9, fxt 1.5e-8 ||x0||). The cap
// 1e-6 keeps the fast regime's error 4x below the 1e-7 ||x0|| of the fidelity requirement
// (bench/README.md, "Noisy runs against the step budget"). Runs without noise never set the factor. S
// here is the tolerance scale (PhysicalClosedLoop::tolerance_scale): where ||x_hat|| leaves
// [1e-3, 1e3] S the tolerances move to the new scale between steps (Run::tune_physical), which is
// the rescaled error test without the restart that rescaling w cost (~120 steps where the swing
// outgrew 1e3 times the jump: ct noise 1e-6 held 1e-2 19,323 -> 17,904 steps, same trajectory
// error 1.47e-8 ||x0||).
constexpr double kNoisyToleranceCap = 1e-6;

// The accuracy of disturbed runs (PolarClosedLoop::set_graded_tolerances). Under a disturbance
// (and no noise) the polar phase's tolerances of rho and theta are the run's times
// f = clamp(e^-rho, 1, kGradedToleranceCap), tau's as configured: the run keeps the absolute
// accuracy of its start, rtol ||x0|| in x and rtol T in t, where rtol relative to the polar state
// would ask for rtol ||x|| ever smaller. Why f = e^-rho meets both requirements:
//   * the settling time: t_s = t(sigma) + R(sigma), R = integral of T e^rho over the rest of
//     the run. A local error d in rho (or in theta, which moves rho by O(d) through rho's rate)
//     at sigma shifts the rest of the trajectory by d in rho (near the origin the disturbed loop
//     is homogeneous in sigma: a matched disturbance has the law's degree 0), so it changes t_s
//     by ~ d R(sigma), and R(sigma) ~ T e^rho / |rho'| (rho' ~ -1, the nominal rate: -1 exactly
//     in the proof of Theorem thm:PT_hom_control). With d ~ f rtol every step's share of the t_s
//     error is ~ rtol T, as at the start (rho = 0, R ~ T), instead of rtol T e^rho;
//   * the trajectory: x = ||x0|| d(rho) theta, so errors d in rho and theta are errors
//     <= ||x0|| e^rho d (lambda_i >= 1, |x| ~ ||x0|| e^rho) in x, i.e. rtol ||x0|| with d = f rtol.
// tau's error is e^rho times rho's already (dtau/dsigma = e^rho) and stays at rtol.
// The law is what keeps theta tighter: u = K0 x + c K_T pi(x / c) depends on the direction theta
// at O(1) (eqs. PT_hom_control_robust, FxT_hom_control), not at e^rho, so theta's factor is
// min(f, kGradedDirectionCap) (u to ~1e3 rtol relative, measured within 1.5e-7 of the reference's
// max|u| on the triple integrator, whose max|u| is the limit cycle's near the origin: at 1e4
// 2.9e-7, at 1e6 2.4e-5). Where the law cannot reach the run's max|u| whatever theta on (10 % off)
// the sphere (PolarClosedLoop::control_ceiling, below 1 - kCeilingClearance of it) theta's
// factor is f as well: max|u| is then exact whatever theta's error, and samples of u there are
// accurate to ~f rtol relative (their x to rtol ||x0||). kGradedToleranceCap bounds f (six digits
// in rho and theta). The companion run of the error estimate (settling_error_estimate.hpp) has
// the same factors, so its tolerances are 100 times the run's. Measured on the paper's oscillator
// under u_ct and B sin 5t from (0.7, 0), rtol 1e-12 (bench_simulation.cpp,
// BM_MatchedDisturbanceRun; tests/simulation/disturbed_reference_test.cpp against a scipy
// reference): 1,670 -> 791 steps, 3.82 -> 1.96 ms CPU in one loaded run (1.94x; the session's
// starting binary 4.24 ms, 2.16x), settling-time error 1.2e-12 -> 1.4e-11 T, x 6e-12 -> 1.8e-11,
// max|u| 5e-14 (its peak is early: the ceiling opens theta's grading in the tail); triple
// integrator 3,658 -> 2,075 steps, attitude (MIMO) 2,102 -> 1,288. Where the steps are left (the
// oscillator): 364 before rho = -5 (factor <= 148: the run's start at rtol, Adams' ~100 steps per
// turn of the disturbance), ~200 to rho = -13.8 where f reaches the cap, ~220 after it; without
// the caps (f uncapped, theta too) 675 steps, 2.4x: the grading alone cannot give 3x. Since then
// the law's norm is cheaper there (kGradedLawError) and the ~220 steps after rho = -13.8 are one
// recorded turn and a closed form (kTailAccuracy): 669 steps, 2.5x; with the compact vector
// operations (integrator.cpp) 3.2x against the method before on NVECTOR_SERIAL's (README, issue 17).
// Runs without a disturbance, and noisy runs (their own factor above), are configured as before.
constexpr double kGradedToleranceCap = 1e6;
constexpr double kGradedDirectionCap = 1e3;
// The law's error allowance under graded tolerances (PolarClosedLoop::grade_law_accuracy), times
// rtol and the grading factor f: the homogeneous norm of theta (off the sphere by the integration
// error, ~f rtol) from one Newton step instead of the full solve. The step's error is quadratic
// in theta's distance from the sphere, and a tenth of rho's local tolerance f rtol per unit of
// sigma. Measured (B sin 5t, the oscillator from (0.7, 0)): at the rounding-level bound 1e-17
// (the default) ~8 % of the run's time was the full solve's (the tail's theta drifts ~1e-4 off the
// sphere); at 0.1 f rtol it is gone.
constexpr double kGradedLawError = 0.1;

// The tail of matched-disturbance runs (tail_turn.hpp; Simulator::Run::follow_tail). Near the
// origin a graded run under a matched disturbance B gamma(t) is the homogeneous loop with a
// forcing of the law's degree (G_d B = B): with gamma frozen, one turn of theta determines every
// later one (rho drops by a fixed D per turn, tau's gains are geometric, q = e^-D), so after one
// recorded turn the run jumps to its arrival in closed form: the later turns cost no steps; their
// epsilon crossings, samples and residual come from the record, and the arrival is the engine's
// (Run::arrival) at the closed form's state. The record starts where rho's grading factor
// reaches its cap (rho = -13.8: the tolerances are relative from there on, so the turn's errors
// are those of every later turn) and closes at its return to the section through its start. It
// is used if its error estimate is below kTailAccuracy rtol (in T and ||x0||), else a new record
// starts at the return: rho's error per jumped turn is gamma's relative drift over the rest of
// the run, |gamma'| R / N0 (gamma enters the sigma-rates as T gamma / N0; R = T G / (1 - q), G the
// turn's gain in tau) acting over a period, plus the orbit's closure (theta at the return, max
// norm; for n > 2 a limit cycle still converging is not closed); turn j carries j of them at the
// weight q^j, so t_s moves by ~that R q / (1 - q)^2 and x by ~that ||x0|| e^{rho0 - D} / (1 - q).
// max|u| cannot change after the turn (the law's ceiling over the sphere,
// PolarClosedLoop::control_ceiling, at the turn's highest rho lowered by D is below the run's
// max|u|). Between the record's points the state is the cubic Hermite interpolant of the step
// ends (error ~h^4/384 |y''''| ~ 1e-6 in rho and theta at h ~ 0.1, i.e. ~1e-6 e^rho in t and x).
// Measured (tests/simulation/disturbed_reference_test.cpp against the scipy reference,
// tail_turn_test.cpp against the step-by-step tail; BM_MatchedDisturbanceRun): the oscillator
// under u_ct and B sin 5t from (0.7, 0) 791 -> 669 steps (one recorded turn from rho = -13.8,
// D = 5.2, then the arrival at rho = -27.6 in closed form), t_s 1.36e-11 T from the reference
// as before (changed by 6e-15 T; the estimate 4e-13), epsilon times and samples as before; u_fxt
// from (0.2, 0) 2,384 -> 1,726. Not used: the triple integrator (its orbit does not close, 1e-2
// per turn), the attitude plant (the ceiling, 27.6, is above its max|u|, 10.1).
constexpr double kTailAccuracy = 1.0;
constexpr int kMaxTailTurns = 64;

// Unmatched disturbances near the origin (pt, ct, fxt; README, Known limits). The law cannot
// cancel q2 outside range(B) (no equivalent control exists, eq. Filippov_regularization), so near
// the origin the state tracks a rest point of homogeneous size r* ~ T ||q2|| / ||x0|| that moves
// with q2. Two things made such runs stop at the step limit, and the polar phase treats both:
//   * Stiffness. At the rest point the loop contracts at an O(1) rate per unit sigma while the
//     rest point moves at ~r* T omega per unit sigma: Adams is stability-bound there (~0.1 sigma
//     per step on the 4x2 plant, ~280 steps per unit of rho while r* follows q2 down). Once
//     |d rho/d sigma| < kRestPointRate (the nominal loop has -1, eq. PT_hom_control's proof) for
//     kRestPointSteps steps in a row, the run restarts the polar phase on BDF (CVODE, dense
//     Jacobian by difference quotients) and keeps it to the end: the rest point regime does not
//     end before the horizon. Only in the fixed frame of the run's scale (the one integrator
//     with a BDF alternative, PolarIntegrator::can_use_stiff): fxt's fixed frame in the law's
//     scale (c / ||x0|| >= kUnmatchedLawScaleRatio) keeps Adams. Measured on the one audit cell
//     that frame takes with an unmatched q2, the ten-integrator chain (T = 100, ratio 1.7e10;
//     tests/simulation/disturbed_law_scale_test.cpp): it leaves its rest point after each zero
//     of q2 for a non-stiff excursion (|d rho/d sigma| ~60, up to ||x|| = 25), where BDF costs
//     ~3x Adams: 60,188 steps with BDF from t = 41.7 on, 36,240 on Adams throughout (t in
//     [41.7, 62], at rest: 1,080 against 2,915; [62.8, 70]: 10,436 against 2,694; 44,528 until
//     2026-12-25, when the switch went to the idle run-scale integrator but restarted this one).
//     Switching back to Adams once d rho/d sigma > 2 for kRestPointSteps steps gave the chain
//     30,478 but cost the run-scale cells (the oscillator's fxt at T = 100 7,656 -> 13,859, the
//     DC motor's 153,599 -> 188,665 steps), so the switch stays one-way. The other cell of that
//     frame, rand04_stiff (tools/plant_audit.py --random-plants 20 --seed 2, ratio 1.06e6),
//     reaches the step limit either way (t = 0.093 on Adams, 0.114 with BDF: BDF's step at the
//     rest point does not follow the tolerance, rtol 1e-12 / 1e-10 / 1e-8 -> t = 0.114 / 0.116
//     / 0.136; max order 2 got to t = 0.42: likely BDF's stability on its lightly damped modes
//     turning at 364 rad per T).
//   * The passage through x = 0. Where q2 crosses zero, r* falls linearly and the state follows
//     it down to the arrival at r = eps_a (at t ~ t0 - 1e-11 for a zero t0 of q2), then the origin
//     logic (Run::arrival: no equivalent control for an unmatched q2 != 0, so it leaves at once in
//     the Filippov direction, leave_origin) takes over. There t - t0 is ~1e-11 while t itself
//     is resolved to ~2e-16, and q2 = g sin(omega t + phi) to ~4 eps |g| absolute: q2 relative
//     to itself, and with it the rest point's direction theta and u, carry a rounding of
//     ~4 eps |g| / |q2(t)|, up to 1e-5 near the arrival. Graded as above, theta's tolerance
//     (1e3 rtol) is far below that, and the steps fell to ~1e-3 sigma, orders 1-3, thousands of
//     failed error tests (4x2 plant, ct: 50,645 steps within 1e-8 of one zero). So every graded
//     factor but tau's is at least kForcingRoundingMargin times that rounding relative to the
//     state's rates (PolarClosedLoop::set_forcing_floor): q2_i's rounding enters theta_i's rate
//     as 4 eps T |g_i| e^{(1 - lambda_i) rho} / ||x0||. Why this stays within the run's accuracy:
//     the floor exceeds the graded factors only where eps T |g| e^{-rho} > rtol ||x0|| 1e3 /
//     kForcingRoundingMargin (r < ~2e-7 for |g| = 0.01 ||x0||), an error d in theta there is an
//     error <= ||x0|| e^rho d in x, i.e. <= kForcingRoundingMargin eps T |g| absolute (1e-14 T |g|,
//     below rtol ||x0|| for |g| < 1e2 ||x0||), and u there is determined by the double-precision
//     q2 only to ~(4 eps |g| / |q2|) times its O(1) dependence on theta anyway (u's error there
//     is at most the floor times c, ~2e-3 c at the arrival for |g| = 0.01 ||x0||, in the passage
//     only; max|u| is not reached there: u ~ B^+ q2 is small).
// Measured (rtol 1e-12, horizon 2; tests/simulation/unmatched_disturbance_test.cpp against
// tools/unmatched_reference.py): the 4x2 plant under ct, q2 = 0.01 ||x0|| sin 5t on every
// component, step limit at t = 3 pi / 5 before; now 4,495 steps, x within 2.5e-11 ||x0|| of the
// reference at every sample (kForcingRoundingMargin 10 / 100 / 1,000: 4,770 / 4,366 / 3,769 steps
// before the escape test below, errors alike; 100 keeps u's error on the passage 10x lower than
// 1,000). Where the passage ends: the arrival at eps_a and the exit (Run::leaves_origin_at), held
// at x = 0 until the Filippov push escapes the law's pull, which before went out and came back up
// to 500 times within ~1e-8 T of a zero (event_limit; fast-mode plant, large ||x0||).
constexpr double kRestPointRate = 0.1;
// The exit from the origin puts r at kExitLevel eps_a (Run::exit_step).
constexpr double kExitLevel = 4.0;
// Under an unmatched q2 (Run::leaves_origin_at): an arrival within kQuickReturn pull times of the
// last exit makes the next exit wait for an escape kEscapeShrink times faster.
constexpr double kQuickReturn = 100.0;
constexpr double kEscapeShrink = 10.0;
constexpr long kRestPointSteps = 20;
constexpr double kForcingRoundingMargin = 100;
// q2 counts as unmatched where its part outside range(B) exceeds this fraction of it.
constexpr double kUnmatchedPart = 1e-12;
// fxt under a disturbance without noise: the fixed frame in the law's scale c = max(||x0||, 1)
// (rotating_frame.hpp) once c / ||x0|| (P_T norms) reaches these ratios; below, the run's scale,
// where the graded tolerances were tuned (Run::frame_scale_ratio). Measured on the audit's fxt
// cells (tools/plant_audit.py --conditions matched,unmatched --T 1,100, 2026-12-25; ratios 1 to
// 1.6e3 at T = 1, 31 to 1.7e10 at T = 100): in the law's scale the matched runs at ratios 1.6e3 /
// 1.6e4 / 2.6e4 / 1.6e3 / 1.7e10 (attitude, DC motor, oscillator at T = 100, fast-mode at T = 1,
// ten-integrator chain) took 9,364 -> 2,501, 100,813 -> 15,087, 5,029 -> 881, 4,217 -> 1,342
// steps and the step limit (t = 6.45) -> 49,171 (settled); unmatched, the same plants at 1.6e3 to
// 2.6e4 reached the step limit in it (8,722 / 153,599 / 7,656 / 9,509 steps in the run's scale),
// only the chain at 1.7e10 gained (the step limit at t = 5.28 -> 44,528 steps; 36,240 since this
// frame no longer restarts at the rest point, "Unmatched disturbances near the origin"). The 4x2
// plant's fxt under its unmatched q2 (ratio 3.0, tests/simulation/unmatched_disturbance_test.cpp)
// and every T = 1 cell but the fast-mode plant's stay in the run's scale.
constexpr double kMatchedLawScaleRatio = 1e3;
constexpr double kUnmatchedLawScaleRatio = 1e6;

// The fast regime (kNoisyTransientAccuracy). Once a held value has ended at its certified rest
// point (Run::rest_until), the next one starts from a state that depends on the held inputs only
// and ends at its own rest point, where its errors decay (above): only the error along its
// transient counts. That transient is the homogeneous loop's from the jump's homogeneous size
// r_hat = ||x_hat / ||x0|| ||_d (x_hat swings out to ~r_hat ||x0||, ~1e3 times the jump, and
// spirals, within 1.2-1.7 turns about x_hat = 0 over its 3-4 decades of r and the time r_hat T,
// into the rest point; README, Known limits), and it passes close to the law's singular point x_hat = 0, which amplifies a relative
// error tau made anywhere on it to ~K tau r_hat ||x0||, measured K ~ 20 (ct) and ~60 (fxt) on
// the paper's oscillator (tests/simulation/rest_point_test.cpp). So such a held value is
// integrated at one relative tolerance throughout, tau = clamp(a / r_hat, rtol, cap) with the
// transient's accuracy a = kNoisyTransientAccuracy rtol (3e-10 at the default rtol 1e-12; noise
// 1e-6 ||x0||: r_hat ~ 2e-4..1.3e-3, tau ~ 2e-7..1e-6), for an error ~K a ||x0|| = 6e-9 / 1.8e-8
// ||x0|| at rtol 1e-12, within the fidelity requirement's 1e-7 ||x0|| by 5x, whatever the swing
// (proportional to rtol: at the robustness study's 1e-9 the rule above gave 1e-6 relative
// wherever the jump was below 1e-3 ||x0||, ~30 cap ||x0|| of error; a fixed a = 3e-10 made its
// smoke study 4 % dearer); the tolerances follow the swing's scale without a restart (above). Before, the rule above gave 1e-6 at the start and ~1.5e-9 relative where
// the swing outgrew its scale 1e3-fold, for 1.47e-8 / 1.42e-8 ||x0||; measured now 5.2e-9 /
// 1.8e-8, steps ct noise 1e-6 held 1e-2 19,323 -> 17,786, fxt 37,399 -> 25,206, and with the rest
// point's linearised solution at the same absolute accuracy (kRestToleranceMax) 16,331 / 23,573,
// errors unchanged (README table); with Newton's give-up (rest_point.cpp) 16,338 / 23,628. At 900
// ct took 3-8 % fewer steps at 3x the error: not used (README, Known limits, with what the
// transient costs independent references per held value).
constexpr double kNoisyTransientAccuracy = 300;  // times rtol
// The requirement's norm (Run::requirement_factor). The accuracy a above is relative to N0, the
// P_T norm of xi0, and K was measured at T = 1, where N0 is ||x0|| in the plant's coordinates to
// within 0.8-1.1 on most of the plant library; the requirement it serves (issue 12, item 3) is
// 1e-7 ||x0|| in the plant's coordinates. At a long T, P_T ~ d(-ln T) P d(-ln T) makes N0 small
// (T = 100: 1.5e-3 ||x0|| on the double integrator, 6.3e-5 on the dc motor), and the rule asked
// for errors far below the requirement: measured 1.5e-12 ||x0|| (double integrator, fxt, noise
// 1e-3 ||x0|| held T/100). The transient's tolerance tau therefore carries the factor by which a
// relative error of the sphere's point x_hat = N0 d(r_hat) theta at the jump is smaller in
// ||x|| / ||x0|| than in ||xi||_{P_T} / N0, in its worst direction (spectral norms; at least 1,
// so never tighter than before): an error K tau r_hat N0 in P_T of before is then one of at most
// that size relative to ||x0|| in x. The factor grows as r falls (d(r) shrinks the components of
// weight lambda > 1 faster, and P_T weighs them least), so the transient's later, smaller points
// are covered by the jump's. Not the ratio ||x0|| / N0 of the initial state: that is x0's
// direction, not the error's, and at 195 / 1.6e4 (cart-pole, dc motor at T = 100) it gave
// 1.2e-7 / 1.7e-6 ||x0|| off the reference (noise_fidelity_plants_test.cpp). Only the fast
// regime's rule carries it (its errors end at the held value's rest point); the others are as
// before. The factor at T = 100 (r = 1e-2 / 1e-3): double integrator 20 / 20, dc motor 56 / 59,
// stiff 30 / 30, spacecraft 5.5 / 5.5, triple integrator 3.8 / 3.8, cart-pole 3.4 / 3.5.
// The held values in the centred polar coordinates that did not start at a rest point
// (kCentredSlowLoosening; Run::tune_physical) carry the same factor on both of their rules: the
// absolute rule's error per step rtol N0 in P_T is one of the point x_hat at its homogeneous size
// r (factor at r, the current point), the transient rule's at the jump's r_hat. Their errors are
// handed on to the next held value (no rest point ends them), so this was measured over the whole
// horizon 2 T against the physical-time reference (noise_fidelity_plants_test.cpp's
// MeasureScenarioFile, reference rtol 1e-13; tools/plant_audit.py --T 100 cells, noise 1e-6
// ||x0|| held T/100; worst error ||x0||, steps, before -> with the factor): stiff pt 7.6e-10 ->
// 2.5e-8, 6,985 -> 5,162; dc motor pt / ct 2.8e-10 -> 1.0e-8, 7,133 / 7,139 -> 4,318 / 4,324;
// cart-pole pt 6.6e-9 -> 1.9e-8 (reference spread 2.4e-8), 8,653 -> 7,787; noise 1e-3 ||x0||:
// double integrator pt 1.8e-10 (1,669 -> 1,154 steps), oscillator ct 2.8e-11, spacecraft ct
// 2.0e-10, triple integrator ct 1.9e-9, cart-pole ct within 4.8e-10 of the run before (its
// reference's spread 3e-7 at rtol 1e-14). Not under u_fxt, measured over the bound there
// (cart-pole fxt, noise 1e-3 ||x0||: 1.36e-7 ||x0|| at t = 9, a held value after its hand-over
// at its fixed-time arrival; reference spread 2.7e-8); a likely reason, not verified: u_fxt is
// homogeneous in x / c (eq. FxT_hom_control, c = 1), not on the sphere of N0 that the factor
// measures. At T = 1 the factor is 1: the audit's 270 runs (tools/plant_audit.py --T 1) take
// the same steps as before.
// The held value in which u_pt or u_ct hands over to physical time before T (Run::tune_physical;
// the hand-over's r_hat = ||x_hat / ||x0|| ||_d in place of the jump's). Up to T that law still
// drives x_hat to the singular point x_hat = 0 by the prescribed time (eq. PT_hom_control), so the
// transient through T amplifies a relative error tau far more than a held value's after T that
// ends at its rest point: measured K ~ 400 (dc motor, ct, noise 1e-6 ||x0|| held 1e-1 T, seed 7:
// hand-over at t = 0.9938, r_hat = 6.2e-3; the absolute rule's factor 4.8e4 gave 1.27e-7 ||x0||
// off the physical-time reference at t = T; factor 1e4 / 3e3 / 1e3 / 1: 2.6e-8 / 8.6e-9 / 7.4e-10
// / 2.1e-10 at 3,622 / 3,636 / 3,648 / 3,891 steps, 3,541 before; noise_fidelity_plants_test.cpp).
// 10 (factor 1.6e3 there): 2.4e-9 at 3,637 steps. u_fxt does not depend on t (its hand-over
// before T is at its fixed-time arrival, the rule after T's): there the tighter factor cost
// 5-8 % more steps (dc motor, cart-pole, triple integrator, noise 1e-6 held 1e-1) for no
// smaller error.
constexpr double kHandoverTransientAccuracy = 10;  // times rtol
// Rest points that the linearised solution cannot take over (Run::rest_until). Its error bound
// kappa^3 L d^2 / (2 alpha) (rest_point.hpp) needs d below ~sqrt(2 alpha tol / (kappa^3 L)); on the
// fast-mode plant (A = [[7000, 1], [-1, 6]]) under fxt, noise 1e-6 ||x0|| held 1e-2, the rest
// points have kappa ~1.9e3 and L / alpha ~3e3 (eigenvalues ~(-8.7e7 +- 1.4e8 i) / T), so d <~ 8e-10,
// while DOP853 in the centred coordinates, held at its stability limit (h |mu| ~ 6.5, steps of
// 4e-8 T), hovers at d ~ 1e-9..1e-8: ~250,000 steps per held value, the step limit at t = 0.248.
// Once a polished rest point is found and kRestStiffSteps steps of the one-step method in the held value
// had h max|mu| >= kRestStiffStability (its step set by stability: an accuracy-bound step at a
// focus this close to its rest point would be longer), the held value continues on BDF (the
// physical phase's stiff integrator, CVODE with a dense Jacobian, keeping the step size), whose
// steps grow there; the next jump restarts with the configured method.
constexpr double kRestStiffStability = 1.0;
constexpr long kRestStiffSteps = 10;
// The loosest tolerance, relative to ||x_hat*||, of the linearised solution about a held value's
// rest point in the fast regime (Run::rest_until): its bound kappa^3 L d^2 / (2 alpha) holds for
// small distances d (rest_point.hpp); 1e-3 means d <~ 3e-3 on the paper's oscillator. Looser
// (3e-3 / 1e-2 / 3e-2) saved 0.1-1.8 % of the steps (ct and fxt, noise 1e-6 held 1e-2): not used.
constexpr double kRestToleranceMax = 1e-3;
// That bound in the fast regime (Run::rest_until, Run::rest_plain_norm_factor). The bound
// kappa^3 L d^2 / (2 alpha) is relative to ||D^-1 w*|| in the rest point's scaled components
// (rest_point.hpp), while the fast regime's tolerance is an absolute accuracy relative to ||w||
// itself; in w the error can be ||D|| ||D^-1 w*|| / ||w*|| times larger (the plain-norm factor,
// >= 1): 2.4e3-6.0e3 at the DC motor's rest points after T (noise 1e-6 ||x0|| held 1e-2 T),
// whose w* lies in its components of small scale. Unconverted, the linearised solution took over
// where its bound was 0.5-6 relative to ||w|| (absolute 2e-7..1e-6 ||x0||, the target a ||x0|| =
// 3e-10) and the audit's cells' worst errors at samples every 1e-5 T were just after those
// hand-overs: DC motor ct / fxt 9.1e-8 / 9.2e-8 ||x0|| at t = 1.5185 (a 1.09x margin on issue
// 12's 1e-7), the other held values' <= 3.4e-8. There (t = 1.51836: d = 3.7e-3, kappa = 2.4,
// bound 6.9e-4 <= tol 7.0e-4, plain-norm factor 2.6e3) the bound in w was 1.9 ||w||, ~8e-7
// ||x0||, the error 9.1e-8: it overstates ~10x. So the bound converted to w, over this slack, is
// held to the tolerance. Slack 1 / 10 / 100 / 300 / 1000 (DC motor fxt, the audit's seed; steps,
// 5,752 before): 6,098 / 5,996 / 5,880 / 5,836 / 5,795, worst over 2 T 1.4e-8 / - / 1.42e-8 /
// 1.43e-8 / 3.4e-8 ||x0|| (elsewhere: t = 1.913 / 1.927); ct 5,945 / 5,860 / 5,726 / - / 5,641.
// At 100 the window t = 1.51-1.52 is 1.96e-9 / 2.56e-9 ||x0|| (ct / fxt; 9.05e-8 / 9.19e-8
// before). Cost elsewhere (the plain-norm factors are larger): the cart-pole's rest points at
// T = 100 have factors 4e4-1.8e6, its fxt cell (noise 1e-6 held T/100) 21,660 -> 25,318 steps
// (at 1000: 24,198), the triple integrator's / stiff / DC motor's +3-4 %, errors not measured.
// So not where the requirement's factor (transient_scale_, "The requirement's norm") is above 1:
// there the tolerance already carries the conversion from P_T to x, the two conversions were not
// measured together, and those cells keep their steps (every T = 100 cell of the audit); at
// T = 1 the factor is 1 on the whole plant library.
constexpr double kRestPlainNormSlack = 100;
// The rest point's frame (centred_polar_integrator.hpp, "The rest point's frame"): where the
// centred polar coordinates step a held value, Newton is tried once the last step changed w by
// <= kRestFrameGate of itself (not only from sqrt(tol), where the linearised solution is near),
// and at a rest point found within kRestFrameDistance of the state (the scaled distance,
// rest_point.hpp) the held value continues in that frame: an exact change of variables, whose
// steps are limited by the field's part beyond the linearisation (~d^2), not by the focus's
// turns. Measured (dc motor, fxt; tools/plant_audit.py cells T = 1 noise 1e-6 ||x0|| held 1e-2,
// T = 100 1e-3:1e-2 and 1e-6:1e-2; before the frame 8,380 / 121,522 / 56,332 steps), gate /
// distance 1e-2 / 0.1: 7,865 / 82,073 / 44,173; 0.1 / 0.3: 6,626 / 64,791 / 35,371; 0.3 / 1:
// 6,587 / 60,118 / 33,924; 1 / 1: 6,647 / 60,718 / 34,006 (before the frame's entry criteria,
// centred_polar_integrator.hpp: with them 6,587 / 60,553 / 33,924).
constexpr double kRestFrameGate = 0.3;
constexpr double kRestFrameDistance = 1.0;
// The fast regime's held values in polar coordinates centred on x_hat = 0
// (centred_polar_integrator.hpp; a held value after one that ended at its rest point, where
// transient_size_ > 0, Run::restart_physical; the others there: kCentredSlowLoosening): the
// absolute tolerance on (rho, theta) is the fast regime's relative tau (kNoisyTransientAccuracy)
// times this factor. Measured against the
// measurement-centred reference (rest_point_test.cpp; ct / fxt, noise 1e-6 ||x0|| held 1e-2,
// horizon 1.2; worst error over the run, steps): factor 1 5.0e-9 / 1.2e-8 ||x0||, 2,685 / 10,926
// (with the polar coordinates of ||x0||, not the law's c = 1 of fxt); 3 9.3e-9 / 1.4e-8, 2,350 /
// 6,166; 5 1.7e-8 / 2.5e-8, 2,231 / 5,768; 10 4.2e-8 / 5.7e-8, 2,079 / 5,324 (Adams in t before:
// 5.2e-9 / 1.8e-8, 3,938 / 11,176). 3 kept the errors of the fast regime where they were there,
// but not on the fast-mode plant (A = [[7000, 1], [-1, 6]], fxt, noise 1e-3 ||x0|| held 1e-2,
// AuditRegression.RecoverableRhsFailureInARungeKuttaStageIsRetried, DOP853 as the second
// method): once its rest points' component scales are the law's (c = 1, not ||x0||_P = 6.3e-4:
// PhysicalClosedLoop::component_scales; the second component's scale was 4.7e-4 for a component
// of 8.8e-7, kappa 1.8e3 -> 2) the linearised solution takes over from d ~ 1e-6 instead of
// 1e-12, more held values end at their rest point, and the next one's transient is this
// method's; at 3 its error was 1.4e-6 at t = 1.791 (1.2e-8 sup ||x||, DOP853 and the run before
// the scales agreeing to 1e-8 there; the rest point's own hand-over at t = 1.79 2e-10 sup), at 1
// 4e-9 sup ||x|| at 46,117 steps (37,355 at 3; 54,803 before the scales). The default DOP853
// unchanged (13,950 steps, 7.5e-10).
constexpr double kCentredPolarLoosening = 1;
// The same factor for DOP853's 8th-order method (IntegratorSettings::centred_polar_dop853, the
// default; centred_polar_integrator.hpp), tuned for equal error, not equal tolerance: its
// 5th-order error estimate overstates the 8th-order step's error. Measured against the
// measurement-centred reference over the whole horizon 2 (rest_point_test.cpp's comparison; ct
// and fxt, noise 1e-6 / 1e-3 / 1e-1 ||x0||, held 1e-2 / 1e-1, samples every 1e-4 T; worst error
// after T, steps): Dormand-Prince 5(4) at 3: ct noise 1e-6 held 1e-2 9.4e-9 ||x0||, 8,149 steps;
// fxt 1.46e-8, 12,168; ct / fxt noise 1e-3 held 1e-1 4.3e-9 / 7.1e-9. DOP853 at 10: 3.7e-9 at
// 4,173, 6.9e-9 at 6,400, 1.1e-9 / 1.9e-9; at 20: 8.1e-9 at 3,907, 1.19e-8 at 5,998, 3.4e-9 /
// 4.4e-9 (every one of the 12 cells at or below Dormand-Prince's error); at 30 / 100 (with
// ARKODE's controller at safety 0.8, a little more accurate) 1.2e-8 / 3.7e-8 (ct), 1.9e-8 /
// 5.7e-8 (fxt), 5.2e-8 fxt noise 1e-3 held 1e-1 at 100. Re-measured on main cb290ad (DOP853's
// step following its controller, kFreeStepGrowth), factor 5 / 10 / 12 / 15 / 20 / 40: the audit's
// 108 ct / fxt runs at T = 1 (as kPolarLooseningDop853's) 190,851 / 174,276 / 170,071 / 165,517 /
// 159,785 / 146,870 steps, 7 / 5 / 5 / 5 / 3 / 2 over the budget (the DC motor's noise 1e-6 held
// 1e-2 over from 15 down); the noise-fidelity tests' worst cell, DC motor fxt noise 1e-6 held
// 1e-2 (seed 7, error growing after T), - / 2.0e-8 / 2.9e-8 / 9.3e-8 / 4.0e-8 / 1.8e-7 ||x0||
// (not monotonic in the factor), the next ones cart-pole fxt (same noise) - / 1.4e-8 / 1.6e-8 /
// 1.8e-8 / 3.0e-8 / 7.2e-8 (on the audit's seed 1, reference at rtol 1e-14: 1.85e-8 / 1.8e-8 /
// - / 3.7e-8 / -) and triple integrator fxt 1.5e-8 at every factor; at 10 the fast-mode
// plant's fxt (noise 1e-2 held 2e-2, seed 7) stopped at the step limit at t = 0.31. So 20 stays:
// no factor measured keeps 5x below 1e-7 ||x0|| on the DC motor's cell and finishes every run
// (at 20 2.5x; that cell's margin is not this factor's to give).
constexpr double kCentredPolarLooseningDop853 = 20;
// The same for the noisy fixed-frame polar phase before the hand-over (polar coordinates of
// ||x0||, Dormand-Prince 5(4) at the run's tolerances before; IntegratorSettings::polar_dop853):
// DOP853 at this factor, its samples from a second solve (Integrator::accurate_state: the cubic
// interpolant between its longer steps was 1.1e-6 ||x0|| off at samples). At 5 against
// Dormand-Prince: tools/plant_audit.py at T = 1 (270 noisy runs) 44 -> 16 over the budget, steps
// 0.65x, right-hand sides 1.0-2.2x (~13 per output sample for the second solve); CPU time
// 0.85-1.29x (bench_noise.cpp, BM_NoisyRunPolarMethod). Tuned on main cb290ad (DOP853's step
// following its controller, kFreeStepGrowth), factor 1 / 2 / 5 / 10 / 20: the audit's ct and fxt
// runs at T = 1 (noise 1e-6 / 1e-3 / 1e-1 ||x0|| held 1e-2 / 1e-1, 108 runs) 168,260 / 163,495 /
// 159,785 / 157,892 / 156,471 steps, 6 / 6 / 3 / 3 / 3 over the budget; the noise-fidelity tests'
// 65 pt / ct / fxt / lin cells against the physical-time reference (noise_fidelity*_test.cpp, 2 /
// 5 / 10 / 20): their worst cells the same at every factor (DC motor, cart-pole, triple
// integrator fxt under noise 1e-6 held 1e-2: 4.0e-8 / 3.0e-8 / 1.4e-8 ||x0||, after T, in the
// centred coordinates), the fixed frame's largest (attitude fxt noise 1e-3 held 1e-2) 1.6e-9 /
// 1.9e-9 / 1.9e-9 / 3.2e-9 ||x0||, 31x inside the bound 1e-7 ||x0|| at 20, no cell's error at
// 20 more than 1.8x its error at 5; at T = 100 (the audit's 48 pt / ct / fxt runs, noise 1e-3 /
// 1e-6 held 1e-2) 417,883 -> 408,328 steps from 5 to 20, none dearer. 20: the largest factor
// measured.
constexpr double kPolarLooseningDop853 = 20;
// The held values in those coordinates that did not start at a rest point (Run::restart_physical;
// their tolerance factor is the physical phase's clamp(||x0|| / S, 1, cap), tune_physical): this
// factor on it, tuned for equal error with the Adams steps in t they replace, not equal tolerance.
// Measured against the measurement-centred reference (rest_point_test.cpp, horizon 2, seed 1,
// samples every 1e-4 T; worst error after T ||x0|| / steps) and CPU per run against Adams
// (BM_NoisyRunFastRegimeMethod, m = 2 against m = 1 in one benchmark run, medians of 3), factor
// 1 / 4 / 8 / 16 / 32: fxt noise 1e-3 held 1e-2 5.4e-9 / - / 4.8e-9 / 1.23e-8 / 3.3e-8, 3,903 /
// 3,454 / 3,129 / 3,015 / 2,871 steps (Adams 6.2e-9, 13,485), CPU 0.90 / 0.78 / 0.72 / 0.68x;
// noise 1e-1 held 1e-1 CPU 1.15-1.27x at 1, 1.01-1.10x at 4, 0.97-1.06x at 8, 0.95-0.97x at 16
// (pt, ct, fxt). 8 keeps every cell's error over the run at or below Adams' in t.
// That factor is also bounded by the fast regime's rule at the jump, tau = clamp(a / r_hat, rtol,
// cap rtol) (kNoisyTransientAccuracy, r_hat = ||x_hat / ||x0|| ||_d at the jump;
// Run::tune_physical), before this factor multiplies it: such a held value's transient passes near x_hat = 0 like the fast
// regime's, which amplifies a relative error tau to ~K tau r_hat ||x0||, and, not ending at a rest
// point, it hands its error on to the next held value. The absolute rule alone reached its cap
// (factor 8e6, ~8e-6 relative to x_hat) where the swing fell ~1e6-fold below ||x0||, which the
// plants of order 3 under noise 1e-6 ||x0|| held 1e-2 T do in every other held value (r_hat ~
// 1e-2 ~ the noise^(1/3), a transient of ~r_hat T as long as the hold, so half of them never reach
// their rest point; the transient rule there: 3-5e4). Measured against the physical-time
// reference (noise_fidelity_plants_test.cpp, seed 7, horizon 2; worst error ||x0||, steps; absolute
// rule -> bounded): dc motor ct 1.52e-6 -> 2.98e-8 (the worst now at T, before this phase),
// 11,017 -> 10,947; dc motor fxt 1.26e-6 -> 1.96e-8, 11,221 -> 11,195; triple integrator ct
// 3.52e-7 -> 8.46e-8, 7,315 -> 7,280; stiff ct 3.48e-7 -> 7.52e-8, 7,876 -> 8,012. The bound
// with factor 1 instead of 8 on top: dc motor ct 2.98e-8 at 11,093 steps: 8 costs nothing.
constexpr double kCentredSlowLoosening = 8;
// Under u_fxt the factor of those held values (before kCentredSlowLoosening and the DOP853
// factor multiply it) is at most kFxtSlowToleranceCap / rtol (Run::tune_physical). Where the
// accuracy went on the noise-fidelity tests' tightest cell, DC motor fxt noise 1e-6 ||x0|| held
// 1e-2 T (seed 7, 4.0e-8 ||x0|| at t = 1.325; 3.5e-10 at T): of its 101 held values after T, 38
// end before their rest point, and the 5 worst errors (2.5e-8..4.0e-8) are all in those, at
// factors 1.4e4-2.9e4 (the absolute or the transient rule at r_hat ~ 1e-2, tolerances 2-5e-6 on
// (rho, theta)); the held values at factors ~1e3 stay <= 4e-9. Not the rest point's frame (without
// it 3.97e-8 at the same t) nor a build-up: at the next jump (t = 1.33) 1.4e-11, the collapse
// contracts it. Cap 1e-8 / 5e-9 (factor 1e4 / 5e3 at rtol 1e-12): 1.5e-8 / 8.8e-9 ||x0|| (the
// latter the run's worst elsewhere, t = 1.74), 5,719 -> 5,831 / 5,918 steps; tools/plant_audit.py
// fxt at T = 1 (54 runs) 94,808 -> 95,097 / 95,323 steps, no run > 2 % / 3 % dearer, but at 5e-9
// the DC motor's 1e-6 held 1e-2 over the budget (6,025 of 6,000); at T = 100 (14 fxt runs)
// unchanged (286,154 -> 286,167). kCentredSlowLoosening 8 -> 4 / 2 for all instead: 2.2e-8 /
// 8.8e-9, but the fxt audit at T = 1 98,586 / 102,974 steps, 37 / 45 runs > 5 % dearer. pt / ct
// unchanged (not measured with the cap).
constexpr double kFxtSlowToleranceCap = 1e-8;
// The same cap under u_pt and u_ct (Run::tune_physical), where the requirement's factor at the
// jump is 1 (at T = 1; "The requirement's norm"), for the same reason: the audit's DC motor ct (noise
// 1e-6 ||x0|| held 1e-2 T, T = 1, the audit's seed), samples every 1e-5 T against the
// measurement-centred reference (rest_point_test.cpp), had its worst error after the rest points'
// one (kRestPlainNormSlack) at t = 1.8045, 8.7e-8 ||x0||, in the fourth of four held values
// (t = 1.77-1.81) none of which started at a rest point, at factors 1.8e4-5.7e4 (the transient
// rule at r_hat ~ 5e-3..1.2e-2; 5.1e-8 carried over the jump at 1.79). Cap 1e-8 / 2e-8 / 3e-8 /
// 1e-7 (with the slack above; the window t = 1.74-1.81 at samples every 2e-5 T, steps of that
// cell / cart-pole ct at T = 100 (6,969 before) / triple integrator ct noise 1e-6 held 1e-2 (4,162
// before)): 6.9e-9 / 2.5e-8 / 8.7e-8 / 8.7e-8 ||x0||, 5,783 / 5,765 / 5,755 / 5,726, 7,735 /
// 7,337 / 7,136 / 6,974, 4,383 / 4,341 / 4,293 / 4,257; over the whole horizon at 1e-8 / 2e-8
// 1.61e-8 (t = 1.418) / 5.35e-8 (t = 1.913, another slow held value): 1e-8, the margin >= 2x.
// At T = 100 (requirement's factor 3-60) cap 1e-8 made the audit's cells 27-48 % dearer (DC
// motor, stiff, cart-pole pt / ct, noise 1e-6 held T/100), 1e-8 times that factor still cart-pole
// pt / ct +11 % (6,969 -> 7,735), errors not measured: there the cap is not applied.
constexpr double kPtCtSlowToleranceCap = 1e-8;
// The linear phase's sub-steps (LinearSegmentPropagator::substep) count as right-hand-side
// evaluations, not as steps, so the step limit did not bound them: on a design whose frozen tv
// loop turns at 3.6e8 rad per T (tests/data/random_plant_rand04_stiff.yaml under held noise) the
// state settles within 1e-4 T of each jump to a rounding floor 2e-13 ||x*|| (balanced norm) from
// the rest point, twice LinearSegmentPropagator::kAtRest, so each held value of 1e-2 T was
// sub-stepped at 1/64 turn: ~3.7e7 sub-steps per hold, a run of hours that `ptsim run` could
// not then interrupt (signals were read between runs; now the run polls its stop request,
// set_stop). That floor is now the at-rest test's own
// (LinearSegmentPropagator::rest_floor: ~6.6e4 sub-steps per held value there), and this limit
// stays as the bound on a run whose sub-steps do not end (under sinusoids the at-rest test is
// kAtRest alone). A run stops with solver_failure once its sub-steps exceed this many per allowed
// step (2e8 at the default limit, about a minute of sub-steps); the runs of the shipped plants
// take far fewer (the audit: rhs evaluations, tools/plant_audit.py).
constexpr long kLinearSubstepsPerStep = 1000;
// The hand-over's held value: the one in which a run of pt, ct or fxt hands over from the polar
// phase to physical time (Run::enter_physical) is integrated in the centred polar coordinates,
// as every later held value is (Run::restart_physical), not by CVODE's Adams in t from a fresh
// start at order 1. Measured (tools/plant_audit.py, T = 1, noise held 1e-1 T): that held value
// cost Adams 784 steps on the cart-pole under fxt (noise 1e-6 ||x0||, hand-over at t = 0.61)
// against ~115 per later held value, and 644 under ct (hand-over at T); in those coordinates
// 213 / 112. With the hand-over's
// homogeneous-scale test before T for pt and ct (PolarClosedLoop::handover_function) a hand-over
// in the middle of a long held value made Adams' fresh start dearer still (oscillator ct, noise
// 1e-6 held 1e-1: 684 -> 788 steps; here 497). Not at a hand-over at t = 0 (a law continuous at
// the origin, or the Euclidean noise test from the start): there the law's whole transient lies
// ahead, and the fast-mode plant under ct (noise 1e-3 ||x0|| held 1e-2, seed 7) stopped at the
// step limit at t = 1.43e-4 in those coordinates. The audit (270 noisy cells at T = 1, with the
// hand-over's test and kThetaRange, centred_polar_integrator.cpp): 16 -> 10 over the budget,
// steps 314,542 -> 271,987, no cell more than 5 % dearer; the noise-fidelity tests at their
// bounds.
// The final window's sup ||x|| inside a step of the centred polar coordinates
// (Run::record_state_inside_step): a step whose interior points come within this fraction of the
// running sup is searched on the accurate dense output, kSupRefineIterations golden-section steps
// (bracket 0.618^8 = 2 % of two point spacings). Margin: the interpolant's points were at most
// 0.71 % low (robustness_study_smoke.yaml against the accurate dense output at 31 points a step).
constexpr double kSupRefineMargin = 0.02;
constexpr int kSupRefineIterations = 8;

// Holds (of the noise, relative to T) up to which the physical phase of pt, ct and fxt uses the
// one-step method in t (Simulator::Simulator); longer holds take Adams and the centred polar
// coordinates. Criterion: every run finishes, then issue 12's step budget (2,000 + 20 per held
// value). Measured on main cb290ad (tools/plant_audit.py --laws ct,fxt --T 1, noise 1e-6 / 1e-3 /
// 1e-1 ||x0||, the double and triple integrators, oscillator, attitude, DC motor and cart-pole:
// 36 runs per hold; steps one-step / longer path, runs over the budget): hold 1e-4 1,861,251 /
// 754,315, 0 / 0; 2e-4 1,433,613 / 429,669, 1 / 0; 5e-4 1,417,810 / 367,708, 5 / 1; 1e-3
// 1,066,708 / 273,822, 6 / 1 (lead, earlier: the audit's 81 pt / ct / fxt runs at 1e-3 2,470,044
// / 680,969). The longer path took fewer steps in all 144 pairs (~1 per held value at noise 1e-3
// and 1e-1), and its samples were closer to the physical-time reference (noise 1e-3, horizon
// 1.2, double integrator ct, oscillator fxt, DC motor ct, attitude fxt, holds 1e-4 ... 5e-4:
// <= 2.2e-10 ||x0||, the one-step method <= 1.2e-8). The one-step method stays at 1e-4: there
// the fast-mode plant under ct (noise 1e-3) did not finish within 200 s on the longer path
// (one-step: 40,836 steps), and elsewhere the longer path's 2.5x fewer steps took 1.4x the wall
// time (runs summed, 125 / 91 s, loaded machine; 1.14x / 1.57x / 0.88x at 2e-4 / 5e-4 / 1e-3).
// At 2e-4 the fast-mode plant finishes on the longer path (ct 15,346-25,781 steps, fxt noise
// 1e-3 / 1e-1 145,749 / 12,587; fxt noise 1e-6 487,706, 2.4x the budget: its fast regime, as at
// 1e-4 on the one-step method, 3,147,691). Below 1e-4 (outside the issue's range) not measured.
constexpr double kOneStepMaxHold = 1e-4;
// ... except for fxt where the noise's size in the law's scale, r_q = ||a / c||_d (a the noise's
// amplitude in xi, c = max{||x0||_P, 1} the law's normalisation), makes a held value's
// transient (~r_q T) at most this many holds long (Simulator::Run::Run): kOneStepMaxHold was
// measured at the scale ||x0||_P (ct, noise 5e-4 ||x0||: r_q ~ 2e-2, transients ~200 holds of
// 1e-4 T), but fxt's c can be far larger (the fast-mode plant: 1,600 ||x0||_P). Measured there
// (fxt, held 1e-4 T, horizon 2 T, budget 402,000; one-step in t -> centred polar coordinates):
// noise 1e-6 ||x0|| (r_q T = 0.21 holds; transients measured ~1.6e-5 T) 3,147,691 -> 975,059
// steps; 1e-3 (8.6 holds) 835,546 -> 175,325, the two paths 2.7e-8 ||x0|| apart over 2 T;
// 1e-1 (556 holds) 44,207 -> the step limit at t = 1.74. 30: between 8.6 and 556, not measured
// in between.
constexpr double kShortHoldTransients = 30;
// u_ct's linear region under held noise (Simulator::Run::linear_region). Where ||x_hat / c||_d >= 1
// u_ct is the linear law u_lin = (K0 + K_T) x_hat (min{1, ||x_hat / c||_d} = 1, eq.
// PT_hom_control_robust), so between jumps the measurement obeys the linear, time-invariant loop
// x_hat' = (A + B K_lin) x_hat + (q2 - A q1): a held value that stays in that region is solved
// exactly, as lin's are (the linear phase's propagator, one step per held value, its sub-steps
// as right-hand side evaluations), instead of in the centred polar coordinates, where that
// field is not homogeneous: their components then move at rates ~r per unit t (the
// ten-integrator chain at T = 100 under noise 1e-3 ||x0|| held T/100, r ~ 1e2..1e4 from t = 0 on,
// the loop's own eigenvalues |mu| <= 0.67: DOP853 took 47 steps per held value at steps of
// 1e-3..1e-2 in t, CVODE's Adams in t 43). The held value is taken only if the region holds with
// this margin on ||x_hat / c||_d at every sub-step's end and at kLinearRegionChecks points per
// unit of rho(A_cl) t inside it (at least its midpoint), else it is integrated as before from its
// start (nothing is recorded before the check). The interior points are needed: the propagator's
// sub-steps follow its statistics, and on the fast-mode plant (T = 1, noise 1e-3 ||x0|| held 1e-2)
// one spans the whole hold; with the ends and midpoint only, a swing through the region's
// boundary inside it was missed (4.0 ||x0|| = 1.9e-6 sup ||x|| off the reference at t = 0.285,
// NoiseFidelityPlants.FastModePlantAgreesRelativeToItsLargestState; margin 10 the same).
// Nor where the plant's spectral radius exceeds the closed loop's rho(A + B K_lin) more than
// kLinearRegionCancellation-fold (the law cancels the plant's fast rates): on the fast-mode plant
// (7,000 against 5.3) the exact solution was off the reference by 1.9e-6 sup ||x|| (held values
// well inside the region, the field A xi + B u there equal to A_cl xi + b to 1e-14, the
// propagator's steps self-consistent to 1e-15; not traced further, likely the cancellation's
// rounding in A_cl through the ill-conditioned Phi), where the centred coordinates agree to 1e-8.
// Taken: the ten-integrator chain (0 against 0.67), the DC motor (10 against 0.26, T = 100).
constexpr double kLinearRegionMargin = 2.0;
constexpr double kLinearRegionChecks = 8.0;
constexpr double kLinearRegionCancellation = 100.0;
// The tv baseline before its freeze under a smooth q2 (Simulator::Run::tv_phase): the degree of
// the forcing's interpolant per sub-step in s, the interpolant's accuracy per component relative
// to its size, and the halvings of a sub-step before the run fails. 1e-14: the forcing's error
// enters z like a perturbation of q2 by that fraction, 100 times below the default rtol (1e-12),
// and ~100 ulp, above the rounding of the interpolant's coefficients (the phase per sub-step is
// small: sum |a_j| ~ 1). Degree 5: the sub-steps the spectrum and the growth e^{lambda - 1} ask
// for anyway carry a phase change of <= omega T h; at omega T = 5 (tools/plant_audit.py) the
// check halves them at most a few times.
constexpr int kTvForcingDegree = 5;
constexpr double kTvForcingAccuracy = 1e-14;
constexpr int kTvForcingMaxHalvings = 40;
// The nominal tv loop (no noise, no disturbance) in s = -ln(1 - t/T) is z' = M z, z = d(s) x,
// M = G_d + T (A0 + B K_T), with the spectrum of M on the imaginary axis (||z||_d is the nominal
// u_ct loop's constant 1: tv's gain is u_ct's along its trajectory). Stepped in sigma (the polar
// phase, Adams) and then in t (BDF after the hand-over at r = 1e-3, ~T - t = 1e-3 T) the cost
// grows with M's turn rate |mu|max per unit s: the shipped plants have |mu| <= 66 (ten-integrator
// chain, T = 100; at T = 1 |mu| = 51 and 33,943 steps), the random stiff plant rand04_stiff
// (tools/plant_audit.py --random-plants 20 --seed 2, eigenvalues of A -0.51 .. -7,135) |mu| = 364
// at T = 1: 130,508 Adams steps at a constant h = 5.3e-5 in sigma (order 5, no error-test
// failure: accuracy on ~400 turns of z) to the hand-over at t = 0.999, then BDF at h ~ 4e-8 .. 3e-9
// in t, the step limit (200,000) at t = 0.999905 before the freeze. Above this rate the run takes
// the exact solution in s instead (Run::tv_phase with no forcing: one step to the freeze); below
// it nominal runs keep the stepped method, bitwise.
constexpr double kTvNominalTurnRate = 100.0;
// The delayed loop's predictor (delayed_simulator.hpp) is an observed run (its ControlHistory
// takes u per step), which kept the fixed frame: on rand04_stiff (above) under u_ct, T = 1,
// tau = T/4, the nominal flow turns at 364 rad per unit sigma, ~1,600 turns to the arrival, and
// Adams took 149,407 steps (order 5 at h = 2.0e-4 in sigma throughout) to a settling time 1.03e-10
// T off T + tau (the engine's claim: 1e-10 T; rtol 1e-11 / 1e-13: 3.3e-10 / 1.3e-11, 176,366 /
// 164,170 steps, 3e-13 the step limit). Above this rate (the shipped plants' nominal flows turn at
// most at 66, as tv's M: the same matrix) such runs take the rotating frame, its steps cut into
// pieces of at most kObservedTurnAngle rad of the fastest turn for the observer: the history's
// Chebyshev interpolant of degree 8 (control_history.hpp) is then within
// (a/2)^9 / (2^8 9!) = 4e-14 of u relative to its size at a = 0.5 rad.
constexpr double kObservedRotatingTurnRate = kTvNominalTurnRate;
constexpr double kObservedTurnAngle = 0.5;
// max|u| inside a polar step (Simulator::Run::record_control_inside_step). Steps in the rotating
// frame (rotating_frame.hpp) span whole turns of the nominal flow (8 steps per oscillator run),
// so the maximum over step ends alone missed the peak (fxt from (0.2, 0): 3.678 against 3.709),
// and in the fixed frame Adams' steps of ~0.05 rad of turn missed it by ~5e-4 (ct from (0.2, 0):
// 1.42039 against 1.42105). Inside a long step the law is evaluated at points at most
// kControlAngleSpacing rad of turn apart; each local maximum of these values (and of the step
// ends) that may exceed the running maximum is refined by successive parabolic interpolation.
// Which may: a sample f at most theta rad of turn from the peak P of a function of angular
// frequency <= the turn rate has f >= P (1 - theta^2 / 8) (|f''| <= rate^2 P, Bernstein's
// inequality; kTurnScreen = 1/4 leaves a factor 2 for the decaying K0 x terms), and in the
// rotating frame the modes' bound of the law over the rest of the step
// (RotatingFrame::control_bound) must exceed the running maximum by more than kBoundSlack
// (relative): steps after the peak cost no evaluation. A peak next to a step's end is located by
// the slope there (one evaluation kSlopeProbe of the interval inside the end): the dense output
// of a step is gone after the next one.
constexpr double kControlAngleSpacing = 0.5;
constexpr double kTurnScreen = 0.25;
constexpr double kBoundSlack = 1e-9;
constexpr double kSlopeProbe = 1e-3;
// In the fixed frame no scan is needed where the law's ceiling over the sphere
// (PolarClosedLoop::control_ceiling, increasing in rho) at the step's end raised by
// kCeilingRhoMargin is below the running maximum: rho moves by at most |rho'| ds in a step, with
// |rho'| ~ 1 (-1 nominally, eq. PT_hom_control's proof) and ds <= kCeilingMaxStep, so nothing
// inside the step can exceed max|u|. That is the tail of a disturbed run after its early peak
// (the oscillator under B sin 5t from rho ~ -5.7 on, half its steps), whose scan cost a dense
// output per step (~4 % of BM_MatchedDisturbanceRun/1); max|u| is unchanged (disturbed_reference_test).
constexpr double kCeilingRhoMargin = 1.0;
constexpr double kCeilingMaxStep = 0.5;
constexpr int kMaxControlPointsPerStep = 4096;
constexpr int kControlRefinements = 6;

// Whether the measurement noise is held (random, a jump every period): every jump restarts the
// integration, so the non-stiff phases use the one-step method (simulator.hpp, "Phases").
bool held_noise(const ClosedLoopSpec& spec) {
  return spec.noise.signal.kind == plant::SignalKind::random;
}

// A configured BDF under held noise (pt, ct, fxt; Simulator::Simulator). BDF is what a stiff plant
// asks for in physical time, but every jump of the noise restarts it at order 1 with a tiny step.
// And the loop of pt, ct and fxt is not stiff through the plant: its linear part is A + B K0 =
// A0 (u = K0 x_hat + c K_T pi(x_hat / c)), nilpotent (A0 G_d = (G_d - I) A0, eq. hom_A0: A0
// lowers the degree by one), so the plant's fast modes (the stiff plant's -1000) are cancelled by
// the law's K0; the rest is the constant B K0 q1 of the held value, the homogeneous part, whose
// rates ~1 / (r T) the polar phase and the centred coordinates (centred_polar_integrator.hpp)
// regularise, and where ||x_hat / c||_d >= 1 the linear law's A0 + B K_T (the nominal loop's
// rates ~1 / T). Such runs therefore use the one-step methods of held noise instead (the polar
// phase, the physical phase, the centred coordinates after T), as for a configured Adams, with
// the polar phase at kExplicitPolarTolerance times the run's tolerances.
// Measured on the stiff plant (scenarios/plant_stiff.yaml, eigenvalues 0, -1, -1000;
// tools/plant_audit.py cells noise / ||x0|| : hold / T, pt / ct / fxt, BDF -> now): at T = 1
// 1e-6:1e-2 49,778 -> 8,210 / 8,210 / 8,560 steps (the polar phase before T 8,229 -> ~3,300; each
// held value after T ~420 BDF steps in t -> ~50 in the centred coordinates); 1e-3:1e-2 15,083 ->
// 2,516 / 2,516 / 1,989; 1e-1:1e-1 -> 1,470 / 1,508 / 1,560 (budget 2,400). Against the BDF
// reference in the plant's coordinates (noise_fidelity_test.cpp, seed 1, horizon 2; worst error
// ||x0||, steps): ct 1e-3:1e-2 BDF 1.28e-8 at 17,314 -> 3.06e-8 at 4,297; fxt 1.01e-8 at 17,520 ->
// 2.21e-8 at 4,371; pt 1e-1:1e-1 4.28e-9 at 3,504 -> 4.12e-9 at 1,796. At the run's own
// tolerance in the polar phase (factor 1) 2,834 / 2,894 / 1,159 steps but 1.24e-7 / 9.7e-8 /
// 2.5e-8: the errors of the polar phase before T (its worst at t = 0.93-0.96 T, where the noisy
// loop swings to ~10 ||x0||) are amplified by the loop and carried past T; 0.1 keeps them within
// the fidelity requirement's 1e-7 ||x0|| by 3x. DOP853 there (its 5th-order embedding's estimate):
// 1,362 steps but 2.5e-5: not used. Before, BDF was kept where the plant's spectral radius times
// the horizon exceeded 3,300 (an explicit stability bound of the plant's -1000 that the loop does
// not have): the stiff plant at T = 100 (horizon 200), noise 1e-3 held 1e-2, BDF -> now: pt / ct
// / fxt 26,321 / 44,010 / the step limit at t = 105 -> 13,736 / 33,656 / 33,188 steps; 1e-6:1e-2
// 124,430 / 124,707 / the step limit -> 19,194 / 19,229 / 57,273; 1e-1:1e-2 11,154 / 16,212 /
// 16,358 -> 2,030 / 4,129 / 2,636; 1e-3:1e-1 4,692 / 21,779 / 117,131 -> 4,149 / 24,091 / 13,797.
// Against the reference over the first 30 held values (noise_fidelity_plants_test.cpp, seed 7;
// worst error ||x0||): fxt 7.9e-7 -> 2.8e-9, ct 6.4e-7 -> 5.3e-8 (BDF's restarts at order 1 after
// every jump, against the bound 1e-7 ||x0||).
constexpr double kExplicitPolarTolerance = 0.1;

// A ControlSource that calls f(t, u) (a lambda of Simulator::run; no allocation).
template <class F>
class FunctionSource final : public ControlSource {
 public:
  explicit FunctionSource(const F& f) : f_(f) {}
  void value(double t, Eigen::Ref<Vector> u) const override { f_(t, u); }

 private:
  const F& f_;
};

}  // namespace

Simulator::Simulator(const ClosedLoopSpec& spec, const Matrix& disturbance_map)
    : spec_(with_step_limit(spec)) {
  validate(spec_);
  if (spec_.delay.tau != 0 || spec_.sampling.scheme != SamplingScheme::continuous)
    throw math::InputError(
        "Simulator: the continuous delay-free simulator got a delayed or sampled spec (use "
        "make_simulator)");
  coordinates_ = std::make_unique<HomogeneousCoordinates>(
      HomogeneousCoordinates::from_design(spec_.design));
  const auto& c = *coordinates_;
  const control::ControllerOptions options = c.law_options(spec_.controller);
  controller_ = control::make_controller(options, c.gains);
  const Eigen::Index n = c.lambda.size();
  // q2 in xi: matched disturbances use the exactly structured B_xi, so they stay matched; an
  // explicit map (the delayed simulator's e^{A tau} B) is taken to xi like any plant vector.
  if (disturbance_map.size() != 0) {
    math::require_shape(disturbance_map, spec_.design.A.rows(), -1, "disturbance map");
    math::require_finite(disturbance_map, "disturbance map");
  }
  const Matrix q2_map = disturbance_map.size() != 0 ? Matrix(c.Phi_inv * disturbance_map)
                        : spec_.disturbance.matched ? c.B
                                                    : c.Phi_inv;
  q2_ = plant::MappedSignal(q2_map, plant::Signal(spec_.disturbance.signal, q2_map.cols()));
  q1_ = plant::MappedSignal(c.Phi_inv, plant::Signal(spec_.noise.signal, n));
  if (spec_.noise.initial_offset.size() != 0)
    math::require_shape(spec_.noise.initial_offset, n, 1, "noise.initial_offset");
  loop_ = std::make_unique<PolarClosedLoop>(c, *controller_, q2_, q1_, spec_.output.epsilons,
                                            spec_.integrator.arrival_threshold);
  // "The accuracy of disturbed runs" (above): before the polar integrators are built.
  const bool graded = spec_.integrator.graded_tolerances && !q2_.is_zero() && q1_.is_zero();
  loop_->set_graded_tolerances(graded, kGradedToleranceCap, kGradedDirectionCap,
                               kGradedLawError * spec_.integrator.rtol);
  // "Unmatched disturbances near the origin" (above): some of q2 outside range(B).
  B_pinv_ = c.B.completeOrthogonalDecomposition().pseudoInverse();
  const Matrix unmatched_part = q2_map - c.B * (B_pinv_ * q2_map);
  unmatched_ = graded && unmatched_part.norm() > kUnmatchedPart * q2_map.norm();
  if (unmatched_) {
    loop_->set_forcing_floor((q2_map * spec_.disturbance.signal.amplitude).cwiseAbs() *
                             (kForcingRoundingMargin * std::numeric_limits<double>::epsilon() *
                              spec_.design.T / spec_.integrator.rtol));
  }
  // Every component of (tau = t/T, rho, theta) is O(1): one absolute tolerance for all.
  CvodeSettings settings = cvode_settings(spec_.integrator, static_cast<int>(n + 2));
  // The rotating frame follows the nominal flow of the homogeneous laws (rotating_frame.hpp).
  // Runs with noise or a disturbance keep the fixed frame: under noise the polar phase hands over
  // to physical time; under the paper's matched B sin(5t) the deviation is as large as the
  // rotation (x0 = 0.7: 1,901 steps rotating, 1,722 fixed).
  const bool homogeneous_law = options.kind == control::ControllerKind::pt ||
                               options.kind == control::ControllerKind::ct ||
                               options.kind == control::ControllerKind::fxt;
  // Under held noise every jump restarts the polar loop: a one-step method there (simulator.hpp,
  // "Phases"); otherwise CVODE, bitwise as before.
  const bool one_step = held_noise(spec_);
  // A configured BDF under held noise (kExplicitPolarTolerance): the one-step methods.
  const bool explicit_despite_bdf = spec_.integrator.explicit_under_held_noise && settings.bdf &&
                                    one_step && homogeneous_law;
  if (explicit_despite_bdf) {
    settings.bdf = false;
    settings.rtol *= kExplicitPolarTolerance;
    for (double& a : settings.atol) a *= kExplicitPolarTolerance;
  }
  // The one-step method of the fixed frame (kPolarLooseningDop853).
  auto polar_erk = [&](OdeSystem& system) {
    ErkSettings erk = erk_settings(settings);
    if (spec_.integrator.polar_dop853) {
      erk.table = ErkTable::dormand_prince_8_5;
      erk.rtol *= kPolarLooseningDop853;
      for (double& a : erk.atol) a *= kPolarLooseningDop853;
    }
    return std::make_unique<ErkIntegrator>(system, erk);
  };
  std::unique_ptr<Integrator> fixed_frame;
  if (one_step && !settings.bdf) {
    fixed_frame = polar_erk(*loop_);
  } else {
    // BDF to switch to at an unmatched run's rest point (Run::stiff_rest_point), in this frame
    // only ("Unmatched disturbances near the origin": the law-scale frame below keeps Adams).
    CvodeSettings polar = settings;
    polar.stiff_alternative = unmatched_ && !settings.bdf;
    fixed_frame = std::make_unique<CvodeIntegrator>(*loop_, polar);
  }
  // fxt from ||x0|| < 1 is homogeneous in x / c with c = 1, not in x / ||x0||: the fixed frame
  // in the law's scale (rotating_frame.hpp) where a run is not in the rotating frame (noise, an
  // observed run). Disturbed runs without noise keep the run's scale, where their graded
  // tolerances were tuned (in c the oscillator's fxt under B sin 5t without the grading took 1,711
  // steps, 1,726 with it: the grading's measured gain, tests/simulation/disturbed_reference_test.cpp,
  // would need re-tuning there), unless c / ||x0|| is large (kMatchedLawScaleRatio,
  // kUnmatchedLawScaleRatio: Run::frame_scale_ratio).
  std::function<std::unique_ptr<Integrator>(OdeSystem&)> scaled;
  if (options.kind == control::ControllerKind::fxt) {
    scaled = [&](OdeSystem& frame) -> std::unique_ptr<Integrator> {
      if (one_step && !settings.bdf) return polar_erk(frame);
      return std::make_unique<CvodeIntegrator>(frame, settings);
    };
  }
  integrator_ = std::make_unique<PolarIntegrator>(
      *loop_, c, settings,
      spec_.integrator.frame == IntegrationFrame::rotating && homogeneous_law && q1_.is_zero() &&
          q2_.is_zero(),
      std::move(fixed_frame), scaled);
  // The physical-time phase (physical_closed_loop.hpp): w = (xi - c) / S is O(1) as well. Two
  // loops are stiff there, so BDF (with a dense Jacobian) integrates them: the time-varying
  // baseline, whose gain grows like 1/(T - t) and is frozen at ~1/tv_freeze_fraction times its
  // initial one; and any law under measurement noise, whose rest point x_hat* after T lies at a
  // homogeneous size r far below the noise, with the loop's time scale ~r T there (pt, ct and
  // fxt: the rest point's one step replaces BDF, Run::rest_until).
  physical_loop_ =
      std::make_unique<PhysicalClosedLoop>(c, *controller_, q2_, q1_, spec_.output.epsilons);
  CvodeSettings physical = cvode_settings(spec_.integrator, static_cast<int>(n));
  // tv is solved exactly once frozen (the linear phase), so BDF is needed there only before the
  // freeze, where the stiff-regime switch below takes over under a held noise (a held value
  // costing the configured method more than kStiffSegmentSteps); without held values to switch
  // at (no noise, or a sinusoidal one) BDF throughout.
  const bool held_values = !q1_.is_zero() && q1_.source().piecewise_constant();
  physical.bdf = (spec_.integrator.method == IntegrationMethod::bdf && !explicit_despite_bdf) ||
                 (options.kind == control::ControllerKind::tv && !held_values);
  physical_loop_->set_centred(!q1_.is_zero());
  // Centred, the tolerances follow the distance from x_hat = 0 between steps (tune_physical).
  physical.tolerances_between_steps = !q1_.is_zero();
  // The physical phase of pt, ct and fxt under noise held longer than kOneStepMaxHold T keeps
  // Adams: after T each held value is a transient of ~600-900 steps into a rest point
  // (rest_point.hpp), where the natural step is far shorter than the hold and the multistep
  // method is the cheaper one (ct, noise 1e-6 held 1e-2: 95,053 steps with Adams, 148,270 with
  // the one-step method). Held for 1e-4 T the transient (~1.5e-4 T) never ends within a held
  // value, the hold limits the step, and the one-step method costs ~1-2 steps per held value
  // against ~19 (ct, noise 5e-4 ||x0|| held 1e-4: 33,894 steps over 2 T). At the noisy runs' own
  // accuracy (kNoisyToleranceCap) the one-step method takes 1.3-1.6x fewer steps than Adams at
  // holds 1e-2 and 1e-1 T but evaluates the loop 2x as often: CPU time equal for ct and 1.0-1.2x
  // Adams' for fxt and noise 1e-3 (one benchmark run, noise 1e-6 / 1e-3, both laws), so Adams stays
  // (with DOP853 in the centred coordinates, only up to the physical phase's first jump:
  // Run::restart_physical).
  const bool short_hold = spec_.noise.signal.period <= kOneStepMaxHold * spec_.design.T;
  if (one_step && !physical.bdf && (!homogeneous_law || short_hold))
    physical_integrator_ = std::make_unique<ErkIntegrator>(*physical_loop_, erk_settings(physical));
  else
    physical_integrator_ = std::make_unique<CvodeIntegrator>(*physical_loop_, physical);
  // The fast regime needs held values longer than its transient (~r0 T, the long holds). Under a
  // short hold fxt builds it too, for the runs whose transients are short in the law's scale
  // (kShortHoldTransients, Run::Run).
  short_hold_ = short_hold;
  if (homogeneous_law && held_values && !physical.bdf &&
      (!short_hold ||
       (options.kind == control::ControllerKind::fxt && spec_.integrator.centred_short_holds))) {
    const bool dop853 = spec_.integrator.centred_polar_dop853;
    centred_integrator_ = std::make_unique<CentredPolarIntegrator>(
        *physical_loop_, c, physical, dop853 ? kCentredPolarLooseningDop853 : kCentredPolarLoosening,
        dop853 ? ErkTable::dormand_prince_8_5 : ErkTable::dormand_prince_5_4);
  }
  if (!q1_.is_zero() && !physical.bdf) {
    CvodeSettings stiff = physical;
    stiff.bdf = true;
    stiff_integrator_ = std::make_unique<CvodeIntegrator>(*physical_loop_, stiff);
  }
  if (controller_->linear_from() < kInf) {
    linear_from_ = controller_->linear_from();
    linear_gain_ = controller_->linear_gain();
    linear_BK_ = c.B * linear_gain_;
    // The sinusoidal parts of b = B K q1 + q2 (in xi), exact in the propagator's oscillators.
    std::vector<LinearSegmentPropagator::Sinusoid> sinusoids;
    for (const auto* q : {&q1_, &q2_}) {
      const plant::SignalSpec& s = q->source().spec();
      if (s.kind != plant::SignalKind::sinusoid) continue;
      Vector g = q->map() * s.amplitude;
      if (q == &q1_) g = linear_BK_ * g;
      sinusoids.push_back({std::move(g), s.frequency, s.phase});
    }
    linear_ = std::make_unique<LinearSegmentPropagator>(c.A + linear_BK_, std::move(sinusoids));
  }
  // u_ct's linear region under held noise (kLinearRegionMargin): pt, ct and fxt's long holds
  // (the centred coordinates), no sinusoidal q2.
  if (options.kind == control::ControllerKind::ct && held_values &&
      q2_.source().piecewise_constant() && centred_integrator_ && !short_hold) {
    ct_linear_gain_ = c.gains.K0 + c.gains.KT;
    ct_linear_BK_ = c.B * ct_linear_gain_;
    ct_linear_ = std::make_unique<LinearSegmentPropagator>(c.A + ct_linear_BK_);
    // Not where the law cancels plant rates far above the loop's (kLinearRegionCancellation).
    const double plant_rate =
        Eigen::EigenSolver<Matrix>(c.A, false).eigenvalues().cwiseAbs().maxCoeff();
    if (!(plant_rate <= kLinearRegionCancellation * ct_linear_->spectral_radius()))
      ct_linear_.reset();
  }
  // The time-varying baseline before its freeze under held noise (and a piecewise-constant or
  // no q2). Between jumps x_hat = xi + q1 obeys x_hat' = (A0 + B K_T d(s)) x_hat + c with the
  // held c = q2 - A q1 (A0 = A + B K0), s = -ln(1 - t/T). In xi, d(s) A0 = e^s A0 d(s) and
  // d(s) B = e^s B hold exactly (homogeneous_coordinates.hpp, eq. hom_A0), and dt/ds = T e^{-s},
  // so z = d(s) x_hat obeys
  //     dz/ds = (G_d + T (A0 + B K_T)) z + T e^{(lambda - 1) s} .* c,
  // linear with constant coefficients under a forcing that grows exponentially per component:
  // exact per sub-step in one matrix exponential (LinearSegmentPropagator, forcing rates
  // lambda - 1), and u = K0 x_hat + K_T z. Why: stepped in t the loop's rates grow like
  // 1/(T - t) and its forcing B K_T d(s) q1 like (T - t)^{-lambda_max}; the fixed-frame polar
  // phase (ERK, no hand-over while ||x|| > 10 ||q1||) and then BDF with a difference-quotient
  // Jacobian of w stalled there (measured on main 3906f34, noise 1e-3 ||x0|| held 1e-2: triple
  // integrator 50,267 BDF steps in its last held value between t = 0.99984 and the freeze, ~10,000
  // per unit of s; the ten-integrator chain 200,000 steps in the polar phase before t = 0.98; the
  // cart-pole the step limit at t = 0.99996). In s the loop is autonomous: its sub-steps follow
  // the fixed spectrum of G_d + T (A0 + B K_T) and e^{max(lambda - 1)} growth of the forcing per
  // sub-step, a few dozen per held value near the freeze and one elsewhere.
  // Under a sinusoidal q2 (with or without held noise) the same holds with c(t) = q2(t) - A q1:
  // the forcing T e^{(lambda - 1) s} .* c(t(s)), t(s) = T (1 - e^{-s}), is smooth in s (its
  // phase omega t moves at omega (T - t) per unit of s, ever slower towards T), and is solved
  // per sub-step as e^{(lambda - 1) tau} times its interpolant of degree kTvForcingDegree
  // (Run::tv_phase; stepped in t it reached the step limit before the freeze: cart-pole, DC
  // motor, stiff, triple integrator at T = 0.01, 1, 100, within 2e-4 T of T, main fb7864b).
  // Without noise and disturbance the same exact solution is taken where the loop in s turns
  // fast (kTvNominalTurnRate).
  const bool smooth_q2 = q2_.source().spec().kind == plant::SignalKind::sinusoid;
  if (options.kind == control::ControllerKind::tv && spec_.integrator.tv_dilated) {
    const Matrix M = c.lambda.asDiagonal().toDenseMatrix() +
                     spec_.design.T * (c.A + c.B * (c.gains.K0 + c.gains.KT));
    const bool forced = (held_values && q2_.source().piecewise_constant()) ||
                        (smooth_q2 && q1_.source().piecewise_constant());
    const bool unforced = q1_.is_zero() && q2_.is_zero();
    if (forced ||
        (unforced && Eigen::EigenSolver<Matrix>(M, false).eigenvalues().cwiseAbs().maxCoeff() >
                         kTvNominalTurnRate))
      tv_dilated_ = std::make_unique<LinearSegmentPropagator>(
          M, Vector(c.lambda.array() - 1.0), smooth_q2 ? kTvForcingDegree : 0);
  }
  norm_ = std::make_unique<math::HomogeneousNorm>(math::Dilation(c.gains.Gd), c.gains.PT);
  if (spec_.output.keep_samples)
    sample_times_ = output_sample_times(spec_.output, spec_.design.T, spec_.horizon);
}

Simulator::~Simulator() = default;

// One run of a Simulator: the phases of the integration as methods, the state of the run as
// members (simulator.hpp, "Phases"). Polar phase: steps in (sigma, rho, theta) with the events of
// PolarClosedLoop; the origin: hold while the equivalent control exists, then leave; physical
// phase: steps in (t, w) after the hand-over. Each method leaves the run in a consistent state and
// says which phase comes next.
class Simulator::Run {
 public:
  Run(Simulator& sim, const Vector& x0, std::uint64_t seed, ControlObserver* observer);
  RunResult execute();
  double frame_scale_ratio() const;

 private:
  enum class Next { polar, physical, done };

  void prepare_signals(std::uint64_t seed);
  void zero_solution();
  bool handover_due(const double* y) { return loop_.handover_function(y) <= 0; }

  // Polar phase.
  Next polar_phase();
  bool stiff_rest_point();
  void record_polar_step(double t_now);
  void record_control_inside_step(double v_end);
  void refine_control_peak(double a, double fa, double b, double fb, double c, double fc,
                           double rate);
  static double parabola_vertex(double a, double fa, double b, double fb, double c, double fc);
  double control_size_at(double sigma);
  Next polar_events(double t_now);
  Next numerical_zero(double t_now);
  Next arrival(double t_now);
  void restart_polar(bool keep_step);
  void normalise(Vector& state);
  double sigma_at(double tk, double t_now, double sigma_now, bool rate_from_state);
  void emit_polar_samples(double t_now, double sigma_now);
  void accurate_sample(double sk, double tk);
  // The tail of matched-disturbance runs (kTailAccuracy).
  bool tail_eligible(bool arrival_active) const;
  Next follow_tail();
  bool tail_usable() const;
  Next jump_tail();
  void observe_polar_step(double t_now, double sigma_now);

  // The origin.
  double equivalent_control(double t, Vector& u_eq);
  double exit_time_from_origin(double t_s);
  void hold_at_origin_until(double t_end);
  void sample_arrival(double t_s);
  void leave_origin(double t_e);
  double exit_step(double t_e);
  bool leaves_origin_at(double t);
  double sinusoid_check_step() const;
  bool q2_constant() const;

  // Physical phase.
  double segment_floor(double t);
  void enter_physical(const Eigen::Ref<const Vector>& xi, double t, bool from_polar = false);
  Next physical_phase();
  Next physical_events(double t_now);
  void restart_physical(double t, bool new_segment);
  void reset_physical(double t, double initial_step);
  void tune_physical();
  double requirement_factor(double r);
  double physical_tolerance() const { return pint_->tolerance_factor() * spec_.integrator.rtol; }
  void switch_to_stiff(double t);
  bool rest_until(double t_now, double t_stop);
  double rest_plain_norm_factor() const;
  void rest_linear_from(double t_now, double t_stop);
  bool slides_until(double t_now, double t_stop);
  void emit_physical_samples(double t_now);
  void record_state_inside_step(double t_now);
  void observe_physical_step(double t_now);

  // Linear phase (linear_segment_propagator.hpp).
  bool linear_due(double t) const;
  // u_ct's linear region (kLinearRegionMargin): 0 not taken, 1 the held value from t solved (t
  // moved to its end), 2 the run ends there.
  int linear_region(double& t);
  Next linear_phase(double t);
  // The epsilon-crossings of ln r over (t0, t0 + h] on an exact solution xi_at(tau, out) (the
  // state at t0 + tau), x1 = xi(t0 + h).
  template <class F>
  void crossings_on(double t0, double h, const Vector& x1, double& log_r, const F& xi_at);
  // The time-varying baseline before its freeze (Simulator::tv_dilated_), then the linear phase.
  Next tv_phase();

  // The observer's view of u (ControlObserver).
  void observe_constant(double t1, const Vector& value, bool breakpoint);
  void observe_origin(double t1);

  // After an accepted step at t_now: the step limit reached (solver_failure) or a stop requested
  // (interrupted, RunSimulator::set_stop): the status is set and the run ends.
  bool must_end(double t_now);
  // A stop requested (polled every kStopPollSubsteps sub-steps of an exact propagator): the
  // status is set (interrupted at t) and the run ends.
  bool substep_stop(double t) {
    return linear_substeps_ % kStopPollSubsteps == 0 && stopped(t);
  }
  bool stopped(double t) {
    if (!sim_.stop_requested()) return false;
    fail(RunStatus::interrupted, interrupted_text(t));
    return true;
  }
  long steps_taken() const {
    return integrator_.steps() - steps0_ + sim_.physical_integrator_->steps() - physical_steps0_ +
           (stiff_ ? stiff_->steps() - stiff_steps0_ : 0) +
           (centred_ ? centred_->steps() - centred_steps0_ : 0) + rest_steps_ + linear_steps_;
  }
  void fail(RunStatus status, const std::string& message) {
    res_.status = status;
    res_.message = message;
  }
  double next_known_time(double t) const {
    return std::min({q1_.next_breakpoint(t), q2_.next_breakpoint(t), spec_.horizon});
  }

  Simulator& sim_;
  const ClosedLoopSpec& spec_;
  const HomogeneousCoordinates& c_;
  const control::Controller& controller_;
  plant::MappedSignal& q1_;
  plant::MappedSignal& q2_;
  PolarClosedLoop& loop_;
  PolarIntegrator& integrator_;
  PhysicalClosedLoop& physical_loop_;
  // The physical phase's integrator: the configured one, or the stiff one once the run has
  // switched to it (switch_to_stiff); stiff_ is null where no switch is possible.
  Integrator* pint_;
  Integrator* stiff_;
  Integrator* centred_;  // the fast regime's (centred_polar_integrator.hpp), or null
  ControlObserver* observer_;
  const Vector x0_;
  const Eigen::Index n_, m_;

  RunResult res_;
  RunRecorder recorder_;
  // The controller's workspace of this run (the integration evaluates the law with it), and the
  // one samples and the observer evaluate it with: a copy of the run's taken before each batch,
  // so that they never write into the run's (a run with samples is bitwise the run without).
  control::ControllerWorkspace law_ws_, probe_ws_, sample_ws_;  // sample_ws_: accurate_sample
  control::FilippovSet U0_;
  double N0_ = 0;
  long steps0_ = 0, rhs0_ = 0, physical_steps0_ = 0, physical_rhs0_ = 0, stiff_steps0_ = 0,
       stiff_rhs0_ = 0, segment_steps0_ = 0, centred_steps0_ = 0, centred_rhs0_ = 0;
  // Linear phase: segments propagated (one step each) and sub-steps (counted as evaluations).
  long linear_steps_ = 0, linear_substeps_ = 0;
  int origin_events_ = 0;
  long rest_rate_steps_ = 0;  // consecutive polar steps at a rest point (stiff_rest_point)
  // The escape test of an unmatched run's exit (leaves_origin_at) and the last exit time.
  double escape_factor_ = 1.0, last_exit_ = -kInf;
  bool at_origin_ = false, physical_ = false;  // physical_: the run handed over to physical time
  // The rest points of held values (rest_point.hpp): whether the loop is autonomous between
  // jumps, the rest point found in the current held value (if any), and the steps it stood for.
  bool rest_eligible_ = false;
  RestPoint rest_;
  // rest_evaluations_: the loop's rhs evaluated by Newton (counted in rhs_evaluations).
  long rest_steps_ = 0, rest_retry_ = 0, rest_frame_retry_ = 0, rest_evaluations_ = 0;
  bool rest_polished_ = false;
  // A held value finished by BDF at its rest point (kRestStiffStability): the stability-bound
  // steps counted so far, and whether pint_ is BDF for that reason until the next jump.
  long rest_bound_steps_ = 0;
  bool rest_on_stiff_ = false;
  // The fast regime (kNoisyTransientAccuracy): whether the current held value ended at its rest
  // point, and r_hat = ||x_hat / ||x0|| ||_d at the last jump if the one before it did (else 0).
  bool rest_reached_ = false;
  double transient_size_ = 0;
  // The fast regime's transient accuracy in the requirement's norm (Run::requirement_factor):
  // the factor at the last jump's r_hat (1 outside the fast regime), ||x0|| in the plant's
  // coordinates, and U and U^{-1} with U^T U = P_T (a unit vector u is the point U^{-1} u of the
  // P_T sphere; computed at the run's first use).
  double transient_scale_ = 1, x0_norm_ = 0;
  Matrix sphere_to_P_, sphere_from_P_;
  // r_hat at the last jump of the centred phase (0 before the first; kCentredSlowLoosening).
  double jump_size_ = 0;
  // The held value of pt's and ct's hand-over before T, up to its end (kHandoverTransientAccuracy).
  bool handover_segment_ = false;
  // Polar phase: the state y = (tau, rho, theta) at sigma, and the last step's start.
  double sigma_ = 0, t_prev_ = 0, sigma_prev_ = 0, t_restart_ = 0;
  double t_physical_restart_ = -kInf;  // the physical phase's last (re)start (physical_events)
  double known_time_reached_ = -kInf;  // the last known time the polar phase stopped at
  // max_i |u_i| at sigma_prev_ (NaN after a restart: u may jump there) and whether it was rising
  // there (a peak lies in the next step or beyond; record_control_inside_step).
  double control_size_prev_ = kNaN;
  bool control_rising_ = false;
  // |d theta/d sigma| at sigma_prev_ in the fixed frame (NaN after a restart: it may jump there).
  double speed_prev_ = kNaN;
  // The point of the scan before sigma_prev_ (its sigma and max_i |u_i|; NaN: none).
  double sigma_before_ = kNaN, control_size_before_ = kNaN;
  Vector y_, y_dense_, y_accurate_, dy_, ceiling_probe_;
  // Physical phase: the state w at t.
  Vector w_, w_dense_;
  // The observer's pieces reach observed_t_; observed_break_ marks a restart since the last one.
  double observed_t_ = 0;
  bool observed_break_ = true;
  Vector xi_, xi_m_, u_, q_, x_, u_eq_, xi_o_, xi_mo_, u_probe_, exit_direction_;
  // slides_until's workspace (it is tried after every physical step of a held value).
  Vector slide_xi_, slide_q1_, slide_p_, slide_x_hat_;
  // The tail's closed form (kTailAccuracy): whether the run may use it, the rho where its record
  // starts, |gamma'|'s bound, the turn being recorded and the restarts it has seen.
  bool tail_form_ = false;
  double tail_start_rho_ = 0, tail_drift_ = 0;
  TailTurn tail_;
  long tail_restarts_ = 0;
};

Simulator::Run::Run(Simulator& sim, const Vector& x0, std::uint64_t seed, ControlObserver* observer)
    : sim_(sim),
      spec_(sim.spec_),
      c_(*sim.coordinates_),
      controller_(*sim.controller_),
      q1_(sim.q1_),
      q2_(sim.q2_),
      loop_(*sim.loop_),
      integrator_(*sim.integrator_),
      physical_loop_(*sim.physical_loop_),
      pint_(sim.physical_integrator_.get()),
      stiff_(sim.stiff_integrator_.get()),
      centred_(sim.centred_integrator_.get()),
      observer_(observer),
      x0_(x0),
      n_(c_.lambda.size()),
      m_(c_.B.cols()),
      recorder_(res_, sim.sample_times_, SampleRows{n_, m_, false},
                SampleStatistics::state_and_control, spec_.output, spec_.horizon) {
  math::require_shape(x0, n_, 1, "x0");
  math::require_finite(x0, "x0");
  prepare_signals(seed);
  const Vector xi0 = c_.Phi_inv * x0;
  N0_ = math::quadratic_norm(c_.gains.PT, xi0);
  x0_norm_ = x0.norm();
  Vector x0_measured = x0;
  if (spec_.noise.initial_offset.size() == n_) x0_measured += spec_.noise.initial_offset;
  law_ws_ = controller_.make_workspace();
  controller_.reset(c_.Phi_inv * x0_measured, law_ws_);
  // Short holds in the law's scale (kShortHoldTransients): fxt under a hold of at most
  // kOneStepMaxHold T keeps the centred polar coordinates where its held values' transients are
  // short in its own scale c = max{||x0||_P, 1}.
  if (sim.short_hold_ && centred_) {
    const Vector q_amplitude = q1_.map() * spec_.noise.signal.amplitude;
    const double c = law_ws_.normalization > 0 ? law_ws_.normalization : N0_;
    const double r_q = sim.norm_->evaluate(q_amplitude / c).value;
    if (!(r_q * spec_.design.T <= kShortHoldTransients * spec_.noise.signal.period))
      centred_ = nullptr;
  }
  probe_ws_ = law_ws_;
  U0_ = controller_.filippov_set(law_ws_);
  y_.resize(n_ + 2);
  y_dense_.resize(n_ + 2);
  y_accurate_.resize(n_ + 2);
  dy_.resize(n_ + 2);
  w_.resize(n_);
  w_dense_.resize(n_);
  for (Vector* v : {&xi_, &xi_m_, &q_, &x_, &xi_o_, &xi_mo_, &slide_xi_, &slide_q1_, &slide_p_,
                    &slide_x_hat_})
    v->resize(n_);
  u_.resize(m_);
  u_probe_.resize(m_);
  u_eq_.resize(m_);
  // Between jumps the centred loop is autonomous for a time-invariant law and held inputs.
  const auto kind = controller_.kind();
  rest_eligible_ = physical_loop_.centred() && q1_.source().piecewise_constant() &&
                   q2_.source().piecewise_constant() &&
                   (kind == control::ControllerKind::pt || kind == control::ControllerKind::ct ||
                    kind == control::ControllerKind::fxt);
}

// The run's signals, seeded from the run seed (seeds.hpp).
void Simulator::Run::prepare_signals(std::uint64_t seed) {
  q1_ = run_signal(q1_.map(), spec_.noise.signal, seed, SeedStream::noise, spec_.horizon);
  q2_ = run_signal(q2_.map(), spec_.disturbance.signal, seed, SeedStream::disturbance,
                   spec_.horizon);
}

// The ratio c / ||x0|| of the law's normalisation to the run's, for PolarIntegrator::select. A
// disturbed run without noise keeps the run's scale (ratio 1), where its graded tolerances were
// tuned, unless c / ||x0|| reaches kMatchedLawScaleRatio (q2 in range(B)) or
// kUnmatchedLawScaleRatio (otherwise); there the run's scale gives fxt steps of h_sigma ~1e-15.
double Simulator::Run::frame_scale_ratio() const {
  const double ratio = law_ws_.normalization > 0 ? law_ws_.normalization / N0_ : 1.0;
  if (q1_.is_zero() && !q2_.is_zero() &&
      ratio < (sim_.unmatched_ ? kUnmatchedLawScaleRatio : kMatchedLawScaleRatio))
    return 1.0;
  return ratio;
}

RunResult Simulator::Run::execute() {
  if (N0_ == 0.0) {
    zero_solution();
    return res_;
  }
  // Arrival is an exact event only where a Filippov sliding mode can exist: a discontinuous law
  // (U0 != {0}) and an exact measurement. The hand-over to physical time is watched where the
  // polar formulation degenerates: a law continuous at the origin, or a noisy measurement.
  const bool arrival_active = U0_.radius > 0 && q1_.is_zero();
  // The homogeneous-scale test before T for u_pt and u_ct where their hand-over's held value
  // goes to the centred polar coordinates (polar_closed_loop.hpp; "The hand-over's held value").
  loop_.set_handover(U0_.radius == 0, !q1_.is_zero(), centred_ != nullptr && rest_eligible_);
  physical_loop_.start_run(N0_, law_ws_);
  // An observed run keeps the fixed frame: the observer (the delayed simulator's ControlHistory)
  // interpolates u on each step, which needs steps short in t, not the rotating frame's; unless
  // the nominal flow turns faster than kObservedRotatingTurnRate, where the rotating frame's
  // steps are cut into pieces for it (observe_polar_step).
  // The rotating frame works in the law's own normalisation c (rotating_frame.hpp).
  integrator_.select(observer_ == nullptr ||
                         integrator_.frame_rotation_rate() > kObservedRotatingTurnRate,
                     frame_scale_ratio());
  tail_form_ = tail_eligible(arrival_active);
  if (tail_form_) {
    // |gamma'| <= ||a|| omega, and the record's start level (kTailAccuracy).
    const plant::SignalSpec& signal = spec_.disturbance.signal;
    tail_drift_ = signal.kind == plant::SignalKind::sinusoid
                      ? signal.amplitude.norm() * std::abs(signal.frequency)
                      : 0.0;
    tail_start_rho_ = -std::log(kGradedToleranceCap);
  }
  sim_.physical_integrator_->begin_run();
  integrator_.use_stiff(false);  // the frame select chose (Run::stiff_rest_point)
  rest_rate_steps_ = 0;
  steps0_ = integrator_.steps();
  rhs0_ = integrator_.rhs_evaluations();
  physical_steps0_ = pint_->steps();
  physical_rhs0_ = pint_->rhs_evaluations();
  if (stiff_) {
    stiff_steps0_ = stiff_->steps();
    stiff_rhs0_ = stiff_->rhs_evaluations();
  }
  if (centred_) {
    centred_->begin_run();
    centred_steps0_ = centred_->steps();
    centred_rhs0_ = centred_->rhs_evaluations();
  }

  // Polar initial state: rho = 0 (||x0/||x0|| ||_d = 1 since ||x0/||x0|| || = 1), theta = xi0/N0.
  const Vector xi0 = c_.Phi_inv * x0_;
  loop_.set_time(y_.data(), 0.0);
  y_[PolarClosedLoop::kRho] = 0.0;
  y_.tail(n_) = xi0 / N0_;
  loop_.start_run(N0_, arrival_active, next_known_time(0.0), law_ws_);
  Next next = Next::polar;
  // A law linear from t = 0 under a non-zero forcing (held or sinusoidal) is solved exactly from
  // the start (the linear phase): its state need not decay to the hand-over's r <= 1e-3, and
  // every held value would cost the polar phase ~20 steps.
  const bool forced = !q1_.is_zero() || !q2_.is_zero();
  // Before the first evaluation of the loop (handover_due below): the held inputs of this run's
  // first segment, not the last segment of the run before (a run depends on its own data only).
  if (held_noise(spec_)) loop_.set_segment_start(0.0);
  if (sim_.tv_dilated_ && observer_ == nullptr) {
    next = tv_phase();
  } else if (handover_due(y_.data()) || (forced && linear_due(0.0))) {
    enter_physical(xi0, 0.0);
    next = Next::physical;
  } else {
    integrator_.reset(sigma_, y_);
    ++res_.reinitializations;
  }
  while (next != Next::done) next = next == Next::polar ? polar_phase() : physical_phase();

  double r_end = 0.0;
  if (!at_origin_)
    r_end = physical_ ? std::exp(physical_loop_.log_r(w_.data()))
                : std::exp(y_[PolarClosedLoop::kRho]);
  recorder_.finish(r_end);
  res_.steps = steps_taken();
  res_.rhs_evaluations = integrator_.rhs_evaluations() - rhs0_ +
                         sim_.physical_integrator_->rhs_evaluations() - physical_rhs0_ +
                         (stiff_ ? stiff_->rhs_evaluations() - stiff_rhs0_ : 0) +
                         (centred_ ? centred_->rhs_evaluations() - centred_rhs0_ : 0) +
                         linear_substeps_ +
                         rest_evaluations_;
  return res_;
}

// x0 = 0: the zero solution, provided nothing pushes the state away.
void Simulator::Run::zero_solution() {
  if (!q2_.is_zero() || !q1_.is_zero())
    throw math::InputError(
        "x0: the zero initial state with a disturbance or noise is not supported (the "
        "homogeneous coordinates are scaled by ||x0||)");
  res_.status = RunStatus::settled;
  res_.settling_time = 0.0;
  res_.settling_time_error_bound = 0.0;
  hold_at_origin_until(spec_.horizon);
  if (observer_) observer_->arrived(0.0);
  observe_origin(spec_.horizon);
  recorder_.finish(0.0);
  std::fill(res_.epsilon_settling_times.begin(), res_.epsilon_settling_times.end(), 0.0);
}

bool Simulator::Run::must_end(double t_now) {
  const long steps = steps_taken();
  if (steps <= spec_.integrator.max_steps) return stopped(t_now);
  fail(RunStatus::solver_failure, step_limit_text(spec_.integrator.max_steps, t_now));
  return true;
}

// ---- Polar phase ----------------------------------------------------------------------------

Simulator::Run::Next Simulator::Run::polar_phase() {
  while (true) {
    const auto outcome = integrator_.step(sigma_ + 1e6);
    if (outcome == Integrator::Outcome::failure) {
      fail(RunStatus::solver_failure, failure_text(integrator_.active(), loop_.time(integrator_.y().data())));
      return Next::done;
    }
    sigma_ = integrator_.s();
    y_ = integrator_.y();
    const double t_now = loop_.time(y_.data());
    record_polar_step(t_now);
    if (must_end(t_now)) return Next::done;
    if (outcome == Integrator::Outcome::root) {
      const Next next = polar_events(t_now);
      if (next != Next::polar) return next;
    } else if (integrator_.can_use_stiff() && !integrator_.stiff_active() && stiff_rest_point()) {
      restart_polar(true);  // "Unmatched disturbances near the origin" (never with the tail form)
      continue;
    }
    if (tail_form_) {
      const Next next = follow_tail();
      if (next != Next::polar) return next;
    }
  }
}

// Whether the polar phase of an unmatched run (the fixed frame on CVODE in the run's scale:
// PolarIntegrator::can_use_stiff) has reached the moving rest point, where Adams is
// stability-bound (kRestPointRate): if so, BDF in that frame from the restart the caller makes
// on, for the rest of the run.
bool Simulator::Run::stiff_rest_point() {
  integrator_.dense(sigma_, dy_, 1);
  // For pt, ct and fxt |d rho/d sigma| small, not d rho/d sigma > -kRestPointRate: a swing
  // outwards (rho rising at ~1) is no rest point, and BDF from there cost more and was less
  // accurate (the 4x2 plant under fxt switched at t = 0.146, rho = -0.2, d rho/d sigma = +1.38:
  // 9,612 steps, 4.1e-11 of the reference; now at t = 0.557, -0.014: 8,499, 2.1e-12; the
  // ten-integrator chain under ct and q2 = 1e-4 sin 0.05 t at T = 100 reached the step limit at
  // t = 8.3 with max|u| 1e51, now the horizon in 8,078 steps). The other laws keep the test of
  // before: tv's polar phase, stiff from its growing gain, needs BDF wherever rho does not fall
  // (the fast-mode plant under tv and q2 = sin 500 t at T = 0.01: 6,380 steps with it, the
  // step limit at t = 0.0103 without).
  const double drho = dy_[PolarClosedLoop::kRho];
  const auto kind = controller_.kind();
  const bool homogeneous_law = kind == control::ControllerKind::pt ||
                               kind == control::ControllerKind::ct ||
                               kind == control::ControllerKind::fxt;
  const bool at_rest = homogeneous_law ? std::abs(drho) < kRestPointRate : drho > -kRestPointRate;
  rest_rate_steps_ = at_rest ? rest_rate_steps_ + 1 : 0;
  if (rest_rate_steps_ < kRestPointSteps) return false;
  integrator_.use_stiff(true);
  return true;
}

// Samples and observer pieces inside the last step, and the statistics at its end.
void Simulator::Run::record_polar_step(double t_now) {
  emit_polar_samples(t_now, sigma_);
  observe_polar_step(t_now, sigma_);
  loop_.evaluate(y_.data(), xi_, xi_m_, u_, law_ws_);
  x_.noalias() = c_.Phi * xi_;
  recorder_.record_state(t_now, x_);
  recorder_.record_control(u_);
  record_control_inside_step(u_.cwiseAbs().maxCoeff());
  loop_.set_control_maximum(res_.max_abs_u);  // for graded tolerances (PolarClosedLoop)
  t_prev_ = t_now;
  sigma_prev_ = sigma_;
}

// max|u| inside the last step [sigma_prev_, sigma_] (kControlAngleSpacing), on a copy of the
// run's workspace as the samples are; v_end = max_i |u_i| at its end (recorded). The turn is the
// frame's rotation rate times the step in the rotating frame (exact for the nominal flow), and
// estimated from the angular speed |d theta/d sigma| at the step's ends in the fixed frame. The
// points are scanned in order and a local maximum is refined at once, so that the running
// maximum the screens compare with is the largest found so far. A peak next to a step's end:
// the parabola through the last three points (the point before the step's start for the start)
// predicts it; where it cannot tell (the peak within a fraction of the interval of the end) the
// slope probe decides.
void Simulator::Run::record_control_inside_step(double v_end) {
  const double a = sigma_prev_, ds = sigma_ - sigma_prev_;
  double f_start = control_size_prev_;
  const bool rising_at_start = control_rising_;
  const double x_before = sigma_before_, f_before = control_size_before_;
  control_size_prev_ = v_end;
  control_rising_ = false;
  sigma_before_ = control_size_before_ = kNaN;
  if (!(ds > 0)) return;
  double turn = integrator_.rotation_rate() * ds;
  if (!integrator_.rotating() && ds <= kCeilingMaxStep) {
    ceiling_probe_ = y_;
    ceiling_probe_[PolarClosedLoop::kRho] += kCeilingRhoMargin;
    if (loop_.control_ceiling(ceiling_probe_.data()) < res_.max_abs_u) {
      speed_prev_ = kNaN;  // not computed at this end
      return;
    }
  }
  if (!integrator_.rotating()) {
    // The speed at the start is the last step's at its end (the same point, a different
    // interpolant) unless the integration restarted there: one dense output per step.
    integrator_.dense(sigma_, dy_, 1);
    const double speed_end = dy_.tail(n_).norm();
    double speed_start = speed_prev_;
    if (std::isnan(speed_start)) {
      integrator_.dense(sigma_prev_, dy_, 1);
      speed_start = dy_.tail(n_).norm();
    }
    speed_prev_ = speed_end;
    turn = ds * std::max(speed_end, speed_start);
  }
  const int k = turn > kControlAngleSpacing
                    ? static_cast<int>(std::min<double>(std::ceil(turn / kControlAngleSpacing) - 1,
                                                        kMaxControlPointsPerStep))
                    : 0;
  const double h = ds / (k + 1), turn_h = turn / (k + 1), rate = turn / ds;
  const double c = law_ws_.normalization;
  // Whether [s, sigma_] may hold a value above the running maximum: the modes' bound (rotating
  // frame), and the turn screen for a sample f within the interval's turn of it.
  auto bound_allows = [&](double s) {
    return !(c * integrator_.control_bound(s) <= res_.max_abs_u * (1 + kBoundSlack));
  };
  auto near_max = [&](double f) {
    return f >= res_.max_abs_u * (1 - kTurnScreen * turn_h * turn_h);
  };
  if (!bound_allows(a)) return;
  probe_ws_ = law_ws_;
  if (std::isnan(f_start)) {
    if (k == 0 && !near_max(v_end)) return;
    f_start = control_size_at(a);
  }
  // The scan: (x1, f1) the last point, (x0, f0) the one before it, (xm, fm) the one before that;
  // before the step's start they are the step before's (its dense output is gone: no bracket
  // reaches into it).
  double xm = kNaN, fm = kNaN, x0 = x_before, f0 = f_before, x1 = a, f1 = f_start;
  for (int j = 1; j <= k + 1; ++j) {
    const double x2 = j <= k ? a + j * h : sigma_;
    // Nothing from x0 on can exceed the running maximum: the rest of the step is done.
    if (j <= k && j >= 2 && !bound_allows(x0)) return;
    const double f2 = j <= k ? control_size_at(x2) : v_end;
    if (j == 1 && rising_at_start && f2 < f1 && near_max(f1) && bound_allows(x1)) {
      // Rising at the step's start (the step before said so) and falling towards x2: the peak is
      // in (a, x2).
      const double xv = parabola_vertex(x0, f0, a, f1, x2, f2);
      const double fv = xv > a && xv < x2 ? control_size_at(xv) : kNaN;
      if (fv > f1) {
        refine_control_peak(a, f1, xv, fv, x2, f2, rate);
      } else {
        const double xp = a + kSlopeProbe * h, fp = control_size_at(xp);
        if (fp > f1) refine_control_peak(a, f1, xp, fp, std::isnan(fv) ? x2 : xv,
                                         std::isnan(fv) ? f2 : fv, rate);
      }
    } else if (j >= 2 && f1 >= f0 && f1 >= f2 && near_max(f1) && bound_allows(x0)) {
      refine_control_peak(x0, f0, x1, f1, x2, f2, rate);
    }
    xm = x0;
    fm = f0;
    x0 = x1;
    f0 = f1;
    x1 = x2;
    f1 = f2;
  }
  // The next step's point before its start.
  sigma_before_ = x0;
  control_size_before_ = f0;
  // Rising into the step's end: the peak is inside or in the next step.
  if (!(f1 > f0) || !near_max(f1) || !bound_allows(x0)) return;
  double fv = kNaN, xv = kNaN;
  if (!std::isnan(fm) && xm < x0) {
    // The parabola through (xm, x0, sigma_) rising at the end by at least half the chord's slope
    // is rising there.
    const double chord = (f1 - f0) / (sigma_ - x0);
    const double curvature = (chord - (f0 - fm) / (x0 - xm)) / (sigma_ - xm);
    const double slope_end = chord + curvature * (sigma_ - x0);
    if (slope_end >= 0.5 * chord) {
      control_rising_ = true;
      return;
    }
    xv = parabola_vertex(xm, fm, x0, f0, sigma_, f1);
    if (xv > x0 && xv < sigma_) fv = control_size_at(xv);
    if (fv > f1) {
      refine_control_peak(x0, f0, xv, fv, sigma_, f1, rate);
      return;
    }
  }
  const double xp = sigma_ - kSlopeProbe * h, fp = control_size_at(xp);
  if (fp > f1) {
    const bool inner = fv > f0 && xv < xp;  // (xv, fv) is a closer lower end than (x0, f0)
    refine_control_peak(inner ? xv : x0, inner ? fv : f0, xp, fp, sigma_, f1, rate);
  } else {
    control_rising_ = true;
  }
}

// The abscissa of the vertex of the parabola through three points (NaN if they are collinear or
// any is NaN).
double Simulator::Run::parabola_vertex(double a, double fa, double b, double fb, double c,
                                       double fc) {
  const double p = (b - a) * (fb - fc), q = (b - c) * (fb - fa);
  const double denominator = 2 * (p - q);
  if (!(denominator != 0)) return kNaN;
  return b - ((b - a) * p - (b - c) * q) / denominator;
}

// Successive parabolic interpolation in the bracket a < b < c with f(b) >= f(a), f(c) (each vertex
// replaces the worse end), at most kControlRefinements evaluations. It stops where the parabola's
// vertex value cannot exceed the running maximum: for a function of angular frequency <= rate the
// vertex value of a bracket of w rad of turn errs by ~w^4 / 736 (a sinusoid), the margin is
// w^4 / 16; where the gain it predicts is below kRefineTolerance; and where the steps stall.
void Simulator::Run::refine_control_peak(double a, double fa, double b, double fb, double c,
                                         double fc, double rate) {
  constexpr double kRefineTolerance = 1e-12;
  const double scale = c - a;
  for (int it = 0; it < kControlRefinements; ++it) {
    const double x = parabola_vertex(a, fa, b, fb, c, fc);
    if (!(x > a && x < c) || std::abs(x - b) <= 1e-7 * scale) return;
    // The parabola's value at x (Newton form through a, b, c).
    const double d1 = (fb - fa) / (b - a), d2 = ((fc - fb) / (c - b) - d1) / (c - a);
    const double predicted = fa + (x - a) * (d1 + (x - b) * d2);
    const double w = rate * (c - a), margin = w * w * w * w / 16;
    if (predicted < res_.max_abs_u * (1 - margin) ||
        predicted - fb <= kRefineTolerance * fb)
      return;
    const double fx = control_size_at(x);
    if (fx >= fb) {
      (x < b ? c : a) = b;
      (x < b ? fc : fa) = fb;
      b = x;
      fb = fx;
    } else {
      (x < b ? a : c) = x;
      (x < b ? fa : fc) = fx;
    }
  }
}

// max_i |u_i| of the law on the dense output at sigma (recorded in max_abs_u).
double Simulator::Run::control_size_at(double sigma) {
  integrator_.dense(sigma, y_dense_, 0);
  loop_.evaluate(y_dense_.data(), xi_o_, xi_mo_, u_probe_, probe_ws_);
  recorder_.record_control(u_probe_);
  return u_probe_.cwiseAbs().maxCoeff();
}

// The events found at the end of the last step (PolarClosedLoop's root functions).
Simulator::Run::Next Simulator::Run::polar_events(double t_now) {
  ++res_.events;
  const auto events = loop_.events(integrator_.roots_found());
  for (std::size_t j = 0; j < events.epsilon.size(); ++j)
    recorder_.epsilon_crossing(j, events.epsilon[j], t_now);
  // An epsilon-crossing is an observation, not a discontinuity: no restart is needed.
  if (!events.needs_restart()) return Next::polar;
  if (events.numerical_zero) return numerical_zero(t_now);
  // The known time first: handling an arrival may move t past it (leaving the origin), and t must
  // never be snapped back afterwards.
  if (events.known_time) {
    loop_.set_time(y_.data(), loop_.stop_time());  // a known time: snap t onto it
    known_time_reached_ = loop_.stop_time();
    if (loop_.stop_time() >= spec_.horizon) {
      emit_polar_samples(spec_.horizon, sigma_);
      res_.status = RunStatus::not_settled;
      return Next::done;
    }
  }
  if (events.arrival) {
    const Next next = arrival(t_now);
    if (next != Next::polar) return next;
  }
  // A switch surface met again right after a restart is the rounding of the surface's function at
  // the restart point (e.g. u_ct's min{1,.} switch at t = 0, where r = 1 exactly): restarting again
  // would repeat it at every step of ~1e-16 (Zeno). The law is continuous across its switches,
  // so such a root is stepped through without a restart.
  const bool switch_only = events.switch_surface && !events.known_time && !events.arrival &&
                           !events.handover;
  if (switch_only && t_now - t_restart_ <= kSwitchRepeatWindow * spec_.design.T)
    return Next::polar;
  // At a jump of the held noise the hand-over test is that of the value held from there on: the
  // jump of q1 may take the root function below zero at once, and a root function that starts a
  // segment below zero is never reported (no sign change), so the polar phase would go on about
  // x = 0 while the law is singular at x_hat = 0 (the robustness study's oscillator, ct under
  // B sin 5t and noise 1e-4 held 1e-2, seed 3606054370660791508: at the jump at T the
  // homogeneous-scale test went from 0.37 to -0.38 and the run chattered at x_hat_1 ~ 0 up to
  // the step limit at t = 1.0049; tests/simulation/physical_phase_test.cpp).
  if (events.known_time && held_noise(spec_)) loop_.set_segment_start(loop_.stop_time());
  if (events.handover || handover_due(y_.data())) {
    loop_.evaluate(y_.data(), xi_, xi_m_, u_, law_ws_);
    // kHandoverTransientAccuracy (set before enter_physical's tolerances): u_fxt does not
    // depend on t, so only pt's and ct's hand-over before T.
    handover_segment_ = loop_.time(y_.data()) < spec_.design.T &&
                        (spec_.controller.kind == control::ControllerKind::ct ||
                         spec_.controller.kind == control::ControllerKind::pt);
    enter_physical(xi_, loop_.time(y_.data()), true);
    return Next::physical;
  }
  // A jump of a held input keeps the step size (the solution is smooth, only its forcing jumps);
  // switch surfaces, arrivals and exits start afresh.
  restart_polar(events.known_time && !events.arrival && !events.switch_surface);
  return Next::polar;
}

// r < 1e-150: below this xi underflows; the state is zero to every printed digit.
Simulator::Run::Next Simulator::Run::numerical_zero(double t_now) {
  std::ostringstream msg;
  msg << "numerical zero (r < " << PolarClosedLoop::kNumericalZero << ") reached at t = " << t_now
      << " by a law that is continuous at x = 0; x = 0 from then on";
  res_.message = msg.str();
  hold_at_origin_until(spec_.horizon);
  // The delayed loop's plant (delayed_simulator.cpp) takes x(t_now + tau) = y(t_now) = 0 from the
  // identity, as at an arrival (before the origin's pieces, which the plant follows at once): its
  // open-loop propagation of the history's u would otherwise keep the rounding of the
  // cancellation of terms ~max ||y|| (tv on the cart-pole at T = 1, tau = 4 T: x(6) = 11.4 ||x0||
  // where y = 0 from t = 1.00022; DelayExtremes.TimeVaryingNumericalZeroIsTheDelayedPlantsArrival).
  if (observer_) observer_->arrived(t_now);
  observe_origin(spec_.horizon);
  recorder_.all_levels_reached(t_now);
  res_.status = RunStatus::not_settled;
  at_origin_ = true;  // held, but not a finite-time arrival
  return Next::done;
}

// Arrival: extrapolate the remaining time with the rate at the event (simulator.hpp), hold the
// origin while the equivalent control exists, then leave it (or stay until the horizon).
Simulator::Run::Next Simulator::Run::arrival(double t_now) {
  const double rate = loop_.rho_rate(y_.data());  // d rho/dt = (dr/dt)/r
  const double remaining = rate < 0 ? 1.0 / -rate : 0.0;
  const double t_s = t_now + remaining;
  res_.arrival_times.push_back(t_s);
  res_.settling_time_error_bound = remaining;
  if (observer_) {
    observe_constant(t_s, u_, false);  // u(t_a) over the extrapolated remaining time
    observer_->arrived(t_s);
  }
  if (++origin_events_ > spec_.integrator.max_origin_events) {
    fail(RunStatus::event_limit, "more than integrator.max_origin_events arrivals and exits");
    return Next::done;
  }
  if (sim_.unmatched_) {
    const double pull_time = kExitLevel * spec_.integrator.arrival_threshold * spec_.design.T;
    escape_factor_ = t_s - last_exit_ <= kQuickReturn * pull_time ? escape_factor_ / kEscapeShrink
                                                                   : 1.0;
  }
  const double t_e = exit_time_from_origin(t_s);
  last_exit_ = t_e;
  sample_arrival(t_s);
  hold_at_origin_until(std::min(t_e, spec_.horizon));
  observe_origin(std::min(t_e, spec_.horizon));
  if (t_e >= spec_.horizon) {
    res_.status = RunStatus::settled;
    res_.settling_time = t_s;
    at_origin_ = true;
    return Next::done;
  }
  res_.exit_times.push_back(t_e);
  ++origin_events_;
  leave_origin(t_e);
  hold_at_origin_until(loop_.time(y_.data()));
  if (observer_) {  // the explicit exit step, x' = B u* + q2(t_e)
    equivalent_control(t_e, u_eq_);
    observe_constant(loop_.time(y_.data()), U0_.closest_point(u_eq_), true);
  }
  t_prev_ = loop_.time(y_.data());
  return Next::polar;
}

void Simulator::Run::restart_polar(bool keep_step) {
  // The run's time is t_k exactly at a known time it was snapped onto (polar_events), whatever
  // tau T rounds to: tau = t_k / T, and tau T may fall an ulp below t_k (T = 100: 0.29 * 100 =
  // 28.999999999999996), where the next known time would be t_k again, a stop root already at
  // zero that CVODE never reports (the stiff plant under noise at T = 100 ran on past its horizon
  // 200 to the step limit at t = 19,512), and the held inputs of the segment those of before t_k.
  const double t = std::max(loop_.time(y_.data()), known_time_reached_);
  loop_.set_stop_time(next_known_time(t));
  if (held_noise(spec_)) loop_.set_segment_start(t);
  normalise(y_);
  integrator_.reset(sigma_, y_, keep_step ? integrator_.last_step() : 0.0);
  t_restart_ = loop_.time(y_.data());
  ++res_.reinitializations;
  observed_break_ = true;
  t_prev_ = loop_.time(y_.data());
  sigma_prev_ = sigma_;
  control_size_prev_ = kNaN;
  control_rising_ = false;
  speed_prev_ = kNaN;
  sigma_before_ = control_size_before_ = kNaN;
}

// Re-project theta onto the unit sphere without moving x: theta = d(s) theta', rho' = rho + s.
void Simulator::Run::normalise(Vector& state) {
  const Vector theta = state.tail(n_);
  const auto nr = sim_.norm_->evaluate(theta, 0.0);
  if (!nr.converged || !(nr.value > 0)) return;
  Vector theta_unit(n_);
  sim_.norm_->projection(theta, theta_unit, nr.log_value);
  state[PolarClosedLoop::kRho] += nr.log_value;
  state.tail(n_) = theta_unit;
}

// sigma_k with t(sigma_k) = t_k inside the last step (t_prev, t_now]: Newton's method on the
// dense output (t is monotone in sigma). Leaves y(sigma_k) in y_dense_. The samples take
// dt/dsigma from the interpolant's derivative; the observer's nodes (`rate_from_state`, 9 per
// step) from the state, dt/dsigma = T e^rho, which saves one CVodeGetDky per iteration, where
// that holds (PolarIntegrator::run_coordinates). In the fixed frame in the law's scale (fxt with
// c != ||x0||) T e^rho of the converted state is not dt/dsigma (the chain at T = 100: 3.6e10
// against 9.3): Newton stalled at its linear first guess, u went into the delayed simulator's
// history up to 6e-8 off in t, and the plant's x left y(t - tau) by 3e-3 max ||y||.
double Simulator::Run::sigma_at(double tk, double t_now, double sigma_now, bool rate_from_state) {
  double sk = (t_now > t_prev_)
                  ? sigma_prev_ + (sigma_now - sigma_prev_) * (tk - t_prev_) / (t_now - t_prev_)
                  : sigma_now;
  bool at_sk = false;
  for (int it = 0; it < 30; ++it) {
    integrator_.dense(sk, y_dense_, 0);
    at_sk = true;
    const double err = loop_.time(y_dense_.data()) - tk;
    if (std::abs(err) <= 4e-16 * std::max(1.0, std::abs(tk))) break;
    double rate;
    if (rate_from_state) {
      rate = spec_.design.T * std::exp(y_dense_[PolarClosedLoop::kRho]);
    } else {
      integrator_.dense(sk, dy_, 1);
      rate = loop_.time_rate(dy_.data());
    }
    const double next = sk - err / rate;
    sk = std::clamp(next, std::min(sigma_prev_, sigma_now), std::max(sigma_prev_, sigma_now));
    at_sk = false;
  }
  if (!at_sk || !rate_from_state) integrator_.dense(sk, y_dense_, 0);
  return sk;
}

// Samples in (t_prev, t_now] from the dense output of the last step, with the law evaluated on a
// copy of the run's workspace: samples must not perturb the run (a run with samples is bitwise
// the run without; ptsim replay relies on it).
void Simulator::Run::emit_polar_samples(double t_now, double sigma_now) {
  probe_ws_ = law_ws_;
  while (recorder_.sample_due(t_now)) {
    const double tk = recorder_.next_sample_time();
    accurate_sample(sigma_at(tk, t_now, sigma_now, false), tk);
    loop_.evaluate(y_dense_.data(), xi_, xi_m_, u_, probe_ws_);
    recorder_.emit(c_.Phi * xi_, c_.Phi * xi_m_, u_, std::exp(y_dense_[PolarClosedLoop::kRho]));
  }
}

// y_dense_ at the sample sigma_k (t_k = t(sigma_k) on the interpolant) replaced by the state
// there at the integration's accuracy where the method's interpolant is coarser
// (Integrator::accurate_state: DOP853 in the noisy fixed frame, kPolarLooseningDop853), moved
// to t_k to first order along the flow (the second solve's t(sigma_k) - t_k is the interpolant's
// error in t, whose square is far below rounding). The second solve evaluates the law on the
// run's workspace: restored after it (a run with samples is bitwise the run without).
void Simulator::Run::accurate_sample(double sk, double tk) {
  sample_ws_ = law_ws_;
  if (!integrator_.accurate_state(sk, y_accurate_)) {
    law_ws_ = sample_ws_;
    return;
  }
  const bool flow = loop_.rhs(sk, y_accurate_.data(), dy_.data()) == 0;
  law_ws_ = sample_ws_;
  y_dense_ = y_accurate_;
  const double rate = loop_.time_rate(dy_.data());
  if (flow && rate > 0) y_dense_ += ((tk - loop_.time(y_accurate_.data())) / rate) * dy_;
}

// ---- The tail of matched-disturbance runs (kTailAccuracy) -------------------------------------

// Graded runs (no noise, no observer, the fixed frame) of ct and fxt, which arrive at the origin,
// under a matched disturbance of degree 0 (G_d B = B) with a known bound of gamma'.
bool Simulator::Run::tail_eligible(bool arrival_active) const {
  const auto kind = controller_.kind();
  if (!spec_.integrator.tail_closed_form || !loop_.graded_tolerances() || !arrival_active ||
      observer_ || integrator_.rotating() ||
      !q1_.is_zero() || !spec_.disturbance.matched ||
      (kind != control::ControllerKind::ct && kind != control::ControllerKind::fxt))
    return false;
  if (q2_.map().rows() != c_.B.rows() || q2_.map().cols() != c_.B.cols() ||
      (q2_.map() - c_.B).cwiseAbs().maxCoeff() != 0.0)
    return false;
  if ((c_.lambda.asDiagonal() * c_.B - c_.B).cwiseAbs().maxCoeff() > 1e-14 * c_.B.norm())
    return false;
  const plant::SignalSpec& signal = spec_.disturbance.signal;
  return signal.kind == plant::SignalKind::constant || signal.kind == plant::SignalKind::sinusoid;
}

// After every polar step of an eligible run: records the turn from the start level on, and at its
// return either jumps (jump_tail) or starts a new record there.
Simulator::Run::Next Simulator::Run::follow_tail() {
  if (res_.reinitializations != tail_restarts_) {  // a restart: the record's history is gone
    tail_.clear();
    tail_restarts_ = res_.reinitializations;
    return Next::polar;
  }
  if (!tail_.recording()) {
    if (y_[PolarClosedLoop::kRho] <= tail_start_rho_) {
      integrator_.dense(sigma_, dy_, 1);
      tail_.start(sigma_, y_, dy_);
    }
    return Next::polar;
  }
  integrator_.dense(sigma_, dy_, 1);
  if (!tail_.returned(y_)) {
    tail_.add(sigma_, y_, dy_);
    return Next::polar;
  }
  // The return inside the last step: the section's root on its dense output (Illinois'
  // regula falsi: the section is smooth there, a few evaluations instead of bisection's ~50).
  double a = tail_.last_sigma(), b = sigma_;
  double fa = tail_.section(tail_.last_state()), fb = tail_.section(y_);
  int side = 0;
  for (int it = 0; it < 60 && b - a > 4e-16 * std::abs(b) && fb != 0; ++it) {
    const double m = b - fb * (b - a) / (fb - fa);
    integrator_.dense(m, y_dense_, 0);
    const double fm = tail_.section(y_dense_);
    if (std::abs(fm) <= 1e-15) {
      b = m;
      break;
    }
    if (fm < 0) {
      a = m;
      fa = fm;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = m;
      fb = fm;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  integrator_.dense(b, y_dense_, 0);
  Vector dy_return(n_ + 2);
  integrator_.dense(b, dy_return, 1);
  tail_.close(b, y_dense_, dy_return);
  if (tail_usable()) return jump_tail();
  tail_.start(sigma_, y_, dy_);
  return Next::polar;
}

// The closed turn's checks (kTailAccuracy): a drop, the orbit closed, gamma's drift over the
// rest of the run, max|u|, the arrival before the stop time within kMaxTailTurns.
bool Simulator::Run::tail_usable() const {
  const double D = tail_.drop(), T = spec_.design.T;
  if (!(D > 0) || !(tail_.tau_gain() > 0)) return false;
  const double q = std::exp(-D);
  const double remaining = T * tail_.tau_gain() / (1.0 - q);
  const double rho0 = tail_.start_state()[PolarClosedLoop::kRho];
  const double log_arrival = std::log(spec_.integrator.arrival_threshold);
  const double turns = (tail_.max_rho() - log_arrival) / D + 2;
  if (!(turns < kMaxTailTurns)) return false;
  // rho's error per jumped turn: gamma's relative drift over the rest of the run acting over a
  // period, and the orbit's closure. Turn j >= 1 carries j of them at the weight q^j: t_s moves
  // by ~that times R q / (1 - q)^2, x by ~that times ||x0|| e^{rho0 - D} / (1 - q).
  const double per_turn = tail_drift_ * remaining / N0_ * tail_.period() + tail_.closure();
  const double jumped = remaining * q;  // the time after the recorded turn
  if (!(per_turn * (jumped / T + std::exp(rho0 - D)) / (1.0 - q) <=
        kTailAccuracy * spec_.integrator.rtol))
    return false;
  if (!(loop_.time(tail_.start_state().data()) + remaining < loop_.stop_time())) return false;
  // max|u| after the turn: the law's ceiling over the sphere at the turn's highest rho lowered
  // by D is below the run's max|u|, so no later turn changes it.
  Vector y = tail_.start_state();
  y[PolarClosedLoop::kRho] = tail_.max_rho() - D;
  return tail_.max_rho() < -1.0 && loop_.control_ceiling(y.data()) < res_.max_abs_u;
}

// The turns after the record in closed form, from where the integration stands (in the record's
// first repetition) to the arrival: epsilon crossings and samples on the way, then the arrival.
Simulator::Run::Next Simulator::Run::jump_tail() {
  constexpr int kRho = PolarClosedLoop::kRho, kTau = PolarClosedLoop::kTau;
  const double T = spec_.design.T, period = tail_.period();
  const double log_arrival = std::log(spec_.integrator.arrival_threshold);
  std::vector<double> log_eps;
  for (double e : spec_.output.epsilons) log_eps.push_back(std::log(e));
  Vector ya(n_ + 2), yb(n_ + 2), ym(n_ + 2);
  // s in [sa, sb] of turn i, interval k where f(state) changes sign: bisection.
  auto locate = [&](int i, int k, double sa, double sb, auto&& f) {
    tail_.state(i, k, sa, ym);
    const bool fa = f(ym) > 0;
    for (int it = 0; it < 60 && sb - sa > 4e-16 * (1.0 + std::abs(sb)); ++it) {
      const double m = 0.5 * (sa + sb);
      tail_.state(i, k, m, ym);
      ((f(ym) > 0) == fa ? sa : sb) = m;
    }
    tail_.state(i, k, sb, ym);
    return sb;
  };
  const double s_begin = sigma_ - (tail_.start_sigma() + period);
  for (int i = 1; i < kMaxTailTurns; ++i) {
    for (int k = 0; k < tail_.intervals(); ++k) {
      double sa = tail_.offset(k), sb = tail_.offset(k + 1);
      if (i == 1) {
        if (sb <= s_begin) continue;
        sa = std::max(sa, s_begin);
      }
      tail_.state(i, k, sa, ya);
      tail_.state(i, k, sb, yb);
      const bool arrive = ya[kRho] > log_arrival && yb[kRho] <= log_arrival;
      if (arrive) {
        sb = locate(i, k, sa, sb, [&](const Vector& y) { return y[kRho] - log_arrival; });
        yb = ym;
      }
      for (std::size_t j = 0; j < log_eps.size(); ++j) {
        const double ga = ya[kRho] - log_eps[j], gb = yb[kRho] - log_eps[j];
        const int direction = ga > 0 && gb <= 0 ? -1 : ga <= 0 && gb > 0 ? 1 : 0;
        if (direction == 0) continue;
        locate(i, k, sa, sb, [&](const Vector& y) { return y[kRho] - log_eps[j]; });
        recorder_.epsilon_crossing(j, direction, T * ym[kTau]);
      }
      const double t_b = T * yb[kTau];
      probe_ws_ = law_ws_;
      while (recorder_.sample_due(t_b)) {
        const double tk = recorder_.next_sample_time();
        locate(i, k, sa, sb, [&](const Vector& y) { return T * y[kTau] - tk; });
        loop_.evaluate(ym.data(), xi_, xi_m_, u_, probe_ws_);
        recorder_.emit(c_.Phi * xi_, c_.Phi * xi_m_, u_, std::exp(ym[kRho]));
      }
      for (Eigen::Index r = 0; r < n_; ++r)
        xi_[r] = N0_ * std::exp(c_.lambda[r] * yb[kRho]) * yb[2 + r];
      x_.noalias() = c_.Phi * xi_;
      recorder_.record_state(t_b, x_);
      if (!arrive) continue;
      y_ = yb;
      sigma_ = tail_.start_sigma() + i * period + sb;
      const double t_now = loop_.time(y_.data());
      t_prev_ = t_now;
      sigma_prev_ = sigma_;
      tail_.clear();
      ++res_.events;
      return arrival(t_now);
    }
  }
  // Not reached (tail_usable bounds the turns to the arrival).
  fail(RunStatus::solver_failure, "the tail's closed form did not reach the arrival");
  return Next::done;
}

// The last step as a smooth piece of u for the observer: u(t) = u_ct(x(sigma(t))) on the dense
// output (ControlHistory interpolates it at Chebyshev nodes in t).
void Simulator::Run::observe_polar_step(double t_now, double sigma_now) {
  if (!observer_ || !(t_now > observed_t_)) return;
  probe_ws_ = law_ws_;
  const bool rate_from_state = integrator_.run_coordinates();
  auto u_at = [&](double t, Eigen::Ref<Vector> out) {
    sigma_at(t, t_now, sigma_now, rate_from_state);
    loop_.evaluate(y_dense_.data(), xi_o_, xi_mo_, out, probe_ws_);
  };
  // In the rotating frame (kObservedRotatingTurnRate) pieces of at most kObservedTurnAngle of
  // the fastest turn, their ends in t from the dense output.
  const double rate = integrator_.rotation_rate();
  const int pieces =
      rate > 0 ? static_cast<int>(std::ceil((sigma_now - sigma_prev_) * rate / kObservedTurnAngle))
               : 1;
  for (int k = 1; k <= pieces; ++k) {
    double t_k = t_now;
    if (k < pieces) {
      integrator_.dense(sigma_prev_ + (sigma_now - sigma_prev_) * k / pieces, y_dense_, 0);
      t_k = loop_.time(y_dense_.data());
      if (!(t_k > observed_t_ && t_k < t_now)) continue;
    }
    observer_->smooth(observed_t_, t_k, observed_break_, FunctionSource<decltype(u_at)>(u_at));
    observed_t_ = t_k;
    observed_break_ = false;
  }
}

// ---- The origin ----------------------------------------------------------------------------

// The equivalent control at the origin: B u_eq = -q2(t) (least squares if q2 is not matched),
// and whether it lies in U0 (margin >= 0; q2 outside range(B) is never feasible).
double Simulator::Run::equivalent_control(double t, Vector& u_eq) {
  q2_.value(t, q_);
  u_eq = -(sim_.B_pinv_ * q_);
  const double unmatched = (c_.B * u_eq + q_).norm();
  if (unmatched > 1e-12 * std::max(1.0, q_.norm())) return -kInf;
  return U0_.margin(u_eq);
}

bool Simulator::Run::q2_constant() const {
  const auto& src = q2_.source().spec();
  return q2_.is_zero() || src.kind == plant::SignalKind::constant ||
         (src.kind == plant::SignalKind::sinusoid && src.frequency == 0.0);
}

// The grid on which U0 membership of a sinusoid's equivalent control is checked: 64 points per
// period (a margin that changes sign between two of them is found by the bisection of the
// first sign change), and at most horizon/1000.
double Simulator::Run::sinusoid_check_step() const {
  constexpr double kPointsPerPeriod = 64.0, kPointsPerHorizon = 1000.0;
  const double omega = std::abs(q2_.source().spec().frequency);
  return std::min(2.0 * math::kPi / omega / kPointsPerPeriod, spec_.horizon / kPointsPerHorizon);
}

// At the origin from t_s: x = 0 is held while the equivalent control lies in U0; the exit time
// (>= horizon: stays until the horizon).
double Simulator::Run::exit_time_from_origin(double t_s) {
  if (leaves_origin_at(t_s)) return t_s;
  if (q2_constant()) return kInf;  // a constant push that does not leave now never will
  if (q2_.source().spec().kind == plant::SignalKind::random) {  // constant between jumps
    for (double b = q2_.next_breakpoint(t_s); b < spec_.horizon; b = q2_.next_breakpoint(b))
      if (leaves_origin_at(b)) return b;
    return kInf;
  }
  const double h = sinusoid_check_step();
  double a = t_s;
  for (long k = 1;; ++k) {
    double b = t_s + static_cast<double>(k) * h;
    if (a >= spec_.horizon) return kInf;
    if (leaves_origin_at(b)) {
      for (int it = 0; it < 200 && b - a > 1e-15 * std::max(1.0, b); ++it) {
        const double mid = 0.5 * (a + b);
        (leaves_origin_at(mid) ? b : a) = mid;
      }
      return b;
    }
    a = b;
  }
}

// Samples with t_k <= t_end at the origin (x = 0, u = u_eq).
void Simulator::Run::hold_at_origin_until(double t_end) {
  const Vector zero = Vector::Zero(n_);
  while (recorder_.sample_due(t_end)) {
    equivalent_control(recorder_.next_sample_time(), u_eq_);
    recorder_.emit(zero, zero, u_eq_, 0.0);
  }
  recorder_.record_zero_state(t_end);
}

// With output.sampling log_to_T the arrival instant itself is a sample (output_grid.hpp):
// x = 0 exactly at t = t_s, u = u_eq(t_s), after the grid's samples before it.
void Simulator::Run::sample_arrival(double t_s) {
  if (spec_.output.sampling != OutputSampling::log_to_T || !(t_s <= spec_.horizon)) return;
  hold_at_origin_until(t_s);
  equivalent_control(t_s, u_eq_);
  const Vector zero = Vector::Zero(n_);
  recorder_.emit_off_grid(t_s, zero, zero, u_eq_, 0.0);
}

// The explicit step delta of the exit at t_e (x' = v = B u* + q2(t_e), u* the point of U0
// closest to u_eq) that brings r to kExitLevel eps_a: ||delta v / N0||_d = kExitLevel eps_a,
// by bisection in ln delta (the norm is increasing in delta); v is left in exit_direction_.
double Simulator::Run::exit_step(double t_e) {
  equivalent_control(t_e, u_eq_);
  q2_.value(t_e, q_);
  exit_direction_ = c_.B * U0_.closest_point(u_eq_) + q_;
  if (exit_direction_.norm() == 0.0) exit_direction_ = c_.B.col(0);
  const double log_r_exit = std::log(kExitLevel * spec_.integrator.arrival_threshold);
  double lo = -700.0, hi = 50.0;  // bracket of ln delta
  for (int it = 0; it < 200 && hi - lo > 1e-13; ++it) {
    const double mid = 0.5 * (lo + hi);
    const Vector z = std::exp(mid) * exit_direction_ / N0_;
    (sim_.norm_->evaluate(z).log_value < log_r_exit ? lo : hi) = mid;
  }
  return std::exp(hi);
}

// Whether the run leaves the origin at t: no equivalent control exists, and under an unmatched
// q2 the Filippov push also escapes the law's pull ("Unmatched disturbances near the origin":
// the exit step reaches kExitLevel eps_a within escape_factor_ times the time ~kExitLevel eps_a T
// in which the law brings such a state back; escape_factor_ falls by kEscapeShrink at every
// arrival within kQuickReturn such times of the last exit: the law's pull there was stronger).
bool Simulator::Run::leaves_origin_at(double t) {
  if (!(equivalent_control(t, u_eq_) < 0)) return false;
  return !sim_.unmatched_ || exit_step(t) <= escape_factor_ * kExitLevel *
                                                spec_.integrator.arrival_threshold * spec_.design.T;
}

// Leaves the origin at t_e with x' = B u* + q2(t_e): the polar state after the explicit step
// delta that brings r to kExitLevel eps_a.
void Simulator::Run::leave_origin(double t_e) {
  const double delta = exit_step(t_e);
  const Vector z = delta * exit_direction_ / N0_;
  Vector theta(n_);
  const auto nr = sim_.norm_->projection(z, theta);
  loop_.set_time(y_.data(), t_e + delta);
  y_[PolarClosedLoop::kRho] = nr.log_value;
  y_.tail(n_) = theta;
}

// ---- Physical phase -------------------------------------------------------------------------

// The floor of the scale S of w = (xi - c) / S for a segment from t (physical_closed_loop.hpp).
// Centred on x = 0 (no noise): the forcing's own scale T ||q2(t)|| (what a held input can push
// the state to within ~T). Without it, a state that decayed far below the forcing (tv after its
// freeze) would see the next held value as a jump of w by many decades, which no step size can
// follow. Centred on x_hat = 0 (noise): a jump of q1 moves the centre, not w, so no forcing
// floor is needed (one would cap the relative accuracy of x_hat at its rest point far below the
// noise); kRescaleFloor ||x0|| only keeps S > 0.
double Simulator::Run::segment_floor(double t) {
  if (physical_loop_.centred()) return PhysicalClosedLoop::kRescaleFloor * N0_;
  double forcing = 0.0;
  if (!q2_.is_zero()) {
    q2_.value(t, q_);
    forcing += spec_.design.T * q_.norm();
  }
  return forcing > 0 ? forcing : std::numeric_limits<double>::min();
}

// Hand-over at t with the state xi (continuous in x, exact in t).
void Simulator::Run::enter_physical(const Eigen::Ref<const Vector>& xi, double t, bool from_polar) {
  w_ = physical_loop_.start_segment(t, xi, segment_floor(t));
  // "The hand-over's held value" (after kCentredSlowLoosening): from the polar phase in the
  // centred polar coordinates, its tolerance bounded by the transient rule at the hand-over's
  // r_hat as a jump's is (kCentredSlowLoosening).
  const bool centred_handover = from_polar && centred_ && rest_eligible_ &&
                                spec_.integrator.centred_every_held_value &&
                                spec_.integrator.centred_polar_dop853;
  if ((handover_segment_ || centred_handover) && physical_loop_.centred())
    jump_size_ = sim_.norm_->evaluate((physical_loop_.scale() / N0_) * w_).value;
  if (centred_handover) pint_ = centred_;
  physical_ = true;
  reset_physical(t, 0.0);
  segment_steps0_ = pint_->steps();
  ++res_.reinitializations;
  observed_break_ = true;
  t_prev_ = t;
}

Simulator::Run::Next Simulator::Run::physical_phase() {
  while (true) {
    if (linear_due(pint_->s())) return linear_phase(pint_->s());
    const double t_stop = next_known_time(pint_->s());
    const auto outcome = pint_->step(t_stop);
    if (outcome == Integrator::Outcome::failure) {
      fail(RunStatus::solver_failure, failure_text(*pint_, pint_->s()));
      return Next::done;
    }
    double t_now = pint_->s();
    w_ = pint_->y();
    emit_physical_samples(t_now);
    observe_physical_step(t_now);
    physical_loop_.evaluate(t_now, w_.data(), xi_, xi_m_, u_, law_ws_);
    x_.noalias() = c_.Phi * xi_;
    record_state_inside_step(t_now);
    recorder_.record_state(t_now, x_);
    recorder_.record_control(u_);
    t_prev_ = t_now;
    if (must_end(t_now)) return Next::done;
    if (outcome == Integrator::Outcome::root) {
      const Next next = physical_events(t_now);
      if (next != Next::physical) return next;
    }
    if (outcome == Integrator::Outcome::step && rest_eligible_ && t_now < t_stop &&
        (slides_until(t_now, t_stop) || rest_until(t_now, t_stop)))
      t_now = t_stop;
    if (t_now >= t_stop) {  // a known time: a jump of q1 or q2, or the horizon
      if (t_stop >= spec_.horizon) {
        res_.status = RunStatus::not_settled;
        return Next::done;
      }
      restart_physical(t_now, true);
      segment_steps0_ = pint_->steps();
      for (int taken; sim_.ct_linear_ && (taken = linear_region(t_now)) != 0;) {
        if (taken == 2) return Next::done;
        restart_physical(t_now, true);
        segment_steps0_ = pint_->steps();
      }
    } else if (stiff_ && pint_ != stiff_ && !rest_eligible_ &&
               pint_->steps() - segment_steps0_ > kStiffSegmentSteps) {
      switch_to_stiff(t_now);
    }
  }
}

// The rest point of the held value (rest_point.hpp): once the state w at t_now is certified to
// be within the run's tolerance of a stable rest point w*, the solution is w* to that tolerance
// until the jump at t_stop, and to rounding at t_stop: the run advances there in one step.
// Earlier, from where the linearised solution about w* is the solution to the run's tolerance
// (RestPoint::linearisation_error(d) <= tol, the phase's tolerance: d ~ 1e-6 at 1e-12, ~1e-4 at
// the noisy runs' cap), the run takes that solution to t_stop in one step instead (samples and the
// observer's pieces on it), skipping the last e-foldings of the spiral into the focus.
// Newton is tried where the last step changed w by <= kRestGate of itself (near a rest point;
// the transient's steps change it by ~1e-2), and its rest point is kept for the held value, so
// that later steps only compare their distance to it.
bool Simulator::Run::rest_until(double t_now, double t_stop) {
  constexpr long kRetrySteps = 10;  // steps before Newton is tried again after a failure
  // The phase's tolerance relative to w (rtol, or looser under noise: reset_physical), and the
  // distance sqrt(tol) where the linearised solution's error ~d^2 reaches it (1e-6 at rtol
  // 1e-12): Newton is tried, and polished, from there on. In the fast regime (simulator.cpp, "The
  // fast regime") the linearised solution's error counts in absolute terms, like the transient's:
  // its bound times ||x_hat|| (~1e-7 ||x0|| there) within the transient's accuracy a ||x0|| (a =
  // kNoisyTransientAccuracy rtol), at most kRestToleranceMax relative. It is the trajectory's
  // until the jump, where the state is within ~e^{-alpha D} of its distance d from the rest point
  // (D the rest of the held value, rest_point.hpp): not always rounding (measured up to 3.7e-4),
  // so a part of it reaches the next held value, whose own transient contracts it (measured
  // 2e-10 sup ||x|| there).
  double tol = physical_tolerance();
  if (transient_size_ > 0)
    tol = std::clamp(transient_scale_ * kNoisyTransientAccuracy * spec_.integrator.rtol * N0_ /
                         (physical_loop_.scale() * w_.norm()),
                     tol,
                     std::max(tol, kRestToleranceMax));
  const double kRestGate = std::sqrt(tol), kRestPolish = kRestGate;
  auto* const centred =
      pint_ == centred_ && centred_ ? static_cast<CentredPolarIntegrator*>(centred_) : nullptr;
  if (rest_.w.size() == 0) {
    // Not in the first kRetrySteps steps of a held value either: there the state is still
    // leaving the jump (the first step passed the gate below only by being short, and Newton
    // failed there in every held value of ct under noise 1e-6 held 1e-2, 10 evaluations each).
    if (pint_->steps() < std::max(rest_retry_, segment_steps0_ + kRetrySteps)) return false;
    pint_->dense(t_now, w_dense_, 1);
    // The frame's looser gate has its own retries: its failures do not delay the attempts at
    // kRestGate (which cost the paper's oscillator 1 % more steps).
    const double change = w_dense_.norm() * pint_->last_step();
    const bool near = change <= kRestGate * w_.norm();
    if (!near && !(centred && change <= kRestFrameGate * w_.norm() &&
                   pint_->steps() >= rest_frame_retry_))
      return false;
    Vector scale(n_);
    physical_loop_.component_scales(w_, scale);
    RestPoint rest = find_rest_point(physical_loop_, t_now, w_, scale, tol);
    rest_evaluations_ += rest.evaluations;
    if (rest.w.size() == 0 || !(rest.decay_rate > 0)) {
      (near ? rest_retry_ : rest_frame_retry_) = pint_->steps() + kRetrySteps;
      return false;
    }
    rest_ = std::move(rest);
  }
  double distance = rest_.distance_from(w_);
  if (centred && !centred->in_rest_frame() && distance <= kRestFrameDistance)
    centred->enter_rest_frame(rest_.w);
  if (distance <= kRestPolish && !rest_polished_) {
    // Newton's rest point from the gate's state is polished once, with the component scales of
    // a state within kRestPolish of it, so that its own error stays below the tolerance. From
    // the rest point itself Newton needs one iteration (9 evaluations of the loop); from that
    // state it took 4 (24).
    rest_polished_ = true;
    Vector scale(n_);
    physical_loop_.component_scales(w_, scale);
    RestPoint rest = find_rest_point(physical_loop_, t_now, rest_.w, scale, tol);
    rest_evaluations_ += rest.evaluations;
    if (rest.w.size() == 0 || !(rest.decay_rate > 0)) return false;
    rest_ = std::move(rest);
    distance = rest_.distance_from(w_);
  }
  if (!rest_polished_ || !(rest_.linearisation_error(distance) * rest_plain_norm_factor() <= tol)) {
    // kRestStiffStability: at a polished rest point that the linearised solution's bound cannot
    // take over, a one-step method stepping at its stability limit goes to BDF for the rest of
    // the held value.
    // (Not in the rest point's frame: its steps are not set by the focus's stability.)
    if (rest_polished_ && stiff_ && pint_ != stiff_ && !(centred && centred->in_rest_frame()) &&
        rest_.mu.cwiseAbs().maxCoeff() * pint_->last_step() >= kRestStiffStability &&
        ++rest_bound_steps_ >= kRestStiffSteps) {
      switch_to_stiff(t_now);
      rest_on_stiff_ = true;
    }
    return false;
  }
  rest_linear_from(t_now, t_stop);
  rest_reached_ = true;
  return true;
}

// The sliding point of a held value (tools/plant_audit.py --random-plants: fully actuated plants,
// m = n). Between jumps x_hat obeys x_hat' = A x_hat + B u(x_hat) + p with the held p = q2 - A q1;
// where p = -B u_eq is matched and u_eq lies inside U0 (with m = n inputs every p is matched, and
// a small noise's u_eq is inside), x_hat = 0 is a Filippov sliding point: the discontinuous law
// brings x_hat there in finite time (~||x_hat / c||_d T) and holds it, x = -q1, u = u_eq, until
// the jump. No rest point of the smooth field exists there, and the integrator chattered across
// x_hat = 0 to the step limit (the oscillator with B = I under noise 1e-6 ||x0|| held 1e-2 T:
// 200,000 steps at t = 0.999999). Once the state reaches kSlideDistance rtol ||x0|| of x_hat = 0
// (the run's own absolute accuracy) with the field pointing inwards, it is held there until
// t_stop in one step, as at a rest point (rest_until).
bool Simulator::Run::slides_until(double t_now, double t_stop) {
  constexpr double kSlideDistance = 1.0;
  if (!(U0_.radius > 0)) return false;
  Vector &xi = slide_xi_, &q1 = slide_q1_, &p = slide_p_, &x_hat = slide_x_hat_;
  physical_loop_.state(w_, xi);
  q1_.value(t_now, q1);
  xi += q1;  // x_hat in xi's coordinates
  x_hat.noalias() = c_.Phi * xi;
  if (!(x_hat.norm() <= kSlideDistance * spec_.integrator.rtol * x0_.norm())) return false;
  p.noalias() = -(c_.A * q1);
  if (!q2_.is_zero()) {
    q2_.value(t_now, q_);
    p += q_;
  }
  u_eq_.noalias() = -(sim_.B_pinv_ * p);
  if ((c_.B * u_eq_ + p).norm() > 1e-12 * std::max(1.0, p.norm())) return false;
  if (!(U0_.margin(u_eq_) > 0)) return false;
  // The field at the state points towards x_hat = 0 (the held value's last steps converged):
  // (xi + q1) . (A (xi + q1) + B u + p) < 0, x_hat's field formed in slide_x_hat_.
  physical_loop_.evaluate(t_now, w_.data(), xi_, xi_m_, u_, law_ws_);
  xi = xi_ + q1;
  x_hat.noalias() = c_.A * xi;
  x_hat.noalias() += c_.B * u_;
  x_hat += p;
  if (!(xi.dot(x_hat) < 0)) return false;
  // Held at x_hat = 0: x = -q1 (in xi), x_measured = 0, u = u_eq until t_stop.
  ++rest_steps_;
  xi = -q1;
  const Vector x = c_.Phi * xi, zero = Vector::Zero(n_);
  const double r = sim_.norm_->evaluate(xi / N0_).value;
  while (recorder_.sample_due(t_stop)) recorder_.emit(x, zero, u_eq_, r);
  w_.setZero();  // S w = x_hat for a held q1 (the centre is -q1 of the segment)
  observe_constant(t_stop, u_eq_, false);
  x_ = x;
  u_ = u_eq_;
  recorder_.record_state(t_stop, x_);
  recorder_.record_control(u_);
  t_prev_ = t_stop;
  rest_reached_ = true;
  return true;
}

// The factor on the linearised solution's bound in rest_until (kRestPlainNormSlack): in the fast
// regime the plain-norm factor ||D|| ||D^-1 w*|| / ||w*|| of the rest point rest_ over the slack,
// at least 1; elsewhere, and where the requirement's factor is above 1 (T far from 1), 1 (the
// bound as before).
double Simulator::Run::rest_plain_norm_factor() const {
  if (!(transient_size_ > 0) || rest_.w.size() == 0 || transient_scale_ > 1.0) return 1.0;
  const double plain = rest_.inv_scale.cwiseInverse().maxCoeff() *
                       rest_.w.cwiseProduct(rest_.inv_scale).norm() / rest_.w.norm();
  return std::max(1.0, plain / kRestPlainNormSlack);
}

// From (t_now, w_) to t_stop on the linearised solution about the rest point rest_ (rest_until).
void Simulator::Run::rest_linear_from(double t_now, double t_stop) {
  // The observer's pieces: kDecayPieces pieces of length 1/alpha (each smooth enough for its
  // interpolation), then u at w* (constant to e^{-kDecayPieces} kappa d <= rtol).
  constexpr int kDecayPieces = 30;
  const Vector w_c = w_;
  ++rest_steps_;
  probe_ws_ = law_ws_;
  while (recorder_.sample_due(t_stop)) {
    const double tk = recorder_.next_sample_time();
    w_dense_ = rest_.linearised(w_c, tk - t_now);
    physical_loop_.evaluate(tk, w_dense_.data(), xi_, xi_m_, u_, probe_ws_);
    recorder_.emit(c_.Phi * xi_, c_.Phi * xi_m_, u_, sim_.norm_->evaluate(xi_ / N0_).value);
  }
  if (observer_) {
    probe_ws_ = law_ws_;
    auto u_at = [&](double t, Eigen::Ref<Vector> out) {
      w_dense_ = rest_.linearised(w_c, t - t_now);
      physical_loop_.evaluate(t, w_dense_.data(), xi_o_, xi_mo_, out, probe_ws_);
    };
    for (int k = 1; k <= kDecayPieces && observed_t_ < t_stop; ++k) {
      const double t1 = std::min(t_stop, t_now + k / rest_.decay_rate);
      if (t1 <= observed_t_) continue;
      observer_->smooth(observed_t_, t1, observed_break_, FunctionSource<decltype(u_at)>(u_at));
      observed_t_ = t1;
      observed_break_ = false;
    }
  }
  w_ = rest_.linearised(w_c, t_stop - t_now);
  probe_ws_ = law_ws_;
  physical_loop_.evaluate(t_stop, w_.data(), xi_, xi_m_, u_, probe_ws_);
  observe_constant(t_stop, u_, false);
  x_.noalias() = c_.Phi * xi_;
  recorder_.record_state(t_stop, x_);
  recorder_.record_control(u_);
  t_prev_ = t_stop;
}

// A law without rest points under noise (lin, linear; pt, ct and fxt have rest_until): the
// non-stiff method needed more than kStiffSegmentSteps steps within one held value. The run
// continues from (t, w) with BDF, keeping the step size, until its horizon.
void Simulator::Run::switch_to_stiff(double t) {
  const double h = pint_->last_step();
  pint_ = stiff_;
  reset_physical(t, h);
  ++res_.reinitializations;
  observed_break_ = true;
  t_prev_ = t;
  segment_steps0_ = pint_->steps();
}

Simulator::Run::Next Simulator::Run::physical_events(double t_now) {
  ++res_.events;
  const auto events = physical_loop_.events(pint_->roots_found());
  for (std::size_t j = 0; j < events.epsilon.size(); ++j)
    recorder_.epsilon_crossing(j, events.epsilon[j], t_now);
  if (events.rescale && physical_loop_.centred()) {
    // Centred on x_hat: the tolerances follow the new distance, the solver continues (its
    // history is kept: a restart there cost ~120 steps per held value; tune_physical).
    physical_loop_.follow_scale(w_);
    tune_physical();
    if (!events.switch_surface) return Next::physical;
  } else if (events.rescale) {
    physical_loop_.state(w_, xi_);
    if (!physical_loop_.centred() &&
        std::max(xi_.norm(), segment_floor(t_now)) < PolarClosedLoop::kNumericalZero * N0_)
      return numerical_zero(t_now);
    w_ = physical_loop_.start_segment(t_now, xi_, segment_floor(t_now));
  }
  // A switch surface met again right after a restart is the rounding of its function at the
  // restart point, as in the polar phase (kSwitchRepeatWindow): stepped through, not restarted
  // again (each restart met it again ~5e-19 sigma on: the paper's oscillator, ct, T = 1,000,
  // noise 1e-3 ||x0|| held 1e-2 T, x_hat at u_ct's switch r = 1 at t = 32.36 until the step
  // limit; NoiseExtremes.SwitchSurfaceRightAfterAPhysicalRestartIsSteppedThrough).
  const bool switch_repeat = events.switch_surface && !events.rescale &&
                             t_now - t_physical_restart_ <= kSwitchRepeatWindow * spec_.design.T;
  if (((events.rescale && !physical_loop_.centred()) || events.switch_surface) && !switch_repeat)
    restart_physical(t_now, false);
  return Next::physical;
}

// Restart at t (after a rescale, a switch surface or a known time; `new_segment`: a known time,
// where held inputs take their next value), keeping the last step size: the state is continuous,
// only the forcing (or the scale of w) changed.
void Simulator::Run::restart_physical(double t, bool new_segment) {
  rest_ = RestPoint();  // a new held value, or a new scale of w
  rest_retry_ = rest_frame_retry_ = 0;
  rest_polished_ = false;
  rest_bound_steps_ = 0;
  if (new_segment && rest_on_stiff_) {  // the configured method again (kRestStiffStability)
    pint_ = sim_.physical_integrator_.get();
    rest_on_stiff_ = false;
  }
  if (new_segment) {
    handover_segment_ = false;
    physical_loop_.state(w_, xi_);
    w_ = physical_loop_.start_segment(t, xi_, segment_floor(t));
    // The fast regime (kNoisyTransientAccuracy): the last held value ended at its rest point.
    transient_size_ = jump_size_ = 0.0;
    if (physical_loop_.centred())
      jump_size_ = sim_.norm_->evaluate((physical_loop_.scale() / N0_) * w_).value;
    if (rest_reached_) transient_size_ = jump_size_;
    transient_scale_ = transient_size_ > 0 ? requirement_factor(transient_size_) : 1.0;
    rest_reached_ = false;
  }
  const double h = pint_->last_step();
  // Every held value of pt, ct and fxt under a long hold in the centred polar coordinates
  // (centred_polar_integrator.hpp), not only the fast regime's after a rest point (only where rest
  // points exist: elsewhere pint_ may be the stiff integrator, kept to the horizon). The held
  // values that do not end at their rest point (slow transients, r0 ~ 0.03-0.3 T, outlasting the
  // hold) cost CVODE's Adams in t 73-111 steps each, restarting at order 1 after every jump; the
  // one-step DOP853 with its accurate samples (the second solve) needs a fraction of that at equal
  // error (kCentredSlowLoosening). Measured against the measurement-centred reference
  // (rest_point_test.cpp, horizon 2, samples every 1e-4 T, seed 1; worst error after T / steps,
  // Adams in t -> here): fxt noise 1e-3 ||x0|| held 1e-2 6.2e-9 -> 4.8e-9 ||x0||, 13,485 -> 3,129
  // (budget 6,000); fxt noise 1e-1 held 1e-1 7.2e-10 -> 1.7e-10, 2,710 -> 853 (budget 2,400); ct
  // noise 1e-3 held 1e-2 9.5e-10 -> 1.35e-9, 5,318 -> 755; ct noise 1e-1 held 1e-1 1.3e-10 ->
  // 9.4e-11, 989 -> 266 (the worst over the run, before T, unchanged in all four); the cells whose
  // held values all end at a rest point (noise 1e-6) unchanged. Only after T (at the same
  // tolerance factor 1): 6,427 / 1,427 / 1,215 / 374 steps, against 3,903 / 982 / 917 / 292 from
  // the physical phase's start. IntegratorSettings::centred_every_held_value false, or
  // Dormand-Prince 5(4) in those coordinates (centred_polar_dop853 false, not tuned for these
  // held values): the rule before it.
  if (centred_ && new_segment && rest_eligible_)
    pint_ = transient_size_ > 0 || (spec_.integrator.centred_every_held_value &&
                                    spec_.integrator.centred_polar_dop853)
                ? centred_
                : sim_.physical_integrator_.get();
  reset_physical(t, h);
  ++res_.reinitializations;
  observed_break_ = true;
  t_prev_ = t;
}

// The accuracy of noisy runs (kNoisyToleranceCap): (re)start the physical phase's integrator at
// (t, w_) with its tolerances for the current scale S of w. Centred on x_hat = 0 (noise) the
// tolerances are the run's rtol and atol times clamp(||x0|| / S, 1, kNoisyToleranceCap / rtol):
// the error per step in xi = c + S w is then ~rtol ||x0|| (the absolute accuracy of the run's
// start) instead of ~rtol S. Without noise the factor is never set: the integrator is as built.
void Simulator::Run::reset_physical(double t, double initial_step) {
  tune_physical();
  pint_->reset(t, w_, initial_step);
  t_physical_restart_ = t;
}

// The tolerances of the physical phase for the current tolerance scale S_tol of the centred
// phase (PhysicalClosedLoop::follow_scale; S_tol = S after a restart): the factor
// clamp(||x0|| / S_tol, 1, cap) on rtol, and that factor times S_tol / S on atol, which is the
// error test of w rescaled to S_tol (the weight rtol |w| + atol of w S / S_tol, over S / S_tol).
void Simulator::Run::tune_physical() {
  if (!physical_loop_.centred()) return;
  const double rtol = spec_.integrator.rtol;
  const double cap = std::max(1.0, kNoisyToleranceCap / rtol);
  const double S_tol = physical_loop_.tolerance_scale();
  double factor = transient_size_ > 0
                      ? std::clamp(transient_scale_ * kNoisyTransientAccuracy / transient_size_,
                                   1.0, cap)
                      : std::clamp(N0_ / S_tol, 1.0, cap);
  // The held values in the centred coordinates that did not start at a rest point: the
  // fast regime's transient rule at the jump's r_hat bounds the absolute rule's factor
  // (kCentredSlowLoosening). Under u_pt and u_ct both in the requirement's norm ("The
  // requirement's norm", at kNoisyTransientAccuracy): the absolute rule's at the current point,
  // the transient rule's at the jump.
  if (pint_ == centred_ && transient_size_ == 0) {
    double requirement_at_jump = 1.0;  // kPtCtSlowToleranceCap
    if (jump_size_ > 0) {
      // The requirement's norm under u_pt and u_ct only (1 under u_fxt).
      const bool in_requirement = spec_.controller.kind != control::ControllerKind::fxt;
      const double at_point =
          in_requirement
              ? requirement_factor(sim_.norm_->evaluate((physical_loop_.scale() / N0_) * w_).value)
              : 1.0;
      const double at_jump = in_requirement ? requirement_factor(jump_size_) : 1.0;
      requirement_at_jump = at_jump;
      factor = std::min(std::clamp(at_point * N0_ / S_tol, 1.0, cap),
                        std::clamp(at_jump * kNoisyTransientAccuracy / jump_size_, 1.0, cap));
    }
    if (spec_.controller.kind == control::ControllerKind::fxt)  // kFxtSlowToleranceCap
      factor = std::min(factor, std::max(1.0, kFxtSlowToleranceCap / rtol));
    else if (requirement_at_jump <= 1.0)  // kPtCtSlowToleranceCap
      factor = std::min(factor, std::max(1.0, kPtCtSlowToleranceCap / rtol));
    factor *= kCentredSlowLoosening;
  }
  // The held value of pt's and ct's hand-over before T: the transient rule at the hand-over's
  // r_hat, with its own accuracy (kHandoverTransientAccuracy).
  if (handover_segment_ && jump_size_ > 0)
    factor = std::min(factor, std::clamp(kHandoverTransientAccuracy / jump_size_, 1.0, cap));
  pint_->set_tolerance_factor(factor, factor * (S_tol / physical_loop_.scale()));
}

// The requirement's norm (kNoisyTransientAccuracy): how much smaller an error of the point
// N0 d(r) theta of the homogeneous sphere is relative to ||x0|| in the plant's coordinates than
// relative to N0 in xi's P_T norm, in the error's worst direction, at least 1: with theta = U^{-1} v
// (|v| = 1), ||U d(r) U^{-1}|| / (N0 ||Phi d(r) U^{-1}|| / ||x0||), spectral norms.
double Simulator::Run::requirement_factor(double r) {
  if (sphere_to_P_.size() == 0) {  // the first held value of the fast regime in this run
    const Eigen::LLT<Matrix> llt(c_.gains.PT);
    sphere_to_P_ = llt.matrixU();
    sphere_from_P_ = sphere_to_P_.inverse();
  }
  const Vector d = c_.lambda.unaryExpr([r](double l) { return std::pow(r, l); });
  const Matrix scaled = d.asDiagonal() * sphere_from_P_;
  const double in_P = (sphere_to_P_ * scaled).jacobiSvd().singularValues()[0];
  const double in_x = N0_ * (c_.Phi * scaled).jacobiSvd().singularValues()[0] / x0_norm_;
  return std::max(1.0, in_P / in_x);
}

// Samples in (t_prev, t_now] from the dense output (in physical time no inversion is needed).
// Neither the run's controller workspace nor the loop's warm start is touched (samples do not
// perturb a run): the law runs on a copy of the workspace, r comes from the simulator's own norm,
// without warm start. A sample a hair before the phase's start is the polar phase's: its time t
// is a component of its state, so at a hand-over at T it can end at T - 3e-12 (DOP853, DC motor
// ct, noise 1e-3 held 1e-2, BM_NoisyRunPolarMethod/0/1/3/2/1) and leave the sample at T(1 -
// 1e-11 ...) of log_to_T to this phase, before its first step (CVodeGetDky: CV_BAD_T): taken at
// the step's start (kSampleSnap of the time scale; further back is an error, as before).
void Simulator::Run::emit_physical_samples(double t_now) {
  constexpr double kSampleSnap = 1e-9;
  probe_ws_ = law_ws_;
  while (recorder_.sample_due(t_now)) {
    const double tk = recorder_.next_sample_time();
    const bool straggler = tk < t_prev_ && t_prev_ - tk <= kSampleSnap * std::max(1.0, std::abs(t_prev_));
    const double td = straggler ? t_prev_ : tk;
    pint_->dense(td, w_dense_, 0);
    physical_loop_.evaluate(tk, w_dense_.data(), xi_, xi_m_, u_, probe_ws_);
    const double r = sim_.norm_->evaluate(xi_ / N0_).value;
    recorder_.emit(c_.Phi * xi_, c_.Phi * xi_m_, u_, r);
  }
}

// The final window's sup ||x|| inside the last step (t_prev_, t_now) of a noisy run, from the
// dense output at kStatePointsPerStep - 1 interior points (no right-hand side is evaluated). Why:
// at the noisy runs' own accuracy (kNoisyToleranceCap) a transient's swing, of which the sup is
// made, takes ~4x fewer steps, and the maximum over step ends alone came out low (ct, noise 1e-6
// ||x0|| held 1e-2: 4.30827e-4 against 4.32061e-4 with samples every 2e-6 T, -0.28 %). Runs
// without noise (not centred) keep the step ends only, bitwise as before. Inside DOP853's ~2x
// longer steps in the centred polar coordinates (kCentredPolarLooseningDop853) the interpolant's
// points fall short: ct noise 1e-6 held 1e-2 -7.8e-4 against the samples' sup with 3 points,
// -1.8e-4 with 7 (Dormand-Prince's steps: -4.3e-5; rest_point_test.cpp, bound 5e-4); the
// robustness smoke study (rtol 1e-9) up to -7.1e-3 with 7, -2.8e-3 with 31, against the accurate
// dense output at 31 points per step. So 7 points, and where they come within kSupRefineMargin of
// the running sup a golden-section search on the accurate dense output: smoke study within
// -2.3e-5 / +3.9e-4 of that reference (Dormand-Prince with 3 points: -6.1e-4), its right-hand
// sides +0.55 %; ct / fxt noise 1e-6 held 1e-2 (bench, window 0.5 T) +1.7 % / +1.3 %; the ct test
// above +1.1e-6 (the search finds the peak between the samples).
void Simulator::Run::record_state_inside_step(double t_now) {
  constexpr int kStatePointsPerStep = 8;
  const double window_start = spec_.horizon - spec_.output.final_window;
  if (!physical_loop_.centred() || !(t_now > window_start)) return;
  const double t0 = std::max(t_prev_, window_start);
  const double dt = (t_now - t0) / kStatePointsPerStep;
  double best = -1.0;
  int k_best = 0;
  for (int k = 1; k < kStatePointsPerStep; ++k) {
    const double t = t0 + dt * k;
    pint_->dense_estimate(t, w_dense_);
    physical_loop_.state(w_dense_, xi_o_);
    const Vector x = c_.Phi * xi_o_;
    recorder_.record_state(t, x);
    if (x.norm() > best) {
      best = x.norm();
      k_best = k;
    }
  }
  if (pint_ != centred_ || !(best >= (1.0 - kSupRefineMargin) * res_.final_residual)) return;
  // Inside the centred polar coordinates' long steps (DOP853) the cubic interpolant and 7 points
  // missed the window's sup by up to 0.7 % (robustness_study_smoke.yaml): where this step may
  // hold it, golden-section search on the accurate dense output (the second solve) around the
  // largest point.
  auto norm_at = [&](double t) {
    pint_->dense(t, w_dense_, 0);
    physical_loop_.state(w_dense_, xi_o_);
    const Vector x = c_.Phi * xi_o_;
    recorder_.record_state(t, x);
    return x.norm();
  };
  constexpr double kGolden = 0.6180339887498949;
  double lo = t0 + dt * (k_best - 1), hi = t0 + dt * (k_best + 1);
  double a = hi - kGolden * (hi - lo), b = lo + kGolden * (hi - lo);
  double fa = norm_at(a), fb = norm_at(b);
  for (int it = 0; it < kSupRefineIterations; ++it) {
    if (fa > fb) {
      hi = b;
      b = a;
      fb = fa;
      a = hi - kGolden * (hi - lo);
      fa = norm_at(a);
    } else {
      lo = a;
      a = b;
      fa = fb;
      b = lo + kGolden * (hi - lo);
      fb = norm_at(b);
    }
  }
}

void Simulator::Run::observe_physical_step(double t_now) {
  if (!observer_ || !(t_now > observed_t_)) return;
  probe_ws_ = law_ws_;
  auto u_at = [&](double t, Eigen::Ref<Vector> out) {
    pint_->dense(t, w_dense_, 0);
    physical_loop_.evaluate(t, w_dense_.data(), xi_o_, xi_mo_, out, probe_ws_);
  };
  observer_->smooth(observed_t_, t_now, observed_break_, FunctionSource<decltype(u_at)>(u_at));
  observed_t_ = t_now;
  observed_break_ = false;
}

// ---- Linear phase ---------------------------------------------------------------------------

// The loop is linear and time-invariant from t on (its forcing piecewise constant and
// sinusoidal, both exact in the propagator). A tv root
// at the freeze lies within CVODE's root tolerance (~1e-14 t) of the freeze time, maybe before
// it: the window kFreezeWindow accepts it (the gain there differs from the frozen one by a
// relative ~1e-13 / tv_freeze_fraction, acting over ~1e-13 T: nothing a double can show).
// u_ct's linear region (kLinearRegionMargin): the held value from the known time t (the physical
// phase restarted there) on the exact solution of x_hat' = (A + B K_lin) x_hat + q2 - A q1, if
// ||x_hat / c||_d >= kLinearRegionMargin at every sub-step's end and midpoint; then t is its end.
// What the linear phase records per sub-step is recorded (samples on the closed form, state and
// u at the sub-step ends, epsilon-crossings), and the state goes back to the physical phase's
// coordinates at the end. Not for an observed run (its pieces of u come from the integrators).
int Simulator::Run::linear_region(double& t) {
  if (observer_ || !physical_loop_.centred() || law_ws_.normalization <= 0) return 0;
  LinearSegmentPropagator& prop = *sim_.ct_linear_;
  const double t_end = next_known_time(t);
  Vector x(n_), x_next(n_), mid(n_), b(n_), q1(n_), q2(n_), x_hat(n_),
      u(prop.forcing_dimension());
  physical_loop_.state(w_, x);
  q1_.value(t, q1);
  q2_.value(t, q2);
  const double c = law_ws_.normalization;
  auto in_region = [&](const Vector& xi) {
    x_hat = (xi + q1) / c;
    return sim_.norm_->evaluate(x_hat).value >= kLinearRegionMargin;
  };
  if (!in_region(x)) return 0;
  b.noalias() = sim_.ct_linear_BK_ * q1;
  b += q2;
  prop.forcing(t, b, u);
  // The check, without recording anything.
  int substeps = 0;
  {
    Vector xs = x;
    for (double ts = t, since = 0.0; ts < t_end; ++substeps) {
      const double h = std::min(prop.substep(since), t_end - ts);
      // Interior points at most 1 / (kLinearRegionChecks rho(A_cl)) apart, the loop's fastest
      // time scale (a single sub-step can span a whole hold).
      const int points = std::max(
          2, static_cast<int>(std::ceil(kLinearRegionChecks * h * prop.spectral_radius())));
      for (int j = 1; j < points; ++j) {
        prop.evaluate(h * j / points, xs, u, mid);
        if (!in_region(mid)) return 0;
      }
      prop.advance(h, xs, u, x_next);
      if (!in_region(x_next)) return 0;
      xs.swap(x_next);
      ts = h >= t_end - ts ? t_end : ts + h;
      since += h;
    }
  }
  // The held value on it (the same sub-steps, their pairs now from the cache).
  double log_r = sim_.norm_->evaluate(x / N0_).log_value;
  observed_break_ = true;
  xi_m_ = x + q1;  // u's right limit at the jump
  u_.noalias() = sim_.ct_linear_gain_ * xi_m_;
  recorder_.record_control(u_);
  double since = 0.0;
  for (int k = 0; k < substeps; ++k) {
    if (substep_stop(t)) return 2;
    const double h = std::min(prop.substep(since), t_end - t);
    const bool last = k + 1 == substeps;
    prop.advance(h, x, u, x_next);
    ++linear_substeps_;
    if (!res_.epsilons.empty())
      crossings_on(t, h, x_next, log_r,
                   [&](double tau, Vector& out) { prop.evaluate(tau, x, u, out); });
    const double t_next = last ? t_end : t + h;
    while (recorder_.sample_due(t_next)) {
      const double tk = recorder_.next_sample_time();
      if (tk >= t_next) xi_o_ = x_next; else prop.evaluate(tk - t, x, u, xi_o_);
      xi_mo_ = xi_o_ + q1;
      u_eq_.noalias() = sim_.ct_linear_gain_ * xi_mo_;
      recorder_.emit(c_.Phi * xi_o_, c_.Phi * xi_mo_, u_eq_,
                     sim_.norm_->evaluate(xi_o_ / N0_).value);
    }
    x.swap(x_next);
    since += h;
    t = t_next;
    xi_m_ = x + q1;
    u_.noalias() = sim_.ct_linear_gain_ * xi_m_;
    x_.noalias() = c_.Phi * x;
    recorder_.record_state(t, x_);
    recorder_.record_control(u_);
  }
  ++linear_steps_;
  t_prev_ = t;
  // Back to the physical phase's coordinates (its segment is the held value's, started at the
  // held value's start: the centre -q1 is the same).
  w_ = physical_loop_.start_segment(t, x, segment_floor(t));
  if (must_end(t)) return 2;
  if (t >= spec_.horizon) {
    res_.status = RunStatus::not_settled;
    return 2;
  }
  return 1;
}

bool Simulator::Run::linear_due(double t) const {
  constexpr double kFreezeWindow = 1e-12;
  return sim_.linear_ && t >= sim_.linear_from_ - kFreezeWindow * spec_.design.T;
}

// From (t, the physical phase's state) to the horizon, exactly (linear_segment_propagator.hpp):
// one segment per stretch between known times (jumps of q1 and q2, the horizon; output samples
// are evaluated inside, so that they do not change the run),
// each counted as one step; inside a segment the sub-steps of the propagator carry what the
// physical phase reports per CVODE step (statistics at their ends, epsilon-crossings located on
// the exact solution, observer pieces), and are counted as right-hand side evaluations. A
// sinusoidal q1 or q2 is in the propagator's forcing vector u (taken at each sub-step's start),
// not in the held b; the measurement x + q1 then takes q1 at its own time.
Simulator::Run::Next Simulator::Run::linear_phase(double t) {
  LinearSegmentPropagator& prop = *sim_.linear_;
  Vector x(n_), x_next(n_), b(n_), b_held = Vector::Constant(n_, kNaN), rest(n_), q1(n_), q2(n_),
      q1_now(n_), u(prop.forcing_dimension());
  const bool sinusoidal_noise = q1_.source().spec().kind == plant::SignalKind::sinusoid;
  const bool sinusoidal_disturbance = q2_.source().spec().kind == plant::SignalKind::sinusoid;
  const bool periodic = prop.sinusoids() > 0;
  auto add_noise = [&](double tau, Eigen::Ref<Vector> xi) {  // xi + q1(tau): the measurement
    if (!sinusoidal_noise) {
      xi += q1;  // the value held on the segment (its left limit at the segment's end)
      return;
    }
    q1_.value(tau, q1_now);
    xi += q1_now;
  };
  physical_loop_.state(w_, x);
  double log_r = sim_.norm_->evaluate(x / N0_).log_value;
  double since_jump = 0.0;
  bool has_rest = false, at_rest = false;
  // The rounding floor of the sub-steps of length floor_h at the held value's rest point
  // (LinearSegmentPropagator::rest_floor), recomputed when h changes; 0 under sinusoids (the
  // rest point moves along its orbit: kAtRest alone).
  double floor = 0.0, floor_h = kNaN;
  observed_break_ = true;
  while (true) {
    const double t_end = next_known_time(t);
    if (sinusoidal_noise) q1.setZero(); else q1_.value(t, q1);  // the values held on [t, t_end)
    if (sinusoidal_disturbance) q2.setZero(); else q2_.value(t, q2);
    b.noalias() = sim_.linear_BK_ * q1;
    b += q2;
    if (b != b_held) {  // the forcing jumped: a new transient towards a new rest point
      b_held = b;
      since_jump = 0.0;
      prop.forcing(t, b, u);
      has_rest = prop.rest_point(u, rest);
      at_rest = false;
      floor_h = kNaN;
      observed_break_ = true;
      // u = K (x + q1) jumps with q1: its right limit at t enters max |u| (the sub-steps record
      // u at their ends, after the transient has begun to decay: 15 % less for the frozen tv).
      xi_m_ = x;
      add_noise(t, xi_m_);
      u_.noalias() = sim_.linear_gain_ * xi_m_;
      recorder_.record_control(u_);
    }
    while (t < t_end) {
      if (substep_stop(t)) return Next::done;
      if (linear_substeps_ > kLinearSubstepsPerStep * spec_.integrator.max_steps) {
        std::ostringstream msg;
        msg << "linear phase: " << kLinearSubstepsPerStep << " x max_steps ("
            << spec_.integrator.max_steps << ") sub-steps of the exact propagator reached at t = "
            << t << " (the held value's rest point is not met to "
            << LinearSegmentPropagator::kAtRest << " of itself nor to its rounding floor)";
        fail(RunStatus::solver_failure, msg.str());
        return Next::done;
      }
      const double h = at_rest ? std::min(prop.rest_substep(), t_end - t)
                               : std::min(prop.substep(since_jump), t_end - t);
      const bool last = h >= t_end - t;
      prop.forcing(t, b, u);
      // At the rest point of a held b (no sinusoids) the rest of the stretch is rest + E (x -
      // rest), exact as E x + F b is, without F b's rounding over a long remainder.
      const bool resting = at_rest && !periodic;
      auto state_at = [&](double tau, Eigen::Ref<Vector> out) {
        if (resting) prop.evaluate_at_rest(tau, x, rest, out);
        else prop.evaluate(tau, x, u, out);
      };
      if (resting) prop.advance_at_rest(h, x, rest, x_next); else prop.advance(h, x, u, x_next);
      ++linear_substeps_;
      if (!res_.epsilons.empty()) crossings_on(t, h, x_next, log_r, state_at);
      if (observer_ && t + h > observed_t_) {
        const double t0 = t;
        auto u_at = [&](double tu, Eigen::Ref<Vector> out) {
          state_at(tu - t0, xi_o_);
          add_noise(tu, xi_o_);
          out.noalias() = sim_.linear_gain_ * xi_o_;
        };
        observer_->smooth(observed_t_, last ? t_end : t + h, observed_break_,
                          FunctionSource<decltype(u_at)>(u_at));
        observed_t_ = last ? t_end : t + h;
        observed_break_ = false;
      }
      // Samples inside the sub-step on the closed form (no cache access: a run with samples is
      // bitwise the run without).
      const double t_next = last ? t_end : t + h;
      while (recorder_.sample_due(t_next)) {
        const double tk = recorder_.next_sample_time();
        if (tk >= t_next) xi_o_ = x_next; else state_at(tk - t, xi_o_);
        xi_mo_ = xi_o_;
        add_noise(std::min(tk, t_next), xi_mo_);
        u_eq_.noalias() = sim_.linear_gain_ * xi_mo_;
        recorder_.emit(c_.Phi * xi_o_, c_.Phi * xi_mo_, u_eq_, sim_.norm_->evaluate(xi_o_ / N0_).value);
      }
      x.swap(x_next);
      t = t_next;
      since_jump += h;
      xi_m_ = x;
      add_noise(t, xi_m_);
      u_.noalias() = sim_.linear_gain_ * xi_m_;
      x_.noalias() = c_.Phi * x;
      recorder_.record_state(t, x_);
      recorder_.record_control(u_);
      // Under sinusoids the rest point moves along its periodic orbit: the one at t. Once there,
      // x stays on the orbit up to the decaying transient (at rest for the rest of the segment).
      if (periodic && has_rest && !at_rest) {
        prop.forcing(t, b, u);
        has_rest = prop.rest_point(u, rest);
      }
      if (has_rest && !periodic && !at_rest && h != floor_h) {
        floor = prop.rest_floor(h, rest, u);
        floor_h = h;
      }
      at_rest = (periodic && at_rest) || (has_rest && prop.at_rest(x, rest, floor));
      if (!physical_loop_.centred() &&
          std::max(x.norm(), segment_floor(t)) < PolarClosedLoop::kNumericalZero * N0_) {
        ++linear_steps_;
        return numerical_zero(t);
      }
    }
    ++linear_steps_;
    t_prev_ = t;
    if (must_end(t)) return Next::done;
    if (t >= spec_.horizon) {
      w_ = physical_loop_.start_segment(t, x, segment_floor(t));  // r at the end (execute())
      res_.status = RunStatus::not_settled;
      return Next::done;
    }
  }
}

// Epsilon-crossings of ln r = ln ||x/||x0|| ||_d over the sub-step (t0, t0 + h] (in the linear
// phase from x0 under the forcing vector u at t0, the held b and the sinusoids, exact over the
// sub-step): the sign of ln r - ln eps_j at the sub-step's ends, each change located by bisection
// on the exact solution (to 1e-15 relative in t). `log_r` enters at t0 and leaves at t0 + h; x1
// is the state at t0 + h (the sub-step's, so that only a bisection takes exponentials outside
// the cache).
template <class F>
void Simulator::Run::crossings_on(double t0, double h, const Vector& x1, double& log_r,
                                  const F& xi_at) {
  Vector x(n_);
  const double guess = std::isfinite(log_r) ? log_r : kNaN;
  auto log_r_at = [&](double tau) {
    xi_at(tau, x);
    return sim_.norm_->evaluate(x / N0_, guess).log_value;
  };
  const double lr0 = log_r, lr1 = sim_.norm_->evaluate(x1 / N0_, guess).log_value;
  for (std::size_t j = 0; j < res_.epsilons.size(); ++j) {
    const double level = std::log(res_.epsilons[j]);
    if ((lr0 > level) == (lr1 > level)) continue;
    double lo = 0.0, hi = h;
    for (int it = 0; it < 200 && hi - lo > 1e-15 * (t0 + hi); ++it) {
      const double mid = 0.5 * (lo + hi);
      ((log_r_at(mid) > level) == (lr0 > level) ? lo : hi) = mid;
    }
    recorder_.epsilon_crossing(j, lr1 > level ? +1 : -1, t0 + hi);
  }
  log_r = lr1;
}

// The time-varying baseline from t = 0 to its freeze under held noise (Simulator::tv_dilated_):
// per held value the state z = d(s) x_hat at its start (x_hat jumps with q1, xi is continuous),
// then sub-steps in s of the exact solution, each counted as a right-hand side evaluation and
// each held value as one step (as the linear phase); the statistics at sub-step ends, samples and
// epsilon-crossings on the exact solution inside. At the freeze the linear phase takes over.
//
// Under a smooth q2 (prop.degree() > 0) the forcing's factor phi(s) = q2(t(s)) - A q1 of
// T e^{(lambda - 1) s} is interpolated per sub-step [s, s + h] at the propagator's nodes, and the
// sub-step is halved until the interpolant matches phi at the midpoints between the nodes to
// kTvForcingAccuracy per component (relative to its size |g| + |A q1|, q2 = g sin(.)); each
// accepted sub-step counts as a step (it is limited by the forcing's accuracy, as an
// integrator's), each tried one as an evaluation.
Simulator::Run::Next Simulator::Run::tv_phase() {
  LinearSegmentPropagator& prop = *sim_.tv_dilated_;
  const double T = spec_.design.T, t_freeze = sim_.linear_from_;
  const auto& lambda = c_.lambda.array();
  auto s_of = [T](double t) { return -std::log1p(-t / T); };
  auto t_of = [T](double s) { return -T * std::expm1(-s); };
  const int p = prop.degree();
  Vector z(n_), z_next(n_), z_k(n_), b(prop.forcing_dimension()), c(n_), q1(n_), q2(n_),
      x_hat(n_), xi(n_), xi_k(n_), phi(n_), scale(n_), size(n_);
  Matrix nodes(n_, p + 1);
  // The size of phi per component, |M| |a| + |c| for q2 = g sin(omega t + phi), g = M a (M the
  // map into xi; the interpolant's error is measured against it: near a zero of the sinusoid,
  // phi itself carries the rounding of its phase, ~10 ulp of |g| at omega t = 10, not of its own
  // value; and g's component carries the rounding of its sum over M's row, ~ulp of |M| |a|:
  // where that row cancels (|M a| 540 times below |M| |a| on a random 8-state plant,
  // tools/plant_audit.py --random-plants 20 --seed 2, rand03_unstable_complex, unmatched q2),
  // 1e-14 |g| was below the rounding and the sub-step halvings ran out at t = 0.12).
  const Vector amplitude =
      p > 0 ? Vector(q2_.map().cwiseAbs() * q2_.source().spec().amplitude.cwiseAbs())
            : Vector::Zero(n_);
  // The forcing vector of the sub-step [s, s + h] into b; false if the interpolant misses phi.
  auto smooth_forcing = [&](double s0, double h) {
    for (int k = 0; k <= p; ++k) {
      q2_.value(t_of(s0 + prop.node(k, h)), q2);
      nodes.col(k) = q2 + c;
    }
    prop.polynomial_forcing(h, nodes, b);
    size = amplitude + c.cwiseAbs();
    bool ok = true;
    for (int k = 0; k < p && ok; ++k) {
      const double tau = 0.5 * (prop.node(k, h) + prop.node(k + 1, h));
      q2_.value(t_of(s0 + tau), q2);
      prop.polynomial_value(tau, b, phi);
      ok = ((phi - q2 - c).array().abs() <= kTvForcingAccuracy * size.array()).all();
    }
    scale = T * (s0 * (lambda - 1.0)).exp();  // T e^{-s} d(s)
    for (int j = 0; j <= p; ++j) b.segment(n_ * j, n_) = scale.cwiseProduct(b.segment(n_ * j, n_));
    return ok;
  };
  // xi and x_hat from z at s (the held q1).
  auto state_at = [&](double s, const Vector& zs, Vector& xh, Vector& x) {
    xh = (-s * lambda).exp() * zs.array();
    x = xh - q1;
  };
  double t = 0.0, s = 0.0;
  xi = c_.Phi_inv * x0_;
  double log_r = sim_.norm_->evaluate(xi / N0_).log_value;
  while (t < t_freeze && t < spec_.horizon) {
    const double t_end = std::min(next_known_time(t), t_freeze);
    const double s_end = s_of(t_end);
    q1_.value(t, q1);  // the values held on [t, t_end)
    q2_.value(t, q2);
    x_hat = xi + q1;
    z = (s * lambda).exp() * x_hat.array();
    c.noalias() = -(c_.A * q1);
    if (p == 0) c += q2;
    controller_.control(t, x_hat, u_, law_ws_);  // u's right limit at the jump
    recorder_.record_control(u_);
    double since_jump = 0.0;
    while (s < s_end) {
      if (substep_stop(t)) return Next::done;
      double h = std::min(prop.substep(since_jump), s_end - s);
      if (p == 0) {
        b = T * ((s * (lambda - 1.0)).exp() * c.array());  // T e^{-s} d(s) c
      } else {
        int halvings = 0;
        for (; !smooth_forcing(s, h); ++halvings, h *= 0.5) {
          ++linear_substeps_;
          if (halvings == kTvForcingMaxHalvings) {
            fail(RunStatus::solver_failure,
                 "the time-varying baseline's disturbance could not be interpolated to 1e-14 at t = " +
                     std::to_string(t));
            return Next::done;
          }
        }
        ++linear_steps_;
      }
      const bool last = h >= s_end - s;
      prop.advance(h, z, b, z_next);
      ++linear_substeps_;
      const double s_next = last ? s_end : s + h;
      const double t_next = last ? t_end : t_of(s_next);
      const double s0 = s;
      auto xi_at = [&](double tk, Vector& out) {
        prop.evaluate(s_of(tk) - s0, z, b, z_k);
        state_at(s_of(tk), z_k, x_hat, out);
      };
      auto xi_after = [&](double tau, Vector& out) { xi_at(t + tau, out); };
      state_at(s_next, z_next, x_hat, xi);
      if (!res_.epsilons.empty()) crossings_on(t, t_next - t, xi, log_r, xi_after);
      probe_ws_ = law_ws_;
      while (recorder_.sample_due(t_next)) {
        const double tk = recorder_.next_sample_time();
        if (tk >= t_next) xi_k = xi; else xi_at(tk, xi_k);
        xi_mo_ = xi_k + q1;
        controller_.control(std::min(tk, t_next), xi_mo_, u_eq_, probe_ws_);
        recorder_.emit(c_.Phi * xi_k, c_.Phi * xi_mo_, u_eq_,
                       sim_.norm_->evaluate(xi_k / N0_).value);
      }
      state_at(s_next, z_next, x_hat, xi);
      z.swap(z_next);
      s = s_next;
      t = t_next;
      since_jump += h;
      controller_.control(t, x_hat, u_, law_ws_);
      x_.noalias() = c_.Phi * xi;
      recorder_.record_state(t, x_);
      recorder_.record_control(u_);
      if (p > 0 && must_end(t)) return Next::done;
    }
    if (p == 0) ++linear_steps_;
    ++res_.reinitializations;
    t_prev_ = t;
    if (must_end(t)) return Next::done;
  }
  enter_physical(xi, t);  // w_ for the linear phase (and for r at the horizon)
  if (t >= spec_.horizon) {
    res_.status = RunStatus::not_settled;
    return Next::done;
  }
  return linear_phase(t);
}

// ---- The observer's view of u -----------------------------------------------------------------

void Simulator::Run::observe_constant(double t1, const Vector& value, bool breakpoint) {
  if (!observer_ || !(t1 > observed_t_)) return;
  observer_->constant(observed_t_, t1, breakpoint || observed_break_, value);
  observed_t_ = t1;
  observed_break_ = false;
}

// The equivalent control at the origin up to t1: constant between the jumps of q2, smooth
// stretches of the grid step of exit_time_from_origin for a sinusoid.
void Simulator::Run::observe_origin(double t1) {
  if (!observer_) return;
  observed_break_ = true;  // u jumps from the limit of u_ct to u_eq
  const bool constant_q2 = q2_constant();
  while (observed_t_ < t1) {
    if (constant_q2 || q2_.source().spec().kind == plant::SignalKind::random) {
      const double b = constant_q2 ? t1 : std::min(t1, q2_.next_breakpoint(observed_t_));
      equivalent_control(0.5 * (observed_t_ + b), u_eq_);  // inside the piece: the right value
      observe_constant(b, u_eq_, true);
    } else {
      const double b = std::min(t1, observed_t_ + sinusoid_check_step());
      auto u_at = [&](double t, Eigen::Ref<Vector> out) {
        equivalent_control(t, u_eq_);
        out = u_eq_;
      };
      observer_->smooth(observed_t_, b, observed_break_, FunctionSource<decltype(u_at)>(u_at));
      observed_t_ = b;
      observed_break_ = false;
    }
  }
}

RunResult Simulator::run(const Vector& x0, std::uint64_t seed, ControlObserver* observer) {
  return Run(*this, x0, seed, observer).execute();
}

RunResult simulate_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed) {
  return make_simulator(spec)->run(x0, seed);
}

}  // namespace ptsim::simulation
