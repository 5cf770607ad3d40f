#include "scene/build_run.hpp"

#include <stdexcept>

#include "scene/radial.hpp"
#include "scene/sample.hpp"
#include "scene/scene_driver.hpp"

namespace tube {

namespace {

template <class Built>
BuiltRun as_run(Built&& b) {
  return {std::move(b.scene), std::move(b.driver)};
}

}  // namespace

BuiltRun build_run(const RunSpec& spec, std::ostream& log) {
  switch (spec.kind) {
    case RunKind::scene: {
      BuiltRun r{build_scene(spec), nullptr};
      r.driver = make_scene_driver(spec, *r.scene.world, r.scene.driven_bodies);
      return r;
    }
    case RunKind::radial:
      return as_run(build_radial(spec));
    case RunKind::deposition:
      return as_run(build_deposition(spec));
    case RunKind::oedometer:
      return as_run(build_oedometer(spec, log));
  }
  throw std::logic_error("run kind '" + kind_name(spec.kind) + "' has no builder");
}

bool cheap_to_build(const RunSpec& spec) {
  return spec.kind != RunKind::oedometer || spec.oedometer.source == OedometerSpec::Source::file;
}

}  // namespace tube
