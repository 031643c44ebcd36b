// libFuzzer driver for the recording parsers (CSV, curve CSV, manifest and sidecar JSON).
// Build with clang (tests/fuzz/CMakeLists.txt); run e.g.
//   recordings_fuzz -max_total_time=60 CORPUS_DIR
// with a corpus written by `recordings_fuzz_replay --write-corpus CORPUS_DIR`.
#include "tests/fuzz/recordings_fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tetragel::recordings::fuzz::run_one(data, size);
}
