// Large arrays on transparent huge pages (2 MiB) where the system gives them on request
// (/sys/kernel/mm/transparent_hugepage/enabled = madvise, Debian 12's default; with `always`
// the advice changes nothing, with `never` it is ignored). The first touch of fresh memory costs
// a page fault per page (measured: docs/performance.md, "Page faults"); a huge page is one fault
// for 512 of them. Only where the memory comes from changes, never a value.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <vector>

#include <sys/mman.h>

namespace pdf {

// Advises the whole 2 MiB pages inside [p, p + bytes) (nothing below 4 MiB); advice only, so
// a refusal is ignored.
inline void advise_huge_pages(const void* p, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 2 * kHuge) return;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (a + kHuge - 1) & ~(kHuge - 1), hi = (a + bytes) & ~(kHuge - 1);
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

// Makes room for n elements in v, advising fresh storage before its first touch (the elements
// v holds move into it); then v.assign(n, value) or v.resize(n) as usual.
template <class T, class A>
void reserve_huge(std::vector<T, A>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  std::vector<T, A> fresh;
  fresh.reserve(n);
  advise_huge_pages(fresh.data(), n * sizeof(T));
  fresh.assign(std::make_move_iterator(v.begin()), std::make_move_iterator(v.end()));
  v.swap(fresh);
}
template <class T, class A>
void assign_huge(std::vector<T, A>& v, std::size_t n, const T& value) {
  v.clear();
  reserve_huge(v, n);
  v.assign(n, value);
}
template <class T, class A>
void resize_huge(std::vector<T, A>& v, std::size_t n) {
  reserve_huge(v, n);
  v.resize(n);
}

}  // namespace pdf
