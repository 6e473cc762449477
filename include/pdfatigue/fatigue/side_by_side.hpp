// Independent jobs (one model each: loads of a calibration, say) run side by side.
//
// run_side_by_side(n, job) calls job(k) for k = 0 .. n-1, min(n, T) at a time, where T is
// omp_get_max_threads() of the caller, each job's own OpenMP regions getting T / min(n, T)
// threads. Every pdfatigue solve gives the same bits on any thread count, so the results do not
// depend on how the jobs are placed. Jobs must not share mutable state. Every job runs even if
// another throws; afterwards the exception of the lowest k that threw is rethrown as it was
// (jobs add their own context, e.g. the load, to the message). Call from outside any parallel
// region.
#pragma once

#include <functional>

namespace pdf {

struct SideBySide {
  int parallel = 1;         // jobs at a time
  int threads_per_job = 1;  // OpenMP threads inside each
};

SideBySide run_side_by_side(int n, const std::function<void(int)>& job);

}  // namespace pdf
