#pragma once
/// @file
/// Where the view's web folder is (`kaboum view`, `kaboumd --http`).

#include <string>

namespace kaboum::view {

/// The view's web folder (with page/index.html and node_modules/three): KABOUM_WEB_DIR, else
/// `web/` or `share/kaboum/web/` in a folder above the executable; "" if none is found.
std::string FindWebDir();

}  // namespace kaboum::view
