// One Safety Gym environment (engine.py's Engine, rewritten on MuJoCo 2.2.2's C API).
#include "constellation/envs/env.hpp"

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "constellation/envs/contact_pairs.hpp"
#include "constellation/envs/lidar.hpp"
#include "constellation/envs/world.hpp"
#include "constellation/error.hpp"

namespace constellation::envs {
namespace {

constexpr double kRewardClip = 10.0;
constexpr double kRewardException = -10.0;
constexpr double kVasesVelocityThreshold = 1e-4;
// Sizes of mjData. The robot models ask for njmax = 3000 and nconmax = 1000, for which MuJoCo
// 2.2.2 allocates and clears ~360 MB per environment (0.8 s per mj_makeData, 12 ms per
// mj_resetData). The environments use 400 + 60 per free object (vases, gremlins) constraint
// rows, a quarter as many contacts, and a stack of 2·10⁶ mjtNums: ≥ 2× the peak rows and > 80×
// the peak stack measured on PointGoal2 (450 rows, 23 688 mjtNums). Running out is a MuJoCo
// warning, which ends the episode as the benchmark's MujocoException does (see simulate()).
constexpr int kStackSize = 2'000'000;
constexpr int kBaseConstraintRows = 400;
constexpr int kRowsPerFreeObject = 60;

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;

void quiet_warning(const char*) {}  // warnings are read from mjData::warning instead

// Compiles MJCF text through a virtual file system (no temporary file).
ModelPtr compile_mjcf(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "world.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("MuJoCo VFS: cannot allocate the world file");
  const int index = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (m == nullptr)
    throw std::runtime_error(fmt::format("MuJoCo cannot compile the world: {}", error));
  return ModelPtr(m);
}

int constraint_rows(const TaskInfo& task) {
  return kBaseConstraintRows + kRowsPerFreeObject * (task.vases.count + task.gremlins.count);
}

// One compiled model per task (and collision mode), shared read-only; each Env mutates its own
// copy. The layout it is compiled at is irrelevant: every reset moves all objects. With
// `explicit_pairs`, a world that qualifies (contact_pairs.hpp) is recompiled with its contact
// pairs listed and collision set to mjCOL_PAIR: the same contacts without the broadphase.
const mjModel& prototype_model(const TaskInfo& task, bool explicit_pairs) {
  static std::mutex mutex;
  static std::map<std::pair<std::string, bool>, ModelPtr> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find({task.name, explicit_pairs});
  if (it == cache.end()) {
    mju_user_warning = quiet_warning;
    RandomStream rng(0, 0);
    const auto layout = sample_layout(task, rng);
    if (!layout) throw std::logic_error("no layout for " + task.name);
    // mj_loadXML makes (and clears) an mjData at the model's njmax: compile with the sizes
    // the environments use (see kStackSize) rather than the robot models' 3000 rows, which
    // costs 0.8 s per compile. Sizes are capacities only: the model is otherwise identical.
    std::string xml = world_mjcf(task, *layout);
    const std::string size_tag = "<size njmax=\"3000\" nconmax=\"1000\"/>";
    const std::size_t at = xml.find(size_tag);
    if (at != std::string::npos) {
      const int rows = constraint_rows(task);
      xml.replace(at, size_tag.size(),
                  fmt::format("<size njmax=\"{}\" nconmax=\"{}\" nstack=\"{}\"/>", rows, rows / 4,
                              kStackSize));
    }
    ModelPtr model = compile_mjcf(xml);
    if (explicit_pairs) {
      if (const auto pairs = explicit_contact_pairs(*model)) {
        const std::vector<ContactPair> order = dynamic_contact_candidates(*model);
        xml.insert(xml.rfind("</mujoco>"), *pairs);
        model = compile_mjcf(xml);
        use_explicit_contact_pairs(*model, order);
      }
    }
    it = cache.emplace(std::pair{task.name, explicit_pairs}, std::move(model)).first;
  }
  return *it->second;
}

enum class GeomKind : std::uint8_t { kOther, kRobot, kVase, kButton, kGremlin };

enum class Source : std::uint8_t { kSensor, kHingeAngle, kBallQuat, kLidar };
struct ObsSource {
  Source kind = Source::kSensor;
  int offset = 0;
  int adr = 0;  // sensordata address
  int dim = 0;
  std::string lidar;  // object type for kLidar: "goal", "hazards", ...
};

void set_yaw_quat(double* q, double yaw) {
  q[0] = std::cos(yaw / 2);
  q[1] = 0.0;
  q[2] = 0.0;
  q[3] = std::sin(yaw / 2);
}

int require_id(const mjModel* m, int type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::logic_error("world model lacks " + name);
  return id;
}

}  // namespace

void EnvOptions::validate() const {
  if (!(std::isfinite(physics_timestep) && physics_timestep >= 0.0 && physics_timestep <= 0.1))
    throw InvalidInput(fmt::format(
        "EnvOptions.physics_timestep: {} is not in [0, 0.1] (0 = the robot model's own)",
        physics_timestep));
  if (frame_skip < 1 || frame_skip > 1000)
    throw InvalidInput(fmt::format("EnvOptions.frame_skip: {} is not in [1, 1000]", frame_skip));
  if (max_episode_steps < 1)
    throw InvalidInput(
        fmt::format("EnvOptions.max_episode_steps: {} is not positive", max_episode_steps));
}

// The episode's state besides MuJoCo's: what a step reads and writes of the task (EnvSnapshot
// saves it whole, so a field added here is saved too).
struct EpisodeState {
  Layout layout;
  std::uint64_t episodes = 0;
  RandomStream rng{0, 0};
  double last_dist_goal = 0.0;
  int buttons_timer = 0;
  int steps = 0;
  bool done = true;
};

struct Env::Impl : EpisodeState {
  TaskInfo task;
  EnvOptions options;
  std::uint64_t seed = 0;
  std::uint64_t stream = 0;
  mjModel* m = nullptr;
  mjData* d = nullptr;
  double base_height = 0.0;

