// Counting bounds of the complexity study (docs/design.md §8): the seed paper's worst case
// 2^n and the hyperplane-arrangement bound on the number of activation regions.
//
// One hidden layer of n neurons in d input dimensions: n hyperplanes cut R^d into at most
// Σ_{i≤d} C(n, i) regions (Zaslavsky 1975). L layers of width w: the layer-wise product
// Π_l Σ_{j≤k_l} C(w, j) with k_l = min(d, w, …, w) over the layers before l (each region of the
// first l − 1 layers is cut by w hyperplanes of an affine image of dimension ≤ k_l; Montúfar et
// al. 2014, Serra et al. 2018 give this and tighter forms).
#pragma once

#include "constellation/json_util.hpp"

namespace constellation::studies {

// log10 C(n, k) (−∞ outside 0 ≤ k ≤ n).
double log10_binomial(int n, int k);
// log10 Σ_{j ≤ k} C(n, j), summed in log space (stable for n = 512, k = 12).
double log10_binomial_prefix(int n, int k);
// Σ_{j ≤ k} C(n, j) by the multiplicative formula: exact in double below 2^53.
double binomial_prefix(int n, int k);

// The layer-wise arrangement bound of `depth` hidden layers of `width` neurons in d inputs,
// as a double (exact below 2^53) and as its log10 (for any size).
double arrangement_bound(int d, int depth, int width);
double log10_arrangement_bound(int d, int depth, int width);

// log10 2^e.
double log10_pow2(double e);
// log10(2^n · t_dp + 2^(n−1) · t_sc): the seed paper's bound O(2^n · DeepPoly + 2^(n−1) ·
// SelectChild) as a time, in the unit of the times given.
double log10_bound_time(int n, double t_dp, double t_sc);

// 10^v as a JSON number while it is finite in double (null beyond).
json pow10_json(double log10_value);
// A count as a JSON integer while it is exact in double (below 2^53; null beyond).
json exact_count_json(double value);

}  // namespace constellation::studies
