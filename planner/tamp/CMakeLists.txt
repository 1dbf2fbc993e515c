# kaboum_tamp: the TAMP binding (scene files, generic robotics externs, symbolic-geometric
# state map, motion generation). The only place where the planner meets geometry.
# It uses its own primitive-shape geometry (collision.h, kinematics.h) and does not link
# kaboum::geometry yet, so work in progress there cannot break it.
kaboum_add_library(kaboum_tamp ALIAS kaboum::tamp
  DEPS_PUBLIC kaboum::planner Eigen3::Eigen
  DEPS_PRIVATE nlohmann_json::nlohmann_json urdfdom::urdfdom ccd fcl)
