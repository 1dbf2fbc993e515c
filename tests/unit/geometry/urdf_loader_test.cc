#include "kaboum/geometry/urdf_loader.h"

#include <fstream>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/testing/data.h"
#include "robot_test_support.h"

namespace kaboum::geometry {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

fs::path UrLikeUrdf() { return testing::SourceDir() / "data/robots/ur_like/ur_like.urdf"; }

std::size_t BoundedPieces(const RobotModel& model) {
  std::size_t n = 0;
  for (const Link& l : model.links()) n += l.convex.size();
  return n;
}

void Write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

// An ASCII STL unit cube [0,1]^3 scaled by `s`.
std::string CubeStl(double s) {
  const double v[8][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                          {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  const int t[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  std::string out = "solid cube\n";
  for (const auto& tri : t) {
    out += "facet normal 0 0 0\nouter loop\n";
    for (int k = 0; k < 3; ++k) {
      out += "vertex " + std::to_string(s * v[tri[k]][0]) + " " + std::to_string(s * v[tri[k]][1]) +
             " " + std::to_string(s * v[tri[k]][2]) + "\n";
    }
    out += "endloop\nendfacet\n";
  }
  return out + "endsolid cube\n";
}

std::string TwoLinkUrdf(const std::string& mesh_uri, const std::string& limit = "lower=\"-1\" upper=\"1\"") {
  return "<robot name=\"two\">\n"
         "  <link name=\"a\"><collision><geometry><mesh filename=\"" + mesh_uri +
         "\"/></geometry></collision></link>\n"
         "  <link name=\"b\"><collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link>\n"
         "  <joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\n"
         "    <axis xyz=\"0 0 1\"/><limit " + limit + " effort=\"1\" velocity=\"1\"/></joint>\n"
         "</robot>\n";
}

// Loading the committed UR-like robot yields its links, six dofs and the requested tool.
TEST(UrdfLoaderTest, LoadsCommittedUrLikeRobot) {
  UrdfLoadOptions options;
  options.tool_link = "tool0";
  const RobotModel model = LoadUrdf(UrLikeUrdf(), options);
  EXPECT_EQ(model.name(), "ur_like");
  EXPECT_EQ(model.num_links(), 9u);
  EXPECT_EQ(model.num_dofs(), 6);
  EXPECT_EQ(model.links()[model.tool_link()].name, "tool0");
  EXPECT_EQ(model.tool_chain_dofs().size(), 6u);
  const Link& upper = model.links()[model.FindLink("upper_arm_link")];
  EXPECT_EQ(upper.convex.size(), 3u);
  // Cylinders are circumscribed 24-gon prisms: they stick out by r (1/cos(π/24) − 1).
  EXPECT_NEAR(upper.convex_error, 0.06 * (1 / std::cos(std::acos(-1.0) / 24) - 1), 1e-12);
  EXPECT_LT(model.convex_error(), 0.001);
  // The cylinder prism encloses the true cylinder: every facet is >= radius from its axis.
  for (const Eigen::Vector4d& plane : upper.convex[0].planes) {
    if (std::abs(plane.z()) < 1e-9) {
      EXPECT_GE(-plane.w(), 0.05 - 1e-9);
    }
  }
  // Adjacent links are never checked against each other.
  for (const auto& [a, b] : model.self_check_pairs()) {
    EXPECT_FALSE(model.links()[a].name == "upper_arm_link" && model.links()[b].name == "forearm_link");
  }
}

// A relative mesh path is loaded through assimp, and its hull is the cube.
TEST(UrdfLoaderTest, LoadsRelativeMeshAndBuildsHull) {
  testing::TempDir dir;
  Write(dir.path() / "meshes/cube.stl", CubeStl(0.2));
  Write(dir.path() / "urdf/two.urdf", TwoLinkUrdf("../meshes/cube.stl"));
  const RobotModel model = LoadUrdf(dir.path() / "urdf/two.urdf", UrdfLoadOptions{.decomposition_epsilon = 0});
  EXPECT_TRUE(std::isinf(model.links()[model.FindLink("a")].convex_error));
  const Link& a = model.links()[model.FindLink("a")];
  EXPECT_EQ(a.mesh.num_triangles(), 12u);
  ASSERT_EQ(a.convex.size(), 1u);
  EXPECT_EQ(a.convex[0].num_vertices(), 8u);
  EXPECT_EQ(a.convex[0].num_planes(), 6u);
  for (const Eigen::Vector4d& p : a.convex[0].planes) {
    EXPECT_NEAR(p.head<3>().norm(), 1.0, 1e-12);
    EXPECT_LE(p.head<3>().dot(Eigen::Vector3d(0.1, 0.1, 0.1)) + p.w(), 0.0);  // centre inside
  }
}

// Mesh links get the bounding convex decomposition by default, through the cache: the
// first load decomposes every mesh, a repeated load reads all of them back (same pieces),
// and the pieces enclose every link vertex.
TEST(UrdfLoaderTest, DecomposesMeshLinksByDefaultThroughTheCache) {
  testing::TempDir dir;
  UrdfLoadOptions options;
  options.cache_directory = dir.path() / "cache";
  UrdfLoadStats first, second;
  const RobotModel a = LoadUrdf(testing_internal::UrLikeMeshUrdf(), options, &first);
  const RobotModel b = LoadUrdf(testing_internal::UrLikeMeshUrdf(), options, &second);
  EXPECT_EQ(first.mesh_elements, 7u);
  EXPECT_EQ(first.decomposed, 7u);
  EXPECT_EQ(first.cache_hits, 0u);
  EXPECT_EQ(second.decomposed, 0u);
  EXPECT_EQ(second.cache_hits, 7u);
  EXPECT_EQ(second.decomposition_seconds, 0.0);
  EXPECT_EQ(first.convex_pieces, second.convex_pieces);
  RecordProperty("pieces", static_cast<int>(first.convex_pieces));
  RecordProperty("decomposition_ms", static_cast<int>(1000 * first.decomposition_seconds));
  EXPECT_EQ(a.convex_error(), kDefaultLinkEpsilon);
  for (std::size_t l = 0; l < a.num_links(); ++l) {
    const Link& la = a.links()[l];
    const Link& lb = b.links()[l];
    ASSERT_EQ(la.convex.size(), lb.convex.size()) << la.name;
    for (std::size_t k = 0; k < la.convex.size(); ++k) EXPECT_EQ(la.convex[k].vertices, lb.convex[k].vertices);
    // Every link vertex lies in some piece (independent check: the pieces' planes).
    for (const Eigen::Vector3d& v : la.mesh.vertices) {
      bool inside = false;
      for (const ConvexPolytope& p : la.convex) {
        bool in = !p.planes.empty();
        for (const Eigen::Vector4d& plane : p.planes) in = in && plane.head<3>().dot(v) + plane.w() <= 1e-9;
        inside = inside || in;
      }
      EXPECT_TRUE(inside) << la.name;
    }
    // The generated links are closed, non-convex meshes: the decomposition has several pieces
    // where one hull would stick out by more than ε.
    if (!la.mesh.triangles.empty()) {
      EXPECT_TRUE(AnalyzeTopology(la.mesh).closed()) << la.name;
    }
  }
  // One hull per mesh: fewer pieces, unknown error.
  const RobotModel hulls = LoadUrdf(testing_internal::UrLikeMeshUrdf(), UrdfLoadOptions{.decomposition_epsilon = 0});
  EXPECT_TRUE(std::isinf(hulls.convex_error()));
  EXPECT_LT(BoundedPieces(hulls), first.convex_pieces);
}

// The ε budget: ε_d = ε/2 − margin, and out-of-range inputs are refused.
TEST(UrdfLoaderTest, LinkModelEpsilonSplitsTheBudget) {
  EXPECT_DOUBLE_EQ(LinkModelEpsilon(0.02), kDefaultLinkEpsilon);
  EXPECT_DOUBLE_EQ(LinkModelEpsilon(0.03, 0.005), 0.01);
  EXPECT_THROW(LinkModelEpsilon(0.0), InvalidArgument);
  EXPECT_THROW(LinkModelEpsilon(0.02, 0.01), InvalidArgument);
  EXPECT_THROW(LinkModelEpsilon(0.02, -0.001), InvalidArgument);
  EXPECT_THAT([&] { LoadUrdf(UrLikeUrdf(), UrdfLoadOptions{.decomposition_epsilon = 1e-6}); },
              ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("decomposition_epsilon")));
}

// package:// URIs resolve through the options' package map.
TEST(UrdfLoaderTest, ResolvesPackageUri) {
  testing::TempDir dir;
  Write(dir.path() / "pkg/meshes/cube.stl", CubeStl(0.1));
  Write(dir.path() / "pkg/urdf/two.urdf", TwoLinkUrdf("package://mypkg/meshes/cube.stl"));
  UrdfLoadOptions options;
  options.cache_directory = dir.path() / "cache";
  options.packages["mypkg"] = dir.path() / "pkg";
  EXPECT_EQ(LoadUrdf(dir.path() / "pkg/urdf/two.urdf", options).links()[0].mesh.num_triangles(), 12u);
  options.packages.clear();
  EXPECT_THAT([&] { LoadUrdf(dir.path() / "pkg/urdf/two.urdf", options); },
              ::testing::ThrowsMessage<InvalidArgument>(AllOf(HasSubstr("mypkg"), HasSubstr("link 'a'"))));
}

// Malformed XML: a ParseError with the file, line and what is wrong.
TEST(UrdfLoaderTest, MalformedXmlNamesFileAndLine) {
  testing::TempDir dir;
  Write(dir.path() / "urdf/bad.urdf", "<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n");
  try {
    LoadUrdf(dir.path() / "urdf/bad.urdf");
    FAIL() << "expected ParseError";
  } catch (const ParseError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("bad.urdf"), HasSubstr("malformed XML")));
    EXPECT_GT(e.where().line, 0u);
  }
}

// A mesh file that does not exist: IoError naming the link and the mesh.
TEST(UrdfLoaderTest, MissingMeshFileIsIoError) {
  testing::TempDir dir;
  Write(dir.path() / "urdf/two.urdf", TwoLinkUrdf("../meshes/nothere.stl"));
  EXPECT_THAT([&] { LoadUrdf(dir.path() / "urdf/two.urdf"); },
              ::testing::ThrowsMessage<IoError>(AllOf(HasSubstr("two.urdf"), HasSubstr("link 'a'"),
                                                      HasSubstr("nothere.stl"), HasSubstr("does not exist"))));
}

// A mesh path escaping the allowed roots is refused even if the file exists.
TEST(UrdfLoaderTest, MeshPathEscapingRootsIsRefused) {
  testing::TempDir dir;
  Write(dir.path() / "outside/cube.stl", CubeStl(0.1));
  Write(dir.path() / "robot/urdf/two.urdf", TwoLinkUrdf("../../outside/cube.stl"));
  EXPECT_THAT([&] { LoadUrdf(dir.path() / "robot/urdf/two.urdf"); },
              ::testing::ThrowsMessage<InvalidArgument>(
                  AllOf(HasSubstr("two.urdf"), HasSubstr("link 'a'"), HasSubstr("outside the allowed roots"))));
  // An absolute path outside is refused too.
  Write(dir.path() / "robot/urdf/abs.urdf", TwoLinkUrdf("/etc/passwd"));
  EXPECT_THROW(LoadUrdf(dir.path() / "robot/urdf/abs.urdf"), InvalidArgument);
}

// Reversed joint limits: a ParseError naming the joint and both values.
TEST(UrdfLoaderTest, ReversedLimitsAreRejected) {
  testing::TempDir dir;
  Write(dir.path() / "meshes/cube.stl", CubeStl(0.1));
  Write(dir.path() / "urdf/two.urdf", TwoLinkUrdf("../meshes/cube.stl", "lower=\"2\" upper=\"-1\""));
  try {
    LoadUrdf(dir.path() / "urdf/two.urdf");
    FAIL() << "expected ParseError";
  } catch (const ParseError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("two.urdf"), HasSubstr("joint 'j'"), HasSubstr("reversed limits")));
    EXPECT_EQ(e.where().line, 5u);  // the <limit> element
  }
}

