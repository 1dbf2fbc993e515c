#pragma once
// The geometry of kaboumd's live view (view::LiveScenes): a request's scene taken from the
// daemon's scene store (the World its planning preprocessed: a memory hit, no second
// preprocessing) and drawn as `kaboum view` draws a scene (tamp/scene_view.h). The drawn
// documents of the last few scenes are kept.

#include <memory>

#include "kaboum/server/scene_store.h"
#include "kaboum/view/live_feed.h"

namespace kaboum::server {

/// `scenes` must outlive the returned object's use.
std::shared_ptr<view::LiveScenes> MakeLiveScenes(SceneStore& scenes);

}  // namespace kaboum::server
