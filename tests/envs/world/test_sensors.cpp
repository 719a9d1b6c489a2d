// Tests of envs/world/src/sensors.cpp, the sensor models of docs/design.md#world: sizes of docs/design.md#notation,
// hand-computed readings, and that each sensor responds to its attribute only (colour -> camera,
// shape -> lidar, material -> proximity).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "m2as/core/error.h"
#include "m2as/envs/world/sensors.h"

using namespace m2as::envs;

namespace {

/// A 4 m × 4 m room of 5 cm cells with a 1-cell wall all round.
GridMap room() {
  GridMap map(80, 80, 0.05);
  for (int i = 0; i < 80; ++i) {
    map.set(i, 0, CellState::kOccupied);
    map.set(i, 79, CellState::kOccupied);
    map.set(0, i, CellState::kOccupied);
    map.set(79, i, CellState::kOccupied);
  }
  return map;
}

/// One class whose attributes the tests change.
ClassTable one_class(const std::string& colour, Shape shape, const std::string& material) {
  ClassTable t = default_class_table();
  t.classes = {{"probe", colour, shape, material}};
  return t;
}

SensorOptions quiet() {
  SensorOptions s;
  s.camera().noise(0.0);
  s.lidar().noise(0.0);
  s.proximity().noise(0.0);
  return s;
}

// The robot at (1.4, 2.0) looks along +x at an object 0.6 m ahead.
const Pose2 kPose{{1.4, 2.0}, 0.0};
const std::vector<Object> kObject{Object{{2.0, 2.0}, 0.15, 0.3, 0}};

std::vector<float> read(Modality m, const ClassTable& t, const SensorOptions& s, uint64_t seed = 5,
                        const std::vector<Object>& objects = kObject) {
  const GridMap map = room();
  Rng rng(seed);
  return sense(s, m, Scene{map, objects, t}, kPose, rng);
}

std::vector<bool> hits_object(Modality m, const ClassTable& t, const SensorOptions& s) {
  const GridMap map = room();
  std::vector<bool> out;
  for (const RayHit& h : cast_beams(s, m, Scene{map, kObject, t}, kPose)) out.push_back(h.kind == HitKind::kObject);
  return out;
}

}  // namespace

TEST(Sensors, DefaultSizesAreSpecSection1) {
  const SensorOptions s;
  EXPECT_EQ(s.dim(Modality::kCamera), 96);
  EXPECT_EQ(s.dim(Modality::kLidar), 64);
  EXPECT_EQ(s.dim(Modality::kProximity), 64);
  const ClassTable t = default_class_table();
  for (Modality m : kModalities) {
    const auto r = read(m, t, s);
    ASSERT_EQ(static_cast<int>(r.size()), s.dim(m)) << modality_name(m);
    for (float v : r) {
      EXPECT_GE(v, 0.0f);
      EXPECT_LE(v, 1.0f);
    }
  }
}

TEST(Sensors, BeamAnglesSpanTheFieldOfView) {
  SensorOptions s;
  s.lidar().beams(3).fov(0.6);
  const auto a = beam_angles(s, Modality::kLidar);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_NEAR(a[0], -0.2, 1e-12);
  EXPECT_NEAR(a[1], 0.0, 1e-12);
  EXPECT_NEAR(a[2], 0.2, 1e-12);
  s.camera().width(4).fov(kPi / 2.0);  // focal length 2 pixels
  const auto c = beam_angles(s, Modality::kCamera);
  EXPECT_NEAR(c[0], std::atan(1.5 / 2.0), 1e-12);  // leftmost pixel looks left
  EXPECT_NEAR(c[3], -std::atan(1.5 / 2.0), 1e-12);
}

TEST(Sensors, LidarReadsNormalisedRangeHeadOn) {
  SensorOptions s = quiet();
  s.lidar().beams(1).max_range(2.0);
  // Circle radius 0.15 at 0.6 m: range 0.45, normalised 0.225.
  EXPECT_NEAR(read(Modality::kLidar, one_class("red", Shape::kRound, "matte"), s)[0], 0.225f, 1e-6);
  // Square half side 0.15, orientation 0: 0.45 too; rotated 0.3 rad: the face is hit farther.
  std::vector<Object> straight{Object{{2.0, 2.0}, 0.15, 0.0, 0}};
  EXPECT_NEAR(read(Modality::kLidar, one_class("red", Shape::kEdgy, "matte"), s, 5, straight)[0], 0.225f, 1e-6);
  // No object: the wall cell at x = 3.95 is 2.55 m ahead, beyond max range: 1.
  EXPECT_FLOAT_EQ(read(Modality::kLidar, one_class("red", Shape::kRound, "matte"), s, 5, {})[0], 1.0f);
  s.lidar().max_range(3.0);
  EXPECT_NEAR(read(Modality::kLidar, one_class("red", Shape::kRound, "matte"), s, 5, {})[0], 2.55f / 3.0f, 1e-6);
}

