#include "scene/scene_driver.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "observe/history.hpp"

namespace tube {

namespace {

// The plain scene: explicit bodies, walls, shells; runs for `duration`.
class SceneDriver : public RunDriver {
 public:
  SceneDriver(const RunSpec& spec, const World& w, const std::vector<int>& driven)
      : hist_(w, driven),
        duration_(spec.scene.duration),
        adaptive_(w.params().adaptive_dt_fraction > 0),
        total_(std::max<std::int64_t>(
            1, static_cast<std::int64_t>(std::ceil(spec.scene.duration / w.params().dt - 1e-9)))) {}
  const std::vector<std::string>& names() const override { return hist_.names(); }
  const std::vector<std::string>& units() const override { return hist_.units(); }
  std::vector<double> row(const World& w) const override { return hist_.row(w); }
  void observe(const World&) override {}
  // A fixed step: exactly ceil(duration / dt) steps. An adaptive one: until the
  // clock reaches the duration (to round-off).
  bool finished(const World& w) const override {
    return adaptive_ ? w.time() >= duration_ * (1 - 1e-12) : w.step_count() >= total_;
  }
  double fraction(const World& w) const override {
    return adaptive_ ? std::min(1.0, w.time() / duration_)
                     : static_cast<double>(w.step_count()) / static_cast<double>(total_);
  }
  void summarize(const World& w, nlohmann::json& s) const override {
    nlohmann::json walls = nlohmann::json::object();
    for (const Wall& wl : w.walls()) walls[wl.name] = {wl.force.x(), wl.force.y(), wl.force.z()};
    s["wall_forces"] = walls;
    s["fragments"] = w.fragment_count();
    s["broken_interfaces"] = w.broken_interfaces();
  }
  void save(BlobWriter&) const override {}  // nothing mutable: the World holds it all
  void load(BlobReader&) override {}
  std::string describe(const World& w) const override {
    std::ostringstream os;
    os << "scene with " << w.body_count() << " bodies, " << w.walls().size() << " walls, "
       << w.bonds().size() << " bonds";
    return os.str();
  }

 private:
  SceneHistory hist_;
  double duration_;
  bool adaptive_;
  std::int64_t total_;
};

}  // namespace

std::unique_ptr<RunDriver> make_scene_driver(const RunSpec& spec, const World& w,
                                             const std::vector<int>& driven_bodies) {
  return std::make_unique<SceneDriver>(spec, w, driven_bodies);
}

}  // namespace tube
