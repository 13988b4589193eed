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
// Internal to hfsd (its header-only x86 helpers also serve the ROS conversion's AVX2 map).
#pragma once

#include <cstddef>
#include <cstdint>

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

// AVX2 paths (compiled in with the AVX-512 ones), for clouds whose points hold x, y, z as
// floats with a fourth 4 bytes after them inside the point.
#define HFSD_AVX2_TARGET __attribute__((target("avx2")))
inline bool haveAvx2() {
  static const bool have = __builtin_cpu_supports("avx2");
  return have;
}

// The first 16 bytes (x y z w, floats) of eight points `kStep` bytes apart from p, transposed:
// one load per point, two rounds of shuffles. Lane 0 of each result holds points 0-3, lane 1
// points 4-7, in order.
template <std::size_t kStep>
HFSD_AVX2_TARGET inline void loadXyzw8(const std::uint8_t* p, __m256& x, __m256& y, __m256& z, __m256& w) {
  static_assert(kStep >= 16, "a point's first 16 bytes are read");
  const auto at = [p](int i) { return reinterpret_cast<const float*>(p + static_cast<std::size_t>(i) * kStep); };
  // a = (x y z w) of points 0 and 4, b of points 1 and 5, and so on.
  const __m256 a = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(at(0))), _mm_loadu_ps(at(4)), 1);
  const __m256 b = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(at(1))), _mm_loadu_ps(at(5)), 1);
  const __m256 c = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(at(2))), _mm_loadu_ps(at(6)), 1);
  const __m256 d = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(at(3))), _mm_loadu_ps(at(7)), 1);
  const __m256 ab_xy = _mm256_unpacklo_ps(a, b);  // x0 x1 y0 y1 | x4 x5 y4 y5
  const __m256 ab_zw = _mm256_unpackhi_ps(a, b);  // z0 z1 w0 w1 | z4 z5 w4 w5
  const __m256 cd_xy = _mm256_unpacklo_ps(c, d);  // x2 x3 y2 y3 | x6 x7 y6 y7
  const __m256 cd_zw = _mm256_unpackhi_ps(c, d);
  x = _mm256_shuffle_ps(ab_xy, cd_xy, 0x44);  // x0 x1 x2 x3 | x4 x5 x6 x7
  y = _mm256_shuffle_ps(ab_xy, cd_xy, 0xEE);
  z = _mm256_shuffle_ps(ab_zw, cd_zw, 0x44);
  w = _mm256_shuffle_ps(ab_zw, cd_zw, 0xEE);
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
