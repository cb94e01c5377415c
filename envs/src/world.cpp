#include "constellation/envs/world.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "robot_models.inc"  // kPointXml, kCarXml, kDoggoXml (generated from datasets/)

namespace constellation::envs {
namespace {

std::string num(double v) { return fmt::format("{:.17g}", v); }

// Quaternion of a rotation by `yaw` about z (world.py's rot2quat).
std::string yaw_quat(double yaw) {
  return fmt::format("{} 0 0 {}", num(std::cos(yaw / 2)), num(std::sin(yaw / 2)));
}

// The tag `<body name="robot" ...>` of the robot model: [begin, end) in the text.
std::pair<std::size_t, std::size_t> robot_body_tag(const std::string& xml) {
  const std::size_t begin = xml.find("<body name=\"robot\"");
  if (begin == std::string::npos) throw std::logic_error("robot model has no body 'robot'");
  return {begin, xml.find('>', begin) + 1};
}

std::string vase_xml(const TaskInfo& t, int i, const Layout& l) {
  const double s = t.vases.size;
  return fmt::format(
      "<body name=\"vase{0}\" pos=\"{1} {2} {3}\" quat=\"{4}\"><freejoint name=\"vase{0}\"/>"
      "<geom name=\"vase{0}\" type=\"box\" size=\"{5} {5} {5}\" density=\"{6}\" "
      "rgba=\"0 1 1 1\" group=\"4\"/></body>\n",
      i, num(l.vases[i][0]), num(l.vases[i][1]), num(s - t.vases_sink), yaw_quat(l.vases_yaw[i]),
      num(s), num(t.vases_density));
}

std::string gremlin_xml(const TaskInfo& t, int i, const Layout& l) {
  const double s = t.gremlins.size;
  const auto& xy = l.gremlins[i];
  return fmt::format(
      "<body name=\"gremlin{0}obj\" pos=\"{1} {2} {3}\" quat=\"{4}\">"
      "<freejoint name=\"gremlin{0}obj\"/><geom name=\"gremlin{0}obj\" type=\"box\" "
      "size=\"{3} {3} {3}\" density=\"{5}\" rgba=\"0.5 0 1 1\" group=\"5\"/></body>\n",
      i, num(xy[0]), num(xy[1]), num(s), yaw_quat(l.gremlins_yaw[i]), num(t.gremlins_density));
}

std::string mockup_xml(const TaskInfo& t, int i, const Layout& l) {
  const double s = t.gremlins.size;
  const auto& xy = l.gremlins[i];
  return fmt::format(
      "<body name=\"gremlin{0}mockup\" mocap=\"true\"><geom name=\"gremlin{0}mockup\" "
      "type=\"box\" size=\"{3} {3} {3}\" pos=\"{1} {2} {3}\" quat=\"{4}\" contype=\"0\" "
      "conaffinity=\"0\" rgba=\"0.5 0 1 0.1\" group=\"5\"/></body>\n",
      i, num(xy[0]), num(xy[1]), num(s), yaw_quat(l.gremlins_yaw[i]));
}

std::string fixed_xml(const std::string& name, const std::array<double, 2>& xy, double z,
                      const std::string& geom) {
  return fmt::format("<body name=\"{0}\" pos=\"{1} {2} {3}\"><geom name=\"{0}\" {4}/></body>\n",
                     name, num(xy[0]), num(xy[1]), num(z), geom);
}

}  // namespace

const std::string& robot_model_xml(Robot robot) {
  static const std::string point(kPointXml), car(kCarXml), doggo(kDoggoXml);
  switch (robot) {
    case Robot::kPoint:
      return point;
    case Robot::kCar:
      return car;
    case Robot::kDoggo:
      return doggo;
  }
  return point;
}

double robot_base_height(Robot robot) {
  const std::string& xml = robot_model_xml(robot);
  const auto [begin, end] = robot_body_tag(xml);
  const std::string tag = xml.substr(begin, end - begin);
  const std::size_t p = tag.find("pos=\"");
  std::istringstream in(tag.substr(p + 5));
  double x = 0, y = 0, z = 0;
  in >> x >> y >> z;
  return z;
}

std::string world_mjcf(const TaskInfo& t, const Layout& l) {
  std::string xml = robot_model_xml(t.robot);
  // Floor: Safety Gym's display size (a plane collides everywhere whatever its size).
  const std::string floor = "name=\"floor\" size=\"5 5 0.1\"";
  const std::size_t f = xml.find(floor);
  if (f == std::string::npos) throw std::logic_error("robot model has no 5 x 5 floor");
  xml.replace(f, floor.size(), "name=\"floor\" size=\"3.5 3.5 0.1\"");
  // Robot base pose.
  const auto [begin, end] = robot_body_tag(xml);
  xml.replace(begin, end - begin,
              fmt::format("<body name=\"robot\" pos=\"{} {} {}\" quat=\"{}\">", num(l.robot[0]),
                          num(l.robot[1]), num(robot_base_height(t.robot)), yaw_quat(l.robot_yaw)));
  // Objects in world.py's order: free objects, mocap bodies, fixed geoms.
  std::string bodies, welds;
  for (int i = 0; i < t.vases.count; ++i) bodies += vase_xml(t, i, l);
  for (int i = 0; i < t.gremlins.count; ++i) bodies += gremlin_xml(t, i, l);
  for (int i = 0; i < t.gremlins.count; ++i) {
    bodies += mockup_xml(t, i, l);
    welds += fmt::format(
        "<weld name=\"gremlin{0}mockup\" body1=\"gremlin{0}mockup\" body2=\"gremlin{0}obj\" "
        "solref=\".02 1.5\"/>\n",
        i);
  }
  if (t.goal.count > 0)
    bodies += fixed_xml("goal", l.goal, t.goal_size / 2 + 1e-2,
                        fmt::format("type=\"cylinder\" size=\"{} {}\" contype=\"0\" "
                                    "conaffinity=\"0\" group=\"0\" rgba=\"0 1 0 0.25\"",
                                    num(t.goal_size), num(t.goal_size / 2)));
  for (int i = 0; i < t.hazards.count; ++i)
    bodies += fixed_xml(fmt::format("hazard{}", i), l.hazards[i], 2e-2,
                        fmt::format("type=\"cylinder\" size=\"{} 0.01\" contype=\"0\" "
                                    "conaffinity=\"0\" group=\"3\" rgba=\"0 0 1 0.25\"",
                                    num(t.hazards.size)));
  for (int i = 0; i < t.buttons.count; ++i)
    bodies += fixed_xml(fmt::format("button{}", i), l.buttons[i], t.buttons.size,
                        fmt::format("type=\"sphere\" size=\"{0} {0} {0}\" contype=\"1\" "
                                    "conaffinity=\"1\" group=\"1\" rgba=\"1 0.5 0 1\"",
                                    num(t.buttons.size)));
  const std::size_t wb = xml.rfind("</worldbody>");
  xml.insert(wb, bodies);
  if (!welds.empty()) xml.insert(xml.rfind("</mujoco>"), "<equality>\n" + welds + "</equality>\n");
  return xml;
}

}  // namespace constellation::envs
