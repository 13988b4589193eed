// Portable SIMD dispatch for the hot loops: GCC builds AVX-512F and AVX2 clones next to the
// baseline (SSE2) version and picks one at load time (ifunc), so builds stay portable while
// machines with AVX2 run 8-wide and with AVX-512 16-wide. hfsd_core is compiled with
// -ffp-contract=off (AVX-512F has FMA instructions), so every clone matches the baseline bit
// for bit.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HFSD_NO_CLONES)
#define HFSD_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define HFSD_SIMD_CLONES
#endif
