#include "kaboum/geometry/bounding_mesh.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/mesh_winding.h"
#include "mesh_internal.h"

namespace kaboum::geometry {
namespace {

constexpr std::uint32_t kNil = UINT32_MAX;

// Symmetric 4x4 quadric: f(v) = [v;1]^T Q [v;1], stored as its 10 distinct entries.
struct Quadric {
  double xx = 0, xy = 0, xz = 0, xw = 0, yy = 0, yz = 0, yw = 0, zz = 0, zw = 0, ww = 0;
  void AddPlane(const Eigen::Vector3d& n, double d) {
    xx += n.x() * n.x(); xy += n.x() * n.y(); xz += n.x() * n.z(); xw += n.x() * d;
    yy += n.y() * n.y(); yz += n.y() * n.z(); yw += n.y() * d;
    zz += n.z() * n.z(); zw += n.z() * d; ww += d * d;
  }
  Quadric& operator+=(const Quadric& o) {
    xx += o.xx; xy += o.xy; xz += o.xz; xw += o.xw; yy += o.yy; yz += o.yz; yw += o.yw;
    zz += o.zz; zw += o.zw; ww += o.ww;
    return *this;
  }
};

// f(v) = v^T A v + 2 b^T v + c, with A positive definite after regularisation.
struct Problem {
  Eigen::Matrix3d A;
  Eigen::Vector3d b;
  double c = 0;
  double Eval(const Eigen::Vector3d& v) const { return v.dot(A * v) + 2.0 * b.dot(v) + c; }
};

Problem MakeProblem(const Quadric& q1, const Quadric& q2, const Eigen::Vector3d& midpoint) {
  Quadric q = q1;
  q += q2;
  Problem p;
  p.A << q.xx, q.xy, q.xz, q.xy, q.yy, q.yz, q.xz, q.yz, q.zz;
  p.b << q.xw, q.yw, q.zw;
  p.c = q.ww;
  // A weak pull towards the edge midpoint makes flat and cylindrical regions (singular A)
  // well posed; it only raises costs, so stopping at ε² stays conservative.
  const double w = 1e-5 * std::max(p.A.trace(), 1e-300);
  p.A.diagonal().array() += w;
  p.b -= w * midpoint;
  p.c += w * midpoint.squaredNorm();
  return p;
}

struct Plane {
  Eigen::Vector3d n;
  double d;
};

// Solves the KKT system of min f s.t. n_i·v + d_i = tau (i in S): up to 6 unknowns.
bool SolveEquality(const Problem& p, const Plane* const* active, int m, double tau,
                   Eigen::Vector3d* v, double* mu) {
  const int n = 3 + m;
  double M[6][7];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M[r][c] = 2.0 * p.A(r, c);
    for (int i = 0; i < m; ++i) M[r][3 + i] = -active[i]->n[r];
    M[r][n] = -2.0 * p.b[r];
  }
  for (int i = 0; i < m; ++i) {
    for (int c = 0; c < 3; ++c) M[3 + i][c] = active[i]->n[c];
    for (int j = 0; j < m; ++j) M[3 + i][3 + j] = 0.0;
    M[3 + i][n] = tau - active[i]->d;
  }
  const double scale = 2.0 * p.A.cwiseAbs().maxCoeff() + 1.0;
  for (int col = 0; col < n; ++col) {
    int piv = col;
    for (int r = col + 1; r < n; ++r) {
      if (std::abs(M[r][col]) > std::abs(M[piv][col])) piv = r;
    }
    if (std::abs(M[piv][col]) < 1e-12 * scale) return false;
    if (piv != col) {
      for (int c = 0; c <= n; ++c) std::swap(M[piv][c], M[col][c]);
    }
    for (int r = col + 1; r < n; ++r) {
      const double f = M[r][col] / M[col][col];
      if (f == 0.0) continue;
      for (int c = col; c <= n; ++c) M[r][c] -= f * M[col][c];
    }
  }
  double x[6];
  for (int r = n - 1; r >= 0; --r) {
    double s = M[r][n];
    for (int c = r + 1; c < n; ++c) s -= M[r][c] * x[c];
    x[r] = s / M[r][r];
  }
  *v = Eigen::Vector3d(x[0], x[1], x[2]);
  for (int i = 0; i < m; ++i) mu[i] = x[3 + i];
  return v->allFinite();
}

struct Candidate {
  bool feasible = false;
  double cost = std::numeric_limits<double>::infinity();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
};

// Algorithm 1: enumerate 0/1/2/3-subsets of active planes and keep the best feasible
// candidate; a feasible KKT point (multipliers ≥ 0) is the global optimum of this convex
// QP, so the search stops there.
Candidate EnumerateContraction(const Problem& p, const std::vector<Plane>& planes, double tau) {
  Candidate best;
  const int k = static_cast<int>(planes.size());
  auto feasible = [&](const Eigen::Vector3d& v) {
    for (const auto& pl : planes) {
      if (pl.n.dot(v) + pl.d < 0.5 * tau) return false;
    }
    return true;
  };
  const Plane* active[3] = {nullptr, nullptr, nullptr};
  double mu[3];
  Eigen::Vector3d v;
  auto consider = [&](int m) {
    if (!SolveEquality(p, active, m, tau, &v, mu)) return false;
    if (!feasible(v)) return false;
    const double cost = p.Eval(v);
    if (cost < best.cost) {
      best.feasible = true;
      best.cost = cost;
      best.v = v;
    }
    const double mu_tol = -1e-9 * (1.0 + std::abs(cost));
    for (int i = 0; i < m; ++i) {
      if (mu[i] < mu_tol) return false;
    }
    return true;  // KKT point: optimal
  };
  if (consider(0)) return best;
  for (int i = 0; i < k; ++i) {
    active[0] = &planes[i];
    if (consider(1)) return best;
  }
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      active[0] = &planes[i];
      active[1] = &planes[j];
      if (consider(2)) return best;
    }
  }
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      for (int l = j + 1; l < k; ++l) {
        active[0] = &planes[i];
        active[1] = &planes[j];
        active[2] = &planes[l];
        if (consider(3)) return best;
      }
    }
  }
  return best;
}

