// Stand-in libFuzzer driver for builds without clang's -fsanitize=fuzzer.
//
// Usage: <fuzzer> [--runs N] [--seed S] [corpus files or dirs...]
// Replays every corpus file, then N inputs derived deterministically from the
// seed: random bytes, and mutations (bit flips, truncation, splicing, byte
// insertion) of corpus entries. Any crash, sanitizer report or abort fails the
// test; a clean run prints how many inputs ran.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
std::vector<std::uint8_t> read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

int main(int argc, char** argv) {
  long runs = 20000;
  unsigned long seed = 1;
  std::vector<std::vector<std::uint8_t>> corpus;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::strtol(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoul(argv[++i], nullptr, 10);
    } else if (std::filesystem::is_directory(a)) {
      for (const auto& e : std::filesystem::directory_iterator(a)) {
        if (e.is_regular_file()) corpus.push_back(read_file(e.path()));
      }
    } else if (std::filesystem::is_regular_file(a)) {
      corpus.push_back(read_file(a));
    } else {
      std::fprintf(stderr, "fuzz driver: no such corpus file or option: %s\n", a.c_str());
      return 2;
    }
  }
  long executed = 0;
  for (const auto& c : corpus) {
    LLVMFuzzerTestOneInput(c.data(), c.size());
    ++executed;
  }
  std::mt19937_64 rng(seed);
  std::vector<std::uint8_t> buf;
  for (long r = 0; r < runs; ++r) {
    buf.clear();
    const auto kind = rng() % 4;
    if (corpus.empty() || kind == 0) {
      const std::size_t n = rng() % 512;
      for (std::size_t i = 0; i < n; ++i) buf.push_back(static_cast<std::uint8_t>(rng()));
    } else {
      buf = corpus[rng() % corpus.size()];
      const int edits = 1 + static_cast<int>(rng() % 8);
      for (int e = 0; e < edits && !buf.empty(); ++e) {
        const std::size_t pos = rng() % buf.size();
        switch (rng() % 5) {
          case 0: buf[pos] = static_cast<std::uint8_t>(buf[pos] ^ (1u << (rng() % 8))); break;
          case 1: buf.resize(pos); break;
          case 2: buf.insert(buf.begin() + static_cast<long>(pos), static_cast<std::uint8_t>(rng())); break;
          case 3: buf.erase(buf.begin() + static_cast<long>(pos)); break;
          default: {
            const auto& other = corpus[rng() % corpus.size()];
            if (!other.empty()) {
              const std::size_t from = rng() % other.size();
              buf.insert(buf.begin() + static_cast<long>(pos), other.begin() + static_cast<long>(from), other.end());
            }
          }
        }
      }
    }
    LLVMFuzzerTestOneInput(buf.data(), buf.size());
    ++executed;
  }
  std::printf("fuzz driver: %ld inputs ran without a crash\n", executed);
  return 0;
}
