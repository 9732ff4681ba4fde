#include "sim/mps/simd.h"

#include <atomic>

namespace mpsfx::mps {
namespace {
std::atomic<bool> g_allowed{true};
}  // namespace

void allow_avx2_kernels(bool allowed) { g_allowed.store(allowed, std::memory_order_relaxed); }

bool avx2_kernels_active() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt");
  return has && g_allowed.load(std::memory_order_relaxed);
#else
  return false;
#endif
}

}  // namespace mpsfx::mps
