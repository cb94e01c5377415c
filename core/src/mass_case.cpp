#include "constellation/mass_case.hpp"

#include <fmt/format.h>

#include <limits>
#include <utility>

#include "constellation/error.hpp"

namespace constellation {

MassCase mass_case_from_json(const json& j, const std::string& where) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (!j.is_object()) throw InvalidInput(fmt::format("{}: expected a JSON object", where));
  const Eigen::VectorXd mean = vector_from_json(require_field(j, "mean", where), where + ": mean");
  const Eigen::MatrixXd cov =
      matrix_from_json(require_field(j, "covariance", where), where + ": covariance");
  const auto d = mean.size();
  // Shapes and symmetry/definiteness are checked by Gaussian ("mean has size 2 but covariance
  // is 3x3", "covariance is not symmetric at (0, 1)", "not positive semidefinite").
  Gaussian g(mean, cov, /*allow_semidefinite=*/true, where);

  const bool has_A = j.contains("A"), has_b = j.contains("b");
  if (has_A != has_b)
    throw InvalidInput(
        fmt::format("{}: '{}' is given without '{}'", where, has_A ? "A" : "b", has_A ? "b" : "A"));
  Eigen::MatrixXd A(0, d);
  Eigen::VectorXd b(0);
  if (has_A) {
    A = matrix_from_json(j["A"], where + ": A");
    b = vector_from_json(j["b"], where + ": b");
    if (A.rows() > 0 && A.cols() != d)
      throw InvalidInput(
          fmt::format("{}: A has {} columns but mean has size {}", where, A.cols(), d));
    if (b.size() != A.rows())
      throw InvalidInput(
          fmt::format("{}: b has {} entries but A has {} rows", where, b.size(), A.rows()));
    if (A.rows() == 0) A.resize(0, d);
  }
  Eigen::VectorXd lower = Eigen::VectorXd::Constant(d, -kInf);
  Eigen::VectorXd upper = Eigen::VectorXd::Constant(d, kInf);
  if (j.contains("lower"))
    lower = vector_from_json_with_nulls(j["lower"], where + ": lower", -kInf);
  if (j.contains("upper")) upper = vector_from_json_with_nulls(j["upper"], where + ": upper", kInf);
  if (lower.size() != d)
    throw InvalidInput(
        fmt::format("{}: lower has {} entries but mean has size {}", where, lower.size(), d));
  if (upper.size() != d)
    throw InvalidInput(
        fmt::format("{}: upper has {} entries but mean has size {}", where, upper.size(), d));
  LinearConstraints c = LinearConstraints::from_rows_and_limits(A, b, lower, upper);
  c.validate(where);
  return {std::move(g), std::move(c)};
}

MassCase load_mass_case(const std::filesystem::path& path) {
  return mass_case_from_json(read_json_file(path), path.string());
}

}  // namespace constellation