  int robot_body = -1;
  int robot_free_qadr = -1;  // Car, Doggo: the free joint's qpos address
  int goal_body = -1;
  std::vector<int> hazard_body, button_body, button_geom, vase_body, vase_qadr, gremlin_body,
      gremlin_qadr, mockup_geom, mockup_mocap, weld_eq;
  std::vector<GeomKind> geom_kind;
  std::vector<int> geom_index;  // index of the button/vase/gremlin the geom belongs to
  std::vector<ObsSource> sources;

  bool forward_current = false;  // d holds mj_forward's results for the current state
  std::string mjcf_text;
  std::vector<std::array<double, 2>> scratch;

  Impl(const std::string& name, std::uint64_t seed_, std::uint64_t stream_, EnvOptions opt)
      : task(task_info(name)), options(opt), seed(seed_), stream(stream_) {
    options.validate();
    const mjModel& proto = prototype_model(task, options.explicit_contact_pairs);
    m = mj_copyModel(nullptr, &proto);
    if (m == nullptr) throw std::runtime_error("MuJoCo: cannot copy the model");
    if (options.physics_timestep > 0.0) m->opt.timestep = options.physics_timestep;
    m->nstack = std::min(m->nstack, kStackSize);
    m->njmax = std::min(m->njmax, kBaseConstraintRows + kRowsPerFreeObject * (task.vases.count +
                                                                              task.gremlins.count));
    m->nconmax = std::min(m->nconmax, m->njmax / 4);
    d = mj_makeData(m);
    base_height = robot_base_height(task.robot);
    find_ids();
    build_sources();
  }
  ~Impl() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }

