// Deterministic parallel sums: fixed blocks of points, summed in a fixed order, so a sum does
// not depend on the number of threads (an OpenMP reduction's order does); and lists gathered
// in parallel in the order a serial loop would make them.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <omp.h>

namespace pdf {

template <std::size_t K>
class BlockSum {
 public:
  static constexpr std::size_t kBlock = 2048;
  explicit BlockSum(std::size_t n) : n_(n), parts_((n + kBlock - 1) / kBlock) {}

  // term(i, acc) adds point i's K contributions into acc. Returns the K totals.
  template <class Term>
  std::array<double, K> operator()(Term&& term) {
    const std::size_t nblocks = parts_.size();
#pragma omp parallel for schedule(static)
    for (std::size_t b = 0; b < nblocks; ++b) {
      std::array<double, K> acc{};
      const std::size_t end = std::min(n_, (b + 1) * kBlock);
      for (std::size_t i = b * kBlock; i < end; ++i) term(i, acc);
      parts_[b] = acc;
    }
    std::array<double, K> tot{};
    for (const auto& p : parts_)
      for (std::size_t k = 0; k < K; ++k) tot[k] += p[k];
    return tot;
  }

 private:
  std::size_t n_;
  std::vector<std::array<double, K>> parts_;
};

// The sum of per-point values computed beforehand (in parallel, by any split), in BlockSum's
// blocks and order: the same bits as BlockSum<1> adding v[i] at point i.
inline double block_sum(const std::vector<double>& v) {
  const std::size_t n = v.size(), block = BlockSum<1>::kBlock;
  double total = 0.0;
  for (std::size_t b = 0; b < n; b += block) {
    double acc = 0.0;
    for (std::size_t i = b; i < std::min(n, b + block); ++i) acc += v[i];
    total += acc;
  }
  return total;
}

// Inside a parallel region: the chunk of an `omp for schedule(static, chunk)` over n indices that
// gives each thread one contiguous share, ascending by thread number (chunks of a given size go
// to the threads round-robin in thread order; a plain schedule(static) leaves the split to the
// implementation).
inline std::int64_t contiguous_chunk(std::int64_t n) {
  const std::int64_t t = omp_get_num_threads();
  return std::max<std::int64_t>(1, (n + t - 1) / t);
}

// Inside a parallel region, called by every thread: appends each thread's `mine` to `out` in
// thread order. After an `omp for schedule(static, contiguous_chunk(n))` over ascending indices,
// `out` is the list the serial loop would have built.
template <class T>
void append_in_thread_order(std::vector<T>& out, const std::vector<T>& mine) {
#pragma omp for ordered schedule(static, 1)
  for (int t = 0; t < omp_get_num_threads(); ++t) {
#pragma omp ordered
    out.insert(out.end(), mine.begin(), mine.end());
  }
}

}  // namespace pdf