// Kinematic loops (a link with two parents, or a cycle) are rejected with the joint names.
TEST(UrdfLoaderTest, KinematicLoopIsRejected) {
  const std::string two_parents =
      "<robot name=\"loop\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>\n"
      "<joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"
      "<joint name=\"j2\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint>\n"
      "<joint name=\"j3\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint>\n"
      "</robot>";
  EXPECT_THAT([&] { ParseUrdf(two_parents, "loop.urdf"); },
              ::testing::ThrowsMessage<ParseError>(AllOf(HasSubstr("loop.urdf:4"), HasSubstr("kinematic loop"),
                                                         HasSubstr("j2"), HasSubstr("j3"))));
  const std::string cycle =
      "<robot name=\"cyc\"><link name=\"r\"/><link name=\"a\"/><link name=\"b\"/>\n"
      "<joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"
      "<joint name=\"j2\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint>\n"
      "</robot>";
  EXPECT_THAT([&] { ParseUrdf(cycle, "cyc.urdf"); },
              ::testing::ThrowsMessage<ParseError>(AllOf(HasSubstr("cyc.urdf"), HasSubstr("kinematic loop"))));
}

// Other structural errors name the element: unknown joint type, undefined link.
TEST(UrdfLoaderTest, StructuralErrorsNameTheElement) {
  const std::string floating =
      "<robot name=\"f\"><link name=\"a\"/><link name=\"b\"/>\n"
      "<joint name=\"free\" type=\"floating\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>";
  EXPECT_THAT([&] { ParseUrdf(floating, "f.urdf"); },
              ::testing::ThrowsMessage<ParseError>(AllOf(HasSubstr("f.urdf:2"), HasSubstr("'free'"), HasSubstr("floating"))));
  const std::string undefined =
      "<robot name=\"u\"><link name=\"a\"/>\n"
      "<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"ghost\"/></joint></robot>";
  EXPECT_THAT([&] { ParseUrdf(undefined, "u.urdf"); },
              ::testing::ThrowsMessage<ParseError>(AllOf(HasSubstr("ghost"), HasSubstr("not defined"))));
}

