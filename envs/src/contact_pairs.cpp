#include "constellation/envs/contact_pairs.hpp"

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <stdexcept>

namespace constellation::envs {
namespace {

std::string num(double v) { return fmt::format("{:.17g}", v); }

bool same(const double* a, const double* b, int n) { return std::equal(a, a + n, b); }

// Dynamic collision's body-pair filter: welded together, or parent and child unless one of
// them is welded to the world (MuJoCo's filterparent, on unless disabled).
bool bodies_filtered(const mjModel& m, int b1, int b2) {
  const int w1 = m.body_weldid[b1], w2 = m.body_weldid[b2];
  if (w1 == w2) return true;
  if (m.opt.disableflags & mjDSBL_FILTERPARENT) return false;
  const int p1 = m.body_weldid[m.body_parentid[w1]], p2 = m.body_weldid[m.body_parentid[w2]];
  return w1 != 0 && w2 != 0 && (w1 == p2 || w2 == p1);
}

bool geoms_filtered(const mjModel& m, int g1, int g2) {
  return !(m.geom_contype[g1] & m.geom_conaffinity[g2]) &&
         !(m.geom_contype[g2] & m.geom_conaffinity[g1]);
}

// Parameters every mixing rule agrees on (see the header).
bool unambiguous(const mjModel& m, int g1, int g2) {
  return m.geom_priority[g1] == m.geom_priority[g2] && m.geom_solmix[g1] == m.geom_solmix[g2] &&
         same(m.geom_solref + mjNREF * g1, m.geom_solref + mjNREF * g2, mjNREF) &&
         same(m.geom_solimp + mjNIMP * g1, m.geom_solimp + mjNIMP * g2, mjNIMP) &&
         m.geom_margin[g1] == m.geom_margin[g2] && m.geom_gap[g1] == m.geom_gap[g2];
}

std::string pair_mjcf(const mjModel& m, const ContactPair& p) {
  const int g1 = p.geom1, g2 = p.geom2;
  double f[3];
  for (int k = 0; k < 3; ++k)
    f[k] = std::max(m.geom_friction[3 * g1 + k], m.geom_friction[3 * g2 + k]);
  const double* ref = m.geom_solref + mjNREF * g1;
  const double* imp = m.geom_solimp + mjNIMP * g1;
  // Pair friction is (tangent1, tangent2, spin, roll1, roll2); a geom's is (slide, spin, roll).
  return fmt::format(
      "<pair geom1=\"{}\" geom2=\"{}\" condim=\"{}\" friction=\"{} {} {} {} {}\" "
      "solref=\"{} {}\" solimp=\"{} {} {} {} {}\" margin=\"{}\" gap=\"{}\"/>\n",
      mj_id2name(&m, mjOBJ_GEOM, g1), mj_id2name(&m, mjOBJ_GEOM, g2),
      std::max(m.geom_condim[g1], m.geom_condim[g2]), num(f[0]), num(f[0]), num(f[1]), num(f[2]),
      num(f[2]), num(ref[0]), num(ref[1]), num(imp[0]), num(imp[1]), num(imp[2]), num(imp[3]),
      num(imp[4]), num(m.geom_margin[g1]), num(m.geom_gap[g1]));
}

}  // namespace

std::vector<ContactPair> dynamic_contact_candidates(const mjModel& m) {
  std::vector<ContactPair> pairs;
  for (int b1 = 0; b1 < m.nbody; ++b1)
    for (int b2 = b1 + 1; b2 < m.nbody; ++b2) {
      if (bodies_filtered(m, b1, b2)) continue;
      for (int i = 0; i < m.body_geomnum[b1]; ++i)
        for (int j = 0; j < m.body_geomnum[b2]; ++j) {
          const int g1 = m.body_geomadr[b1] + i, g2 = m.body_geomadr[b2] + j;
          if (!geoms_filtered(m, g1, g2)) pairs.push_back({g1, g2});
        }
    }
  return pairs;
}

std::optional<std::string> explicit_contact_pairs(const mjModel& m) {
  // Excluded body pairs and predefined pairs would need their own rules: keep dynamic then.
  if (m.nexclude > 0 || m.npair > 0 || m.opt.collision != mjCOL_ALL) return std::nullopt;
  const std::vector<ContactPair> pairs = dynamic_contact_candidates(m);
  std::string xml = "<contact>\n";
  for (const ContactPair& p : pairs) {
    if (!unambiguous(m, p.geom1, p.geom2) || !mj_id2name(&m, mjOBJ_GEOM, p.geom1) ||
        !mj_id2name(&m, mjOBJ_GEOM, p.geom2))
      return std::nullopt;
    xml += pair_mjcf(m, p);
  }
  return xml + "</contact>\n";
}

namespace {

// Moves entry `from` of every per-pair array of `m` to `to` in a copy (`out`).
void copy_pair(const mjModel& m, int from, mjModel& out, int to) {
  out.pair_dim[to] = m.pair_dim[from];
  out.pair_geom1[to] = m.pair_geom1[from];
  out.pair_geom2[to] = m.pair_geom2[from];
  out.pair_signature[to] = m.pair_signature[from];
  std::copy_n(m.pair_solref + mjNREF * from, mjNREF, out.pair_solref + mjNREF * to);
  std::copy_n(m.pair_solimp + mjNIMP * from, mjNIMP, out.pair_solimp + mjNIMP * to);
  out.pair_margin[to] = m.pair_margin[from];
  out.pair_gap[to] = m.pair_gap[from];
  std::copy_n(m.pair_friction + 5 * from, 5, out.pair_friction + 5 * to);
}

}  // namespace

void use_explicit_contact_pairs(mjModel& m, const std::vector<ContactPair>& order) {
  if (m.npair != static_cast<int>(order.size()))
    throw std::logic_error(fmt::format("explicit contact pairs: the model has {} pairs, {} listed",
                                       m.npair, order.size()));
  // The compiler sorts the pairs by body signature, not stably: put them back in the
  // broadphase's order, which fixes the order of the contacts and hence of the constraint rows.
  mjModel* sorted = mj_copyModel(nullptr, &m);
  if (sorted == nullptr) throw std::runtime_error("MuJoCo: cannot copy the model");
  for (int to = 0; to < m.npair; ++to) {
    const ContactPair& want = order[static_cast<std::size_t>(to)];
    int from = 0;
    while (from < m.npair &&
           !(sorted->pair_geom1[from] == want.geom1 && sorted->pair_geom2[from] == want.geom2))
      ++from;
    if (from == m.npair)
      throw std::logic_error(fmt::format("explicit contact pairs: pair {}-{} is not in the model",
                                         want.geom1, want.geom2));
    copy_pair(*sorted, from, m, to);
  }
  mj_deleteModel(sorted);
  m.opt.collision = mjCOL_PAIR;
}

}  // namespace constellation::envs
