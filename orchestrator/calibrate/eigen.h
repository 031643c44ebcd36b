#pragma once
// Eigen for the calibration sources. GCC 12 with -march=native reports -Wmaybe-uninitialized
// inside its own AVX-512 intrinsics (avx512fintrin.h, the _mm512_undefined_* idiom) when they
// are inlined into Eigen's vectorised kernels: a compiler false positive, not our code. It is
// silenced for the .cpp files that include this header (include it first, from .cpp files only).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>