TEST(Sensors, ProximityReadsReflectivityOfTheSurfaceHit) {
  SensorOptions s = quiet();
  s.proximity().beams(1).max_range(3.0);
  EXPECT_NEAR(read(Modality::kProximity, one_class("red", Shape::kRound, "matte"), s)[0], 0.2f, 1e-6);
  EXPECT_NEAR(read(Modality::kProximity, one_class("red", Shape::kRound, "shiny"), s)[0], 0.9f, 1e-6);
  EXPECT_NEAR(read(Modality::kProximity, one_class("red", Shape::kRound, "shiny"), s, 5, {})[0], 0.5f, 1e-6);  // wall
  s.proximity().max_range(1.0);
  EXPECT_NEAR(read(Modality::kProximity, one_class("red", Shape::kRound, "shiny"), s, 5, {})[0], 0.0f,
              1e-6);  // nothing
}

TEST(Sensors, CameraSeesClassColourShadedByTheObjectsDistance) {
  SensorOptions s = quiet();
  s.camera().width(1);
  const auto red = read(Modality::kCamera, one_class("red", Shape::kRound, "matte"), s);
  const double shade = std::exp(-0.15 * 0.6);  // centre 0.6 m away
  EXPECT_NEAR(red[0], 0.85 * shade, 1e-6);
  EXPECT_NEAR(red[1], 0.1 * shade, 1e-6);
  EXPECT_NEAR(red[2], 0.1 * shade, 1e-6);
  const auto wall = read(Modality::kCamera, one_class("red", Shape::kRound, "matte"), s, 5, {});
  EXPECT_NEAR(wall[0], 0.5 * std::exp(-0.15 * 2.55), 1e-6);
  s.camera().max_range(2.0);
  EXPECT_NEAR(read(Modality::kCamera, one_class("red", Shape::kRound, "matte"), s, 5, {})[0], 0.0f, 1e-6);
}

TEST(SensorIsolation, ColourChangesOnlyTheCamera) {
  const SensorOptions s;  // with noise: equal seeds give equal noise
  const ClassTable green = one_class("green", Shape::kRound, "matte");
  const ClassTable red = one_class("red", Shape::kRound, "matte");
  EXPECT_EQ(read(Modality::kLidar, green, s), read(Modality::kLidar, red, s));
  EXPECT_EQ(read(Modality::kProximity, green, s), read(Modality::kProximity, red, s));
  EXPECT_NE(read(Modality::kCamera, green, s), read(Modality::kCamera, red, s));
}

TEST(SensorIsolation, MaterialChangesOnlyTheProximity) {
  const SensorOptions s;
  const ClassTable matte = one_class("red", Shape::kRound, "matte");
  const ClassTable shiny = one_class("red", Shape::kRound, "shiny");
  EXPECT_EQ(read(Modality::kLidar, matte, s), read(Modality::kLidar, shiny, s));
  EXPECT_EQ(read(Modality::kCamera, matte, s), read(Modality::kCamera, shiny, s));
  EXPECT_NE(read(Modality::kProximity, matte, s), read(Modality::kProximity, shiny, s));
}

TEST(SensorIsolation, ShapeChangesTheLidarAndOnlyTheSilhouetteOfCameraAndProximity) {
  const SensorOptions s;
  const ClassTable round = one_class("red", Shape::kRound, "matte");
  const ClassTable edgy = one_class("red", Shape::kEdgy, "matte");
  EXPECT_NE(read(Modality::kLidar, round, s), read(Modality::kLidar, edgy, s));
  // Where both shapes are hit, camera and proximity read the same values: no shading by the
  // surface's profile or angle.
  for (Modality m : {Modality::kCamera, Modality::kProximity}) {
    const auto a = read(m, round, s), b = read(m, edgy, s);
    const auto ha = hits_object(m, round, s), hb = hits_object(m, edgy, s);
    const int per = m == Modality::kCamera ? 3 : 1;
    int common = 0;
    for (size_t i = 0; i < ha.size(); ++i) {
      if (!(ha[i] && hb[i])) continue;
      ++common;
      for (int k = 0; k < per; ++k) EXPECT_EQ(a[per * i + k], b[per * i + k]) << modality_name(m) << " ray " << i;
    }
    EXPECT_GT(common, 5) << modality_name(m);
  }
  // The lidar differs on rays that hit both shapes: it sees the profile.
  const auto la = read(Modality::kLidar, round, s), lb = read(Modality::kLidar, edgy, s);
  const auto ha = hits_object(Modality::kLidar, round, s), hb = hits_object(Modality::kLidar, edgy, s);
  int differ = 0;
  for (size_t i = 0; i < ha.size(); ++i) differ += ha[i] && hb[i] && la[i] != lb[i];
  EXPECT_GT(differ, 5);
}

