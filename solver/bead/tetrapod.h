#pragma once
// The tetrapod parcel (paper section 2.2.1, after Radl et al.): four equal spheres at the vertices
// of a regular tetrahedron. Only the geometry lives here; the rigid-body state is
// solver/state/particles.h.
#include <array>

#include "solver/state/quat.h"
#include "solver/state/vec3.h"

namespace tetragel::bead {

struct TetrapodGeometry {
  double sphere_radius = 0.0;  // [m] D / 2
  double circumradius = 0.0;   // [m] xi: centroid to sphere centre
};

// Body-frame sphere centres: centroid at the origin, sphere 0 (the apex) on +z, spheres 1-3 (the
// base) in the plane z = -xi/3 at azimuths 0, 120, 240 degrees. This is the same convention (and
// the same function) as regular_tetrahedron() in solver/state/particles.h, so orientations
// produced by the packing generator mean the same thing to the rigid-body integrator.
std::array<Vec3, 4> tetrapod_offsets(double circumradius);

// Volume of the four spheres [m^3] (the tetrapod's solid volume; the open frame between them is
// not solid).
double tetrapod_solid_volume(const TetrapodGeometry& g);

// Space-frame sphere centres of a tetrapod at `centre` with orientation `q` (body -> space).
std::array<Vec3, 4> tetrapod_sphere_centres(const TetrapodGeometry& g, const Vec3& centre,
                                            const Quat& q);

// The unit quaternion of the proper rotation whose matrix has columns ex, ey, ez (the images of
// the body axes). The columns must be orthonormal and right-handed (ez = ex x ey).
Quat quat_from_axes(const Vec3& ex, const Vec3& ey, const Vec3& ez);

}  // namespace tetragel::bead
