// PDF_SIMD_CLONES: compile a hot loop twice, for AVX2 where the CPU has it and for the x86-64
// baseline (SSE2); the loader picks one at start-up. AVX2 without FMA rounds every product and
// sum as SSE2 does, so both clones give the same bits, and the build stays portable (no
// -march=native). Used by the band LU's inner loops and the force kernel's material law.
#pragma once

#if defined(__GNUC__) && defined(__x86_64__)
#define PDF_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PDF_SIMD_CLONES
#endif
