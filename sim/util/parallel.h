#pragma once
// f(i) for every i < n on TBB's threads, in blocks of `grain`. For per-particle passes whose iterations are
// independent (each writes only its own i), so the result does not depend on the thread count.
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace mpsfx {

template <class F>
void parallel_over(std::size_t n, F&& f, std::size_t grain = 1024) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
}

}  // namespace mpsfx
