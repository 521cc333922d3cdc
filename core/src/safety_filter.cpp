// The reciprocal safety filter (safety_filter.hpp; docs/MATH.md §11).
#include "swarm/core/safety_filter.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace swarm::core {

namespace {

bool Finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

/// A term of b that divides by sqrt(2 A s): never by less than this.
constexpr double kMinSlack_m = 1e-9;
/// The most any one term may add to b (a separating pair at the keep-out distance): far above
/// every bound, so the row is inactive, and never infinite.
constexpr double kMaxTerm = 1e6;

/// `a` turned by `angle` about the unit axis `k` (Rodrigues).
Vec3 Turn(const Vec3& a, const Vec3& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return a * c + k.cross(a) * s + k * (k.dot(a) * (1.0 - c));
}

}  // namespace

SafetyFilter::SafetyFilter(const SafetyFilterParams& p) : p_(p) {
  auto bad = [](const char* m) { throw std::invalid_argument(std::string("safety filter: ") + m); };
  if (!(p_.min_separation_m > 0.0) || !(p_.margin_m >= 0.0)) bad("min_separation_m > 0 and margin_m >= 0 required");
  if (!(p_.alpha_xy_m_s2 > 0.0) || !(p_.alpha_z_m_s2 > 0.0)) bad("braking authorities must be > 0");
  if (!(p_.gamma > 0.0) || !(p_.downwash_e >= 1.0)) bad("gamma > 0 and downwash_e >= 1 required");
  if (!(p_.a_xy_max_m_s2 > 0.0) || !(p_.a_z_max_m_s2 > p_.a_z_min_m_s2)) bad("bounds must be a non-empty box");
  if (p_.max_iterations < 1) bad("max_iterations must be >= 1");
}

double SafetyFilter::Authority(const Vec3& u) const {
  // Along a unit direction of the downwash-scaled space: horizontal authority on its
  // horizontal part, vertical authority (scaled by 1/E as distances are) on its vertical part.
  return p_.alpha_xy_m_s2 * std::hypot(u.x(), u.y()) + p_.alpha_z_m_s2 / p_.downwash_e * std::abs(u.z());
}