// Mimic, prismatic and continuous joints: the mimic follows its source in FK.
TEST(UrdfLoaderTest, MimicPrismaticAndContinuousJoints) {
  const std::string xml =
      "<robot name=\"m\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><link name=\"d\"/>\n"
      "<joint name=\"spin\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 1\"/></joint>\n"
      "<joint name=\"f1\" type=\"prismatic\"><parent link=\"b\"/><child link=\"c\"/><axis xyz=\"1 0 0\"/>"
      "<limit lower=\"0\" upper=\"0.04\" effort=\"1\" velocity=\"1\"/></joint>\n"
      "<joint name=\"f2\" type=\"prismatic\"><parent link=\"b\"/><child link=\"d\"/><axis xyz=\"-1 0 0\"/>"
      "<limit lower=\"0\" upper=\"0.04\" effort=\"1\" velocity=\"1\"/><mimic joint=\"f1\" multiplier=\"2\" offset=\"0.01\"/></joint>\n"
      "</robot>";
  const RobotModel model = ParseUrdf(xml, "m.urdf");
  ASSERT_EQ(model.num_dofs(), 2);
  EXPECT_TRUE(std::isinf(model.lower_limits()[0]));
  std::vector<Pose> X;
  Eigen::VectorXd q(2);
  q << 0.0, 0.03;
  ComputeLinkPoses(model, Pose::Identity(), q, &X);
  EXPECT_NEAR(X[model.FindLink("c")].translation().x(), 0.03, 1e-12);
  EXPECT_NEAR(X[model.FindLink("d")].translation().x(), -(2 * 0.03 + 0.01), 1e-12);
}

