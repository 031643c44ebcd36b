#include "solver/bead/geodesic.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

namespace tetragel::bead {

namespace {

// The 12 vertices (0, +-1, +-phi) and cyclic permutations; neighbours are 2 apart.
std::vector<Vec3> icosahedron_vertices() {
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  std::vector<Vec3> v;
  for (double s1 : {-1.0, 1.0}) {
    for (double s2 : {-phi, phi}) {
      v.push_back({0.0, s1, s2});
      v.push_back({s1, s2, 0.0});
      v.push_back({s2, 0.0, s1});
    }
  }
  return v;
}

// The 20 faces are exactly the vertex triples that are pairwise neighbours; finding them this way
// leaves no hand-typed table to get wrong. Each is oriented counter-clockwise from outside.
std::vector<std::array<int, 3>> icosahedron_faces(const std::vector<Vec3>& v) {
  const auto neighbours = [&](int a, int b) { return std::abs(norm(v[a] - v[b]) - 2.0) < 1e-9; };
  std::vector<std::array<int, 3>> faces;
  const int n = static_cast<int>(v.size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      for (int c = b + 1; c < n; ++c) {
        if (!neighbours(a, b) || !neighbours(b, c) || !neighbours(a, c)) continue;
        const Vec3 outward = cross(v[b] - v[a], v[c] - v[a]);
        if (dot(outward, v[a] + v[b] + v[c]) > 0.0) {
          faces.push_back({a, b, c});
        } else {
          faces.push_back({a, c, b});
        }
      }
    }
  }
  return faces;
}

// A grid point is identified by its barycentric weights on the icosahedron corners, listed in
// increasing corner index with zero weights dropped; two faces sharing an edge therefore name
// (and compute) the shared points identically, bit for bit.
using GridKey = std::array<int, 6>;

GridKey grid_key(const std::array<int, 3>& corner, const std::array<int, 3>& weight) {
  std::array<std::pair<int, int>, 3> terms{};
  for (int k = 0; k < 3; ++k) terms[k] = {weight[k] > 0 ? corner[k] : 1 << 30, weight[k]};
  std::sort(terms.begin(), terms.end());
  GridKey key{};
  for (int k = 0; k < 3; ++k) {
    key[2 * k] = terms[k].second > 0 ? terms[k].first : -1;
    key[2 * k + 1] = terms[k].second;
  }
  return key;
}

}  // namespace

GeodesicSphere icosahedral_geodesic_sphere(int frequency) {
  if (frequency < 1) {
    throw std::invalid_argument("icosahedral_geodesic_sphere: frequency must be >= 1, got " +
                                std::to_string(frequency));
  }
  const std::vector<Vec3> ico = icosahedron_vertices();
  const std::vector<std::array<int, 3>> ico_faces = icosahedron_faces(ico);

  GeodesicSphere sphere;
  sphere.frequency = frequency;
  std::map<GridKey, int> index_of;
  const auto vertex = [&](const std::array<int, 3>& corner, int wb, int wc) {
    const GridKey key = grid_key(corner, {frequency - wb - wc, wb, wc});
    const auto found = index_of.find(key);
    if (found != index_of.end()) return found->second;
    Vec3 p;
    for (int k = 0; k < 3 && key[2 * k] >= 0; ++k) {
      p += static_cast<double>(key[2 * k + 1]) * ico[key[2 * k]];
    }
    const int id = static_cast<int>(sphere.vertices.size());
    sphere.vertices.push_back(p * (1.0 / norm(p)));
    index_of.emplace(key, id);
    return id;
  };

  const int f = frequency;
  for (const auto& face : ico_faces) {
    // Grid point (i, j) has weight i on corner 1 and j on corner 2; the two triangle kinds below
    // keep the orientation of the parent face.
    for (int i = 0; i < f; ++i) {
      for (int j = 0; i + j < f; ++j) {
        sphere.faces.push_back(
            {vertex(face, i, j), vertex(face, i + 1, j), vertex(face, i, j + 1)});
        if (i + j + 2 <= f) {
          sphere.faces.push_back(
              {vertex(face, i + 1, j), vertex(face, i + 1, j + 1), vertex(face, i, j + 1)});
        }
      }
    }
  }
  return sphere;
}

std::array<Vec3, 3> GeodesicSphere::corners(std::size_t face) const {
  const auto& f = faces[face];
  return {vertices[f[0]], vertices[f[1]], vertices[f[2]]};
}

Vec3 GeodesicSphere::centroid(std::size_t face) const {
  const auto c = corners(face);
  return (c[0] + c[1] + c[2]) * (1.0 / 3.0);
}

Vec3 GeodesicSphere::normal(std::size_t face) const {
  const auto c = corners(face);
  const Vec3 n = cross(c[1] - c[0], c[2] - c[0]);
  return n * (1.0 / norm(n));
}

double GeodesicSphere::area(std::size_t face) const {
  const auto c = corners(face);
  return 0.5 * norm(cross(c[1] - c[0], c[2] - c[0]));
}

}  // namespace tetragel::bead
