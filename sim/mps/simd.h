#pragma once
// Run-time choice of the AVX2 kernels (the neighbour search's distance test, the pair weights): the build targets
// baseline x86-64, and these kernels run four or eight lanes wide where the CPU has AVX2. Their results equal the
// portable loops' bit for bit (tested). Tests switch AVX2 off to run the portable loops on machines that have it.
// Inline: the pair weights ask once per particle.
#include <atomic>

namespace mpsfx::mps {

inline std::atomic<bool> g_avx2_kernels_allowed{true};

inline void allow_avx2_kernels(bool allowed) { g_avx2_kernels_allowed.store(allowed, std::memory_order_relaxed); }

// The AVX2 kernels run: the CPU has AVX2 (and popcnt) and they are allowed.
inline bool avx2_kernels_active() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
  return has && g_avx2_kernels_allowed.load(std::memory_order_relaxed);
#else
  return false;
#endif
}

}  // namespace mpsfx::mps
