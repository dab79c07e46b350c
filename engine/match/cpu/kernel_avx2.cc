// The kernel for processors with AVX2 and FMA; this file alone is built with -mavx2 -mfma.
#include <cmath>
#include <cstring>

#include "engine/match/cpu/kernel.h"

#define S2M_KERNEL_NAME score_blocks_avx2
#define S2M_BOUND_NAME bound_blocks_avx2
#define S2M_INVERT_NAME invert_blocks_avx2
#include "engine/match/cpu/kernel_impl.inc"
