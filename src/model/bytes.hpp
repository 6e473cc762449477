// Private to the checkpoint's owners (model, fatigue state, solver state, src/io/checkpoint.cpp):
// raw little-endian PODs and length-prefixed arrays. Same machine and build only.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace pdf::bytes {

struct Writer {
  std::string& s;
  template <class T>
  void pod(const T& x) {
    static_assert(std::is_trivially_copyable_v<T>);
    s.append(reinterpret_cast<const char*>(&x), sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    if (!v.empty()) s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& x) {
    pod<std::uint64_t>(x.size());
    s.append(x);
  }
};

// Reads what Writer wrote; throws std::runtime_error("checkpoint is truncated") past the end.
struct Reader {
  const char*& p;
  const char* end;
  void need(std::size_t n) {
    if (static_cast<std::size_t>(end - p) < n) throw std::runtime_error("checkpoint is truncated");
  }
  template <class T>
  T pod() {
    need(sizeof(T));
    T x;
    std::memcpy(&x, p, sizeof(T));
    p += sizeof(T);
    return x;
  }
  template <class T>
  void vec(std::vector<T>& v) {
    const auto n = pod<std::uint64_t>();
    if (n > static_cast<std::size_t>(end - p) / sizeof(T)) throw std::runtime_error("checkpoint is truncated");
    v.resize(n);
    if (n) std::memcpy(static_cast<void*>(v.data()), p, n * sizeof(T));  // T is trivially copyable data (Eigen vectors too)
    p += n * sizeof(T);
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    need(n);
    std::string x(p, n);
    p += n;
    return x;
  }
};

}  // namespace pdf::bytes
