#pragma once
// Small helpers for the agriloc_io tests: a per-test temporary folder.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "temp_dir.hpp"

namespace agriloc::io::test {

/// A fresh folder under the system temp dir, removed at destruction.
class TempDir : public agriloc::test::TempDir {
 public:
  TempDir() : agriloc::test::TempDir("agriloc_io_") {}
};

inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

/// Runs `f` and returns the IoError message ("" if nothing was thrown).
template <typename F>
std::string io_error_of(F&& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

}  // namespace agriloc::io::test
