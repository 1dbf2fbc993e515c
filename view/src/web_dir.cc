#include "kaboum/view/web_dir.h"

#include <cstdlib>
#include <filesystem>

namespace kaboum::view {

std::string FindWebDir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto has_page = [&](const fs::path& dir) {
    return fs::exists(dir / "page" / "index.html", ec);
  };
  if (const char* env = std::getenv("KABOUM_WEB_DIR"); env && has_page(env)) return env;
  fs::path dir = fs::read_symlink("/proc/self/exe", ec).parent_path();
  for (int i = 0; i < 6 && !dir.empty(); ++i) {
    if (has_page(dir / "web")) return (dir / "web").string();
    if (has_page(dir / "share" / "kaboum" / "web"))
      return (dir / "share" / "kaboum" / "web").string();
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return "";
}

}  // namespace kaboum::view
