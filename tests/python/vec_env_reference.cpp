// The C++ side of tests/python/test_vec_env.py's bit-for-bit comparison: steps a VecEnv with
// actions read from a file and writes every result as raw float64/uint8, so that the test
// compares the Python module's arrays with the C++ library's byte for byte.
//
// Usage: vec_env_reference TASK NUM_ENVS SEED STEPS THREADS ACTIONS.bin OUT.bin
//   ACTIONS.bin: STEPS × NUM_ENVS × act_size float64 (native byte order, C order).
//   OUT.bin: reset obs (NUM_ENVS × obs_size float64), then per step: obs, reward, cost
//   (float64), terminated, truncated (uint8), has_final_observation (uint8), final observations
//   with rows of environments without one set to 0, cost by type (NUM_ENVS × 5 float64).
// Exit 0, or 3 with a message on bad input.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include "constellation/envs/vec_env.hpp"

namespace {

template <typename T>
void write(std::ofstream& out, const std::vector<T>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(T)));
}

int run(int argc, char** argv) {
  if (argc != 8) {
    std::fprintf(stderr,
                 "usage: vec_env_reference TASK NUM_ENVS SEED STEPS THREADS ACTIONS.bin OUT.bin\n");
    return 2;
  }
  const std::string task = argv[1];
  const int n = std::stoi(argv[2]);
  const std::uint64_t seed = std::stoull(argv[3]);
  const int steps = std::stoi(argv[4]);
  constellation::envs::VecEnv vec(task, n, seed);
  vec.set_num_threads(std::stoi(argv[5]));
  const auto N = static_cast<std::size_t>(n);
  const auto n_obs = static_cast<std::size_t>(vec.obs_size());
  const auto n_act = static_cast<std::size_t>(vec.act_size());

  std::ifstream in(argv[6], std::ios::binary);
  std::vector<double> actions(static_cast<std::size_t>(steps) * N * n_act);
  in.read(reinterpret_cast<char*>(actions.data()),
          static_cast<std::streamsize>(actions.size() * sizeof(double)));
  if (!in) {
    std::fprintf(stderr, "vec_env_reference: %s: too short\n", argv[6]);
    return 3;
  }
  std::ofstream out(argv[7], std::ios::binary);
  std::vector<double> obs(N * n_obs), reward(N), cost(N), by_type(N * 5);
  std::vector<std::uint8_t> term(N), trunc(N);
  vec.reset(obs.data());
  write(out, obs);
  for (int t = 0; t < steps; ++t) {
    vec.step(actions.data() + static_cast<std::size_t>(t) * N * n_act, obs.data(), reward.data(),
             cost.data(), term.data(), trunc.data());
    std::vector<double> final_obs = vec.final_observations();
    for (std::size_t i = 0; i < N; ++i) {
      if (!vec.has_final_observation()[i])
        for (std::size_t j = 0; j < n_obs; ++j) final_obs[i * n_obs + j] = 0.0;
      for (std::size_t k = 0; k < 5; ++k) by_type[i * 5 + k] = vec.infos()[i].cost_by_type[k];
    }
    write(out, obs);
    write(out, reward);
    write(out, cost);
    write(out, term);
    write(out, trunc);
    write(out, vec.has_final_observation());
    write(out, final_obs);
    write(out, by_type);
  }
  return out ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vec_env_reference: %s\n", e.what());
    return 3;
  }
}
