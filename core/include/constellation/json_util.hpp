// JSON reading and writing shared by loaders, the CLI and the studies.
//
// Reading: every accessor takes the field path it reads ("case.json: covariance[2][1]") and
// throws InvalidInput naming it when the value is missing, of the wrong type, ragged or
// non-finite. Writing: doubles go through nlohmann's dump(), which prints the shortest
// representation that round-trips; non-finite values (which JSON cannot hold) are written as
// the strings "inf", "-inf" and "nan" by json_number(), and read back by number_from_json().
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace constellation {

using json = nlohmann::json;

// InvalidInput naming `path` when it is a directory (an ifstream opens one, then fails to read).
void check_readable_file(const std::filesystem::path& path);
// Parses a file; InvalidInput names the file and, for syntax errors, the byte offset.
json read_json_file(const std::filesystem::path& path);
// Writes `j` (2-space indent, trailing newline) to `path` atomically (temp file + rename),
// creating its folder; InvalidInput naming the file when that fails.
void write_json_file(const std::filesystem::path& path, const json& j);

json json_number(double x);
json json_vector(const Eigen::Ref<const Eigen::VectorXd>& v);
json json_matrix(const Eigen::Ref<const Eigen::MatrixXd>& M);  // array of rows

// Reads a number; null is read as `null_value` when allow_null, else an error. With
// allow_nonfinite, the strings "inf", "-inf", "nan" are accepted; otherwise non-finite values
// are errors.
double number_from_json(const json& j, const std::string& where, bool allow_nonfinite = false);
Eigen::VectorXd vector_from_json(const json& j, const std::string& where);
// Like vector_from_json, but null entries become `null_value` (e.g. ±∞ for box limits).
Eigen::VectorXd vector_from_json_with_nulls(const json& j, const std::string& where,
                                            double null_value);
// Array of equally long rows; `cols` = −1 accepts any width.
Eigen::MatrixXd matrix_from_json(const json& j, const std::string& where, int cols = -1);
// j[key] or InvalidInput "where: missing field 'key'".
const json& require_field(const json& j, const std::string& key, const std::string& where);

// "1.5,-2,3e-4" → vector; InvalidInput names `option` and the bad item.
Eigen::VectorXd parse_csv_vector(const std::string& text, const std::string& option);

}  // namespace constellation