int SafetyFilter::BuildRows(const Vec3& p_W, const Vec3& v_W, const Vec3& a_ref_W,
                            std::span<const NeighborState> neighbors, const Geofence& fence,
                            std::array<Row, kMaxRows>& rows, int& violations) const {
  int n = 0;
  violations = 0;
  const Vec3 S(1.0, 1.0, 1.0 / p_.downwash_e);  // diag(1, 1, 1/E)
  const double Ds = keep_out_m();
  const std::size_t count = std::min<std::size_t>(neighbors.size(), kMaxNeighbors);
  for (std::size_t k = 0; k < count; ++k) {
    const NeighborState& j = neighbors[k];
    if (!Finite(j.p_W) || !Finite(j.v_W) || !Finite(j.a_ref_W)) continue;  // no estimate: no row
    const Vec3 x = S.cwiseProduct(p_W - j.p_W);  // scaled relative position, this agent minus j
    const Vec3 u = S.cwiseProduct(v_W - j.v_W);
    const double d = x.norm();
    // Coincident agents: apart along world x, the lower id towards -x, so the two rows differ.
    const Vec3 xh = d > 1e-9 ? Vec3(x / d) : Vec3(p_W.x() <= j.p_W.x() ? -1.0 : 1.0, 0.0, 0.0);
    const double alpha = Authority(xh);
    const double A = 2.0 * alpha;                  // both agents' authority along the pair
    const double rho = j.cooperative ? 0.5 : 1.0;  // this agent's share
    Row& r = rows[static_cast<std::size_t>(n++)];
    r.safety = true;
    r.fence = false;
    r.neighbor = j.id;
    r.g = -S.cwiseProduct(xh);  // -x^T S a / d: rows are normalised by d
    if (d <= Ds) {
      // Already inside the keep-out distance: accelerate apart at this agent's share.
      ++violations;
      r.b = -rho * A;
      continue;
    }
    const double xu = x.dot(u);
    const double sq = std::sqrt(2.0 * A * std::max(d - Ds, kMinSlack_m));
    const double h = sq + xu / d;
    // A xu / sqrt(2 A (d - Ds)): inside h >= 0 it is >= -A d; clamped there, and bounded above.
    const double term = std::clamp(A * xu / sq, -A * d, kMaxTerm);
    const double b = p_.gamma * h * h * h * d + u.squaredNorm() - xu * xu / (d * d) + term;
    // -x^T S (a_i - a_ref_i) <= rho (b + x^T S (a_ref_i - a_ref_j)), divided by d.
    const double ref = x.dot(S.cwiseProduct(a_ref_W - j.a_ref_W));
    r.b = (rho * (b + ref) - x.dot(S.cwiseProduct(a_ref_W))) / d;
  }
  if (fence.enabled) {
    const std::array<Vec3, kFenceRows> normals = {Vec3::UnitX(),        Vec3(-Vec3::UnitX()), Vec3::UnitY(),
                                                  Vec3(-Vec3::UnitY()), Vec3::UnitZ(),        Vec3(-Vec3::UnitZ())};
    const std::array<double, kFenceRows> c = {fence.max_m.x(),  -fence.min_m.x(), fence.max_m.y(),
                                              -fence.min_m.y(), fence.max_m.z(),  -fence.min_m.z()};
    for (int f = 0; f < kFenceRows; ++f) {
      if (f == 5 && !fence.floor) continue;
      const Vec3& nrm = normals[static_cast<std::size_t>(f)];
      const double alpha = f < 4 ? p_.alpha_xy_m_s2 : p_.alpha_z_m_s2;
      const double s = c[static_cast<std::size_t>(f)] - nrm.dot(p_W) - fence.margin_m;
      const double nv = nrm.dot(v_W);
      Row& r = rows[static_cast<std::size_t>(n++)];
      r.safety = true;
      r.fence = true;
      r.g = nrm;
      if (s <= 0.0) {
        // On or past the margin: no outward acceleration; brake inward while moving out.
        r.b = nv > 0.0 ? -alpha : 0.0;
        continue;
      }
      const double sq = std::sqrt(2.0 * alpha * std::max(s, kMinSlack_m));
      const double h = sq - nv;
      const double term = std::clamp(-alpha * nv / sq, -alpha, kMaxTerm);
      // Class-K gamma (h + h^3): the cubic alone lets an agent that presses on a face settle
      // slowly, short of it (MATH.md §11).
      r.b = p_.gamma * (h + h * h * h) + term;
    }
  }
  // The controller's own limits: an octagon inside |a_xy| <= a_xy_max, and the vertical range.
  const double apothem = p_.a_xy_max_m_s2 * std::cos(kPi / 8.0);
  for (int k = 0; k < 8; ++k) {
    Row& r = rows[static_cast<std::size_t>(n++)];
    const double t = k * kPi / 4.0;
    r.safety = false;
    r.fence = false;
    r.g = Vec3(std::cos(t), std::sin(t), 0.0);
    r.b = apothem;
  }
  rows[static_cast<std::size_t>(n++)] = {Vec3::UnitZ(), p_.a_z_max_m_s2, false, false};
  rows[static_cast<std::size_t>(n++)] = {Vec3(-Vec3::UnitZ()), -p_.a_z_min_m_s2, false, false};
  return n;
}

