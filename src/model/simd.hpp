// PDF_SIMD_CLONES: compile a hot loop twice, for AVX2 where the CPU has it and for the x86-64
// baseline (SSE2); the loader picks one at start-up. AVX2 without FMA rounds every product and
// sum as SSE2 does, so both clones give the same bits, and the build stays portable (no
// -march=native). Used by the force kernel's material law. PDF_SIMD_CLONES_WIDE adds an AVX-512
// clone, for loops that only multiply and subtract element by element (the band LU's axpys),
// which round the same at any width: ~10 % faster factorisations where the CPU has it.
#pragma once

#if defined(__GNUC__) && defined(__x86_64__)
#define PDF_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#define PDF_SIMD_CLONES_WIDE __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define PDF_SIMD_CLONES
#define PDF_SIMD_CLONES_WIDE
#endif
