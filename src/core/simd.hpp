// SIMD in the core, two ways to one end, both chosen at run time on x86-64:
// 1. HFSD_SIMD_CLONES on a plain loop: GCC builds x86-64-v4 (AVX-512 F/BW/DQ/VL) and AVX2
//    clones beside the baseline (SSE2) version and picks one at load time (ifunc), so builds
//    stay portable while machines with AVX2 run 8-wide and with AVX-512 16-wide. hfsd_core is
//    compiled with -ffp-contract=off (the x86-64-v4 clone has FMA), so every clone matches the
//    baseline bit for bit.
// 2. Hand-written AVX-512 intrinsics where the compiler's loop falls short: HFSD_AVX512 is
//    defined where they are compiled (x86-64 with GCC or Clang), haveAvx512() says whether
//    this CPU has the F, BW, VL and DQ subsets they use, and SimdPath lets a test pick the
//    portable loop. Each such path computes what the portable loop does, operation for
//    operation, so results are bit-identical (test_simd, test_local compare them).
// Internal to hfsd_core.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HFSD_NO_CLONES)
#define HFSD_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define HFSD_SIMD_CLONES
#endif

namespace hfsd {
namespace detail {

/// Which implementation a kernel with a hand-written path runs: the fastest this CPU has, or
/// the portable one (for tests that compare them).
enum class SimdPath { Fastest, Portable };

}  // namespace detail
}  // namespace hfsd

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && !defined(HFSD_NO_CLONES)
#include <immintrin.h>
#define HFSD_AVX512 1
#define HFSD_AVX512_TARGET __attribute__((target("avx512f,avx512bw,avx512vl,avx512dq")))

namespace hfsd {
namespace detail {

inline bool haveAvx512() {
  static const bool have = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
  return have;
}

// max_ps / min_ps through their zero-masking forms with every lane set (the same
// instruction): GCC 12's plain forms warn of an uninitialised operand of their own.
// As x86's maxps/minps, they return b where either is NaN: std::max(a, b) is maxPs(b, a),
// std::min(a, b) is minPs(b, a).
HFSD_AVX512_TARGET inline __m512 maxPs(__m512 a, __m512 b) { return _mm512_maskz_max_ps(0xFFFF, a, b); }
HFSD_AVX512_TARGET inline __m512 minPs(__m512 a, __m512 b) { return _mm512_maskz_min_ps(0xFFFF, a, b); }

// Lanes [0, n) of 16 (n >= 16: all).
inline __mmask16 firstLanes(int n) {
  return n >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1U << n) - 1U);
}

}  // namespace detail
}  // namespace hfsd
#endif

namespace hfsd {
namespace detail {

/// True when SimdPath::Fastest runs the hand-written AVX-512 paths on this CPU (compiled in,
/// and the CPU has the subsets they use); tests that compare the paths skip otherwise.
inline bool fastestIsAvx512() {
#if defined(HFSD_AVX512)
  return haveAvx512();
#else
  return false;
#endif
}

}  // namespace detail
}  // namespace hfsd
