// A parallel loop over [0, n) with OpenMP that reports progress and stops early when the
// run is cancelled: exceptions never cross the OpenMP region (that would terminate).
#pragma once

#include <atomic>
#include <exception>
#include <mutex>

#include <omp.h>

#include "ctx3d/stage.hpp"

namespace ctx3d {

template <class F>
void parallel_for(Context& ctx, std::size_t n, F&& body) {
  std::atomic<bool> stop{false};
  std::atomic<std::size_t> done{0};
  std::exception_ptr error;
  std::mutex m;
#pragma omp parallel for schedule(dynamic, 4) num_threads(ctx.threads())
  for (long long k = 0; k < static_cast<long long>(n); ++k) {
    if (stop) continue;
    try {
      body(static_cast<std::size_t>(k));
      std::size_t d = ++done;
      if (omp_get_thread_num() == 0 && (d & 63) == 0) ctx.progress(static_cast<double>(d), static_cast<double>(n));
    } catch (...) {
      std::lock_guard<std::mutex> lk(m);
      if (!error) error = std::current_exception();
      stop = true;
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace ctx3d
