// The contact history of the World's neighbour list over a rebuild (stages of
// World::rebuild_neighbor_list, world/neighbor_list.cpp): the kept listings and
// the new ones merged in pair order, each new listing taking over the
// tangential springs of its contacts in the old list; the same for the wall
// contacts. Active contacts of the old list that the new one lacks are counted
// (Diagnostics::lost_contacts).
#include <tuple>

#include "world/listing.hpp"
#include "world/world.hpp"

namespace tube {

using listing::pack;

World::Listing World::merge_listing(const Listing& fresh, const Relisting& relisted, bool sleep_ok,
                                    std::int64_t* expected_out, std::int64_t* found_out) const {
  // The kept pairs and the new ones, in pair order (a, b).
  // A pair listed anew takes over the tangential history (ft, active, kind) of
  // the contacts of the same identity in its old listing: vertex contacts by
  // vertex, edge contacts by (edge of a, edge of b), both in ascending order in
  // each pair. Active contacts of a dropped listing that the new one lacks are
  // counted as lost.
  const std::vector<std::uint8_t>& anew = relisted.anew;
  Listing m;
  m.pairs.reserve(cache_.pairs.size() + fresh.pairs.size());
  m.vc.reserve(cache_.vcon.size() + fresh.vc.size());
  m.ec.reserve(cache_.econ.size() + fresh.ec.size());
  m.cand.reserve(cache_.cand.size() + fresh.cand.size());
  std::int64_t expected = 0, found = 0;
  // The sleep state (cache_.path, wakes) of the kept pairs stays theirs (sleep_ok:
  // it belongs to the old list); new listings start awake.
  m.vwake.reserve(m.vc.capacity());
  m.ewake.reserve(m.ec.capacity());
  m.pwake.reserve(m.pairs.capacity());
  auto append = [&](BodyPair bp, const std::vector<VertexContact>& vc,
                    const std::vector<EdgeContact>& ec, const std::vector<std::int32_t>& cand,
                    int kept) {  // kept: the pair's index in the old list, -1 for a new listing
    const int v0 = static_cast<int>(m.vc.size()), e0 = static_cast<int>(m.ec.size());
    const bool wakes = kept >= 0 && sleep_ok;
    for (int k = bp.v0; k < bp.v1; ++k) {
      VertexContact c = vc[k];
      const auto first = cand.begin() + c.cand;
      c.cand = static_cast<std::int32_t>(m.cand.size());
      m.cand.insert(m.cand.end(), first, first + (c.nface + c.nedge + c.nvert));
      m.vc.push_back(c);
      m.vwake.push_back(wakes ? cache_.vwake[k] : 0.0);
    }
    m.ec.insert(m.ec.end(), ec.begin() + bp.e0, ec.begin() + bp.e1);
    for (int k = bp.e0; k < bp.e1; ++k) m.ewake.push_back(wakes ? cache_.ewake[k] : 0.0);
    m.pwake.push_back(wakes ? cache_.pwake[kept] : 0.0);
    bp.v0 = v0;
    bp.v1 = static_cast<int>(m.vc.size());
    bp.e0 = e0;
    bp.e1 = static_cast<int>(m.ec.size());
    m.pairs.push_back(bp);
  };
  auto carry = [&](const BodyPair& o) {  // o: the old listing of the pair just appended
    const BodyPair& bp = m.pairs.back();
    for (int k = o.v0; k < o.v1; ++k) expected += cache_.vcon[k].active;
    for (int k = o.e0; k < o.e1; ++k) expected += cache_.econ[k].active;
    int q = o.v0;
    for (int k = bp.v0; k < bp.v1 && q < o.v1; ++k) {
      VertexContact& c = m.vc[k];
      while (q < o.v1 && cache_.vcon[q].vertex < c.vertex) ++q;
      if (q < o.v1 && cache_.vcon[q].vertex == c.vertex && cache_.vcon[q].active) {
        c.ft = cache_.vcon[q].ft;
        c.active = 1;
        c.kind = cache_.vcon[q].kind;
        ++found;
      }
    }
    q = o.e0;
    for (int k = bp.e0; k < bp.e1 && q < o.e1; ++k) {
      EdgeContact& c = m.ec[k];
      const std::uint64_t key = pack(c.ea, c.eb);
      while (q < o.e1 && pack(cache_.econ[q].ea, cache_.econ[q].eb) < key) ++q;
      if (q < o.e1 && pack(cache_.econ[q].ea, cache_.econ[q].eb) == key && cache_.econ[q].active) {
        c.ft = cache_.econ[q].ft;
        c.active = 1;
        ++found;
      }
    }
  };
  {
    auto pkey = [](const BodyPair& p) { return pack(p.a, p.b); };
    size_t io = 0, in = 0;
    const size_t no = cache_.pairs.size(), nn = fresh.pairs.size();
    while (io < no || in < nn) {
      if (in == nn || (io < no && pkey(cache_.pairs[io]) < pkey(fresh.pairs[in]))) {
        const int k = static_cast<int>(io++);
        const BodyPair& o = cache_.pairs[k];
        if (!anew[o.a] && !anew[o.b]) {
          append(o, cache_.vcon, cache_.econ, cache_.cand,
                 k);  // kept as listed, hints and wakes included
        } else {      // no longer listed
          for (int k = o.v0; k < o.v1; ++k) expected += cache_.vcon[k].active;
          for (int k = o.e0; k < o.e1; ++k) expected += cache_.econ[k].active;
        }
      } else if (io == no || pkey(fresh.pairs[in]) < pkey(cache_.pairs[io])) {
        append(fresh.pairs[in++], fresh.vc, fresh.ec, fresh.cand, -1);
      } else {  // listed anew (a pair of two kept bodies is never in fresh.pairs)
        append(fresh.pairs[in++], fresh.vc, fresh.ec, fresh.cand, -1);
        carry(cache_.pairs[io++]);
      }
    }
  }
  *expected_out += expected;
  *found_out += found;
  return m;
}

void World::carry_wall_history(std::vector<WallContact>* fresh, std::int64_t* expected,
                               std::int64_t* found) const {
  // Both lists are in (body, wall, vertex) order: one merge carries the history.
  auto wless = [](const WallContact& x, const WallContact& y) {
    return std::tie(x.body, x.wall, x.vertex) < std::tie(y.body, y.wall, y.vertex);
  };
  for (const WallContact& c : cache_.wall_contacts) *expected += c.active;
  size_t q = 0;
  for (WallContact& c : *fresh) {
    while (q < cache_.wall_contacts.size() && wless(cache_.wall_contacts[q], c)) ++q;
    if (q == cache_.wall_contacts.size()) break;
    const WallContact& o = cache_.wall_contacts[q];
    if (o.body == c.body && o.wall == c.wall && o.vertex == c.vertex && o.active) {
      c.ft = o.ft;
      c.active = 1;
      ++*found;
    }
  }
}

}  // namespace tube
