#include "history_rows.hpp"

namespace tube::server {

std::vector<std::string> split_row(const std::string& data) {
  std::vector<std::string> out;
  if (data.size() < 2) return out;
  std::size_t start = 1;
  const std::size_t end = data.size() - 1;  // the ']'
  while (start <= end) {
    std::size_t comma = data.find(',', start);
    if (comma == std::string::npos || comma > end) comma = end;
    out.push_back(data.substr(start, comma - start));
    start = comma + 1;
    if (comma == end) break;
  }
  return out;
}

std::vector<std::string> contract_columns(const std::string& kind) {
  std::vector<std::string> c = {"step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                                "clusters_broken_fraction", "fragments"};
  std::vector<std::string> extra;
  if (kind == "radial") extra = {"plate_displacement", "plate_force"};
  if (kind == "deposition") extra = {"packing_height", "number_density", "void_ratio", "void_ratio_star"};
  if (kind == "oedometer")
    extra = {"axial_strain", "axial_stress", "bottom_stress", "sample_height", "void_ratio", "void_ratio_star",
             "inertial_number"};
  c.insert(c.end(), extra.begin(), extra.end());
  return c;
}

}  // namespace tube::server
