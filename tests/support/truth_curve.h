#pragma once
// A solver result's loading curve as a texture-analyser truth for `tetragel synth --truth csv`:
// compression [mm] (strain x the bead's initial height) and force [N] x scale, through Debian's
// python3 and h5py (the result file as a user's script would read it).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "tests/support/process.h"

namespace tetragel::test {

// `tetragel synth` options of that truth recorded on the small bead (~1.3 mm): its initial
// height as the truth's and the beads' diameter (no scatter), and an instrument for it. 100 mm/s
// needs a fast sample rate, the small bead's mN forces a finer load cell than the paper's.
inline std::vector<std::pair<std::string, std::string>> small_bead_synth_options(
    const std::filesystem::path& csv, const std::string& height) {
  return {{"--truth", "csv"},
          {"--truth-file", csv.string()},
          {"--truth-diameter", height},
          {"--diameter", height},
          {"--diameter-sd", "0"},
          {"--max-strain", "0.5"},
          {"--seed", "7"},
          {"--sample-rate", "50000"},
          {"--start-height", "1.4"},
          {"--force-resolution", "0.0001"},
          {"--force-offset-sd", "0.0002"},
          {"--force-noise", "0.00003"}};
}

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