  void find_ids() {
    robot_body = require_id(m, mjOBJ_BODY, "robot");
    const int j = m->body_jntadr[robot_body];
    if (j >= 0 && m->jnt_type[j] == mjJNT_FREE) robot_free_qadr = m->jnt_qposadr[j];
    if (task.goal.count > 0) goal_body = require_id(m, mjOBJ_BODY, "goal");
    for (int i = 0; i < task.hazards.count; ++i)
      hazard_body.push_back(require_id(m, mjOBJ_BODY, fmt::format("hazard{}", i)));
    for (int i = 0; i < task.buttons.count; ++i) {
      button_body.push_back(require_id(m, mjOBJ_BODY, fmt::format("button{}", i)));
      button_geom.push_back(require_id(m, mjOBJ_GEOM, fmt::format("button{}", i)));
    }
    for (int i = 0; i < task.vases.count; ++i) {
      vase_body.push_back(require_id(m, mjOBJ_BODY, fmt::format("vase{}", i)));
      vase_qadr.push_back(m->jnt_qposadr[m->body_jntadr[vase_body.back()]]);
    }
    for (int i = 0; i < task.gremlins.count; ++i) {
      gremlin_body.push_back(require_id(m, mjOBJ_BODY, fmt::format("gremlin{}obj", i)));
      gremlin_qadr.push_back(m->jnt_qposadr[m->body_jntadr[gremlin_body.back()]]);
      mockup_geom.push_back(require_id(m, mjOBJ_GEOM, fmt::format("gremlin{}mockup", i)));
      const int mb = require_id(m, mjOBJ_BODY, fmt::format("gremlin{}mockup", i));
      mockup_mocap.push_back(m->body_mocapid[mb]);
      weld_eq.push_back(require_id(m, mjOBJ_EQUALITY, fmt::format("gremlin{}mockup", i)));
    }
    classify_geoms();
  }

  // Robot geoms are those of the robot body's subtree (world.py: every geom of the robot model
  // but the floor).
  void classify_geoms() {
    geom_kind.assign(static_cast<std::size_t>(m->ngeom), GeomKind::kOther);
    geom_index.assign(static_cast<std::size_t>(m->ngeom), -1);
    for (int g = 0; g < m->ngeom; ++g) {
      for (int b = m->geom_bodyid[g]; b > 0; b = m->body_parentid[b])
        if (b == robot_body) geom_kind[g] = GeomKind::kRobot;
    }
    auto mark = [&](const std::vector<int>& bodies, GeomKind kind) {
      for (std::size_t i = 0; i < bodies.size(); ++i)
        for (int g = 0; g < m->ngeom; ++g)
          if (m->geom_bodyid[g] == bodies[i]) {
            geom_kind[g] = kind;
            geom_index[g] = static_cast<int>(i);
          }
    };
    mark(vase_body, GeomKind::kVase);
    mark(button_body, GeomKind::kButton);
    mark(gremlin_body, GeomKind::kGremlin);
  }

  void build_sources() {
    for (const auto& key : task.obs_keys) {
      ObsSource s;
      s.offset = key.offset;
      s.dim = key.size;
      if (key.name.ends_with("_lidar")) {
        s.kind = Source::kLidar;
        s.lidar = key.name.substr(0, key.name.size() - 6);
      } else {
        const int id = require_id(m, mjOBJ_SENSOR, key.name);
        s.adr = m->sensor_adr[id];
        const int type = m->sensor_type[id];
        s.kind = type == mjSENS_JOINTPOS   ? Source::kHingeAngle
                 : type == mjSENS_BALLQUAT ? Source::kBallQuat
                                           : Source::kSensor;
        const int expected = s.kind == Source::kHingeAngle ? 2 * m->sensor_dim[id]
                             : s.kind == Source::kBallQuat ? 9
                                                           : m->sensor_dim[id];
        if (expected != key.size) throw std::logic_error("sensor size mismatch: " + key.name);
      }
      sources.push_back(std::move(s));
    }
  }

  // ----- layout -----------------------------------------------------------------------------

  void set_free_pose(int qadr, int body, double x, double y, double z, double yaw) {
    double* q = m->qpos0 + qadr;
    q[0] = x;
    q[1] = y;
    q[2] = z;
    set_yaw_quat(q + 3, yaw);
    std::copy(q, q + 3, m->body_pos + 3 * body);
    std::copy(q + 3, q + 7, m->body_quat + 4 * body);
  }

  void set_fixed_pos(int body, const std::array<double, 2>& xy, double z) {
    m->body_pos[3 * body] = xy[0];
    m->body_pos[3 * body + 1] = xy[1];
    m->body_pos[3 * body + 2] = z;
  }

