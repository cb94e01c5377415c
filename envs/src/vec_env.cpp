#include "constellation/envs/vec_env.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include "constellation/error.hpp"

namespace constellation::envs {

VecEnv::VecEnv(const std::string& task, int num_envs, std::uint64_t seed, EnvOptions options)
    : info_(task_info(task)), options_(options), seed_(seed) {
  if (num_envs < 1)
    throw InvalidInput(fmt::format("VecEnv: num_envs = {} must be at least 1", num_envs));
  options_.validate();
  envs_.reserve(static_cast<std::size_t>(num_envs));
  for (int i = 0; i < num_envs; ++i)
    envs_.emplace_back(task, seed, static_cast<std::uint64_t>(i), options_);
  final_obs_.assign(static_cast<std::size_t>(num_envs) * info_.obs_size, 0.0);
  has_final_.assign(static_cast<std::size_t>(num_envs), 0);
  infos_.assign(static_cast<std::size_t>(num_envs), StepInfo{});
}

void VecEnv::set_num_threads(int n) {
  if (n < 0) throw InvalidInput(fmt::format("VecEnv: num_threads = {} is negative", n));
  num_threads_ = n;
}

int VecEnv::num_threads() const { return num_threads_ > 0 ? num_threads_ : omp_get_max_threads(); }

void VecEnv::reset(double* obs) {
  const int n = num_envs();
  const int obs_size = info_.obs_size;
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(num_threads())
  for (int i = 0; i < n; ++i) {
    try {
      envs_[i].reset(obs + static_cast<std::size_t>(i) * obs_size);
    } catch (...) {
#pragma omp critical
      error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  std::fill(has_final_.begin(), has_final_.end(), 0);
  was_reset_ = true;
}

void VecEnv::step(const std::vector<double>& actions, double* obs, double* reward, double* cost,
                  std::uint8_t* terminated, std::uint8_t* truncated) {
  const std::size_t want = static_cast<std::size_t>(num_envs()) * info_.act_size;
  if (actions.size() != want)
    throw InvalidInput(
        fmt::format("VecEnv.step: {} action entries, expected num_envs × act_size "
                    "= {} × {} = {}",
                    actions.size(), num_envs(), info_.act_size, want));
  step(actions.data(), obs, reward, cost, terminated, truncated);
}

void VecEnv::step(const double* actions, double* obs, double* reward, double* cost,
                  std::uint8_t* terminated, std::uint8_t* truncated) {
  if (!was_reset_) throw InvalidInput("VecEnv.step: call reset() before the first step()");
  const int n = num_envs();
  const int act = info_.act_size;
  const int obs_size = info_.obs_size;
  // Validate everything before any environment moves (no half-stepped batch).
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < act; ++k) {
      const double a = actions[static_cast<std::size_t>(i) * act + k];
      if (!std::isfinite(a))
        throw InvalidInput(fmt::format("VecEnv.step: action of env {} entry {} is {}", i, k, a));
    }
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(num_threads())
  for (int i = 0; i < n; ++i) {
    try {
      double* o = obs + static_cast<std::size_t>(i) * obs_size;
      const StepResult r = envs_[i].step(actions + static_cast<std::size_t>(i) * act, o);
      reward[i] = r.reward;
      cost[i] = r.cost;
      terminated[i] = r.terminated ? 1 : 0;
      truncated[i] = r.truncated ? 1 : 0;
      infos_[i] = r.info;
      has_final_[i] = (r.terminated || r.truncated) ? 1 : 0;
      if (has_final_[i]) {
        std::copy(o, o + obs_size, final_obs_.begin() + static_cast<std::ptrdiff_t>(i) * obs_size);
        envs_[i].reset(o);  // same-step auto-reset: `obs` starts the next episode
      }
    } catch (...) {
#pragma omp critical
      error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

void VecEnv::probe_costs(const double* candidates, int k, int horizon, double* costs,
                         const std::uint8_t* only) {
  if (!was_reset_) throw InvalidInput("VecEnv.probe_costs: call reset() before probing");
  if (k < 1) throw InvalidInput(fmt::format("VecEnv.probe_costs: k = {} must be at least 1", k));
  if (horizon < 1)
    throw InvalidInput(fmt::format("VecEnv.probe_costs: horizon = {} must be at least 1", horizon));
  const int n = num_envs();
  const int act = info_.act_size;
  const auto probed = [&](int i) { return only == nullptr || only[i] != 0; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < k && probed(i); ++j)
      for (int e = 0; e < act; ++e) {
        const double a = candidates[(static_cast<std::size_t>(i) * k + j) * act + e];
        if (!std::isfinite(a))
          throw InvalidInput(
              fmt::format("VecEnv.probe_costs: candidate {} of env {} entry {} is {}", j, i, e, a));
      }
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 1) num_threads(num_threads())
  for (int i = 0; i < n; ++i) {
    try {
      if (!probed(i)) {
        std::fill_n(costs + static_cast<std::size_t>(i) * k, k,
                    std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      Env& env = envs_[i];
      std::vector<double> scratch(static_cast<std::size_t>(info_.obs_size));
      const EnvSnapshot here = env.snapshot();
      for (int j = 0; j < k; ++j) {
        const double* a = candidates + (static_cast<std::size_t>(i) * k + j) * act;
        double total = 0.0;
        for (int t = 0; t < horizon; ++t) {
          const StepResult r = env.step(a, scratch.data());
          total += r.cost;
          if (r.terminated || r.truncated) break;
        }
        costs[static_cast<std::size_t>(i) * k + j] = total;
        env.restore(here);
      }
    } catch (...) {
#pragma omp critical
      error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace constellation::envs
