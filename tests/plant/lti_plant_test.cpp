// Tests of plant::LtiPlant against hand computation on the paper's harmonic oscillator
// (A = [0 1; -1 0], B = [0; 1]). All inputs are small integers or halves, so every product and
// sum is exact in double precision and the comparisons are exact.

#include "plant/lti_plant.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ptsim::plant {
namespace {

using ::testing::HasSubstr;

Matrix oscillator_A() {
  Matrix A(2, 2);
  A << 0, 1, -1, 0;
  return A;
}
Matrix oscillator_B() {
  Matrix B(2, 1);
  B << 0, 1;
  return B;
}

TEST(LtiPlant, DerivativeWithoutDisturbance) {
  const LtiPlant p(oscillator_A(), oscillator_B(), MappedSignal{});
  EXPECT_EQ(p.state_dimension(), 2);
  EXPECT_EQ(p.input_dimension(), 1);
  Vector x(2), u(1), dx(2);
  x << 1, 2;
  u << 3;
  p.derivative(0.0, x, u, dx);
  // A x = (2, -1), B u = (0, 3).
  EXPECT_EQ(dx(0), 2.0);
  EXPECT_EQ(dx(1), 2.0);
}

TEST(LtiPlant, DerivativeWithMatchedAndGeneralDisturbance) {
  SignalSpec g;
  g.kind = SignalKind::constant;
  g.amplitude = Vector::Constant(1, 0.5);
  const LtiPlant matched(oscillator_A(), oscillator_B(),
                         MappedSignal(oscillator_B(), Signal(g, 1)));
  Vector x(2), u(1), dx(2);
  x << 1, 2;
  u << 3;
  matched.derivative(0.0, x, u, dx);
  EXPECT_EQ(dx(0), 2.0);
  EXPECT_EQ(dx(1), 2.5);  // + B gamma = (0, 0.5)

  SignalSpec q;
  q.kind = SignalKind::constant;
  q.amplitude = Vector::Zero(2);
  q.amplitude << -1.5, 0.25;
  const LtiPlant general(oscillator_A(), oscillator_B(),
                         MappedSignal(Matrix::Identity(2, 2), Signal(q, 2)));
  general.derivative(0.0, x, u, dx);
  EXPECT_EQ(dx(0), 0.5);
  EXPECT_EQ(dx(1), 2.25);
  Vector q2(2);
  general.disturbance_value(1.0, q2);
  EXPECT_EQ(q2, q.amplitude);
}

TEST(LtiPlant, RejectsBadSizesAndValues) {
  try {
    LtiPlant p(Matrix::Zero(2, 3), Matrix::Zero(2, 1), MappedSignal{});
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("A: expected 2x2, got 2x3"));
  }
  try {
    LtiPlant p(oscillator_A(), Matrix::Zero(3, 1), MappedSignal{});
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("B: expected 2xany, got 3x1"));
  }
  Matrix A = oscillator_A();
  A(1, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(LtiPlant(A, oscillator_B(), MappedSignal{}), math::InputError);

  SignalSpec q;
  q.kind = SignalKind::constant;
  q.amplitude = Vector::Ones(3);
  try {
    LtiPlant p(oscillator_A(), oscillator_B(), MappedSignal(Matrix::Identity(3, 3), Signal(q, 3)));
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("disturbance: expected dimension 2, got 3"));
  }

  const LtiPlant p(oscillator_A(), oscillator_B(), MappedSignal{});
  Vector x(3), u(1), dx(2);
  EXPECT_THROW(p.derivative(0.0, x, u, dx), math::InputError);
}

}  // namespace
}  // namespace ptsim::plant
