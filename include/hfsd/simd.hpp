// Portable SIMD dispatch for the hot loops: GCC builds an AVX2 clone next to the baseline
// (SSE2) version and picks one at load time (ifunc), so builds stay portable while machines
// with AVX2 run 8-wide. "avx2" alone implies no FMA, so results match the baseline bit for bit.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HFSD_NO_CLONES)
#define HFSD_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HFSD_SIMD_CLONES
#endif
