// Portable SIMD dispatch for the hot loops: GCC builds x86-64-v4 (AVX-512 F/BW/DQ/VL) and
// AVX2 clones next to the baseline (SSE2) version and picks one at load time (ifunc), so
// builds stay portable while machines with AVX2 run 8-wide and with AVX-512 16-wide (BW:
// byte lanes too, for the label loops). hfsd_core is compiled with -ffp-contract=off (the
// x86-64-v4 clone has FMA instructions), so every clone matches the baseline bit for bit.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HFSD_NO_CLONES)
#define HFSD_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define HFSD_SIMD_CLONES
#endif
