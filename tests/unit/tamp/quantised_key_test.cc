#include "kaboum/tamp/quantised_key.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

constexpr double kRes = QuantisedKey::kResolution;

QuantisedKey KeyOf(double v) {
  QuantisedKey k;
  k.Add(v);
  return k;
}

// -0, +0 and sign noise far below the resolution give one key; the "%.6f" keys printed
// "-0.000000" for -1e-17 and split 0.5000004999 / 0.5000005001 (2e-10 apart).
TEST(QuantisedKeyTest, NegativeZeroAndNoiseBelowTheResolutionGiveEqualKeys) {
  for (double v : {-0.0, 1e-17, -1e-17, 0.4 * kRes, -0.4 * kRes})
    EXPECT_EQ(KeyOf(v), KeyOf(0.0)) << v;
  EXPECT_EQ(KeyOf(0.5000004999), KeyOf(0.5000005001));
  Eigen::VectorXd q(3), q_noisy(3);
  q << 0.0, 1.25, -2.5;
  q_noisy << -0.0, 1.25 + 1e-13, -2.5 - 1e-13;
  QuantisedKey a, b;
  a.Add(q);
  b.Add(q_noisy);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.Hash(), b.Hash());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << 0.6, -0.2, 0.1;
  Eigen::Isometry3d X_noisy = X;
  X_noisy.linear() = Eigen::AngleAxisd(1e-13, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_noisy.translation().x() += 1e-12;
  EXPECT_EQ(QuantisedKey().Add(X), QuantisedKey().Add(X_noisy));
}

// Property against the distance oracle, seeded: equal keys mean the values are within the
// resolution, values more than the resolution apart never share a key, and values in the
// same quantum cell (well inside it) always do.
TEST(QuantisedKeyTest, KeysAreEqualExactlyWithinTheResolution) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> value(-7.0, 7.0), gap(0.0, 3.0 * kRes),
      inside(-0.2 * kRes, 0.2 * kRes);
  int equal = 0, different = 0;
  for (int i = 0; i < 20000; ++i) {
    const double a = value(rng);
    const double b = a + (i % 2 ? 1 : -1) * gap(rng);
    if (KeyOf(a) == KeyOf(b)) {
      ++equal;
      EXPECT_LE(std::abs(a - b), kRes * (1 + 1e-6)) << a << " " << b;
    } else {
      ++different;
    }
    if (std::abs(a - b) > kRes * (1 + 1e-6)) {
      EXPECT_NE(KeyOf(a), KeyOf(b)) << a << " " << b;
    }
    // A cell centre and points well inside its cell.
    const double centre = std::round(a / kRes) * kRes;
    EXPECT_EQ(KeyOf(centre + inside(rng)), KeyOf(centre + inside(rng))) << centre;
  }
  // Both outcomes occur (the gap straddles the resolution).
  EXPECT_GT(equal, 1000);
  EXPECT_GT(different, 1000);
}

// Names and configurations are length-delimited, NaN / infinities do not collide with
// finite values, and the hash is the same on every platform (a pinned value).
TEST(QuantisedKeyTest, AppendsAreUnambiguousAndHashIsStable) {
  EXPECT_NE(QuantisedKey().Add("ab").Add("c"), QuantisedKey().Add("a").Add("bc"));
  EXPECT_NE(QuantisedKey().Add("robot_with_long_name"), QuantisedKey().Add("robot_with_long_namf"));
  Eigen::VectorXd q2(2), q1(1);
  q2 << 1, 2;
  q1 << 1;
  Eigen::VectorXd q1b(1);
  q1b << 2;
  EXPECT_NE(QuantisedKey().Add(q2), QuantisedKey().Add(q1).Add(q1b));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(KeyOf(nan), KeyOf(nan));
  EXPECT_NE(KeyOf(nan), KeyOf(0.0));
  EXPECT_NE(KeyOf(inf), KeyOf(-inf));
  EXPECT_EQ(KeyOf(1e300), KeyOf(inf));
  EXPECT_NE(KeyOf(9e9), KeyOf(inf));
  EXPECT_EQ(QuantisedKey::Quantise(1.5), 1500000000);
  EXPECT_EQ(QuantisedKey::Quantise(-3.7e-9), -4);
  EXPECT_EQ(QuantisedKey::Quantise(2.6e-9), 3);
  QuantisedKey k;
  k.AddInt(3).Add("can").Add(0.25);
  EXPECT_EQ(k.Hash(), QuantisedKey().AddInt(3).Add("can").Add(0.25 + 1e-14).Hash());
  EXPECT_EQ(k.Hash(), 12941314444498559775ull) << k.Hash();
}

Scene RemoveScene() {
  const auto path = testing::SourceDir() / "scenarios" / "remove_n" / "scene.json";
  std::ifstream in(path);
  nlohmann::json j = nlohmann::json::parse(in);
  for (auto& robot : j["robots"]) robot.erase("prefer");
  return ParseScene(j.dump(), path);
}

// The World's caches use the key: a pick at a pose with sub-resolution noise (and -0
// entries) is served from the grasp and sweep caches with the same motion; a pose 1e-6 m
// away is a new query. The state map interns -0 and +0 joint values as one state.
TEST(QuantisedKeyTest, WorldCachesAndStateMapShareKeysWithinTheResolution) {
  const World world(RemoveScene());
  const auto& o = world.scene().objects.front();
  const auto m = PickMotion(world, 0, o.type, o.X_WO);
  ASSERT_TRUE(m.has_value());
  EXPECT_FALSE(MotionCollides(world, *m, MotionCheckRequest::Environment()));
  const GeometryStats before = world.stats();
  Pose X_noisy = o.X_WO;
  X_noisy.translation() += Eigen::Vector3d(1e-12, -1e-12, 0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (X_noisy.linear()(i, j) == 0) X_noisy.linear()(i, j) = -0.0;
  const auto again = PickMotion(world, 0, o.type, X_noisy);
  ASSERT_TRUE(again.has_value());
  EXPECT_FALSE(MotionCollides(world, *again, MotionCheckRequest::Environment()));
  const GeometryStats after = world.stats();
  EXPECT_EQ(after.grasp_cache_hits, before.grasp_cache_hits + 1);
  EXPECT_EQ(after.predicate_cache_hits, before.predicate_cache_hits + 1);
  EXPECT_EQ(after.ik_calls, before.ik_calls);
  ASSERT_EQ(again->waypoints.size(), m->waypoints.size());
  for (std::size_t i = 0; i < m->waypoints.size(); ++i)
    EXPECT_EQ(again->waypoints[i], m->waypoints[i]);
  Pose X_moved = o.X_WO;
  X_moved.translation().x() += 1e-6;
  PickMotion(world, 0, o.type, X_moved);
  EXPECT_EQ(world.stats().grasp_cache_hits, after.grasp_cache_hits);
  EXPECT_GT(world.stats().ik_calls, after.ik_calls);

  StateMap map(world);
  GeometricState s = InitialState(world);
  s.q[0][0] = 0.0;
  const std::string symbol = map.Intern(s);
  s.q[0][0] = -0.0;
  EXPECT_EQ(map.Intern(s), symbol);
  s.q[0][0] = -1e-17;
  EXPECT_EQ(map.Intern(s), symbol);
  s.q[0][0] = 2 * kRes;
  EXPECT_NE(map.Intern(s), symbol);
}

}  // namespace
}  // namespace kaboum::tamp
