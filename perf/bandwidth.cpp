// Memory bandwidth of this machine, for the kernel's roofline (perf/roofline.sh): the best of 5
// passes over 1 GiB arrays, a vectorised sum (read) and a scaled copy (read + write), on
// OMP_NUM_THREADS threads. Prints one line: "threads T: read R GB/s, copy C GB/s".
#include <chrono>
#include <cstdio>
#include <vector>
#include <omp.h>
int main() {
  const size_t n = 1u << 27;  // 1 GiB of doubles
  std::vector<double> a(n, 1.0), b(n, 2.0);
  double best_r = 0, best_c = 0;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    double s = 0;
#pragma omp parallel for reduction(+ : s) schedule(static)
    for (size_t i = 0; i < n; ++i) s += a[i];
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best_r = std::max(best_r, n * 8.0 / dt / 1e9);
    t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; ++i) b[i] = a[i] + 0.5 * s * 1e-30;
    dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best_c = std::max(best_c, n * 16.0 / dt / 1e9);
  }
  std::printf("threads %d: read %.1f GB/s, copy (read+write) %.1f GB/s\n", omp_get_max_threads(), best_r, best_c);
}
