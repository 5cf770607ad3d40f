// What one run kind adds to the common run loop of run.cpp: its history
// columns, when it is finished, and its summary. The loop steps the World,
// records history and snapshots, reports bond breaks and writes the results.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/blob.hpp"
#include "world/world.hpp"

namespace tube {

class RunDriver {
 public:
  virtual ~RunDriver() = default;
  // History columns (common ones first, see observe/history.hpp) and units.
  virtual const std::vector<std::string>& names() const = 0;
  virtual const std::vector<std::string>& units() const = 0;
  virtual std::vector<double> row(const World& w) const = 0;
  // Called after every step (and once before the first).
  virtual void observe(const World& w) = 0;
  // Called before every step, after finished() said no: what the run kind
  // imposes on the world from what it observed (a servo-controlled plate's
  // velocity, say). Must depend only on the world and the driver's saved state,
  // so that a resumed run takes the same steps.
  virtual void control(World& /*w*/) {}
  virtual bool finished(const World& w) const = 0;
  // Progress in [0, 1] for the progress lines (an estimate for open-ended runs).
  virtual double fraction(const World& w) const = 0;
  // Adds the kind's results to the summary.
  virtual void summarize(const World& w, nlohmann::json& summary) const = 0;
  // What the run fixed at its start and a reader needs while it runs (summary
  // names and units, schemas/quantities.json): sent with every progress record.
  virtual nlohmann::json constants() const { return nlohmann::json::object(); }
  // One line for the log: what is being run.
  virtual std::string describe(const World& w) const = 0;
  // Checkpoints: the driver's own mutable state, bit for bit (the World saves
  // its own). load() is called on a driver built from the same spec.
  virtual void save(BlobWriter& out) const = 0;
  virtual void load(BlobReader& in) = 0;
};

}  // namespace tube