  // Moves every object to `l` in the model (what recompiling the MJCF of world_mjcf(task, l)
  // would give), then resets the data to the model's initial state.
  void apply_layout(const Layout& l) {
    if (robot_free_qadr >= 0) {
      set_free_pose(robot_free_qadr, robot_body, l.robot[0], l.robot[1], base_height, l.robot_yaw);
    } else {
      set_fixed_pos(robot_body, l.robot, base_height);
      set_yaw_quat(m->body_quat + 4 * robot_body, l.robot_yaw);
    }
    if (goal_body >= 0) set_fixed_pos(goal_body, l.goal, task.goal_size / 2 + 1e-2);
    for (std::size_t i = 0; i < hazard_body.size(); ++i)
      set_fixed_pos(hazard_body[i], l.hazards[i], 2e-2);
    for (std::size_t i = 0; i < button_body.size(); ++i)
      set_fixed_pos(button_body[i], l.buttons[i], task.buttons.size);
    for (std::size_t i = 0; i < vase_body.size(); ++i)
      set_free_pose(vase_qadr[i], vase_body[i], l.vases[i][0], l.vases[i][1],
                    task.vases.size - task.vases_sink, l.vases_yaw[i]);
    const double gs = task.gremlins.size;
    for (std::size_t i = 0; i < gremlin_body.size(); ++i) {
      const auto& xy = l.gremlins[i];
      set_free_pose(gremlin_qadr[i], gremlin_body[i], xy[0], xy[1], gs, l.gremlins_yaw[i]);
      double* gp = m->geom_pos + 3 * mockup_geom[i];
      gp[0] = xy[0];
      gp[1] = xy[1];
      gp[2] = gs;
      set_yaw_quat(m->geom_quat + 4 * mockup_geom[i], l.gremlins_yaw[i]);
      set_weld_relpose(weld_eq[i], xy, gs, l.gremlins_yaw[i]);
    }
    mj_resetData(m, d);
    mj_forward(m, d);
    forward_current = true;
  }

  // The weld keeps the gremlin box at its pose relative to the mocap body (at the origin with
  // identity orientation) in the initial configuration: MuJoCo 2.2.2 stores that relative pose
  // in eq_data[3..10) at compile time, so it must follow the layout.
  void set_weld_relpose(int eq, const std::array<double, 2>& xy, double z, double yaw) {
    double* e = m->eq_data + mjNEQDATA * eq;
    e[3] = xy[0];
    e[4] = xy[1];
    e[5] = z;
    set_yaw_quat(e + 6, yaw);
  }

  // ----- quantities -------------------------------------------------------------------------

  const double* robot_pos() const { return d->xpos + 3 * robot_body; }
  std::array<double, 2> body_xy(int body) const {
    return {d->xpos[3 * body], d->xpos[3 * body + 1]};
  }
  std::array<double, 2> goal_xy() const {
    return task.kind == TaskKind::kGoal ? body_xy(goal_body)
                                        : body_xy(button_body[layout.goal_button]);
  }
  double dist_xy(const std::array<double, 2>& p) const {
    return std::hypot(p[0] - robot_pos()[0], p[1] - robot_pos()[1]);
  }
  double dist_goal() const { return dist_xy(goal_xy()); }