TEST(SensorIsolation, LambertShadingRevealsShapeToTheCamera) {
  SensorOptions s = quiet();
  s.camera().shading(CameraShading::kLambert);
  const auto a = read(Modality::kCamera, one_class("red", Shape::kRound, "matte"), s);
  const auto b = read(Modality::kCamera, one_class("red", Shape::kEdgy, "matte"), s);
  const auto ha = hits_object(Modality::kCamera, one_class("red", Shape::kRound, "matte"), s);
  const auto hb = hits_object(Modality::kCamera, one_class("red", Shape::kEdgy, "matte"), s);
  int differ = 0;
  for (size_t i = 0; i < ha.size(); ++i) differ += ha[i] && hb[i] && a[3 * i] != b[3 * i];
  EXPECT_GT(differ, 0);
}

TEST(Sensors, SameSeedSameReadingOtherSeedOtherNoise) {
  const SensorOptions s;
  const ClassTable t = default_class_table();
  EXPECT_EQ(read(Modality::kLidar, t, s, 3), read(Modality::kLidar, t, s, 3));
  EXPECT_NE(read(Modality::kLidar, t, s, 3), read(Modality::kLidar, t, s, 4));
}

TEST(Sensors, BadOptionsNameTheKey) {
  SensorOptions s;
  s.lidar().beams(0);
  try {
    s.validate("configs/env.yaml");
    FAIL() << "expected an error";
  } catch (const m2as::Error& e) {
    EXPECT_NE(std::string(e.what()).find("configs/env.yaml: key 'sensors.lidar.beams'"), std::string::npos) << e.what();
  }
  SensorOptions c;
  c.camera().fov(4.0);
  EXPECT_THROW(c.validate("x"), m2as::Error);
}

TEST(Sensors, ANoisyMaterialDrawsOneReflectivityPerReading) {
  // docs/design.md#distractor: every beam on the object reads the same draw from U[r − s, r + s], a new one per
  // reading.
  SensorOptions s = quiet();
  s.proximity().beams(8).max_range(3.0);
  ClassTable t = one_class("blue", Shape::kRound, "noise");
  t.materials["noise"] = 0.55;
  t.material_spread["noise"] = 0.35;
  const int n = 4000;
  double sum = 0, sum2 = 0;
  const auto on = hits_object(Modality::kProximity, t, s);
  const auto first = std::find(on.begin(), on.end(), true) - on.begin();
  ASSERT_LT(first, static_cast<std::ptrdiff_t>(on.size()));
  for (int seed = 0; seed < n; ++seed) {
    const auto r = read(Modality::kProximity, t, s, static_cast<uint64_t>(seed));
    const double v = r[first];
    for (size_t i = 0; i < r.size(); ++i) ASSERT_EQ(r[i], on[i] ? r[first] : 0.5f) << i;  // beside it: the wall
    ASSERT_GE(v, 0.2 - 1e-6);
    ASSERT_LE(v, 0.9 + 1e-6);
    sum += v;
    sum2 += v * v;
  }
  // The uniform's mean 0.55 and variance (2s)² / 12 = 0.04083, each within 4 standard errors.
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.55, 4.0 * std::sqrt(0.04083 / n));
  EXPECT_NEAR(var, 0.04083,
              4.0 * 0.7 * 0.7 / std::sqrt(180.0 * n));  // sd of a uniform's sample variance: (2s)²/√(180 n)
  EXPECT_NE(read(Modality::kProximity, t, s, 1)[first], read(Modality::kProximity, t, s, 2)[first]);
  EXPECT_EQ(read(Modality::kProximity, t, s, 1), read(Modality::kProximity, t, s, 1));
}
