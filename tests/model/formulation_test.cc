// MODEL.md §14.3 check 1: at states with zero lateral velocity the vector and thesis forms give
// the same dv/dt and alpha rate, and their phi rates differ exactly by the frame-rotation term.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "model/dynamics.h"
#include "model/params.h"

namespace disc {
namespace {

using Eigen::Vector3d;

// Rates of the geometric angles (alpha, phi) of MODEL.md §14.1 implied by (dn/dt, dv/dt),
// differentiated analytically.
void ImpliedAngleRates(const Vector3d& v, const Vector3d& a, const Vector3d& n,
                       const Vector3d& ndot, double* alpha_dot, double* phi_dot) {
  const double V = v.norm();
  const Vector3d u = v / V;
  const Vector3d udot = (a - a.dot(u) * u) / V;
  const Vector3d y = Vector3d::UnitY();
  const Vector3d c = y.cross(u), cdot = y.cross(udot);
  const Vector3d e3 = c.normalized();
  const Vector3d e3dot = (cdot - e3 * e3.dot(cdot)) / c.norm();
  const Vector3d e2 = e3.cross(u);
  const Vector3d e2dot = e3dot.cross(u) + e3.cross(udot);
  const double sa = n.dot(u);
  const double ca = std::sqrt(1 - sa * sa);
  *alpha_dot = (ndot.dot(u) + n.dot(udot)) / ca;
  const double p = n.dot(e2), q = n.dot(e3);
  const double pdot = ndot.dot(e2) + n.dot(e2dot), qdot = ndot.dot(e3) + n.dot(e3dot);
  *phi_dot = (qdot * p - q * pdot) / (p * p + q * q);
}

struct Setup {
  const char* preset;
  double e;
};

class PlanarAgreement : public ::testing::TestWithParam<Setup> {};

TEST_P(PlanarAgreement, SameForcesAlphaRateAndPhiRateUpToFrameRotation) {
  FlightSpec spec = Preset(GetParam().preset);
  spec.model.coef.e = GetParam().e;
  const ModelConstants<double> k = MakeConstants(spec.model);
  const ThesisRhs<double> saved{k, false}, earlier{k, true};
  const VectorRhs<double> vec{k};
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> ua(-89.5, 89.5), up(0, 360), uv(0.5, 30), ub(-85, 85);
  for (int i = 0; i < 400; ++i) {
    const double alpha = ua(rng) * kDegToRad, phi = up(rng) * kDegToRad;
    const double V = uv(rng), beta = ub(rng) * kDegToRad;
    const Vector3d v(V * std::cos(beta), V * std::sin(beta), 0.0);  // vz = 0, vx > 0
    ThesisRhs<double>::State st;
    st << alpha, phi, 0.3, 1.0, -0.2, v;
    VectorRhs<double>::State sv;
    const Vector3d n = NormalFromAngles(v, alpha, phi);
    sv << 0.3, 1.0, -0.2, v, n;
    const auto dt = saved(st), de = earlier(st);
    const auto dv = vec(sv);
    const Vector3d a = dv.segment<3>(3);
    const double scale = a.norm() + k.g;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(dt[5 + j], a[j], 1e-12 * scale) << "saved, state " << i;
      EXPECT_NEAR(de[5 + j], a[j], 1e-12 * scale) << "earlier, state " << i;
    }
    double alpha_dot, phi_dot;
    ImpliedAngleRates(v, a, n, dv.segment<3>(6), &alpha_dot, &phi_dot);
    EXPECT_NEAR(alpha_dot, dt[0], 1e-10 * (std::abs(dt[0]) + 1e-3)) << "state " << i;
    // MODEL.md §14.3: Δφ̇ = (vy/V)(vx az − vz ax)/H² + tan α (a·w)/V, w = sin φ e2 − cos φ e3.
    const Vector3d u = v / V;
    const Vector3d e3 = Vector3d::UnitY().cross(u).normalized();
    const Vector3d e2 = e3.cross(u);
    const Vector3d w = std::sin(phi) * e2 - std::cos(phi) * e3;
    const double H = std::hypot(v.x(), v.z());
    const double dphi =
        (v.y() / V) * (v.x() * a.z() - v.z() * a.x()) / (H * H) + std::tan(alpha) * a.dot(w) / V;
    EXPECT_NEAR(phi_dot - dt[1], dphi, 1e-10 * (std::abs(phi_dot) + std::abs(dt[1]) + 1e-3))
        << "state " << i;
    // And the difference is not trivially zero: the thesis φ̇ lacks a real term.
    if (i == 0) {
      EXPECT_GT(std::abs(dphi), 1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, PlanarAgreement,
                         ::testing::Values(Setup{"coaster", 0.8}, Setup{"coaster", 0.5},
                                           Setup{"ruellia", 0.5}, Setup{"ruellia-notebook", 0.5}),
                         [](const auto& p) {
                           std::string s = p.param.preset;
                           for (char& c : s) {
                             if (c == '-') c = '_';
                           }
                           return s + (p.param.e == 0.8 ? "_e08" : "_e05");
                         });

TEST(VectorForm, FiniteAtDegenerateStates) {
  const ModelConstants<double> k = MakeConstants(Preset("ruellia").model);
  const VectorRhs<double> vec{k};
  VectorRhs<double>::State s;
  s << 0, 1, 0, 0, 0, 0, 0, 1, 0;  // V = 0
  EXPECT_TRUE(vec(s).allFinite());
  s << 0, 1, 0, 0, 5, 0, 0, 1, 0;  // vertical velocity, n parallel to v
  auto d = vec(s);
  EXPECT_TRUE(d.allFinite());
  EXPECT_EQ(d.segment<3>(6).norm(), 0.0);  // no precession, zero lift
  EXPECT_NEAR(d[3], 0.0, 1e-15);
  s << 0, 1, 0, 3, 4, 0, 0, 0, 1;  // face... edge-on, n perpendicular to v
  d = vec(s);
  EXPECT_TRUE(d.allFinite());
  // dn/dt is perpendicular to n: |n| is conserved.
  EXPECT_NEAR(d.segment<3>(6).dot(s.segment<3>(6)), 0.0, 1e-14);
}

TEST(ThesisForm, ClearErrorAtVerticalVelocity) {
  const ModelConstants<double> k = MakeConstants(Preset("coaster").model);
  const ThesisRhs<double> saved{k, false};
  ThesisRhs<double>::State s;
  s << 0.001, 4.7, 0, 1, 0, 0, 10, 0;
  EXPECT_THROW(saved(s), IntegrationError);
}

}  // namespace
}  // namespace disc