bool SafetyFilter::Solve(const std::array<Row, kMaxRows>& rows, int n, const Vec3& a0, Vec3& a,
                         SafetyFilterResult& out) const {
  // The dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983) for the
  // Hessian I: a = a0 - sum_{j in A} lambda_j g_j with every active row tight and lambda >= 0.
  // Each step takes the most violated row p (the first of equals: a fixed order) and raises its
  // multiplier; a moves along -z, z the part of g_p outside the span of the active rows, and
  // the active multipliers fall by r = (N^T N)^-1 N^T g_p per unit. A multiplier that reaches
  // zero leaves A (a partial step); else p joins A (a full step). In three unknowns A holds at
  // most three rows, so every step is a 3x3 solve; the steps are bounded by max_iterations.
  std::array<int, 3> act{};
  Vec3 lam = Vec3::Zero();  // multipliers of act[0..m)
  int m = 0;
  a = a0;
  const double add_tol = p_.tolerance_m_s2 * 1e-3;
  out.iterations = 0;
  for (;;) {
    int p = -1;
    double worst = add_tol;
    for (int k = 0; k < n; ++k) {
      const Row& r = rows[static_cast<std::size_t>(k)];
      if (r.g.squaredNorm() < 1e-18) continue;
      bool active = false;
      for (int i = 0; i < m; ++i) active = active || act[static_cast<std::size_t>(i)] == k;
      const double v = r.g.dot(a) - r.b;
      if (!active && v > worst) {
        worst = v;
        p = k;
      }
    }
    if (p < 0) break;  // every row met: the optimum
    const Vec3& gp = rows[static_cast<std::size_t>(p)].g;
    double lam_p = 0.0;
    for (;;) {
      if (++out.iterations > p_.max_iterations) return false;
      Mat3 M = Mat3::Identity();
      Vec3 rhs = Vec3::Zero();
      for (int i = 0; i < m; ++i) {
        const Vec3& gi = rows[static_cast<std::size_t>(act[static_cast<std::size_t>(i)])].g;
        rhs[i] = gi.dot(gp);
        for (int j = 0; j < m; ++j)
          M(i, j) = gi.dot(rows[static_cast<std::size_t>(act[static_cast<std::size_t>(j)])].g);
      }
      const Vec3 r = m > 0 ? Vec3(M.fullPivLu().solve(rhs)) : Vec3::Zero();
      Vec3 z = gp;
      for (int i = 0; i < m; ++i) z -= r[i] * rows[static_cast<std::size_t>(act[static_cast<std::size_t>(i)])].g;
      const double zz = z.squaredNorm();
      const double v = gp.dot(a) - rows[static_cast<std::size_t>(p)].b;
      const double t_full = zz > 1e-12 ? v / zz : std::numeric_limits<double>::infinity();
      double t_part = std::numeric_limits<double>::infinity();
      int drop = -1;
      for (int i = 0; i < m; ++i) {
        if (r[i] > 1e-12 && lam[i] / r[i] < t_part) {
          t_part = lam[i] / r[i];
          drop = i;
        }
      }
      if (!std::isfinite(t_full) && !std::isfinite(t_part)) return false;  // the rows cannot all be met
      const double t = std::min(t_full, t_part);
      if (zz > 1e-12) a -= t * z;  // else g_p lies in the span of A: only the multipliers move
      for (int i = 0; i < m; ++i) lam[i] -= t * r[i];
      lam_p += t;
      if (t_full <= t_part) {
        if (m == 3) return false;  // cannot happen with independent rows; never index past A
        act[static_cast<std::size_t>(m)] = p;
        lam[m] = lam_p;
        ++m;
        break;
      }
      for (int i = drop; i + 1 < m; ++i) {  // the row whose multiplier reached zero leaves A
        act[static_cast<std::size_t>(i)] = act[static_cast<std::size_t>(i + 1)];
        lam[i] = lam[i + 1];
      }
      --m;
      lam[m] = 0.0;
    }
  }
  double binding = 0.0;
  for (int i = 0; i < m; ++i) {
    const Row& r = rows[static_cast<std::size_t>(act[static_cast<std::size_t>(i)])];
    if (lam[i] > 0.0 && r.safety) {
      ++out.active_rows;
      if (r.fence) out.geofence_limited = true;
      if (!r.fence && lam[i] > binding) {
        binding = lam[i];
        out.neighbor_id = r.neighbor;
      }
    }
  }
  return true;
}

