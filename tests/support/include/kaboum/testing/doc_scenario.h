#pragma once
/// @file
/// The tutorial scenario of docs/own_robot.md, built from the text's own snippets: every
/// fenced block whose info string has `file=NAME` is a file of the scenario folder, written
/// next to a copy of the generated robots (scenarios/robots), as the tutorial lays it out.

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "kaboum/testing/data.h"

namespace kaboum::testing {

/// NAME → text of every fenced block of `markdown` whose info string has `file=NAME`.
inline std::map<std::string, std::string> FileBlocks(const std::filesystem::path& markdown) {
  std::ifstream in(markdown);
  std::map<std::string, std::string> blocks;
  std::string line, current;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) {
      if (inside) {
        inside = false;
        current.clear();
        continue;
      }
      inside = true;
      const std::size_t at = line.find("file=");
      if (at != std::string::npos) current = line.substr(at + 5);
      continue;
    }
    if (inside && !current.empty()) blocks[current] += line + "\n";
  }
  return blocks;
}

/// Writes the tutorial's scenario under `root` (root/my_cell with the blocks, root/robots
/// with the generated robots) and returns root/my_cell.
inline std::filesystem::path WriteOwnRobotScenario(const std::filesystem::path& root) {
  std::filesystem::create_directories(root / "my_cell");
  std::filesystem::copy(SourceDir() / "scenarios" / "robots", root / "robots");
  for (const auto& [name, text] : FileBlocks(SourceDir() / "docs" / "own_robot.md"))
    std::ofstream(root / "my_cell" / name) << text;
  return root / "my_cell";
}

}  // namespace kaboum::testing
