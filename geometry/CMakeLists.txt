# kaboum_geometry: meshes, bounding meshes, bounding convex decomposition, convex sets,
# GJK predicates and broad phase, robots (URDF), FK/IK, swept volumes, exact baseline.
kaboum_add_library(kaboum_geometry ALIAS kaboum::geometry
  DEPS_PUBLIC kaboum::common Eigen3::Eigen
  DEPS_PRIVATE fcl ccd assimp::assimp urdfdom::urdfdom tinyxml Qhull::qhull_r
               nlohmann_json::nlohmann_json Threads::Threads)
