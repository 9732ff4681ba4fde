#pragma once
// Run-time choice of the AVX2 kernels (the neighbour search's distance test, the pair weights): the build targets
// baseline x86-64, and these kernels run four or eight lanes wide where the CPU has AVX2. Their results equal the
// portable loops' bit for bit (tested). Tests switch AVX2 off to run the portable loops on machines that have it.
namespace mpsfx::mps {

void allow_avx2_kernels(bool allowed);
// The AVX2 kernels run: the CPU has AVX2 (and popcnt) and they are allowed.
bool avx2_kernels_active();

}  // namespace mpsfx::mps
