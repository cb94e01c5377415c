// Shared pieces of the fuzz targets (fuzz/README.md): the bytes as a file for the loaders that
// read paths, a decoder of bytes into small bounded numbers, and the check that turns a broken
// property into a crash that libFuzzer records.
#pragma once

#include <fuzzer/FuzzedDataProvider.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "constellation/error.hpp"
#include "constellation/network.hpp"
#include "constellation/network_io.hpp"

namespace constellation::fuzz {

// A broken property: print it and abort (libFuzzer saves the input as crash-<sha1>).
[[noreturn]] inline void fail(const char* what, const std::string& detail = {}) {
  std::fprintf(stderr, "fuzz property violated: %s %s\n", what, detail.c_str());
  std::abort();
}
#define FUZZ_CHECK(cond, ...)                                                   \
  do {                                                                          \
    if (!(cond)) ::constellation::fuzz::fail(#cond __VA_OPT__(, ) __VA_ARGS__); \
  } while (0)

// The directory of the input file: $TMPDIR if set, else /dev/shm (memory) if present, else /tmp.
// Not /tmp by default: rewriting one file per input on the disk-backed /tmp (ext4) blocked about
// once per input (3 361 voluntary context switches in 3 000 inputs of fuzz_network_json, 12.4 s;
// on /dev/shm 17 and 2.5 s), which made the reader targets five times slower.
inline std::filesystem::path input_directory() {
  const char* tmp = std::getenv("TMPDIR");
  if (tmp && *tmp) return tmp;
  std::error_code ec;
  if (std::filesystem::is_directory("/dev/shm", ec)) return "/dev/shm";
  return "/tmp";
}

// The input written to one file per process (the loaders take paths, as the CLI does), in
// input_directory(), named by the process id so that parallel jobs do not collide.
inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size,
                                         const std::string& extension) {
  static const std::filesystem::path dir = input_directory();
  const std::filesystem::path p =
      dir / ("constellation-fuzz-" + std::to_string(::getpid()) + extension);
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

// The bytes loaded as a network file of the given extension, or nothing when the loader rejects
// them with InvalidInput (the documented error); any other exception escapes and is a finding.
inline std::optional<Network> load_network_or_reject(const std::uint8_t* data, std::size_t size,
                                                     const std::string& extension) {
  const auto path = write_input(data, size, extension);
  try {
    return load_network(path);
  } catch (const InvalidInput&) {
    return std::nullopt;
  }
}

// A double of moderate magnitude: a signed 16-bit mantissa times 2^e, e in [−12, 12], or one of
// the edge values 0, ±1 — wide enough to reach overflow-prone and degenerate cases, never NaN.
inline double moderate(FuzzedDataProvider& in) {
  const int kind = in.ConsumeIntegralInRange<int>(0, 7);
  if (kind == 0) return 0.0;
  if (kind == 1) return in.ConsumeBool() ? 1.0 : -1.0;
  const double m = in.ConsumeIntegral<std::int16_t>() / 32768.0;
  return std::ldexp(m, in.ConsumeIntegralInRange<int>(-12, 12));
}

inline Eigen::VectorXd moderate_vector(FuzzedDataProvider& in, int n) {
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = moderate(in);
  return v;
}

// A small ReLU network with `inputs` inputs: 1–2 hidden layers of width 1–5, `outputs` outputs,
// moderate weights and biases.
inline Network small_network(FuzzedDataProvider& in, int inputs, int outputs) {
  const int hidden = in.ConsumeIntegralInRange<int>(1, 2);
  std::vector<int> sizes{inputs};
  for (int k = 0; k < hidden; ++k) sizes.push_back(in.ConsumeIntegralInRange<int>(1, 5));
  sizes.push_back(outputs);
  std::vector<DenseLayer> layers;
  for (std::size_t k = 0; k + 1 < sizes.size(); ++k) {
    DenseLayer L{Eigen::MatrixXd(sizes[k + 1], sizes[k]), Eigen::VectorXd(sizes[k + 1])};
    for (Eigen::Index i = 0; i < L.weights.size(); ++i) L.weights.data()[i] = moderate(in);
    L.biases = moderate_vector(in, sizes[k + 1]);
    layers.push_back(std::move(L));
  }
  return Network(std::move(layers), "fuzzed network");
}

}  // namespace constellation::fuzz
