// A batch of Safety Gym environments stepped in parallel (OpenMP), deterministic per seed.
//
// Seeding. Environment i of a VecEnv with seed s is Env(task, s, /*stream=*/i): its k-th
// episode's layout is drawn from RandomStream(s, derive_stream(kEnvironment, i, k)). Nothing
// else in an environment is random, so every result is a function of (task, s, options, the
// actions) alone: bit-identical for any thread count and any schedule (each environment is
// stepped by exactly one thread per call, and environments share no state).
//
// Auto-reset (the semantics of Gymnasium's vector environments, 0.26–0.29, "same-step"):
//   * step() steps every environment; when environment i's step ends its episode
//     (terminated[i] or truncated[i]), it is reset at once within the same call: row i of
//     `obs` is the first observation of its new episode, and the last observation of the
//     ended episode is row i of final_observations() (Gymnasium's info["final_observation"]).
//     reward[i], cost[i], terminated[i], truncated[i] and infos()[i] belong to the step that
//     ended the episode (infos()[i] is read before the reset).
//   * has_final_observation()[i] is 1 exactly for those environments on the last step() call;
//     rows of final_observations() for other environments are left unspecified.
//   * The caller never needs to call reset() again after the first; calling it resets all
//     environments (each starts its next seeded layout).
//
// Arrays are row-major: obs is num_envs × obs_size, actions num_envs × act_size; reward and
// cost num_envs doubles; terminated and truncated num_envs bytes (0 or 1).
//
// Example:
//   VecEnv vec("PointGoal1", 16, /*seed=*/1);
//   std::vector<double> obs(16 * vec.obs_size()), act(16 * vec.act_size(), 0.0), r(16), c(16);
//   std::vector<std::uint8_t> term(16), trunc(16);
//   vec.reset(obs.data());
//   vec.step(act.data(), obs.data(), r.data(), c.data(), term.data(), trunc.data());
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "constellation/envs/env.hpp"
#include "constellation/envs/task.hpp"

namespace constellation::envs {

class VecEnv {
 public:
  // Throws InvalidInput: unknown task (the message lists the valid names), num_envs < 1,
  // invalid options.
  VecEnv(const std::string& task, int num_envs, std::uint64_t seed, EnvOptions options = {});

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int obs_size() const { return info_.obs_size; }
  int act_size() const { return info_.act_size; }
  const TaskInfo& task() const { return info_; }
  const EnvOptions& options() const { return options_; }
  std::uint64_t seed() const { return seed_; }
  const std::vector<double>& action_low() const { return info_.action_low; }
  const std::vector<double>& action_high() const { return info_.action_high; }

  // Resets every environment; writes num_envs × obs_size observations.
  void reset(double* obs);
  // Steps every environment with auto-reset (see above). Throws InvalidInput, before any
  // environment moves, when an action is NaN or infinite (naming env and entry), or when
  // reset() was never called.
  void step(const double* actions, double* obs, double* reward, double* cost,
            std::uint8_t* terminated, std::uint8_t* truncated);
  // Same, with `actions.size()` checked against num_envs × act_size (InvalidInput otherwise).
  void step(const std::vector<double>& actions, double* obs, double* reward, double* cost,
            std::uint8_t* terminated, std::uint8_t* truncated);

  // Counterfactual costs from the current states; no environment moves. For environment i and
  // candidate j, the cost summed over `horizon` steps of holding the action
  // candidates[(i·k + j)·act_size …] from environment i's current state (fewer steps when the
  // episode ends first): with horizon 1 it is the cost step() would return for that action.
  // Each environment branches with Env::snapshot()/restore(), so later steps are unchanged.
  // Writes num_envs × k costs. With `only` (num_envs bytes), environments whose entry is 0 are
  // not probed, their costs are NaN and their candidates are not read. Throws InvalidInput,
  // before anything runs, for k < 1, horizon < 1, a non-finite candidate of a probed
  // environment (naming env, candidate and entry), or before reset().
  void probe_costs(const double* candidates, int k, int horizon, double* costs,
                   const std::uint8_t* only = nullptr);

  // After step(): the final observations of the episodes that ended (num_envs × obs_size) and
  // which rows are valid; the per-environment step information.
  const std::vector<double>& final_observations() const { return final_obs_; }
  const std::vector<std::uint8_t>& has_final_observation() const { return has_final_; }
  const std::vector<StepInfo>& infos() const { return infos_; }

  // Threads used by step()/reset(): 0 (the default) = omp_get_max_threads() at each call.
  void set_num_threads(int n);  // InvalidInput when n < 0
  int num_threads() const;      // the number the next call will use

  Env& env(int i) { return envs_.at(static_cast<std::size_t>(i)); }
  const Env& env(int i) const { return envs_.at(static_cast<std::size_t>(i)); }

 private:
  TaskInfo info_;
  EnvOptions options_;
  std::uint64_t seed_ = 0;
  std::vector<Env> envs_;
  std::vector<double> final_obs_;
  std::vector<std::uint8_t> has_final_;
  std::vector<StepInfo> infos_;
  int num_threads_ = 0;
  bool was_reset_ = false;
};

}  // namespace constellation::envs