// <limit velocity> becomes the joint's velocity limit (rad/s, m/s); velocity 0 (urdfdom's
// "unspecified") and a joint without <limit> have none (+inf).
TEST(UrdfLoaderTest, VelocityLimitsFromUrdf) {
  const std::string xml =
      "<robot name=\"v\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><link name=\"d\"/>\n"
      "<joint name=\"j1\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 1\"/>"
      "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1.75\"/></joint>\n"
      "<joint name=\"j2\" type=\"prismatic\"><parent link=\"b\"/><child link=\"c\"/><axis xyz=\"1 0 0\"/>"
      "<limit lower=\"0\" upper=\"0.5\" effort=\"1\" velocity=\"0\"/></joint>\n"
      "<joint name=\"j3\" type=\"continuous\"><parent link=\"c\"/><child link=\"d\"/><axis xyz=\"0 0 1\"/></joint>\n"
      "</robot>";
  const RobotModel model = ParseUrdf(xml, "v.urdf");
  ASSERT_EQ(model.velocity_limits().size(), 3);
  EXPECT_EQ(model.velocity_limits()[0], 1.75);
  EXPECT_TRUE(std::isinf(model.velocity_limits()[1]));
  EXPECT_TRUE(std::isinf(model.velocity_limits()[2]));
  EXPECT_EQ(model.joints()[static_cast<std::size_t>(model.FindJoint("j1"))].max_velocity, 1.75);
  // A hand-built model must not claim a non-positive limit.
  std::vector<Joint> joints = model.joints();
  joints[0].max_velocity = 0.0;
  EXPECT_THAT([&] { RobotModel("bad", model.links(), joints); },
              ::testing::ThrowsMessage<InvalidArgument>(AllOf(HasSubstr("j1"), HasSubstr("velocity limit"))));
}

