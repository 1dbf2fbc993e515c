#pragma once
// The geometry of kaboumd's live view (view::LiveScenes): a request's scene document loaded
// as the daemon loads it (server::LoadTampScene under the configured scene roots) and drawn
// as `kaboum view` draws a scene (tamp/scene_view.h). The last few scenes are kept loaded.

#include <filesystem>
#include <memory>
#include <vector>

#include "kaboum/view/live_feed.h"

namespace kaboum::server {

std::shared_ptr<view::LiveScenes> MakeLiveScenes(std::vector<std::filesystem::path> scene_roots);

}  // namespace kaboum::server
