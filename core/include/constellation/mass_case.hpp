// A Gaussian-mass case (CASE.json, the input of `constellation prob` and of datasets/cdf-cases/):
// a Gaussian N(mean, covariance) and a region given as rows A x ≤ b and/or a box lower ≤ x ≤
// upper (null entries = ±∞). Other fields (name, reference, source, ...) are ignored.
//
//   {"mean": [...], "covariance": [[...], ...],
//    "A": [[...], ...], "b": [...],            (optional, together)
//    "lower": [..., null, ...], "upper": [...]} (optional)
//
// The covariance may be positive semidefinite (only some estimators accept it, see
// mass_estimator.hpp). Every error is an InvalidInput naming the file (or `where`) and field.
#pragma once

#include <filesystem>
#include <string>

#include "constellation/gaussian.hpp"
#include "constellation/json_util.hpp"
#include "constellation/linear_constraints.hpp"

namespace constellation {

struct MassCase {
  Gaussian gaussian;
  LinearConstraints region;  // validated; rows of A first, then the box's unit rows
};

// Parses a CASE.json object; `where` prefixes messages (the file name).
MassCase mass_case_from_json(const json& j, const std::string& where);
// Reads and parses CASE.json (read_json_file's messages for unreadable or malformed files).
MassCase load_mass_case(const std::filesystem::path& path);

}  // namespace constellation
