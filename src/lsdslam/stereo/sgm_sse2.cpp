// The SGM kernels for the x86-64 baseline (SSE2).
#define SERDP_SGM_NS sse2
#include "lsdslam/stereo/sgm_kernel.inc"