// The real UR5 and Panda URDFs load with meshes from ../shared/data.
TEST(UrdfLoaderTest, LoadsSharedUr5AndPanda) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  KABOUM_REQUIRE_SHARED_DATA("robots/panda");
  const RobotModel ur5 = testing_internal::LoadTestRobot(
      testing::SharedData("robots/ur5/urdf/ur5_robot.local.urdf"), "tool0");
  EXPECT_EQ(ur5.num_dofs(), 6);
  EXPECT_EQ(ur5.convex_error(), kDefaultLinkEpsilon);
  // The UR5's <limit velocity>: 3.15 rad/s for the three large joints, 3.2 for the wrist.
  Eigen::VectorXd ur5_velocity(6);
  ur5_velocity << 3.15, 3.15, 3.15, 3.2, 3.2, 3.2;
  EXPECT_EQ(ur5.velocity_limits(), ur5_velocity);
  const RobotModel panda = testing_internal::LoadTestRobot(
      testing::SharedData("robots/panda/urdf/panda.local.urdf"), "panda_hand");
  EXPECT_EQ(panda.convex_error(), kDefaultLinkEpsilon);
  EXPECT_EQ(panda.num_dofs(), 8);  // 7 arm joints + one finger (the other mimics it)
  EXPECT_EQ(panda.tool_chain_dofs().size(), 7u);
  for (const Link& link : panda.links()) {
    if (!link.mesh.triangles.empty()) {
      EXPECT_FALSE(link.convex.empty()) << link.name;
    }
  }
}

}  // namespace
}  // namespace kaboum::geometry
