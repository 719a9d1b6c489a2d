// Tests of envs/world/src/geometry.cpp: a ray against a circle by the chord formula, and a square's signed
// distance.
#include <gtest/gtest.h>

#include <cmath>

#include "m2as/envs/world/geometry.h"

using namespace m2as::envs;

TEST(Geometry, CircleOffAxisMatchesTheChordFormula) {
  // Ray at angle θ from a point at distance d of the centre: t = d cos θ − sqrt(r² − d² sin² θ).
  const double d = 1.0, r = 0.25, th = 0.1;
  const auto hit = intersect_circle({0.5, 1.0}, direction(th), {1.5, 1.0}, r);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance, d * std::cos(th) - std::sqrt(r * r - d * d * std::sin(th) * std::sin(th)), 1e-12);
  EXPECT_NEAR(hit->normal.norm(), 1.0, 1e-12);
  EXPECT_FALSE(intersect_circle({0.5, 1.0}, direction(0.3), {1.5, 1.0}, r).has_value());  // sin 0.3 > r / d
}

TEST(Geometry, SignedDistanceOfASquare) {
  EXPECT_NEAR(square_signed_distance({2.0, 0.0}, {0.0, 0.0}, 1.0, 0.0), 1.0, 1e-12);
  EXPECT_NEAR(square_signed_distance({2.0, 2.0}, {0.0, 0.0}, 1.0, 0.0), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(square_signed_distance({0.5, 0.0}, {0.0, 0.0}, 1.0, 0.0), -0.5, 1e-12);
  EXPECT_NEAR(square_signed_distance({2.0, 0.0}, {0.0, 0.0}, 1.0, kPi / 4.0), 2.0 - std::sqrt(2.0), 1e-12);
}