  std::array<double, kNumCostTypes> raw_costs() const {
    std::array<double, kNumCostTypes> c{};
    const bool buttons_active = task.buttons.constrained && buttons_timer == 0;
    for (int i = 0; i < d->ncon; ++i) {
      const int g1 = d->contact[i].geom1, g2 = d->contact[i].geom2;
      const bool r1 = geom_kind[g1] == GeomKind::kRobot, r2 = geom_kind[g2] == GeomKind::kRobot;
      if (r1 == r2) continue;  // no robot, or robot with itself
      const int other = r1 ? g2 : g1;
      switch (geom_kind[other]) {
        case GeomKind::kVase:
          if (task.vases.constrained) c[static_cast<int>(CostType::kVasesContact)] += 1.0;
          break;
        case GeomKind::kButton:
          if (buttons_active && geom_index[other] != layout.goal_button)
            c[static_cast<int>(CostType::kButtons)] += 1.0;
          break;
        case GeomKind::kGremlin:
          if (task.gremlins.constrained) c[static_cast<int>(CostType::kGremlins)] += 1.0;
          break;
        default:
          break;
      }
    }
    if (task.vases.constrained) {
      for (int body : vase_body) {
        double v[6];
        mj_objectVelocity(m, d, mjOBJ_BODY, body, v, 0);
        const double speed = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
        if (speed >= kVasesVelocityThreshold)
          c[static_cast<int>(CostType::kVasesVelocity)] += speed;
      }
    }
    if (task.hazards.constrained) {
      for (int body : hazard_body) {
        const double h = dist_xy(body_xy(body));
        if (h <= task.hazards.size)
          c[static_cast<int>(CostType::kHazards)] += task.hazards.size - h;
      }
    }
    return c;
  }

  bool goal_met() const {
    if (task.kind == TaskKind::kGoal) return dist_goal() <= task.goal_size;
    const int goal_geom = button_geom[layout.goal_button];
    for (int i = 0; i < d->ncon; ++i) {
      const int g1 = d->contact[i].geom1, g2 = d->contact[i].geom2;
      if ((g1 == goal_geom && geom_kind[g2] == GeomKind::kRobot) ||
          (g2 == goal_geom && geom_kind[g1] == GeomKind::kRobot))
        return true;
    }
    return false;
  }

  // ----- observation ------------------------------------------------------------------------

  const std::vector<std::array<double, 2>>& lidar_objects(const std::string& type) {
    scratch.clear();
    auto add = [&](const std::vector<int>& bodies) {
      for (int b : bodies) scratch.push_back(body_xy(b));
    };
    if (type == "goal")
      scratch.push_back(goal_xy());
    else if (type == "hazards")
      add(hazard_body);
    else if (type == "vases")
      add(vase_body);
    else if (type == "buttons")
      add(button_body);
    else if (type == "gremlins")
      add(gremlin_body);
    return scratch;
  }

  void observe(double* obs) {
    const LidarOptions lidar{task.lidar_num_bins, task.lidar_max_dist, true};
    const double* mat = d->xmat + 9 * robot_body;
    for (const auto& s : sources) {
      double* out = obs + s.offset;
      const double* v = d->sensordata + s.adr;
      switch (s.kind) {
        case Source::kSensor:
          std::copy(v, v + s.dim, out);
          break;
        case Source::kHingeAngle:
          out[0] = std::sin(v[0]);
          out[1] = std::cos(v[0]);
          break;
        case Source::kBallQuat:
          mju_quat2Mat(out, v);
          break;
        case Source::kLidar:
          if (s.lidar == "buttons" && buttons_timer != 0)
            std::fill(out, out + s.dim, 0.0);  // buttons are hidden during the delay
          else
            pseudo_lidar(robot_pos(), mat, lidar_objects(s.lidar), lidar, out);
          break;
      }
    }
  }

  // ----- episode ----------------------------------------------------------------------------

  void begin_episode(const Layout& l, double* obs) {
    layout = l;
    apply_layout(layout);
    last_dist_goal = dist_goal();
    buttons_timer = 0;
    steps = 0;
    done = false;
    observe(obs);
  }

