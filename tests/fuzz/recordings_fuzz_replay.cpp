// Deterministic stand-in for libFuzzer, for compilers without it (and for the test suite):
// valid seed inputs for each parser, mutated by a seeded generator in the ways that break
// parsers — bit flips, inserted and deleted bytes, duplicated and spliced ranges, numbers
// replaced by NaN / infinities / huge exponents / words, delimiters and line ends swapped.
//
//   recordings_fuzz_replay [ITERATIONS [SEED]]     run (default 20000 inputs, seed 1)
//   recordings_fuzz_replay --write-corpus DIR       write the seeds as a libFuzzer corpus
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "tests/fuzz/recordings_fuzz_target.h"

namespace {

// Each seed starts with its parser selector byte (see recordings_fuzz_target.h).
std::vector<std::string> seeds() {
  std::string csv = "time (s),displacement (mm),force (N)\n";
  for (int i = 0; i < 40; ++i) {
    char row[64];
    std::snprintf(row, sizeof row, "%.3f,%.3f,%.3f\n", 0.002 * i, 0.001 * i, 0.0004 * i * i);
    csv += row;
  }
  std::string ta = "\"Time\";\"Distance\";\"Kraft\"\nsec;mm;g\n";
  for (int i = 0; i < 30; ++i) {
    char row[64];
    std::snprintf(row, sizeof row, "%d,%03d;%d,%03d;%d,%d\n", i / 500, (2 * i) % 1000, i / 1000,
                  i % 1000, i * i / 10, i % 10);
    ta += row;
  }
  const std::string curve = "compression (mm),force (N)\n0,0\n0.1,0.002\n0.2,0.009\n0.3,0.03\n";
  const std::string manifest = R"({"format": "tetragel-recordings", "version": 1,
  "synthetic": true, "description": "fuzz", "provenance": {"command": "x"},
  "csv": {"delimiter": ";", "units": {"force": "g"}, "columns": {"time": "Zeit"}},
  "defaults": {"protocol": {"kind": "cyclic", "target_strain": 0.3}, "start_height_mm": 2.4},
  "recordings": [{"file": "a.csv", "replicate": "r1", "rate_mm_s": 0.5, "age_days": 3},
                 {"file": "b/c.csv", "replicate": "r2", "rate_mm_s": 1e-3,
                  "protocol": {"kind": "relaxation", "hold_time_s": 130}}]})";
  const std::string sidecar = R"({"format": "tetragel-recording", "version": 1, "replicate": "r1",
  "rate_mm_s": 3, "protocol": {"kind": "monotonic"}, "displacement": "height",
  "measured_diameter_mm": 2.2, "apparent_poisson_ratio": 0.103})";
  return {std::string(1, '\0') + csv, std::string(1, '\1') + ta, std::string(1, '\2') + curve,
          std::string(1, '\3') + manifest, std::string(1, '\3') + sidecar};
}

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}

  std::string mutate(std::string s, const std::vector<std::string>& pool) {
    const int rounds = 1 + pick(4);
    for (int r = 0; r < rounds; ++r) {
      if (s.size() < 2) s += "0,";
      const std::size_t at = 1 + pick(s.size() - 1);  // byte 0 selects the parser: keep it
      switch (pick(9)) {
        case 0:
          s[at] = static_cast<char>(s[at] ^ (1 << pick(8)));
          break;
        case 1:
          s.insert(at, 1, static_cast<char>(pick(256)));
          break;
        case 2:
          s.erase(at, 1 + pick(std::min<std::size_t>(16, s.size() - at)));
          break;
        case 3: {
          const std::size_t length = pick(std::min<std::size_t>(64, s.size() - at) + 1);
          s.insert(pick(s.size()) + 1 > s.size() ? s.size() : 1 + pick(s.size() - 1),
                   s.substr(at, length));
          break;
        }
        case 4: {
          static const char* kTokens[] = {
              "nan",   "NaN", "-inf", "1e999", "-0",     "",  "abc",
              "0x1p3", "1,5", "\"",   "\"\"",  "1e-400", "+", "9999999999999999999"};
          const std::size_t end = s.find_first_of(",;\n\"}]", at);
          s.replace(at, (end == std::string::npos ? s.size() : end) - at,
                    kTokens[pick(sizeof kTokens / sizeof *kTokens)]);
          break;
        }
        case 5: {
          static const char kSwaps[] = {',', ';', '\t', '\n', '\r', ' ', '{', '}', '[', ']', ':'};
          s[at] = kSwaps[pick(sizeof kSwaps)];
          break;
        }
        case 6:
          s.resize(at);
          break;
        case 7: {
          const std::string& other = pool[pick(pool.size())];
          const std::size_t from = other.size() > 1 ? 1 + pick(other.size() - 1) : 0;
          s.insert(at, other.substr(from, pick(128)));
          break;
        }
        default: {
          // Long runs stress recursion and quadratic corners (regex, nesting).
          s.insert(at, std::string(1 + pick(3000), "[{a0,\n"[pick(6)]));
          break;
        }
      }
    }
    if (s.size() > 8192) s.resize(8192);  // libFuzzer's default max_len is 4096
    return s;
  }

 private:
  std::size_t pick(std::size_t n) {
    return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  std::mt19937_64 rng_;
};

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> pool = seeds();
  if (argc == 3 && std::strcmp(argv[1], "--write-corpus") == 0) {
    std::filesystem::create_directories(argv[2]);
    for (std::size_t i = 0; i < pool.size(); ++i) {
      std::ofstream(std::filesystem::path(argv[2]) / ("seed" + std::to_string(i)), std::ios::binary)
          << pool[i];
    }
    return 0;
  }
  const long iterations = argc > 1 ? std::atol(argv[1]) : 20000;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  Mutator mutator(seed);
  for (const std::string& s : pool) {
    tetragel::recordings::fuzz::run_one(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  }
  std::string current;
  for (long i = 0; i < iterations; ++i) {
    // Mostly fresh mutations of a seed, sometimes a mutation of the previous input, so that
    // damage accumulates as it does in a fuzzer's corpus.
    const std::string& base = (i % 4 == 3 && !current.empty())
                                  ? current
                                  : pool[static_cast<std::size_t>(i) % pool.size()];
    current = mutator.mutate(base, pool);
    tetragel::recordings::fuzz::run_one(reinterpret_cast<const std::uint8_t*>(current.data()),
                                        current.size());
  }
  std::printf("recordings_fuzz_replay: %ld inputs, seed %llu, no failure\n", iterations,
              static_cast<unsigned long long>(seed));
  return 0;
}
