// A fresh temporary directory per test, unique across processes (mkdtemp), removed at the end of
// the scope: tests that write files do not collide under `ctest -j` or parallel builds.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name) {
    std::string t = (std::filesystem::temp_directory_path() / ("pdfatigue_" + name + "_XXXXXX")).string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed for " + t);
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};
