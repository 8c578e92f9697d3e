// The SGM kernels for AVX2 (this file is compiled with -mavx2; used only when the CPU has it).
#define SERDP_SGM_NS avx2
#define SERDP_SGM_AVX2 1
#include "lsdslam/stereo/sgm_kernel.inc"
