// libFuzzer target for the daemon's scene document (server/src/scene_store.cc): the input is
// the scene text of a PlanRequest or of a chunked upload. SceneStore::Get must either
// return a scene or throw InvalidArgument whose message starts "bad scene:" (its
// contract), never crash or throw anything else; a second Get is a memory hit of the same
// scene. Independently, the text split into chunks (MakeChunks) and reassembled in reverse
// order (ChunkAssembler) must give back exactly the input.

#include <string>

#include "fuzz_support.h"
#include "kaboum/server/scene_store.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kaboum;
  const std::string text(reinterpret_cast<const char*>(data), size);
  server::SceneStore store;  // memory only, fresh per input
  try {
    const server::SceneLookup first = store.Get(text);
    fuzz::Require(first.source == server::SceneSource::kPreprocessed && first.scene != nullptr);
    fuzz::Require(first.scene->execution.is_object());
    const server::SceneLookup again = store.Get(text);
    fuzz::Require(again.source == server::SceneSource::kMemory && again.scene == first.scene);
  } catch (const InvalidArgument& e) {
    fuzz::Require(std::string_view(e.what()).find("bad scene:") != std::string_view::npos);
  }

  const auto chunks = server::MakeChunks(text, 1 + size % 61);
  server::ChunkAssembler assembler;
  std::optional<std::string> whole;
  for (auto it = chunks.rbegin(); it != chunks.rend(); ++it) {
    fuzz::Require(!whole.has_value());
    whole = assembler.Add(*it, size);
  }
  fuzz::Require(whole.has_value() && *whole == text);
  return 0;
}
