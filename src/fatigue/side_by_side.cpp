#include "pdfatigue/fatigue/side_by_side.hpp"

#include <algorithm>
#include <exception>
#include <vector>

#include <omp.h>

namespace pdf {

SideBySide run_side_by_side(int n, const std::function<void(int)>& job) {
  SideBySide p;
  if (n <= 0) return p;
  const int threads = omp_get_max_threads();
  const int levels = omp_get_max_active_levels();
  p.parallel = std::min(n, threads);
  p.threads_per_job = std::max(1, threads / p.parallel);
  std::vector<std::exception_ptr> errors(n);
  omp_set_max_active_levels(2);
#pragma omp parallel for num_threads(p.parallel) schedule(dynamic, 1)
  for (int k = 0; k < n; ++k) {
    omp_set_num_threads(p.threads_per_job);
    try {
      job(k);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  }
  omp_set_max_active_levels(levels);
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return p;
}

}  // namespace pdf