// The same optimum found faster: a dual active-set walk from the unconstrained minimiser
// (add the most violated plane, drop planes with negative multipliers). It only returns
// when it reaches a feasible KKT point, which is the unique optimum; otherwise (cycling,
// singular subsets) the exhaustive enumeration above decides.
Candidate OptimiseContraction(const Problem& p, const std::vector<Plane>& planes, double tau,
                              std::size_t* fallbacks) {
  const Plane* active[4];
  int m = 0;
  double mu[4];
  Eigen::Vector3d v;
  if (!SolveEquality(p, active, 0, tau, &v, mu)) {
    ++*fallbacks;
    return EnumerateContraction(p, planes, tau);
  }
  for (int iter = 0; iter < 24; ++iter) {
    // Drop the most negative multiplier first (keeps the walk dual feasible).
    int worst = -1;
    double worst_mu = -1e-12;
    for (int i = 0; i < m; ++i) {
      if (mu[i] < worst_mu) {
        worst_mu = mu[i];
        worst = i;
      }
    }
    if (worst < 0) {
      const Plane* violated = nullptr;
      double most = 0.0;
      for (const auto& pl : planes) {
        const double s = pl.n.dot(v) + pl.d - 0.5 * tau;
        if (s < most) {
          bool in_set = false;
          for (int i = 0; i < m; ++i) in_set = in_set || active[i] == &pl;
          if (in_set) continue;
          most = s;
          violated = &pl;
        }
      }
      if (violated == nullptr) {
        Candidate c;
        c.feasible = true;
        c.v = v;
        c.cost = p.Eval(v);
        return c;
      }
      if (m == 3) {
        // Four candidate planes in 3-D: swap the new one for one of the three whose
        // replacement keeps every multiplier non-negative.
        bool swapped = false;
        for (int r = 0; r < 3 && !swapped; ++r) {
          const Plane* trial[3] = {active[0], active[1], active[2]};
          trial[r] = violated;
          Eigen::Vector3d tv;
          double tmu[3];
          if (!SolveEquality(p, trial, 3, tau, &tv, tmu)) continue;
          if (tmu[0] < 0.0 || tmu[1] < 0.0 || tmu[2] < 0.0) continue;
          active[r] = violated;
          swapped = true;
        }
        if (!swapped) break;
      } else {
        active[m++] = violated;
      }
    } else {
      active[worst] = active[m - 1];
      --m;
    }
    if (!SolveEquality(p, active, m, tau, &v, mu)) break;
  }
  ++*fallbacks;
  return EnumerateContraction(p, planes, tau);
}

