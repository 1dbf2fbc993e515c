# kaboum_view: the read-only HTTP server of the 3D view (cpp-httplib, Debian's
# libcpp-httplib-dev), used by `kaboum view`, and the live feed of `kaboumd --http` (a DDS
# client of the daemon's status topics).
kaboum_add_library(kaboum_view ALIAS kaboum::view
  DEPS_PUBLIC kaboum::common kaboum::protocol nlohmann_json::nlohmann_json
  DEPS_PRIVATE PkgConfig::HTTPLIB Threads::Threads)
