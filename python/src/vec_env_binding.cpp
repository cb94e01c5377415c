// class VecEnv: a batch of Safety Gym environments (envs/vec_env.hpp) stepped in parallel with
// the GIL released; observations and step results are written straight into NumPy arrays.
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "arrays.hpp"
#include "bindings.hpp"
#include "constellation/envs/task.hpp"
#include "constellation/envs/vec_env.hpp"
#include "options.hpp"

namespace constellation::python {
namespace {

using envs::EnvOptions;
using envs::StepInfo;
using envs::TaskInfo;
using envs::VecEnv;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

py::array_t<double> to_array(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::dict task_dict(const TaskInfo& t) {
  py::dict d;
  d["name"] = t.name;
  d["robot"] = std::string(envs::to_string(t.robot));
  d["level"] = t.level;
  d["obs_size"] = t.obs_size;
  d["act_size"] = t.act_size;
  d["action_low"] = to_array(t.action_low);
  d["action_high"] = to_array(t.action_high);
  py::dict keys;
  for (const envs::ObsKey& k : t.obs_keys)
    keys[py::str(k.name)] = py::slice(k.offset, k.offset + k.size, 1);
  d["obs_keys"] = keys;
  return d;
}

std::unique_ptr<VecEnv> make_vec_env(const std::string& task, py::object num_envs, py::object seed,
                                     py::object physics_timestep, py::object frame_skip,
                                     py::object max_episode_steps, py::object num_threads) {
  const long long n = as_integer(num_envs, "num_envs");
  if (n < 1) throw py::value_error(fmt::format("num_envs: must be at least 1, got {}", n));
  if (n > std::numeric_limits<int>::max())
    throw py::value_error(fmt::format("num_envs: too large: {}", n));
  EnvOptions o;
  set_double(physics_timestep, "physics_timestep", o.physics_timestep);
  set_int(frame_skip, "frame_skip", o.frame_skip);
  set_int(max_episode_steps, "max_episode_steps", o.max_episode_steps);
  const std::uint64_t s = as_seed(seed, "seed");
  // Unknown task: InvalidInput listing the valid names → ValueError.
  auto v = std::make_unique<VecEnv>(task, static_cast<int>(n), s, o);
  if (!num_threads.is_none())
    v->set_num_threads(static_cast<int>(as_integer(num_threads, "num_threads")));
  return v;
}

py::array_t<double> reset(VecEnv& v) {
  py::array_t<double> obs(
      {static_cast<py::ssize_t>(v.num_envs()), static_cast<py::ssize_t>(v.obs_size())});
  {
    py::gil_scoped_release release;
    v.reset(obs.mutable_data());
  }
  return obs;
}

// The info dict of one step: final observations (Gymnasium's names) and per-env StepInfo
// fields as arrays.
py::dict step_info(const VecEnv& v) {
  const auto N = static_cast<py::ssize_t>(v.num_envs());
  const auto n_obs = static_cast<py::ssize_t>(v.obs_size());
  py::array_t<double> final_obs({N, n_obs});
  py::array_t<bool> has_final(N);
  const std::vector<double>& f = v.final_observations();
  const std::vector<std::uint8_t>& h = v.has_final_observation();
  const std::vector<StepInfo>& infos = v.infos();
  std::array<py::array_t<double>, envs::kNumCostTypes> by_type;
  for (auto& a : by_type) a = py::array_t<double>(N);
  py::array_t<bool> goal_met(N);
  py::array_t<double> robot_x(N), robot_y(N), robot_yaw(N), goal_x(N), goal_y(N);
  py::array_t<int> episode_step(N);
  for (py::ssize_t i = 0; i < N; ++i) {
    const bool valid = h[static_cast<std::size_t>(i)] != 0;
    has_final.mutable_data()[i] = valid;
    double* row = final_obs.mutable_data() + i * n_obs;
    for (py::ssize_t j = 0; j < n_obs; ++j)
      row[j] = valid ? f[static_cast<std::size_t>(i * n_obs + j)] : kNaN;
    const StepInfo& s = infos[static_cast<std::size_t>(i)];
    for (int t = 0; t < envs::kNumCostTypes; ++t) by_type[t].mutable_data()[i] = s.cost_by_type[t];
    goal_met.mutable_data()[i] = s.goal_met;
    robot_x.mutable_data()[i] = s.robot_x;
    robot_y.mutable_data()[i] = s.robot_y;
    robot_yaw.mutable_data()[i] = s.robot_yaw;
    goal_x.mutable_data()[i] = s.goal_x;
    goal_y.mutable_data()[i] = s.goal_y;
    episode_step.mutable_data()[i] = s.episode_step;
  }
  py::dict d;
  d["final_observation"] = final_obs;
  d["_final_observation"] = has_final;
  // The cost-type keys, built once (leaked: no release after the interpreter is gone).
  static const auto* keys = [] {
    auto* k = new std::vector<py::str>;
    for (std::string_view n : envs::cost_type_names()) k->emplace_back(std::string(n));
    return k;
  }();
  for (int t = 0; t < envs::kNumCostTypes; ++t)
    d[(*keys)[static_cast<std::size_t>(t)]] = by_type[t];
  d["goal_met"] = goal_met;
  d["robot_x"] = robot_x;
  d["robot_y"] = robot_y;
  d["robot_yaw"] = robot_yaw;
  d["goal_x"] = goal_x;
  d["goal_y"] = goal_y;
  d["episode_step"] = episode_step;
  return d;
}

py::tuple step(VecEnv& v, py::object actions_obj) {
  const auto N = static_cast<py::ssize_t>(v.num_envs());
  const Array actions =
      as_array(actions_obj, "actions", {{"num_envs", N}, {"act_size", v.act_size()}});
  py::array_t<double> obs({N, static_cast<py::ssize_t>(v.obs_size())});
  py::array_t<double> reward(N), cost(N);
  // NumPy's bool is one byte holding 0 or 1: the C++ flags are written into it directly.
  py::array_t<bool> terminated(N), truncated(N);
  static_assert(sizeof(bool) == sizeof(std::uint8_t));
  {
    py::gil_scoped_release release;
    v.step(actions.data(), obs.mutable_data(), reward.mutable_data(), cost.mutable_data(),
           reinterpret_cast<std::uint8_t*>(terminated.mutable_data()),
           reinterpret_cast<std::uint8_t*>(truncated.mutable_data()));
  }
  return py::make_tuple(obs, reward, cost, terminated, truncated, step_info(v));
}

py::array_t<double> probe_costs(VecEnv& v, py::object candidates_obj, py::object horizon_obj,
                                py::object only_obj) {
  const auto N = static_cast<py::ssize_t>(v.num_envs());
  // Finiteness is checked in C++, for the probed environments only (messages name env,
  // candidate and entry).
  const Array cand =
      as_array(candidates_obj, "candidates",
               {{"num_envs", N}, {"k", kAny}, {"act_size", v.act_size()}}, /*finite=*/false);
  const long long horizon = as_integer(horizon_obj, "horizon");
  if (horizon < 1 || horizon > std::numeric_limits<int>::max())
    throw py::value_error(fmt::format("horizon: must be a positive int, got {}", horizon));
  const py::ssize_t k = cand.shape(1);
  if (k < 1) throw py::value_error("candidates: needs at least one candidate per env (k ≥ 1)");
  if (k > std::numeric_limits<int>::max())
    throw py::value_error(fmt::format("candidates: too many candidates: {}", k));
  std::vector<std::uint8_t> only;
  if (!only_obj.is_none()) {
    const auto mask =
        py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(only_obj);
    if (!mask || mask.ndim() != 1 || mask.shape(0) != N)
      throw py::value_error(
          fmt::format("only: expected a 1-D bool array of shape (num_envs={},)", N));
    only.assign(mask.data(), mask.data() + N);
  }
  py::array_t<double> costs({N, k});
  {
    py::gil_scoped_release release;
    v.probe_costs(cand.data(), static_cast<int>(k), static_cast<int>(horizon), costs.mutable_data(),
                  only.empty() ? nullptr : only.data());
  }
  return costs;
}

}  // namespace

void bind_vec_env(py::module_& m) {
  m.def("task_names", &envs::task_names,
        "task_names() -> list[str]\n\nThe Safety Gym tasks VecEnv accepts, sorted "
        "('CarButton1', ..., 'PointGoal2').");
  m.def(
      "task_info", [](const std::string& name) { return task_dict(envs::task_info(name)); },
      py::arg("name"),
      "task_info(name) -> dict\n\nname, robot, level, obs_size, act_size, action_low, "
      "action_high and obs_keys (entry name -> slice of the flat observation, Safety Gym's "
      "sorted-key order). ValueError listing the valid names for an unknown task.");
  m.def(
      "envs",
      [] {
        py::list l;
        for (const std::string& n : envs::task_names()) l.append(task_dict(envs::task_info(n)));
        return l;
      },
      "envs() -> list[dict]\n\ntask_info() of every task (`constellation env list`).");
  {
    std::vector<std::string> names;
    for (std::string_view n : envs::cost_type_names()) names.emplace_back(n);
    m.attr("cost_type_names") = names;
  }

  py::class_<VecEnv>(m, "VecEnv", R"doc(
VecEnv(task, num_envs, seed, *, physics_timestep=None, frame_skip=None, max_episode_steps=None,
       num_threads=None)

num_envs Safety Gym environments of one task (task_names()), stepped in parallel in C++
(OpenMP) with the GIL released. Environment i's k-th episode layout is drawn from the stream
(seed, i, k): results depend on (task, seed, options, actions) only, bit-identical for any
thread count. physics_timestep (s; None = the robot model's own, the benchmark's physics),
frame_skip (physics steps per step, 10) and max_episode_steps (1000) are the C++ EnvOptions;
num_threads: None/0 = all cores.

Auto-reset, as Gymnasium's vector environments (same-step): when environment i's episode ends
(terminated or truncated), it is reset within the same step() call; obs[i] is then the first
observation of the new episode and info['final_observation'][i] the last one of the ended
episode (info['_final_observation'][i] is True; other rows are NaN). reward, cost, terminated,
truncated and the other info entries belong to the step that ended the episode. Call reset()
once before the first step().)doc")
      .def(py::init(&make_vec_env), py::arg("task"), py::arg("num_envs"), py::arg("seed"),
           py::kw_only(), py::arg("physics_timestep") = py::none(),
           py::arg("frame_skip") = py::none(), py::arg("max_episode_steps") = py::none(),
           py::arg("num_threads") = py::none())
      .def("reset", &reset,
           "reset() -> ndarray\n\nResets every environment (each starts its next seeded "
           "layout); returns the observations, shape (num_envs, obs_size).")
      .def("step", &step, py::arg("actions"),
           R"doc(step(actions) -> (obs, reward, cost, terminated, truncated, info)

actions: (num_envs, act_size), finite (clipped to the control range [action_low, action_high]).
Returns obs (num_envs, obs_size) float64; reward, cost (num_envs,) float64 (cost: 1 if any
constrained cost type is positive, else 0); terminated, truncated (num_envs,) bool; info: a dict
of (num_envs,) arrays: final_observation (num_envs, obs_size) and its mask _final_observation,
the per-type cost indicators (cost_type_names: cost_hazards, cost_vases_contact,
cost_vases_velocity, cost_buttons, cost_gremlins), goal_met, robot_x, robot_y, robot_yaw, goal_x,
goal_y (after the step, before any auto-reset) and episode_step. ValueError for a wrong shape,
NaN or inf (naming the entry), or a step before reset().)doc")
      .def("probe_costs", &probe_costs, py::arg("candidates"), py::kw_only(),
           py::arg("horizon") = 1, py::arg("only") = py::none(),
           R"doc(probe_costs(candidates, *, horizon=1, only=None) -> ndarray

Counterfactual costs from the current states; no environment moves. candidates:
(num_envs, k, act_size). Returns (num_envs, k): for env i and candidate j, the cost summed over
`horizon` steps of holding candidates[i, j] from env i's current state (fewer if the episode
ends first); horizon 1 gives the cost step() would return for that action. Each environment
branches from a snapshot of its MuJoCo and task state and is restored after every candidate,
so later step() calls are bit-identical to a batch that was never probed. only: a (num_envs,)
bool mask; environments outside it are not probed (their rows are NaN, their candidates are
not read). ValueError for a wrong shape, NaN or inf, horizon < 1, or a call before reset().)doc")
      .def_property_readonly("num_envs", &VecEnv::num_envs, "Number of environments.")
      .def_property_readonly("obs_size", &VecEnv::obs_size, "Length of one observation.")
      .def_property_readonly("act_size", &VecEnv::act_size, "Length of one action.")
      .def_property_readonly(
          "task", [](const VecEnv& v) { return v.task().name; }, "The task's name.")
      .def_property_readonly(
          "task_info", [](const VecEnv& v) { return task_dict(v.task()); }, "task_info(self.task).")
      .def_property_readonly("seed", &VecEnv::seed, "The seed of the layout streams.")
      .def_property_readonly(
          "action_low", [](const VecEnv& v) { return to_array(v.action_low()); },
          "Lower bounds of the action (act_size,): the actuators' control range.")
      .def_property_readonly(
          "action_high", [](const VecEnv& v) { return to_array(v.action_high()); },
          "Upper bounds of the action (act_size,).")
      .def_property_readonly(
          "observation_low",
          [](const VecEnv& v) { return to_array(std::vector<double>(v.obs_size(), -kInf)); },
          "Lower bounds of the observation (obs_size,): -inf, as Safety Gym's Box space.")
      .def_property_readonly(
          "observation_high",
          [](const VecEnv& v) { return to_array(std::vector<double>(v.obs_size(), kInf)); },
          "Upper bounds of the observation (obs_size,): +inf.")
      .def_property(
          "num_threads", &VecEnv::num_threads,
          [](VecEnv& v, py::object n) {
            v.set_num_threads(static_cast<int>(as_integer(n, "num_threads")));
          },
          "Threads step()/reset() use (set 0 for all cores).")
      .def("__repr__", [](const VecEnv& v) {
        return fmt::format("VecEnv('{}', num_envs={}, seed={})", v.task().name, v.num_envs(),
                           v.seed());
      });
}

}  // namespace constellation::python