SafetyFilterResult SafetyFilter::Filter(const Vec3& p_W, const Vec3& v_W, const Vec3& a_ref_W, const Vec3& a_nom_W,
                                        std::span<const NeighborState> neighbors, const Geofence& fence) const {
  SafetyFilterResult out;
  out.a_W = a_nom_W;
  if (!Finite(p_W) || !Finite(v_W) || !Finite(a_ref_W) || !Finite(a_nom_W)) return out;  // nothing to judge by
  std::array<Row, kMaxRows> rows{};
  const int n = BuildRows(p_W, v_W, a_ref_W, neighbors, fence, rows, out.violations);
  int safety_rows = 0;
  bool violated = false;
  for (int k = 0; k < n; ++k) {
    const Row& r = rows[static_cast<std::size_t>(k)];
    if (!r.safety) continue;
    ++safety_rows;
    if (r.g.dot(a_nom_W) > r.b + p_.tolerance_m_s2) violated = true;
  }
  out.rows = safety_rows;
  if (!violated) return out;  // the same bits: no row is active
  out.active = true;

  // Head-on tie-break: a pair row violated while a_nom points at that neighbour.
  Vec3 a0 = a_nom_W;
  const double a_norm = a_nom_W.norm();
  const std::size_t pairs = std::min<std::size_t>(neighbors.size(), kMaxNeighbors);
  for (std::size_t k = 0, row = 0; k < pairs && a_norm > 1e-9; ++k) {
    const NeighborState& j = neighbors[k];
    if (!Finite(j.p_W) || !Finite(j.v_W) || !Finite(j.a_ref_W)) continue;
    const Row& r = rows[row++];
    if (r.g.dot(a_nom_W) <= r.b + p_.tolerance_m_s2) continue;
    const Vec3 to_j = j.p_W - p_W;
    const double dist = to_j.norm();
    if (dist < 1e-9) continue;
    const double cos_angle = to_j.dot(a_nom_W) / (dist * a_norm);
    if (cos_angle > std::cos(p_.deadlock_angle_rad)) {
      const Vec3 axis = std::abs(to_j.z()) > 0.9 * dist ? Vec3::UnitX() : Vec3::UnitZ();
      a0 = Turn(a_nom_W, axis, p_.deadlock_turn_rad);
      out.deadlock_turn = true;
      break;
    }
  }

  Vec3 a = a0;
  const bool solved = Solve(rows, n, a0, a, out);
  double worst = 0.0;
  for (int k = 0; k < n; ++k) {
    const Row& r = rows[static_cast<std::size_t>(k)];
    worst = std::max(worst, r.g.dot(a) - r.b);
  }
  if (!solved || !Finite(a) || worst > 1e3 * p_.tolerance_m_s2) {
    // The rows cannot all be met within the bounds: brake (velocity to zero over 0.5 s, within
    // the braking authorities), and say so.
    out.infeasible = true;
    Vec3 brake = -v_W / 0.5;
    const double bxy = std::hypot(brake.x(), brake.y());
    if (bxy > p_.alpha_xy_m_s2) brake.head<2>() *= p_.alpha_xy_m_s2 / bxy;
    brake.z() = std::clamp(brake.z(), -p_.alpha_z_m_s2, p_.alpha_z_m_s2);
    a = brake;
  }
  if (out.neighbor_id < 0) {
    // Braking, or a pair row met by another's move: name the pair row a_nom violates most.
    double most = p_.tolerance_m_s2;
    for (int k = 0; k < n; ++k) {
      const Row& r = rows[static_cast<std::size_t>(k)];
      if (!r.safety || r.fence) continue;
      const double v = r.g.dot(a_nom_W) - r.b;
      if (v > most) {
        most = v;
        out.neighbor_id = r.neighbor;
      }
    }
  }
  out.a_W = a;
  out.correction_m_s2 = (a - a_nom_W).norm();
  return out;
}

}  // namespace swarm::core
