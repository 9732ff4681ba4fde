#pragma once
// Nested dielectrics (Schmidt & Budge, "Simple Nested Dielectrics in Ray Traced Images", JGT 2002): the media a
// path is inside, and what a dielectric surface it meets means for it. Where closed volumes overlap, the one of
// higher priority owns the overlap, so its surfaces inside another volume are real interfaces and the other
// volume's surfaces inside it are not. An interface's relative index is n(this material) / n(the medium on the
// other side), e.g. 1.000293 / 1.333 for an air bubble inside water.
#include <limits>
#include <vector>

#include "render/material.h"

namespace mpsfx::render {

constexpr int kMaxMedia = 8;

// The media a path is inside, innermost last. The medium in effect is the one of highest priority (the latest
// entered among equals): Schmidt & Budge's nested dielectrics.
struct Media {
  int id[kMaxMedia];
  int n = 0;
  int top(const std::vector<Material>& mats, int skip_one = -1) const {
    int best = -1, best_p = std::numeric_limits<int>::min();
    bool skipped = false;
    for (int i = n - 1; i >= 0; --i) {
      if (!skipped && id[i] == skip_one) {
        skipped = true;
        continue;
      }
      if (mats[id[i]].priority > best_p) {
        best = id[i];
        best_p = mats[id[i]].priority;
      }
    }
    return best;
  }
  bool contains(int m) const {
    for (int i = 0; i < n; ++i)
      if (id[i] == m) return true;
    return false;
  }
  bool push(int m) {
    if (n == kMaxMedia) return false;
    id[n++] = m;
    return true;
  }
  void remove(int m) {
    for (int i = n - 1; i >= 0; --i)
      if (id[i] == m) {
        for (int j = i; j + 1 < n; ++j) id[j] = id[j + 1];
        --n;
        return;
      }
  }
};

// Outcome of meeting a dielectric surface with the path's media: a pass-through (the surface lies inside a
// medium of higher priority, or is the inner face of one already left) or an interface with relative index eta.
struct Crossing {
  bool pass_through = false;
  bool entering = false;
  float eta = 1.0f;
};

inline Crossing classify_dielectric(const std::vector<Material>& mats, const Media& media, int material,
                                    bool entering) {
  Crossing x;
  x.entering = entering;
  const Material& m = mats[material];
  float n_out = 1.0f;
  const int top = media.top(mats);
  if (entering) {
    if (top >= 0 && mats[top].priority > m.priority) {
      x.pass_through = true;
      return x;
    }
    if (top >= 0) n_out = mats[top].ior;
  } else {
    if (media.contains(material) && top != material) {
      x.pass_through = true;
      return x;
    }
    const int other = media.top(mats, material);
    if (other >= 0) n_out = mats[other].ior;
  }
  x.eta = m.ior / n_out;
  return x;
}

}  // namespace mpsfx::render
