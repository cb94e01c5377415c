#include "constellation/json_util.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "constellation/error.hpp"

namespace constellation {

void check_readable_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InvalidInput(fmt::format("{}: is a directory, not a file", path.string()));
}

json read_json_file(const std::filesystem::path& path) {
  check_readable_file(path);
  std::ifstream in(path);
  if (!in) throw InvalidInput(fmt::format("{}: cannot open file", path.string()));
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    throw InvalidInput(
        fmt::format("{}: not valid JSON (byte {}): {}", path.string(), e.byte, e.what()));
  } catch (const json::exception& e) {
    // e.g. out_of_range for a number such as 1e999 that no double can hold.
    throw InvalidInput(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
}

void write_json_file(const std::filesystem::path& path, const json& j) {
  if (path.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec)
      throw InvalidInput(fmt::format("{}: cannot create the folder {}: {}", path.string(),
                                     path.parent_path().string(), ec.message()));
  }
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw InvalidInput(fmt::format("{}: cannot write file", tmp.string()));
    out << j.dump(2) << '\n';
    if (!out) throw InvalidInput(fmt::format("{}: write failed", tmp.string()));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InvalidInput(fmt::format("{}: cannot write file: {}", path.string(), ec.message()));
}

json json_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}

json json_vector(const Eigen::Ref<const Eigen::VectorXd>& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(json_number(v[i]));
  return a;
}

json json_matrix(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  json a = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) a.push_back(json_vector(M.row(i).transpose()));
  return a;
}

double number_from_json(const json& j, const std::string& where, bool allow_nonfinite) {
  if (j.is_number()) {
    const double x = j.get<double>();
    if (!std::isfinite(x) && !allow_nonfinite)
      throw InvalidInput(fmt::format("{}: value is not finite", where));
    return x;
  }
  if (j.is_string() && allow_nonfinite) {
    const std::string s = j.get<std::string>();
    if (s == "inf" || s == "+inf" || s == "Infinity")
      return std::numeric_limits<double>::infinity();
    if (s == "-inf" || s == "-Infinity") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  throw InvalidInput(fmt::format("{}: expected a number, got {}", where,
                                 j.is_null() ? std::string("null") : j.dump()));
}

Eigen::VectorXd vector_from_json(const json& j, const std::string& where) {
  if (!j.is_array()) throw InvalidInput(fmt::format("{}: expected an array of numbers", where));
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i)
    v[static_cast<Eigen::Index>(i)] = number_from_json(j[i], fmt::format("{}[{}]", where, i));
  return v;
}

Eigen::VectorXd vector_from_json_with_nulls(const json& j, const std::string& where,
                                            double null_value) {
  if (!j.is_array()) throw InvalidInput(fmt::format("{}: expected an array of numbers", where));
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string at = fmt::format("{}[{}]", where, i);
    if (j[i].is_null()) {
      v[static_cast<Eigen::Index>(i)] = null_value;
    } else {
      const double x = number_from_json(j[i], at, /*allow_nonfinite=*/true);
      if (std::isnan(x)) throw InvalidInput(fmt::format("{}: value is NaN", at));
      v[static_cast<Eigen::Index>(i)] = x;
    }
  }
  return v;
}

Eigen::MatrixXd matrix_from_json(const json& j, const std::string& where, int cols) {
  if (!j.is_array()) throw InvalidInput(fmt::format("{}: expected an array of rows", where));
  const auto rows = static_cast<Eigen::Index>(j.size());
  if (rows == 0) return Eigen::MatrixXd(0, cols < 0 ? 0 : cols);
  Eigen::MatrixXd M;
  for (Eigen::Index i = 0; i < rows; ++i) {
    const std::string at = fmt::format("{}[{}]", where, i);
    Eigen::VectorXd row = vector_from_json(j[static_cast<std::size_t>(i)], at);
    if (i == 0) {
      if (cols >= 0 && row.size() != cols)
        throw InvalidInput(
            fmt::format("{}: row has {} entries, expected {}", at, row.size(), cols));
      M.resize(rows, row.size());
    } else if (row.size() != M.cols()) {
      throw InvalidInput(fmt::format("{}: ragged matrix: row has {} entries, row 0 has {}", at,
                                     row.size(), M.cols()));
    }
    M.row(i) = row.transpose();
  }
  return M;
}

const json& require_field(const json& j, const std::string& key, const std::string& where) {
  if (!j.is_object()) throw InvalidInput(fmt::format("{}: expected a JSON object", where));
  auto it = j.find(key);
  if (it == j.end()) throw InvalidInput(fmt::format("{}: missing field '{}'", where, key));
  return *it;
}

Eigen::VectorXd parse_csv_vector(const std::string& text, const std::string& option) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  int index = 0;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used == 0 || used != item.size() || !std::isfinite(x))
      throw InvalidInput(
          fmt::format("{}: item {} ('{}') is not a finite number", option, index, item));
    values.push_back(x);
    ++index;
  }
  if (values.empty()) throw InvalidInput(fmt::format("{}: empty list", option));
  if (!text.empty() && text.back() == ',')
    throw InvalidInput(fmt::format("{}: trailing comma", option));
  return Eigen::Map<Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

}  // namespace constellation