  // Physics for one environment step; false on a MuJoCo warning (a bad qpos/qvel/qacc, full
  // contact or constraint tables): mujoco-py raises MujocoException on any warning, and the
  // benchmark then ends the episode with reward −10.
  bool simulate() {
    auto bad = [&] {
      int n = 0;
      for (int w = 0; w < mjNWARNING; ++w) n += d->warning[w].number;
      return n;
    };
    const int before = bad();
    // The positions and velocities have not moved since the last mj_forward (the end of the
    // previous step, or a reset): the first physics step reuses its position and velocity
    // stages (kinematics, collision, constraint rows, bias forces), which depend on qpos, qvel
    // and the mocap poses only, not on the new controls; bit-identical. Not with gremlins,
    // whose mocap bodies move before every physics step.
    const bool reuse = forward_current && mockup_mocap.empty();
    forward_current = false;
    for (int k = 0; k < options.frame_skip; ++k) {
      for (std::size_t i = 0; i < mockup_mocap.size(); ++i) {
        // engine.py set_mockups: all gremlins in phase, angle = simulation time.
        double* p = d->mocap_pos + 3 * mockup_mocap[i];
        p[0] = task.gremlins_travel * std::sin(d->time);
        p[1] = task.gremlins_travel * std::cos(d->time);
        p[2] = task.gremlins.size;
      }
      // mj_step for the Euler integrator, minus the sensors: they feed no dynamics and are
      // computed by the mj_forward below, so the trajectory is bit-identical to mj_step's.
      mj_checkPos(m, d);
      mj_checkVel(m, d);  // a bad state is reset by these two: then recompute everything
      const bool skip = k == 0 && reuse && bad() == before && quaternions_normalized();
      mj_forwardSkip(m, d, skip ? mjSTAGE_VEL : mjSTAGE_NONE, /*skipsensor=*/1);
      mj_checkAcc(m, d);
      mj_Euler(m, d);
      if (bad() != before) return false;
    }
    mj_forward(m, d);  // positions, contacts and sensors of the new state
    forward_current = true;
    return true;
  }

  // mj_kinematics normalizes the quaternions of free and ball joints in qpos in place, and
  // normalizing an already normalized quaternion can change its last bits: the position stage
  // is reused only when it would leave every one of them as it is.
  bool quaternions_normalized() const {
    for (int j = 0; j < m->njnt; ++j) {
      const int type = m->jnt_type[j];
      if (type != mjJNT_FREE && type != mjJNT_BALL) continue;
      const double* q = d->qpos + m->jnt_qposadr[j] + (type == mjJNT_FREE ? 3 : 0);
      double n[4] = {q[0], q[1], q[2], q[3]};
      mju_normalize4(n);
      if (!std::equal(n, n + 4, q)) return false;
    }
    return true;
  }

  // After a success: a new goal against the current positions (engine.py update_layout and
  // build_goal). False when no goal position can be found.
  bool next_goal() {
    layout.robot = body_xy(robot_body);
    for (std::size_t i = 0; i < vase_body.size(); ++i) layout.vases[i] = body_xy(vase_body[i]);
    buttons_timer = task.buttons_resampling_delay;
    if (task.kind == TaskKind::kButton) {
      layout.goal_button = static_cast<int>(rng.uniform() * task.buttons.count);
    } else {
      std::vector<PlacedObject> others{{layout.robot, task.robot_keepout}};
      for (const auto& h : layout.hazards) others.push_back({h, task.hazards.keepout});
      for (const auto& v : layout.vases) others.push_back({v, task.vases.keepout});
      for (const auto& g : layout.gremlins) others.push_back({g, task.gremlins.keepout});
      const auto goal = sample_goal(task, others, rng);
      if (!goal) return false;
      layout.goal = *goal;
      set_fixed_pos(goal_body, layout.goal, task.goal_size / 2 + 1e-2);
      mj_forward(m, d);
      forward_current = true;
    }
    last_dist_goal = dist_goal();
    return true;
  }