// 16 bytes keep the heap cache friendly. `stamp` mixes both endpoint versions; a stale
// entry that slips through only costs one extra evaluation (costs and the link condition
// are recomputed on pop), it can never break enclosure.
struct Entry {
  float key;
  std::uint32_t a, b, stamp;
  bool operator<(const Entry& o) const { return key > o.key; }  // min-heap via std heap
};

class Simplifier {
 public:
  Simplifier(const TriangleMesh& mesh, const BoundingMeshOptions& options)
      : options_(options) {
    const std::size_t n = mesh.vertices.size();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const auto& v : mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    centre_ = 0.5 * (lo + hi);
    diag_ = (hi - lo).norm();
    tau_ = 1e-11 * diag_;
    pos_.resize(n);
    for (std::size_t i = 0; i < n; ++i) pos_[i] = mesh.vertices[i] - centre_;
    tri_ = mesh.triangles;
    if (options.direction == BoundingDirection::kInward) {
      for (auto& t : tri_) std::swap(t[1], t[2]);
    }
    tri_alive_.assign(tri_.size(), 1);
    quad_.assign(n, Quadric{});
    vfirst_.assign(n, kNil);
    cnext_.assign(tri_.size() * 3, kNil);
    alive_.assign(n, 0);
    version_.assign(n, 0);
    mark_a_.assign(n, 0);
    mark_b_.assign(n, 0);
    for (std::uint32_t t = 0; t < tri_.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = tri_[t][k];
        cnext_[3 * t + k] = vfirst_[v];
        vfirst_[v] = 3 * t + k;
        alive_[v] = 1;
      }
      Plane pl;
      if (TrianglePlane(t, &pl)) {
        for (int k = 0; k < 3; ++k) quad_[tri_[t][k]].AddPlane(pl.n, pl.d);
      }
    }
    TriangleMesh oriented{{}, tri_};
    oriented.vertices.resize(n);
    frozen_ = internal::IrregularVertices(oriented);
    cos_turn_ = std::cos(options.max_normal_turn);
    star_.reserve(64);
    planes_.reserve(64);
  }

  TriangleMesh Run(BoundingMeshStats* stats) {
    const auto classify_start = std::chrono::steady_clock::now();
    if (options_.freeze_unsupported && options_.direction == BoundingDirection::kOutward) {
      FreezeUnsupported(stats);
    }
    stats->classify_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - classify_start).count();
    const auto start = std::chrono::steady_clock::now();
    timespec cpu_start{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_start);
    std::size_t live_vertices = 0;
    for (std::size_t v = 0; v < alive_.size(); ++v) {
      if (alive_[v]) {
        ++live_vertices;
        if (frozen_[v]) ++stats->frozen_vertices;
      }
    }
    stats->input_vertices = live_vertices;
    stats->input_triangles = tri_.size();
    // Initial queue: every interior edge once (from the triangle where a < b along it).
    heap_.reserve(tri_.size() * 2);
    for (std::uint32_t t = 0; t < tri_.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = tri_[t][k];
        const std::uint32_t b = tri_[t][(k + 1) % 3];
        if (a < b) PushLowerBound(a, b);
      }
    }
    std::make_heap(heap_.begin(), heap_.end());
    const double eps2 = options_.epsilon * options_.epsilon;
    while (!heap_.empty()) {
      if (options_.target_vertices > 0 && live_vertices <= options_.target_vertices) break;
      std::pop_heap(heap_.begin(), heap_.end());
      Entry e = heap_.back();
      heap_.pop_back();
      if (!alive_[e.a] || !alive_[e.b] || Stamp(e.a, e.b) != e.stamp) continue;
      if (e.key >= eps2) break;  // (quadric lower bounds or earlier exact costs)
      // Exact cost with the current stars (they may have changed since the push).
      ++stats->evaluations;
      const Candidate c = Evaluate(e.a, e.b);
      if (!c.feasible || c.cost >= eps2) continue;  // re-queued when a's quadric changes
      // Compare as stored (float) so an entry re-queued with its exact key is accepted
      // the next time it comes up: no ping-pong between nearly equal costs.
      if (!heap_.empty() && static_cast<float>(c.cost) > heap_.front().key) {
        e.key = static_cast<float>(c.cost);  // a priority only: the exact cost is recomputed when popped
        heap_.push_back(e);
        std::push_heap(heap_.begin(), heap_.end());
        continue;
      }
      if (Contract(e.a, e.b, c.v)) {
        ++stats->contractions;
        --live_vertices;
        stats->max_cost = std::max(stats->max_cost, c.cost);
      }
    }
    stats->exhaustive_searches = fallbacks_;
    stats->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    timespec cpu_end{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_end);
    stats->cpu_seconds = static_cast<double>(cpu_end.tv_sec - cpu_start.tv_sec) +
                         1e-9 * static_cast<double>(cpu_end.tv_nsec - cpu_start.tv_nsec);
    return Extract(stats);
  }

 private:
  // Vertices of triangles whose back side is outside the input solid are not protected by
  // the enclosure argument (it only covers points of {w >= 1/2} and their limits): keep them
  // where they are. Positions are still the input's (relative to centre_).
  void FreezeUnsupported(BoundingMeshStats* stats) {
    TriangleMesh input{pos_, tri_};
    const FastWindingNumber winding(std::move(input));
    const std::vector<double> back = winding.BackSideWindingNumbers();
    for (std::size_t t = 0; t < back.size(); ++t) {
      if (back[t] >= options_.unsupported_threshold) continue;
      ++stats->unsupported_triangles;
      for (auto v : tri_[t]) frozen_[v] = 1;
    }
  }

  bool TrianglePlane(std::uint32_t t, Plane* pl) const {
    const Eigen::Vector3d& p0 = pos_[tri_[t][0]];
    const Eigen::Vector3d n = (pos_[tri_[t][1]] - p0).cross(pos_[tri_[t][2]] - p0);
    const double len = n.norm();
    if (!(len > 1e-300)) return false;
    pl->n = n / len;
    pl->d = -pl->n.dot(p0);
    return true;
  }

  // Live triangles around v, pruning dead corners from its list on the way.
  template <typename F>
  void ForEachTriangle(std::uint32_t v, F&& f) {
    std::uint32_t* link = &vfirst_[v];
    while (*link != kNil) {
      const std::uint32_t c = *link;
      if (!tri_alive_[c / 3]) {
        *link = cnext_[c];
        continue;
      }
      f(c / 3, c % 3);
      link = &cnext_[c];
    }
  }

  std::uint32_t Stamp(std::uint32_t a, std::uint32_t b) const {
    return version_[a] * 0x9E3779B1u + version_[b];
  }

  void PushLowerBound(std::uint32_t a, std::uint32_t b) {
    if (frozen_[a] || frozen_[b]) return;
    const Problem p = MakeProblem(quad_[a], quad_[b], 0.5 * (pos_[a] + pos_[b]));
    Eigen::Vector3d v;
    double mu[1];
    if (!SolveEquality(p, nullptr, 0, 0.0, &v, mu)) v = 0.5 * (pos_[a] + pos_[b]);
    const double key = std::max(p.Eval(v), 0.0);
    heap_.push_back(Entry{static_cast<float>(key), a, b, Stamp(a, b)});
  }

  void PushAndHeapify(std::uint32_t a, std::uint32_t b) {
    const std::size_t before = heap_.size();
    PushLowerBound(a, b);
    if (heap_.size() > before) std::push_heap(heap_.begin(), heap_.end());
  }

  void CollectPlanes(std::uint32_t a, std::uint32_t b) {
    planes_.clear();
    auto add = [&](std::uint32_t t, int) {
      Plane pl;
      if (!TrianglePlane(t, &pl)) return;
      for (auto& q : planes_) {
        if ((q.n - pl.n).squaredNorm() < 1e-24) {
          q.d = std::min(q.d, pl.d);
          return;
        }
      }
      planes_.push_back(pl);
    };
    ForEachTriangle(a, add);
    ForEachTriangle(b, [&](std::uint32_t t, int k) {
      const auto& tr = tri_[t];
      if (tr[(k + 1) % 3] == a || tr[(k + 2) % 3] == a) return;  // already seen from a
      add(t, k);
    });
  }

  Candidate Evaluate(std::uint32_t a, std::uint32_t b) {
    CollectPlanes(a, b);
    const Problem p = MakeProblem(quad_[a], quad_[b], 0.5 * (pos_[a] + pos_[b]));
    return OptimiseContraction(p, planes_, tau_, &fallbacks_);
  }

  std::size_t Valence(std::uint32_t v) {
    std::size_t count = 0;
    ForEachTriangle(v, [&](std::uint32_t, int) { ++count; });
    return count;
  }

  bool Contract(std::uint32_t a, std::uint32_t b, const Eigen::Vector3d& v) {
    // Link condition: the common neighbours of a and b are exactly the two opposite
    // vertices of the two triangles sharing edge ab.
    ++stamp_;
    ForEachTriangle(a, [&](std::uint32_t t, int) {
      for (auto x : tri_[t]) mark_a_[x] = stamp_;
    });
    int shared = 0;
    std::uint32_t opposite[2] = {kNil, kNil};
    int common = 0;
    ForEachTriangle(b, [&](std::uint32_t t, int k) {
      const auto& tr = tri_[t];
      if (tr[(k + 1) % 3] == a || tr[(k + 2) % 3] == a) {
        const std::uint32_t o = tr[(k + 1) % 3] == a ? tr[(k + 2) % 3] : tr[(k + 1) % 3];
        if (shared < 2) opposite[shared] = o;
        ++shared;
      }
      for (auto x : tr) {
        if (x == a || x == b) continue;
        if (mark_a_[x] == stamp_ && mark_b_[x] != stamp_) {
          mark_b_[x] = stamp_;
          ++common;
        }
      }
    });
    if (shared != 2 || common != 2 || opposite[0] == opposite[1]) return false;
    if (Valence(opposite[0]) <= 3 || Valence(opposite[1]) <= 3) return false;
    // Certified side test (Shewchuk's orient3d error bound): v' must be on the outer side
    // of every star triangle in exact arithmetic, not only of the rounded unit planes the
    // optimiser used (slivers have badly rounded normals). This is what the enclosure
    // proof needs: every tetrahedron (t, v') is positively oriented.
    bool ok = true;
    auto outer_side = [&](std::uint32_t t, int) {
      const auto& tr = tri_[t];
      const Eigen::Vector3d e1 = pos_[tr[1]] - pos_[tr[0]];
      const Eigen::Vector3d e2 = pos_[tr[2]] - pos_[tr[0]];
      const Eigen::Vector3d e3 = v - pos_[tr[0]];
      const double det = e1.cross(e2).dot(e3);
      const Eigen::Vector3d a1 = e1.cwiseAbs();
      const Eigen::Vector3d a2 = e2.cwiseAbs();
      const Eigen::Vector3d a3 = e3.cwiseAbs();
      const double permanent = a3.x() * (a1.y() * a2.z() + a1.z() * a2.y()) +
                               a3.y() * (a1.z() * a2.x() + a1.x() * a2.z()) +
                               a3.z() * (a1.x() * a2.y() + a1.y() * a2.x());
      // Shewchuk's orient3d bound is 7.8e-16 · permanent; 1e-15 leaves headroom.
      const double bound = 1e-15 * permanent;
      if (!(det > bound)) ok = false;
    };
    ForEachTriangle(a, outer_side);
    if (!ok) return false;
    ForEachTriangle(b, outer_side);
    if (!ok) return false;
    // Fold-over and degeneracy guard on every surviving triangle.
    auto check = [&](std::uint32_t t, int k, std::uint32_t other) {
      const auto& tr = tri_[t];
      if (tr[(k + 1) % 3] == other || tr[(k + 2) % 3] == other) return;  // removed
      const Eigen::Vector3d& p1 = pos_[tr[(k + 1) % 3]];
      const Eigen::Vector3d& p2 = pos_[tr[(k + 2) % 3]];
      const Eigen::Vector3d old_n = (p1 - pos_[tr[k]]).cross(p2 - pos_[tr[k]]);
      const Eigen::Vector3d new_n = (p1 - v).cross(p2 - v);
      const double nn = new_n.norm();
      if (!(nn > 1e-20 * diag_ * diag_) ||
          new_n.dot(old_n) < cos_turn_ * nn * old_n.norm()) {
        ok = false;
      }
    };
    ForEachTriangle(a, [&](std::uint32_t t, int k) { check(t, k, b); });
    if (!ok) return false;
    ForEachTriangle(b, [&](std::uint32_t t, int k) { check(t, k, a); });
    if (!ok) return false;
    // Apply: b merges into a at v.
    ForEachTriangle(b, [&](std::uint32_t t, int k) {
      const auto& tr = tri_[t];
      if (tr[(k + 1) % 3] == a || tr[(k + 2) % 3] == a) tri_alive_[t] = 0;
    });
    std::uint32_t c = vfirst_[b];
    while (c != kNil) {
      const std::uint32_t next = cnext_[c];
      if (tri_alive_[c / 3]) {
        tri_[c / 3][c % 3] = a;
        cnext_[c] = vfirst_[a];
        vfirst_[a] = c;
      }
      c = next;
    }
    vfirst_[b] = kNil;
    alive_[b] = 0;
    pos_[a] = v;
    quad_[a] += quad_[b];
    // Only a's quadric changed, so only edges around a need new lower bounds; entries of
    // other edges keep valid lower bounds and get their exact cost when popped.
    ++version_[a];
    ForEachTriangle(a, [&](std::uint32_t t, int k) { PushAndHeapify(a, tri_[t][(k + 1) % 3]); });
    return true;
  }

  TriangleMesh Extract(BoundingMeshStats* stats) {
    TriangleMesh out;
    std::vector<std::uint32_t> index(pos_.size(), kNil);
    for (std::uint32_t t = 0; t < tri_.size(); ++t) {
      if (!tri_alive_[t]) continue;
      std::array<std::uint32_t, 3> tr;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = tri_[t][k];
        if (index[v] == kNil) {
          index[v] = static_cast<std::uint32_t>(out.vertices.size());
          out.vertices.push_back(pos_[v] + centre_);
        }
        tr[k] = index[v];
      }
      if (options_.direction == BoundingDirection::kInward) std::swap(tr[1], tr[2]);
      out.triangles.push_back(tr);
    }
    stats->output_vertices = out.vertices.size();
    stats->output_triangles = out.triangles.size();
    return out;
  }

  BoundingMeshOptions options_;
  Eigen::Vector3d centre_;
  double diag_ = 0;
  double tau_ = 0;
  double cos_turn_ = 0;
  std::vector<Eigen::Vector3d> pos_;
  std::vector<std::array<std::uint32_t, 3>> tri_;
  std::vector<char> tri_alive_;
  std::vector<Quadric> quad_;
  std::vector<std::uint32_t> vfirst_, cnext_;
  std::vector<char> alive_, frozen_;
  std::vector<std::uint32_t> version_, mark_a_, mark_b_;
  std::uint32_t stamp_ = 0;
  std::vector<std::uint32_t> star_, ring_;
  std::vector<Plane> planes_;
  std::vector<Entry> heap_;

 public:
  std::size_t fallbacks_ = 0;
};

}  // namespace

