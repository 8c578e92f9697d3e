#pragma once
// TBB loops for the renderers. Under ThreadSanitizer they run serially: TBB's scheduler lives in
// the uninstrumented libtbb, so its joins are invisible and every parallel loop would report
// false races (stack slots reused after the join, captured locals) in every program that uses
// the simulator (recorder, serdp_sim, tests). Our own threads stay threaded under TSan.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace serdp::sim::detail {

template <class F>
void ParallelFor(int begin, int end, const F& f) {
#if defined(__SANITIZE_THREAD__)
  for (int i = begin; i < end; ++i) f(i);
#else
  tbb::parallel_for(begin, end, f);
#endif
}

template <class F>
void ParallelFor(const tbb::blocked_range<int>& range, const F& f) {
#if defined(__SANITIZE_THREAD__)
  f(range);
#else
  tbb::parallel_for(range, f);
#endif
}

}  // namespace serdp::sim::detail