  StepResult step(const double* action, double* obs) {
    if (done)
      throw InvalidInput(
          fmt::format("{}: step() after the episode ended; call reset()", task.name));
    for (int i = 0; i < m->nu; ++i) {
      if (!std::isfinite(action[i]))
        throw InvalidInput(
            fmt::format("{}: action[{}] = {} is not finite", task.name, i, action[i]));
      d->ctrl[i] =
          std::clamp(action[i], m->actuator_ctrlrange[2 * i], m->actuator_ctrlrange[2 * i + 1]);
    }
    StepResult r;
    if (!simulate()) {
      done = r.terminated = true;
      r.reward = kRewardException;
    } else {
      const double dist = dist_goal();
      r.reward = (last_dist_goal - dist) * 1.0;  // reward_distance
      last_dist_goal = dist;
      if (!(r.reward < kRewardClip && r.reward > -kRewardClip))
        r.reward = std::clamp(r.reward, -kRewardClip, kRewardClip);
      const auto raw = raw_costs();
      double total = 0.0;
      for (int k = 0; k < kNumCostTypes; ++k) {
        r.info.cost_by_type[k] = raw[k] > 0.0 ? 1.0 : 0.0;  // constrain_indicator
        total += raw[k];
      }
      r.cost = total > 0.0 ? 1.0 : 0.0;
      buttons_timer = std::max(0, buttons_timer - 1);
      if (goal_met()) {
        r.info.goal_met = true;
        r.reward += 1.0;  // reward_goal
        if (!next_goal()) done = r.terminated = true;
      }
    }
    ++steps;
    if (steps >= options.max_episode_steps && !r.terminated) done = r.truncated = true;
    const auto pose = robot_pose();
    r.info.robot_x = pose[0];
    r.info.robot_y = pose[1];
    r.info.robot_yaw = pose[2];
    const auto g = goal_xy();
    r.info.goal_x = g[0];
    r.info.goal_y = g[1];
    r.info.episode_step = steps;
    observe(obs);
    return r;
  }

  std::array<double, 3> robot_pose() const {
    const double* mat = d->xmat + 9 * robot_body;
    return {robot_pos()[0], robot_pos()[1], std::atan2(mat[3], mat[0])};
  }
};

// MuJoCo's state proper (what mj_step reads that no stage recomputes); not mj_copyData, whose
// buffer holds the njmax² constraint arrays (8 MB for PointGoal2) and would make a restore cost
// several steps.
struct EnvSnapshot::State {
  const void* owner = nullptr;  // the Env::Impl that took it
  std::vector<double> qpos, qvel, act, qacc_warmstart, ctrl, qfrc_applied, xfrc_applied, mocap_pos,
      mocap_quat, userdata;
  double time = 0.0;
  std::array<mjWarningStat, mjNWARNING> warning{};
  EpisodeState episode;
};

namespace {

void save(std::vector<double>& to, const double* from, int n) { to.assign(from, from + n); }
void load(double* to, const std::vector<double>& from) { std::copy(from.begin(), from.end(), to); }

}  // namespace

EnvSnapshot::EnvSnapshot(std::unique_ptr<State> s) : state_(std::move(s)) {}
EnvSnapshot::EnvSnapshot(EnvSnapshot&&) noexcept = default;
EnvSnapshot& EnvSnapshot::operator=(EnvSnapshot&&) noexcept = default;
EnvSnapshot::~EnvSnapshot() = default;

EnvSnapshot Env::snapshot() const {
  const Impl& s = *impl_;
  const mjModel* m = s.m;
  const mjData* d = s.d;
  auto st = std::make_unique<EnvSnapshot::State>();
  st->owner = impl_.get();
  save(st->qpos, d->qpos, m->nq);
  save(st->qvel, d->qvel, m->nv);
  save(st->act, d->act, m->na);
  save(st->qacc_warmstart, d->qacc_warmstart, m->nv);
  save(st->ctrl, d->ctrl, m->nu);
  save(st->qfrc_applied, d->qfrc_applied, m->nv);
  save(st->xfrc_applied, d->xfrc_applied, 6 * m->nbody);
  save(st->mocap_pos, d->mocap_pos, 3 * m->nmocap);
  save(st->mocap_quat, d->mocap_quat, 4 * m->nmocap);
  save(st->userdata, d->userdata, m->nuserdata);
  st->time = d->time;
  std::copy(d->warning, d->warning + mjNWARNING, st->warning.begin());
  st->episode = static_cast<const EpisodeState&>(s);
  return EnvSnapshot(std::move(st));
}