TriangleMesh ComputeBoundingMesh(const TriangleMesh& mesh, const BoundingMeshOptions& options,
                                 BoundingMeshStats* stats) {
  if (!(options.epsilon > 0.0) || !std::isfinite(options.epsilon)) {
    throw InvalidArgument("ComputeBoundingMesh: epsilon = " + std::to_string(options.epsilon) +
                          ", expected a finite value > 0 (metres)");
  }
  if (!(options.unsupported_threshold > 0.0 && options.unsupported_threshold <= 1.0)) {
    throw InvalidArgument("ComputeBoundingMesh: unsupported_threshold = " +
                          std::to_string(options.unsupported_threshold) + ", expected (0, 1]");
  }
  if (!(options.max_normal_turn > 0.0 && options.max_normal_turn <= M_PI)) {
    throw InvalidArgument("ComputeBoundingMesh: max_normal_turn = " +
                          std::to_string(options.max_normal_turn) + ", expected (0, pi]");
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (auto idx : mesh.triangles[t]) {
      if (idx >= mesh.vertices.size()) {
        throw InvalidArgument("ComputeBoundingMesh: triangle " + std::to_string(t) +
                              " references vertex " + std::to_string(idx) + ", expected < " +
                              std::to_string(mesh.vertices.size()));
      }
    }
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw InvalidArgument("ComputeBoundingMesh: vertex " + std::to_string(i) +
                            " is not finite, expected finite coordinates");
    }
  }
  BoundingMeshStats local;
  if (stats == nullptr) stats = &local;
  *stats = BoundingMeshStats{};
  if (mesh.triangles.empty()) return {};
  Simplifier simplifier(mesh, options);
  return simplifier.Run(stats);
}

}  // namespace kaboum::geometry
