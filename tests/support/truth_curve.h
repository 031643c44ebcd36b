#pragma once
// A solver result's loading curve as a texture-analyser truth for `tetragel synth --truth csv`:
// compression [mm] (strain x the bead's initial height) and force [N] x scale, through Debian's
// python3 and h5py (the result file as a user's script would read it).
#include <filesystem>
#include <string>

#include "tests/support/process.h"

namespace tetragel::test {

// Writes `csv`; the Exit's out is the bead's initial height [mm] (the diameter its strain refers
// to), one line.
inline Exit write_truth_curve(const std::filesystem::path& dir, const std::filesystem::path& result,
                              const std::filesystem::path& csv, double scale = 1.0) {
  return run_in(dir, {"/usr/bin/python3", "-c", R"PY(
import json, sys
import h5py
with h5py.File(sys.argv[1], "r") as f:
    strain, force = f["curve/strain"][:], f["curve/force"][:]
    height = json.loads(f.attrs["derived"])["initial_height"] * 1e3
with open(sys.argv[2], "w") as out:
    out.write("compression (mm),force (N)\n")
    for e, F in zip(strain, force):
        out.write("%.9g,%.9g\n" % (e * height, F * float(sys.argv[3])))
print("%.9g" % height)
)PY",
                      result.string(), csv.string(), std::to_string(scale)});
}

}  // namespace tetragel::test
