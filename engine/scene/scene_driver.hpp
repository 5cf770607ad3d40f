// The driver of a plain scene run (kind "scene"): explicit bodies, walls and
// shells, run for spec.scene.duration, recording SceneHistory's columns.
#pragma once

#include <memory>
#include <vector>

#include "scene/driver.hpp"
#include "spec/spec.hpp"

namespace tube {

std::unique_ptr<RunDriver> make_scene_driver(const RunSpec& spec, const World& w,
                                             const std::vector<int>& driven_bodies);

}  // namespace tube