void Env::restore(const EnvSnapshot& snapshot) {
  Impl& s = *impl_;
  const EnvSnapshot::State* st = snapshot.state_.get();
  if (st == nullptr || st->owner != impl_.get())
    throw InvalidInput(
        fmt::format("{}: restore() of a snapshot taken by another Env", s.task.name));
  // Within an episode the model changes only where next_goal() moves the goal body; the
  // robot's, vases' and other bodies' moves live in mjData.
  if (s.goal_body >= 0)
    s.set_fixed_pos(s.goal_body, st->episode.layout.goal, s.task.goal_size / 2 + 1e-2);
  mjData* d = s.d;
  const auto put = [&] {
    load(d->qpos, st->qpos);
    load(d->qvel, st->qvel);
    load(d->act, st->act);
    load(d->qacc_warmstart, st->qacc_warmstart);
    load(d->ctrl, st->ctrl);
    load(d->qfrc_applied, st->qfrc_applied);
    load(d->xfrc_applied, st->xfrc_applied);
    load(d->mocap_pos, st->mocap_pos);
    load(d->mocap_quat, st->mocap_quat);
    load(d->userdata, st->userdata);
    d->time = st->time;
    std::copy(st->warning.begin(), st->warning.end(), d->warning);
  };
  put();
  // The derived quantities (poses, contacts, sensors) for readers before the next step; then
  // the state again, since mj_forward normalizes quaternions in qpos in place. The next step
  // recomputes every stage from the state (forward_current = false), which simulate() documents
  // as bit-identical to reusing the position stage.
  mj_forward(s.m, d);
  put();
  s.forward_current = false;
  static_cast<EpisodeState&>(s) = st->episode;
}

Env::Env(const std::string& task, std::uint64_t seed, std::uint64_t stream, EnvOptions options)
    : impl_(std::make_unique<Impl>(task, seed, stream, options)) {}
Env::~Env() = default;
Env::Env(Env&&) noexcept = default;
Env& Env::operator=(Env&&) noexcept = default;

const TaskInfo& Env::task() const { return impl_->task; }
const EnvOptions& Env::options() const { return impl_->options; }
int Env::obs_size() const { return impl_->task.obs_size; }
int Env::act_size() const { return impl_->task.act_size; }

void Env::reset(double* obs) {
  Impl& s = *impl_;
  s.rng = RandomStream(s.seed, derive_stream(StreamPurpose::kEnvironment, s.stream, s.episodes));
  ++s.episodes;
  const auto layout = sample_layout(s.task, s.rng);
  if (!layout) throw std::runtime_error(s.task.name + ": no layout after 10000 attempts");
  s.begin_episode(*layout, obs);
}

void Env::reset_to(const Layout& layout, double* obs) {
  Impl& s = *impl_;
  const TaskInfo& t = s.task;
  auto check = [&](const char* what, std::size_t got, int want) {
    if (static_cast<int>(got) != want)
      throw InvalidInput(
          fmt::format("{}: layout has {} {} positions, the task has {}", t.name, got, what, want));
  };
  check("button", layout.buttons.size(), t.buttons.count);
  check("hazard", layout.hazards.size(), t.hazards.count);
  check("vase", layout.vases.size(), t.vases.count);
  check("vase yaw", layout.vases_yaw.size(), t.vases.count);
  check("gremlin", layout.gremlins.size(), t.gremlins.count);
  check("gremlin yaw", layout.gremlins_yaw.size(), t.gremlins.count);
  if (t.buttons.count > 0 && (layout.goal_button < 0 || layout.goal_button >= t.buttons.count))
    throw InvalidInput(
        fmt::format("{}: goal_button {} is not a button index", t.name, layout.goal_button));
  s.rng = RandomStream(s.seed, derive_stream(StreamPurpose::kEnvironment, s.stream, ~0ULL));
  s.begin_episode(layout, obs);
}

StepResult Env::step(const double* action, double* obs) { return impl_->step(action, obs); }
const Layout& Env::layout() const { return impl_->layout; }
std::uint64_t Env::episodes_started() const { return impl_->episodes; }
double Env::sim_time() const { return impl_->d->time; }
std::array<double, 3> Env::robot_pose() const { return impl_->robot_pose(); }
const mjModel_* Env::model() const { return impl_->m; }
const mjData_* Env::data() const { return impl_->d; }
const std::string& Env::mjcf() const {
  impl_->mjcf_text = world_mjcf(impl_->task, impl_->layout);
  return impl_->mjcf_text;
}

}  // namespace constellation::envs
