#pragma once
// Class I icosahedral geodesic sphere (Kitrick 1990, the paper's ref. [40]): each of the 20
// icosahedron faces is cut into f^2 triangles by a planar triangular grid of frequency f, and the
// grid points are pushed radially onto the unit sphere. 20 f^2 faces, 30 f^2 edges, 10 f^2 + 2
// vertices; f = 4 is the paper's "4v" sphere with 320 faces.
#include <array>
#include <cstddef>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel::bead {

struct GeodesicSphere {
  std::vector<Vec3> vertices;             // on the unit sphere
  std::vector<std::array<int, 3>> faces;  // vertex indices, counter-clockwise seen from outside
  int frequency = 0;

  std::size_t n_faces() const { return faces.size(); }
  // The flat triangle's corners, its centroid, its outward unit normal and its area.
  std::array<Vec3, 3> corners(std::size_t face) const;
  Vec3 centroid(std::size_t face) const;
  Vec3 normal(std::size_t face) const;
  double area(std::size_t face) const;
};

// Throws std::invalid_argument if frequency < 1.
GeodesicSphere icosahedral_geodesic_sphere(int frequency);

}  // namespace tetragel::bead
