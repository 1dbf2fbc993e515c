# kaboum_view: the read-only HTTP server of the 3D view (cpp-httplib, Debian's
# libcpp-httplib-dev), used by `kaboum view`.
kaboum_add_library(kaboum_view ALIAS kaboum::view
  DEPS_PUBLIC kaboum::common
  DEPS_PRIVATE PkgConfig::HTTPLIB Threads::Threads)
