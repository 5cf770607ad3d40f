#include "scene/contact_load.hpp"

#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace tube {

namespace {

// Quantiles of a sample (nearest rank), as JSON; null when empty.
nlohmann::json spread(std::vector<double> v) {
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))]; };
  double sum = 0;
  for (double x : v) sum += x;
  return {{"mean", sum / static_cast<double>(v.size())}, {"p50", at(0.5)}, {"p90", at(0.9)},
          {"p99", at(0.99)}, {"max", v.back()}};
}

const char* kind_name(ContactSample::Kind k) {
  switch (k) {
    case ContactSample::Kind::vertex_vertex: return "vertex_vertex";
    case ContactSample::Kind::vertex_edge: return "vertex_edge";
    case ContactSample::Kind::vertex_face: return "vertex_face";
    case ContactSample::Kind::edge_edge: return "edge_edge";
    case ContactSample::Kind::wall: return "wall";
  }
  return "?";
}

}  // namespace

nlohmann::json contact_load_report(const World& w) {
  const std::vector<ContactSample> samples = w.contact_samples();
  double total = 0, total_bodies = 0;
  for (const ContactSample& s : samples) {
    total += s.normal_force;
    if (s.b >= 0) total_bodies += s.normal_force;
  }
  auto share = [](double part, double whole) { return whole > 0 ? part / whole : 0.0; };

  // By closest-feature kind: count, the elastic normal force and overlap / r.
  nlohmann::json kinds = nlohmann::json::object();
  for (int k = 0; k <= static_cast<int>(ContactSample::Kind::wall); ++k) {
    const auto kind = static_cast<ContactSample::Kind>(k);
    std::vector<double> rel;
    double force = 0;
    for (const ContactSample& s : samples)
      if (s.kind == kind) {
        rel.push_back(s.overlap / s.rounding);
        force += s.normal_force;
      }
    kinds[kind_name(kind)] = {{"count", rel.size()},
                              {"normal_force_N", force},
                              {"normal_force_share", share(force, total)},
                              {"overlap_over_r", spread(rel)}};
  }

  // Body pairs: how many sub-element contacts each touching pair has, and the
  // share of the body-body normal force carried by pairs with that many; pairs
  // inside one shell (sectors of a broken cluster) apart from those between shells.
  std::map<std::pair<int, int>, std::pair<int, double>> pairs;  // (a, b) -> (contacts, force)
  for (const ContactSample& s : samples) {
    if (s.b < 0) continue;
    auto& p = pairs[{s.a, s.b}];
    ++p.first;
    p.second += s.normal_force;
  }
  constexpr int kMax = 6;  // the last bin: 6 or more
  std::array<int, kMax + 1> npairs{};
  std::array<double, kMax + 1> nforce{};
  int inside = 0, between = 0;
  double inside_force = 0, between_force = 0;
  std::vector<double> per_pair_force;
  for (const auto& [ab, p] : pairs) {
    const int bin = std::min(p.first, kMax);
    ++npairs[bin];
    nforce[bin] += p.second;
    per_pair_force.push_back(p.second);
    const int ca = w.cluster(ab.first), cb = w.cluster(ab.second);
    if (ca >= 0 && ca == cb) {
      ++inside;
      inside_force += p.second;
    } else {
      ++between;
      between_force += p.second;
    }
  }
  nlohmann::json by_count = nlohmann::json::array();
  for (int k = 1; k <= kMax; ++k)
    by_count.push_back({{"contacts", k == kMax ? std::to_string(kMax) + "+" : std::to_string(k)},
                        {"pairs", npairs[k]},
                        {"normal_force_share", share(nforce[k], total_bodies)}});
  const double mean_contacts =
      pairs.empty() ? 0.0 : static_cast<double>(samples.size() - std::count_if(samples.begin(), samples.end(), [](const ContactSample& s) { return s.b < 0; })) / static_cast<double>(pairs.size());

  // Walls: contacts and normal force per wall.
  nlohmann::json walls = nlohmann::json::object();
  for (size_t k = 0; k < w.walls().size(); ++k) {
    int count = 0;
    double force = 0;
    for (const ContactSample& s : samples)
      if (s.b == -1 - static_cast<int>(k)) {
        ++count;
        force += s.normal_force;
      }
    walls[w.walls()[k].name] = {{"count", count}, {"normal_force_N", force}};
  }

  // Intact bonds: how many are compressed (f_I > 0, Eq. 2.1) and what they carry.
  int intact = 0, compressed = 0;
  double compression = 0, tension = 0;
  for (const BondInterface& f : w.interfaces()) {
    if (!f.intact) continue;
    for (int k = f.bond0; k < f.bond1; ++k) {
      const double fI = w.bonds()[k].fI;
      ++intact;
      if (fI > 0) {
        ++compressed;
        compression += fI;
      } else {
        tension -= fI;
      }
    }
  }

  return {{"active_contacts", samples.size()},
          {"normal_force_N", total},
          {"by_kind", kinds},
          {"body_pairs",
           {{"touching", pairs.size()},
            {"mean_contacts_per_pair", mean_contacts},
            {"by_contact_count", by_count},
            {"normal_force_per_pair_N", spread(per_pair_force)},
            {"inside_one_shell", {{"pairs", inside}, {"normal_force_share", share(inside_force, total_bodies)}}},
            {"between_shells", {{"pairs", between}, {"normal_force_share", share(between_force, total_bodies)}}}}},
          {"walls", walls},
          {"bonds",
           {{"intact", intact},
            {"compressed", compressed},
            {"compression_N", compression},
            {"tension_N", tension}}}};
}

}  // namespace tube
