#pragma once
/// @file
/// Generated instances of the regular CLG contingent-benchmark families, written as the
/// suite writes them (../shared/data/contingent/clg holds one small instance of each):
/// bts-n (bomb in one of n packages, one toilet, dunk or sense), ebtcs-n (dunking needs the
/// package known and the toilet unclogged), medpks-n (one of n illnesses, stains to
/// inspect), logistics-cC-sS-pP (each package at an unknown place of its city), ctp chain-n
/// (a chain of n steps, one of the two edges of each step traversable), localize-n (a robot
/// in an unknown cell of a grid, sensing which sides are free), unix-n (a file in one leaf of
/// a directory tree), colorballs-n-k (balls of unknown cells and colours on a grid), doors-n
/// (one open door per even column of a grid), wumpus-n (a wumpus on one cell of each pair
/// along the diagonal, stenches to smell), egrid-n (a grid of open and locked cells, each
/// lock of an unknown shape, keys to carry). Data only;
/// header-only. Each instance is {domain, problem, hidden}; hidden is empty when the
/// suite's instance has no hidden-state file (validation then enumerates the worlds).

#include <algorithm>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace kaboum::testing {

struct ClgInstance {
  std::string name, domain, problem, hidden;
};

/// The problem of bts-n and ebtcs-n (`domain` bts or btcs): bomb b0 in one of packages
/// p0..p(n-1), one toilet.
inline std::string BombProblem(const std::string& domain, int n) {
  std::ostringstream p;
  p << "(define (problem " << domain << "-" << n << "-1)\n(:domain " << domain << ")\n(:objects\nb0 - bomb\n";
  for (int i = 0; i < n; ++i) p << "p" << i << "\n";
  p << "- package\nt0\n- toilet\n)\n(:init\n";
  for (int i = 0; i < n; ++i) p << "(unknown (in p" << i << " b0))\n";
  p << "(oneof\n";
  for (int i = 0; i < n; ++i) p << "(in p" << i << " b0)\n";
  p << ")\n)\n(:goal (defused b0))\n)\n";
  return p.str();
}

/// bts-n: the shared bts10 with n packages.
inline ClgInstance ClgBts(int n) {
  ClgInstance out;
  out.name = "bts" + std::to_string(n);
  out.domain = R"((define (domain bts)
  (:types package bomb toilet)
  (:predicates
   (in ?p - package ?b - bomb)
   (defused ?b - bomb)
)
  (:action senseP
   :parameters (?p - package ?b - bomb)
   :observe (in ?p ?b))
  (:action dunk
   :parameters (?p - package ?b - bomb ?t - toilet)
   :effect (and (when (in ?p ?b) (defused ?b))))
)
)";
  out.problem = BombProblem("bts", n);
  return out;
}

/// ebtcs-n: the shared ebtcs-10 (and its hidden file: one world per package) with n packages.
inline ClgInstance ClgEbtcs(int n) {
  ClgInstance out;
  out.name = "ebtcs-" + std::to_string(n);
  out.domain = R"((define (domain btcs)
  (:types package bomb toilet)
  (:predicates
   (in ?p - package ?b - bomb)
   (defused ?b - bomb)
   (nclog ?toilet - toilet)
)
  (:action senseP
   :parameters (?p - package ?b - bomb)
   :observe (in ?p ?b))
  (:action dunk
   :parameters (?p - package ?b - bomb ?t - toilet)
   :precondition (and (nclog ?t) (in ?p ?b))
   :effect (and (defused ?b) (not (nclog ?t))))
 (:action flush
  :parameters (?t - toilet)
  :effect (nclog ?t))
)
)";
  std::ostringstream h;
  h << "(define (problem btcs-" << n << "-1)\n";
  for (int i = 0; i < n; ++i) h << "    (:hidden (in p" << i << " b0))\n";
  h << ")\n";
  out.problem = BombProblem("btcs", n);
  out.hidden = h.str();
  return out;
}

/// medpks-n: the shared medpks010 with illnesses i0..in and stains s0..sn.
inline ClgInstance ClgMedpks(int n) {
  ClgInstance out;
  char name[16];
  std::snprintf(name, sizeof name, "medpks%03d", n);
  out.name = name;
  std::ostringstream d;
  d << "(define (domain medicalPKS" << n << ")\n    (:types ILLNESS DYE)\n    (:constants\n       ";
  for (int i = 0; i <= n; ++i) d << " i" << i;
  d << " - ILLNESS\n       ";
  for (int i = 0; i <= n; ++i) d << " s" << i;
  d << " - DYE)\n    (:predicates\n        (ndead)\n        (stain ?i - DYE)\n        (ill ?i - ILLNESS)\n    )\n"
    << "    (:action inspect-stain\n        :parameters (?i - DYE)\n        :precondition (ndead)\n"
    << "        :observe (stain ?i)\n    )\n";
  for (int i = 1; i <= n; ++i)
    d << "    (:action medicate" << i << "\n        :precondition (and (ndead) (ill i" << i << "))\n"
      << "        :effect (when (ill i" << i << ") (ill i0))\n    )\n";
  d << "    (:action do-stain\n        :precondition (ndead)\n        :effect (and";
  for (int i = 1; i <= n; ++i) d << " (when (ill i" << i << ") (stain s" << i << "))\n                    ";
  d << " (when (ill i0) (stain s0))\n                )\n    )\n)\n";
  std::ostringstream p;
  p << "(define (problem medicalPKS" << n << ")\n    (:domain medicalPKS" << n << ")\n    (:init (stain s0)\n"
    << "           (ndead)\n           (oneof";
  for (int i = 0; i <= n; ++i) p << " (ill i" << i << ")";
  p << ")\n    )\n    (:hidden (ill i" << (n * 7 + 3) % (n + 1) << "))\n    (:goal (and (ill i0) (ndead)))\n)\n";
  out.domain = d.str();
  out.problem = p.str();
  return out;
}

/// The domain of the shared logistics1 (logistics_conf: conditional loads and unloads,
/// sensing a package where a truck or the airplane is).
inline std::string ClgLogisticsDomain() {
  std::ostringstream d;
  d << R"((define (domain logistics_conf)
  (:types OBJ TRUCK LOCATION AIRPLANE CITY AIRPORT )
  (:predicates (at_tl ?obj - TRUCK  ?loc - LOCATION)
    (at_ta ?obj - TRUCK  ?loc - AIRPORT)
    (at_aa ?obj - AIRPLANE ?loc - AIRPORT)
    (at_ol ?obj - OBJ ?loc - LOCATION)
    (at_oa ?obj - OBJ ?loc - AIRPORT)
    (in_ot ?obj1 - OBJ ?obj2 - TRUCK)
    (in_oa ?obj1 - OBJ ?obj2 - AIRPLANE)
    (in_city_l ?loc - LOCATION ?city - CITY)
    (in_city_a ?loc - AIRPORT ?city - CITY)
    (in_city_t ?loc - TRUCK ?city - CITY))
(:action sense_package_loc_t
 :parameters (?obj - OBJ ?loc - LOCATION ?truck - TRUCK)
 :precondition (at_tl ?truck ?loc)
 :observe (at_ol ?obj ?loc))
(:action sense_package_ap_t
 :parameters (?obj - OBJ ?loc - AIRPORT ?truck - TRUCK)
 :precondition (at_ta ?truck ?loc)
 :observe (at_oa ?obj ?loc))
(:action sense_package_ap_a
 :parameters (?obj - OBJ ?loc - AIRPORT ?airplane - AIRPLANE)
 :precondition (at_aa ?airplane ?loc)
 :observe (at_oa ?obj ?loc))
(:action LOAD_TRUCK_LOC
  :parameters (?obj - OBJ ?truck - TRUCK ?loc - LOCATION ?city - CITY)
  :precondition (and (at_tl ?truck ?loc) (in_city_t ?truck ?city) (in_city_l ?loc ?city))
  :effect (when (at_ol ?obj ?loc) (and (not (at_ol ?obj ?loc)) (in_ot ?obj ?truck))))
(:action LOAD_TRUCK_AP
  :parameters (?obj - OBJ ?truck - TRUCK ?loc - AIRPORT ?city - CITY)
  :precondition (and (at_ta ?truck ?loc) (in_city_t ?truck ?city) (in_city_a ?loc ?city))
  :effect (when (at_oa ?obj ?loc) (and (not (at_oa ?obj ?loc)) (in_ot ?obj ?truck))))
(:action LOAD_AIRPLANE
  :parameters (?obj - OBJ ?airplane - AIRPLANE ?loc - AIRPORT)
  :precondition (at_aa ?airplane ?loc)
  :effect (when (at_oa ?obj ?loc) (and (not (at_oa ?obj ?loc)) (in_oa ?obj ?airplane))))
(:action UNLOAD_TRUCK_LOC
  :parameters (?obj - OBJ ?truck - TRUCK ?loc - LOCATION ?city - CITY)
  :precondition (and (at_tl ?truck ?loc) (in_city_t ?truck ?city) (in_city_l ?loc ?city))
  :effect (when (in_ot ?obj ?truck) (and (not (in_ot ?obj ?truck)) (at_ol ?obj ?loc))))
(:action UNLOAD_TRUCK_AP
  :parameters (?obj - OBJ ?truck - TRUCK ?loc - AIRPORT ?city - CITY)
  :precondition (and (at_ta ?truck ?loc) (in_city_t ?truck ?city) (in_city_a ?loc ?city))
  :effect (when (in_ot ?obj ?truck) (and (not (in_ot ?obj ?truck)) (at_oa ?obj ?loc))))
(:action UNLOAD_AIRPLANE
  :parameters (?obj - OBJ ?airplane - AIRPLANE ?loc - AIRPORT)
  :precondition (at_aa ?airplane ?loc)
  :effect (when (in_oa ?obj ?airplane) (and (not (in_oa ?obj ?airplane)) (at_oa ?obj ?loc))))
(:action DRIVE_TRUCK_LOC_AP
  :parameters (?truck - TRUCK ?loc1 - LOCATION ?loc2 - AIRPORT ?city - CITY)
  :precondition (and (at_tl ?truck ?loc1) (in_city_l ?loc1 ?city) (in_city_a ?loc2 ?city) (in_city_t ?truck ?city))
  :effect (and (not (at_tl ?truck ?loc1)) (at_ta ?truck ?loc2)))
(:action DRIVE_TRUCK_AP_LOC
  :parameters (?truck - TRUCK ?loc1 - AIRPORT ?loc2 - LOCATION ?city - CITY)
  :precondition (and (at_ta ?truck ?loc1) (in_city_a ?loc1 ?city) (in_city_l ?loc2 ?city) (in_city_t ?truck ?city))
  :effect (and (not (at_ta ?truck ?loc1)) (at_tl ?truck ?loc2)))
(:action FLY_AIRPLANE
  :parameters (?airplane - AIRPLANE ?loc1 - AIRPORT ?loc2 - AIRPORT)
  :precondition (at_aa ?airplane ?loc1)
  :effect (and (not (at_aa ?airplane ?loc1)) (at_aa ?airplane ?loc2)))
)
)";
  return d.str();
}

/// logistics-cC-sS-pP-a1 as the suite's logistics instances: C cities, each with an
/// airport lC0 and S-1 locations lC1..; one truck per city at a random place of it, the
/// airplane at l00; each package at an unknown place (oneof) of a random city, its goal a
/// random place of another city. Seeded: the same arguments give the same instance.
inline ClgInstance ClgLogistics(int cities, int size, int packages, unsigned seed = 1) {
  std::mt19937 rng(seed);
  const auto uniform = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  ClgInstance out;
  std::ostringstream name;
  name << "logistics-c" << cities << "-s" << size << "-p" << packages;
  out.name = name.str();
  out.domain = ClgLogisticsDomain();
  const auto place = [](int c, int k) {
    std::ostringstream text;
    text << "l" << c << k;
    return text.str();
  };
  std::ostringstream p;
  p << "(define (problem " << out.name << "-a1)\n(:domain logistics_conf)\n(:objects a0\n - AIRPLANE\n         ";
  for (int c = 0; c < cities; ++c) p << " c" << c;
  p << "\n - CITY\n         ";
  for (int c = 0; c < cities; ++c) p << " t" << c;
  p << "\n - TRUCK\n         ";
  for (int c = 0; c < cities; ++c)
    for (int k = 1; k < size; ++k) p << " " << place(c, k);
  p << "\n - LOCATION\n         ";
  for (int c = 0; c < cities; ++c) p << " " << place(c, 0);
  p << "\n - AIRPORT\n         ";
  for (int i = 0; i < packages; ++i) p << " p" << i;
  p << "\n - OBJ\n)\n(:init\n";
  for (int c = 0; c < cities; ++c) {
    p << "(in_city_a  " << place(c, 0) << " c" << c << ")\n";
    for (int k = 1; k < size; ++k) p << "(in_city_l  " << place(c, k) << " c" << c << ")\n";
  }
  for (int c = 0; c < cities; ++c) {
    const int k = uniform(size);
    p << "(in_city_t t" << c << " c" << c << ")\n";
    p << (k == 0 ? "(at_ta t" : "(at_tl t") << c << " " << place(c, k) << ")\n";
  }
  p << "(at_aa a0 l00)\n";
  std::vector<std::string> goals;
  for (int i = 0; i < packages; ++i) {
    const int c = uniform(cities);
    p << "\n";
    for (int k = 0; k < size; ++k)
      p << "(unknown (" << (k == 0 ? "at_oa" : "at_ol") << " p" << i << " " << place(c, k) << "))\n";
    p << "(oneof\n";
    for (int k = 0; k < size; ++k) p << "   (" << (k == 0 ? "at_oa" : "at_ol") << " p" << i << " " << place(c, k) << ")\n";
    p << ")\n";
    const int gc = cities > 1 ? (c + 1 + uniform(cities - 1)) % cities : c;
    const int gk = uniform(size);
    std::ostringstream goal;
    goal << "(" << (gk == 0 ? "at_oa" : "at_ol") << " p" << i << " " << place(gc, gk) << ")";
    goals.push_back(goal.str());
  }
  p << ")\n(:goal\n(and\n";
  for (const auto& g : goals) p << g << "\n";
  p << ")\n)\n)\n";
  out.problem = p.str();
  return out;
}

/// ctp chain-n: the shared chain-p1 with vertices v0..vn; between v(i) and v(i+1) two
/// edges, one of them traversable (oneof). Goal: at vn.
inline ClgInstance ClgCtpChain(int n) {
  ClgInstance out;
  out.name = "chain-p" + std::to_string(n);
  out.domain = R"((define (domain ctp)
    (:requirements :typing :equality)
    (:types vertex edge)
    (:predicates
        (adjacent ?x - vertex ?e - edge)
        (traversable ?e - edge)
        (at ?x - vertex)
    )
    (:action move-along
        :parameters (?x ?y - vertex ?e - edge)
        :precondition (and (at ?x) (adjacent ?x ?e) (adjacent ?y ?e) (traversable ?e))
        :effect (and (not (at ?x)) (at ?y))
    )
    (:action edge-obs
        :parameters (?x - vertex ?e - edge)
        :precondition (and (at ?x) (adjacent ?x ?e))
        :observe (traversable ?e)
    )
))";
  std::ostringstream p;
  p << "(define (problem p" << n << ")\n    (:domain ctp)\n    (:objects\n       ";
  for (int i = 0; i <= n; ++i) p << " v" << i;
  p << " - vertex\n       ";
  for (int i = 0; i < 2 * n; ++i) p << " e" << i;
  p << " - edge)\n    (:init\n";
  for (int i = 0; i < n; ++i)
    p << "        (adjacent v" << i << " e" << 2 * i << ") (adjacent v" << i + 1 << " e" << 2 * i << ")\n"
      << "        (adjacent v" << i << " e" << 2 * i + 1 << ") (adjacent v" << i + 1 << " e" << 2 * i + 1 << ")\n";
  p << "        (at v0)\n";
  for (int i = 0; i < n; ++i) p << "        (oneof (traversable e" << 2 * i << ") (traversable e" << 2 * i + 1 << "))\n";
  p << "    )\n    (:goal (at v" << n << "))\n)\n";
  out.problem = p.str();
  return out;
}

/// The name pX-Y of a grid cell, as localize and colorballs write them.
inline std::string GridCell(int x, int y) {
  std::ostringstream name;
  name << "p" << x << "-" << y;
  return name.str();
}

/// localize-n (n odd, as the suite's sizes): the shared localize3 on an n x n grid of cells pX-Y (X, Y from 1), the cells
/// with both coordinates even left out (walls; n = 3 is localize3's ring). The robot is in
/// one cell of all (oneof), moves only after `checking` (which makes the free-<side>
/// facts those of its cell) and senses the sides. Goal: at pn-n; hidden: at p1-1.
inline ClgInstance ClgLocalize(int n) {
  ClgInstance out;
  out.name = "localize" + std::to_string(n);
  const auto cell = [n](int x, int y) { return x >= 1 && y >= 1 && x <= n && y <= n && (x % 2 == 1 || y % 2 == 1); };
  const auto name = GridCell;
  struct Side {
    const char* name;
    int dx, dy;
  };
  const Side sides[] = {{"up", 0, 1}, {"down", 0, -1}, {"left", -1, 0}, {"right", 1, 0}};
  std::ostringstream d;
  d << "(define (domain sliding-doors)\n   (:requirements :strips :typing)\n   (:types pos )\n"
    << "   (:predicates (ok) ( at ?i ) (free-up) (free-down) (free-left) (free-right) )\n   (:constants";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y)
      if (cell(x, y)) d << " " << name(x, y);
  d << " - pos\n )\n";
  for (const Side& side : sides) d << "   (:action sense-" << side.name << "\n     :observe (free-" << side.name << ") )\n";
  for (const Side& side : sides) {
    d << "   (:action move-" << side.name << "\n     :precondition (and (ok) (free-" << side.name
      << "))\n     :effect (and (not (ok))\n";
    for (int x = 1; x <= n; ++x)
      for (int y = 1; y <= n; ++y)
        if (cell(x, y) && cell(x + side.dx, y + side.dy))
          d << "       (when (and  (at " << name(x, y) << ")) (and (at " << name(x + side.dx, y + side.dy)
            << ") (not (at  " << name(x, y) << "))))\n";
    d << "   ))\n";
  }
  d << "   (:action checking\n     :parameters ()\n     :effect (and (ok)\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) {
      if (!cell(x, y)) continue;
      d << "       (when (and  (not (ok)) (at " << name(x, y) << ")) (and";
      for (const Side& side : sides)
        d << (cell(x + side.dx, y + side.dy) ? " (" : " (not (") << "free-" << side.name
          << (cell(x + side.dx, y + side.dy) ? ")" : "))");
      d << "))\n";
    }
  d << " )) )\n";
  std::ostringstream p;
  p << "(define (problem sliding-doors-" << n << ")\n(:domain sliding-doors)\n   (:init\n    (and\n     (oneof\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y)
      if (cell(x, y)) p << "      (at " << name(x, y) << ")\n";
  p << "  )\n )\n)\n(:hidden (at p1-1) )\n    (:goal  (at " << name(n, n) << ")))\n";
  out.domain = d.str();
  out.problem = p.str();
  return out;
}

/// unix-n: the shared unix1 with a complete binary directory tree of depth n + 1 under
/// root (sub1, sub2, sub11, ...); my-file is in one of the leaves (oneof), the goal moves it
/// to root. Hidden: one world per leaf.
inline ClgInstance ClgUnix(int n) {
  ClgInstance out;
  out.name = "unix" + std::to_string(n);
  out.domain = R"(;unix domain
(define (domain unix)
(:types FILE DIR)
(:predicates (file-in-dir ?file - FILE ?dir - DIR)
    (sub-dir ?par-dir - DIR ?child-dir - DIR)
    (is-cur-dir ?d - DIR))
(:action cd-down
 :parameters (?cur-dir - DIR ?child-dir - DIR)
 :precondition (and (is-cur-dir ?cur-dir)(sub-dir ?cur-dir ?child-dir))
 :effect (and (is-cur-dir ?child-dir)(not (is-cur-dir ?cur-dir))))
(:action cd-up
 :parameters (?cur-dir - DIR ?par-dir - DIR)
 :precondition (and (is-cur-dir ?cur-dir)(sub-dir ?par-dir ?cur-dir))
 :effect (and (is-cur-dir ?par-dir)(not (is-cur-dir ?cur-dir))))
(:action ls
 :parameters (?cur-dir - DIR ?file - FILE)
 :precondition (is-cur-dir ?cur-dir)
 :observe (file-in-dir ?file ?cur-dir))
(:action mv
 :parameters (?file - FILE ?cur-dir - DIR ?target-dir - DIR)
 :precondition (and (is-cur-dir ?cur-dir)(file-in-dir ?file ?cur-dir))
 :effect (and (not (file-in-dir ?file ?cur-dir))(file-in-dir ?file ?target-dir)))
)
)";
  std::vector<std::string> level{"root"}, dirs{"root"}, edges;
  for (int d = 0; d <= n; ++d) {
    std::vector<std::string> next;
    for (const std::string& parent : level)
      for (const char* child : {"1", "2"}) {
        next.push_back((parent == "root" ? std::string("sub") : parent) + child);
        edges.push_back("(sub-dir " + parent + " " + next.back() + ")");
        dirs.push_back(next.back());
      }
    level = std::move(next);
  }
  std::ostringstream p, h;
  p << "(define (problem unix-" << n << ")\n   (:domain unix)\n   (:objects";
  for (const auto& d : dirs) p << " " << d;
  p << " - DIR my-file - FILE)\n   (:init\n";
  for (const auto& e : edges) p << "     " << e << "\n";
  p << "     (is-cur-dir root)\n";
  for (const auto& leaf : level) p << "     (unknown (file-in-dir my-file " << leaf << "))\n";
  p << "     (oneof";
  for (const auto& leaf : level) p << "\n        (file-in-dir my-file " << leaf << ")";
  p << ")\n   )\n   (:goal (file-in-dir my-file root))\n)\n";
  h << "(define (problem unix-" << n << ")\n";
  for (const auto& leaf : level) h << "    (:hidden (file-in-dir my-file " << leaf << "))\n";
  h << ")\n";
  out.problem = p.str();
  out.hidden = h.str();
  return out;
}

/// colorballs-n-k: the shared colorballs-02-2 on an n x n grid pX-Y with k balls, each at
/// an unknown cell and of an unknown one of four colours (oneofs); the four garbage cans,
/// one per colour, at the corners (red p1-1, blue p1-n, green pn-1, purple pn-n: the
/// shared instance's layout for n = 2). Goal: every ball trashed in its colour's can.
inline ClgInstance ClgColorballs(int n, int k) {
  ClgInstance out;
  out.name = "colorballs-" + std::to_string(n) + "-" + std::to_string(k);
  out.domain = R"((define (domain colorballs)
   (:requirements :strips :typing)
   (:types pos obj col gar)
   (:predicates (color ?o ?c) (trashed ?o) (garbage-color ?t ?c) (garbage-at ?t ?p)
                (adj ?i ?j)  (at ?i) (holding ?o) (obj-at ?o ?i) )
   (:action observe-color
     :parameters (?c - col ?o - obj)
     :precondition (holding ?o)
     :observe (color ?o ?c))
   (:action observe-ball
      :parameters (?pos - pos ?o - obj)
      :precondition (at ?pos)
      :observe (obj-at ?o ?pos))
   (:action move
      :parameters (?i - pos ?j - pos )
      :precondition (and (adj ?i ?j) (at ?i))
      :effect (and (not (at ?i)) (at ?j)))
   (:action pickup
      :parameters (?o - obj ?i - pos)
      :precondition (and (at ?i) (obj-at ?o ?i))
      :effect (and (holding ?o) (not (obj-at ?o ?i))))
   (:action trash
      :parameters (?o - obj ?c - col ?t - gar ?p - pos)
      :precondition (and (color ?o ?c) (holding ?o) (garbage-at ?t ?p) (at ?p))
      :effect (when (garbage-color ?t ?c) (trashed ?o) ))
)
)";
  const auto cell = GridCell;
  const char* const colours[] = {"red", "blue", "green", "purple"};
  const std::string corners[] = {cell(1, 1), cell(1, n), cell(n, 1), cell(n, n)};
  std::ostringstream p;
  p << "(define (problem " << out.name << ")\n(:domain colorballs)\n (:objects\n";
  for (int o = 1; o <= k; ++o) p << "    o" << o << "\n";
  p << " - obj\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) p << "    " << cell(x, y) << "\n";
  p << " - pos\n    red\n    blue\n    purple\n    green\n - col\n    t1\n    t2\n    t3\n    t4\n - gar\n    )\n"
    << "   (:init\n    (and\n     (at p1-1)\n";
  for (int t = 0; t < 4; ++t) p << "    (garbage-at t" << t + 1 << " " << corners[t] << ")\n";
  for (int t = 0; t < 4; ++t) p << "    (garbage-color t" << t + 1 << " " << colours[t] << ")\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) {
      if (x < n) p << "     (adj " << cell(x, y) << " " << cell(x + 1, y) << ") (adj " << cell(x + 1, y) << " " << cell(x, y) << ")\n";
      if (y < n) p << "     (adj " << cell(x, y) << " " << cell(x, y + 1) << ") (adj " << cell(x, y + 1) << " " << cell(x, y) << ")\n";
    }
  for (int o = 1; o <= k; ++o) {
    p << "    (oneof";
    for (int x = 1; x <= n; ++x)
      for (int y = 1; y <= n; ++y) p << "\n        (obj-at o" << o << " " << cell(x, y) << ")";
    p << ")\n";
  }
  for (int o = 1; o <= k; ++o) {
    p << "    (oneof";
    for (const char* c : colours) p << "\n       (color o" << o << " " << c << ")";
    p << ")\n";
  }
  p << "    )\n    )\n    (:goal (and";
  for (int o = 1; o <= k; ++o) p << " (trashed o" << o << ")";
  p << ")))\n";
  out.problem = p.str();
  return out;
}

/// doors-n (n odd): the shared doors5 on an n x n grid pX-Y: the robot starts at p1-m and
/// must reach pn-m (m = (n + 1) / 2); in every even column X exactly one door pX-Y is open
/// (oneof), the other columns are open; a door is sensed from a neighbouring cell. No
/// hidden file (n^(n/2) worlds: validation enumerates or samples them).
inline ClgInstance ClgDoors(int n) {
  ClgInstance out;
  out.name = "doors" + std::to_string(n);
  out.domain = R"((define (domain doors)
   (:requirements :strips :typing)
   (:types pos )
   (:predicates (adj ?i ?j) (at ?i)  (opened ?i) )
   (:action sense-door
      :parameters (?i - pos ?j - pos )
      :precondition   (and (at ?i) (adj ?i ?j))
      :observe (opened ?j) )
   (:action move
      :parameters (?i - pos ?j - pos )
      :precondition (and (adj ?i ?j) (at ?i) (opened ?j))
      :effect  (and (not (at ?i)) (at ?j)))
)
)";
  const int m = (n + 1) / 2;
  std::ostringstream p;
  p << "(define (problem doors-" << n << ")\n(:domain doors)\n (:objects\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) p << "    " << GridCell(x, y) << "\n";
  p << " - pos\n    )\n   (:init\n    (and\n (at " << GridCell(1, m) << ")\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) {
      if (x < n)
        p << "     (adj " << GridCell(x, y) << " " << GridCell(x + 1, y) << ")\n     (adj " << GridCell(x + 1, y) << " "
          << GridCell(x, y) << ")\n";
      if (y < n)
        p << "     (adj " << GridCell(x, y) << " " << GridCell(x, y + 1) << ")\n     (adj " << GridCell(x, y + 1) << " "
          << GridCell(x, y) << ")\n";
    }
  for (int x = 1; x <= n; ++x) {
    if (x % 2 == 0) p << "     (oneof\n";
    for (int y = 1; y <= n; ++y) p << "        (opened " << GridCell(x, y) << ")\n";
    if (x % 2 == 0) p << "     )\n";
  }
  p << "    )\n    )\n    (:goal (and (at " << GridCell(n, m) << "))\n))\n";
  out.problem = p.str();
  return out;
}

/// wumpus-n: the shared wumpus05 on an n x n grid pX-Y (X, Y from 1). The agent starts at
/// p1-1, the gold is at pn-n; for k = 2..n-1 one cell of the pair pk-(k+1), p(k+1)-k holds
/// the wumpus (oneof over their safe facts, clauses linking safe, wumpus-at and pit-at), and
/// the stench (breeze) clauses tie each neighbour of an unsafe cell to the cells around it.
/// Hidden: the 2^(n-2) worlds (wumpus-at the first cell of a pair first), written only while
/// they are at most 256; beyond that validation enumerates or samples the worlds.
inline ClgInstance ClgWumpus(int n) {
  ClgInstance out;
  char name[16];
  std::snprintf(name, sizeof name, "wumpus%02d", n);
  out.name = name;
  const auto unknown = [n](int x, int y) { return x >= 2 && y >= 2 && x <= n && y <= n && (x - y == 1 || y - x == 1); };
  std::ostringstream d;
  d << "(define (domain wumpus)\n   (:requirements :strips :typing)\n   (:types pos )\n"
    << "   (:predicates (adj ?i ?j - pos) (at ?i - pos) (safe ?i - pos)\n"
    << "                (wumpus-at ?x - pos) (alive) (stench ?i - pos)\n"
    << "                (gold-at ?i - pos) (got-the-treasure)\n"
    << "                (breeze ?i - pos) (pit-at ?p - pos) )\n   (:constants\n";
  for (int x = 1; x <= n; ++x)
    for (int y = 1; y <= n; ++y) d << "    " << GridCell(x, y) << "\n";
  d << "     - pos\n   )\n   (:action move\n      :parameters (?i - pos ?j - pos )\n"
    << "      :precondition (and (adj ?i ?j) (at ?i) (alive) (safe ?j) )\n"
    << "      :effect  (and (not (at ?i)) (at ?j))\n   )\n   (:action smell_wumpus\n"
    << "     :parameters (?pos - pos )\n     :precondition (and (alive) (at ?pos) )\n"
    << "     :observe (stench ?pos)\n   )\n   (:action feel-breeze\n     :parameters (?pos - pos )\n"
    << "     :precondition (and (alive) (at ?pos) )\n     :observe (breeze ?pos)\n   )\n   (:action grab\n"
    << "      :parameters ( ?i - pos)\n      :precondition (and (at ?i) (gold-at ?i) (alive))\n"
    << "      :effect (and (got-the-treasure) (not (gold-at ?i)))\n   )\n)\n";
  std::ostringstream p;
  p << "(define (problem wumpus-" << n << ")\n(:domain wumpus)\n   (:init\n    (and\n     (at p1-1)\n     (alive)\n";
  const auto adj = [&p](int x0, int y0, int x1, int y1) {
    p << "     (adj " << GridCell(x0, y0) << " " << GridCell(x1, y1) << ")\n     (adj " << GridCell(x1, y1) << " "
      << GridCell(x0, y0) << ")\n";
  };
  for (int x = 1; x < n; ++x)
    for (int y = 1; y <= n; ++y) adj(x, y, x + 1, y);
  for (int y = 1; y < n; ++y)
    for (int x = 1; x <= n; ++x) adj(x, y, x, y + 1);
  p << "     (gold-at " << GridCell(n, n) << ")\n";
  for (int x = 1; x <= n; ++x) p << "     (safe " << GridCell(x, 1) << ")\n";
  for (int y = 2; y <= n; ++y) p << "     (safe " << GridCell(1, y) << ")\n";
  for (int x = 2; x <= n; ++x)
    for (int y = 2; y <= n; ++y) {
      if (!unknown(x, y))
        p << "     (safe " << GridCell(x, y) << ")\n";
      else if (x == y + 1)
        p << "     (oneof\n       (safe " << GridCell(y, x) << ")\n       (safe " << GridCell(x, y) << ")\n     )\n";
    }
  p << " ;;; Safes\n";
  for (int x = 2; x <= n; ++x)
    for (int y = 2; y <= n; ++y)
      if (unknown(x, y)) {
        const std::string c = GridCell(x, y);
        p << "(or (not (safe " << c << ")) (not (wumpus-at " << c << ")))\n(or (not (safe " << c << ")) (not (pit-at "
          << c << ")) )\n(or (safe " << c << ") (wumpus-at " << c << ") (pit-at " << c << ") )\n";
      }
  // The cells next to an unsafe cell, diagonal x + y = 2k by diagonal, with the unsafe cells
  // around each in the shared instance's order.
  std::vector<std::pair<std::string, std::vector<std::string>>> sensed;
  for (int k = 2; k <= n; ++k) {
    const bool lower = k >= 3, upper = k <= n - 1;
    std::vector<std::string> around;
    if (k + 1 <= n) {
      if (lower) around.push_back(GridCell(k - 1, k));
      if (upper) around.push_back(GridCell(k, k + 1));
      sensed.emplace_back(GridCell(k - 1, k + 1), around);
      around.clear();
      if (upper) around.push_back(GridCell(k + 1, k));
      if (lower) around.push_back(GridCell(k, k - 1));
      sensed.emplace_back(GridCell(k + 1, k - 1), around);
      around.clear();
    }
    if (k == n) {
      around = {GridCell(k - 1, k), GridCell(k, k - 1)};
    } else {
      if (upper) around.push_back(GridCell(k + 1, k));
      if (lower) around.insert(around.end(), {GridCell(k, k - 1), GridCell(k - 1, k)});
      if (upper) around.push_back(GridCell(k, k + 1));
    }
    sensed.emplace_back(GridCell(k, k), around);
  }
  for (const auto& [percept, hazard] : {std::pair<const char*, const char*>{"stench", "wumpus-at"}, {"breeze", "pit-at"}}) {
    p << " ;;; " << (hazard[0] == 'w' ? "Wumpuses" : "Pits") << "\n";
    for (const auto& [cell, around] : sensed) {
      std::ostringstream some, none;  // percept => a hazard around; a hazard => percept
      some << "(or (not (" << percept << " " << cell << "))";
      for (const auto& a : around) some << " (" << hazard << " " << a << ")";
      some << ")\n";
      for (const auto& a : around) none << "(or (" << percept << " " << cell << ") (not (" << hazard << " " << a << ")))\n";
      // A cell next to one unsafe cell has its clauses the other way round.
      p << (around.size() == 1 ? none.str() + some.str() : some.str() + none.str());
    }
  }
  p << "     )\n    )\n      (:goal (and (got-the-treasure) (alive)) )\n)\n";
  out.domain = d.str();
  out.problem = p.str();
  const int pairs = n - 2;
  if (pairs >= 1 && pairs <= 8) {
    std::ostringstream h;
    h << "(define (problem wumpus" << n << ")\n";
    for (int world = 0; world < (1 << pairs); ++world) {
      h << "    (:hidden";
      for (int k = 2; k <= n - 1; ++k) {
        const bool first = ((world >> (n - 1 - k)) & 1) == 0;
        const int wx = first ? k : k + 1, wy = first ? k + 1 : k;
        h << " (safe " << GridCell(wy, wx) << ") (wumpus-at " << GridCell(wx, wy) << ")";
        const int neighbours[4][2] = {{wx - 1, wy}, {wx, wy - 1}, {wx, wy + 1}, {wx + 1, wy}};
        for (const auto& c : neighbours)
          if (c[0] >= 1 && c[1] >= 1 && c[0] <= n && c[1] <= n) h << " (stench " << GridCell(c[0], c[1]) << ")";
        h << "\n            ";
      }
      h << ")\n";
    }
    h << ")\n";
    out.hidden = h.str();
  }
  return out;
}

/// The cell fX-Yf of an egrid grid (X, Y from 0).
inline std::string EgridCell(int x, int y) {
  std::ostringstream name;
  name << "f" << x << "-" << y << "f";
  return name.str();
}

/// egrid-n: the shared egrid2 (grid-x3-y3-t2-k11-l22-p100) on an (n + 1) x (n + 1) grid with
/// two key shapes, one key of each and n locks of each shape, every lock of an unknown shape
/// (oneof over the shapes, sensed from a neighbouring cell) and every key with a goal place.
/// n = 2 is the shared instance's layout; larger n a seeded layout (the same seed gives the
/// same instance) where the robot starts on a key, keys and goals lie on open cells and the
/// open cells stay connected, so every instance is solvable (as egrid2, without unlocking).
inline ClgInstance ClgEgrid(int n, unsigned seed = 1) {
  const int side = n + 1;
  struct Layout {
    std::vector<std::pair<int, int>> locks, keys, goals;
  };
  Layout layout;
  if (n == 2) {
    layout.locks = {{1, 2}, {0, 0}, {2, 0}, {2, 1}};
    layout.keys = {{0, 2}, {1, 0}};
    layout.goals = {{1, 0}, {0, 1}};
  } else {
    std::mt19937 rng(seed);
    const auto pick = [&] { return std::pair<int, int>(static_cast<int>(rng() % side), static_cast<int>(rng() % side)); };
    while (layout.keys.size() < 2) {
      const auto c = pick();
      if (std::find(layout.keys.begin(), layout.keys.end(), c) == layout.keys.end()) layout.keys.push_back(c);
    }
    while (layout.goals.size() < 2) layout.goals.push_back(pick());
    std::vector<std::vector<bool>> locked(side, std::vector<bool>(side, false));
    const auto connected = [&] {
      std::vector<std::vector<bool>> seen(side, std::vector<bool>(side, false));
      std::vector<std::pair<int, int>> stack{layout.keys[0]};
      seen[layout.keys[0].first][layout.keys[0].second] = true;
      int reached = 1;
      while (!stack.empty()) {
        const auto [x, y] = stack.back();
        stack.pop_back();
        for (const auto& [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
          const int u = x + dx, v = y + dy;
          if (u < 0 || v < 0 || u >= side || v >= side || seen[u][v] || locked[u][v]) continue;
          seen[u][v] = true;
          ++reached;
          stack.emplace_back(u, v);
        }
      }
      int open = 0;
      for (const auto& row : locked) open += static_cast<int>(std::count(row.begin(), row.end(), false));
      return reached == open;
    };
    const auto needed = [&](std::pair<int, int> c) {
      return std::find(layout.keys.begin(), layout.keys.end(), c) != layout.keys.end() ||
             std::find(layout.goals.begin(), layout.goals.end(), c) != layout.goals.end();
    };
    for (int attempts = 0; static_cast<int>(layout.locks.size()) < 2 * n && attempts < 100 * side * side; ++attempts) {
      const auto c = pick();
      if (locked[c.first][c.second] || needed(c)) continue;
      locked[c.first][c.second] = true;
      if (connected())
        layout.locks.push_back(c);
      else
        locked[c.first][c.second] = false;
    }
  }
  const auto is_locked = [&](int x, int y) {
    return std::find(layout.locks.begin(), layout.locks.end(), std::pair{x, y}) != layout.locks.end();
  };
  ClgInstance out;
  out.name = "egrid" + std::to_string(n);
  out.domain = R"((define (domain grid)
(:requirements :strips)
(:predicates (conn ?x ?y)
             (key-shape ?k ?s)
             (lock-shape ?x ?s)
             (at ?r ?x )
             (at-robot ?x)
             (place ?p)
             (key ?k)
             (shape ?s)
             (locked ?x)
             (holding ?k)
             (open ?x)
             (arm-empty ))
(:action observe-lock-shape
 :parameters (?curpos ?lockpos ?shape)
 :precondition (and (place ?curpos) (place ?lockpos) (shape ?shape)
                    (conn ?curpos ?lockpos) (at-robot ?curpos))
 :observe (lock-shape ?lockpos ?shape))
(:action unlock
:parameters (?curpos ?lockpos ?key ?shape)
:precondition (and (place ?curpos) (place ?lockpos) (key ?key) (shape ?shape)
          (conn ?curpos ?lockpos) (key-shape ?key ?shape)
                   (at-robot ?curpos)
                   (holding ?key) (lock-shape ?lockpos ?shape))
:effect (and (open ?lockpos) (not (locked ?lockpos))))
(:action move
:parameters (?curpos ?nextpos)
:precondition (and (place ?curpos) (place ?nextpos)
               (at-robot ?curpos) (conn ?curpos ?nextpos) (open ?nextpos))
:effect (and (at-robot ?nextpos) (not (at-robot ?curpos))))
(:action pickup
:parameters (?curpos ?key)
:precondition (and (place ?curpos) (key ?key)
                  (at-robot ?curpos) (at ?key ?curpos) (arm-empty ))
:effect (and (holding ?key)
   (not (at ?key ?curpos)) (not (arm-empty ))))
(:action putdown
:parameters (?curpos ?key)
:precondition (and (place ?curpos) (key ?key)
                  (at-robot ?curpos) (holding ?key))
:effect (and (arm-empty ) (at ?key ?curpos) (not (holding ?key)))))
)";
  std::ostringstream p;
  p << "(define (problem grid-x" << side << "-y" << side << "-t2-k11-l" << n << n << "-p100)\n(:domain grid)\n(:objects \n";
  for (int y = 0; y < side; ++y) {
    p << "       ";
    for (int x = 0; x < side; ++x) p << " " << EgridCell(x, y);
    p << " \n";
  }
  p << "        shape0 shape1 \n        key0-0 \n        key1-0 \n)\n(:init\n(arm-empty)\n";
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) p << "(place " << EgridCell(x, y) << ")\n";
  p << "(shape shape0)\n(shape shape1)\n(key key0-0)\n(key-shape key0-0 shape0)\n(key key1-0)\n(key-shape key1-0 shape1)\n";
  for (const bool back : {false, true}) {
    for (int y = 0; y < side; ++y)
      for (int x = 0; x + 1 < side; ++x)
        p << "(conn " << EgridCell(back ? x + 1 : x, y) << " " << EgridCell(back ? x : x + 1, y) << ")\n";
    for (int y = 0; y + 1 < side; ++y)
      for (int x = 0; x < side; ++x)
        p << "(conn " << EgridCell(x, back ? y + 1 : y) << " " << EgridCell(x, back ? y : y + 1) << ")\n";
  }
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      if (!is_locked(x, y)) p << "(open " << EgridCell(x, y) << ")\n";
  for (const auto& [x, y] : layout.locks) {
    const std::string c = EgridCell(x, y);
    p << "(locked " << c << ")\n(unknown (lock-shape " << c << " shape0))\n(unknown (lock-shape " << c
      << " shape1))\n(oneof\n(lock-shape " << c << " shape0)\n(lock-shape " << c << " shape1)\n)\n";
  }
  for (int k = 0; k < 2; ++k) p << "(at key" << k << "-0 " << EgridCell(layout.keys[k].first, layout.keys[k].second) << ")\n";
  p << "(at-robot " << EgridCell(layout.keys[0].first, layout.keys[0].second) << ")\n)\n(:goal\n(and\n";
  for (int k = 0; k < 2; ++k)
    p << "(at key" << k << "-0 " << EgridCell(layout.goals[k].first, layout.goals[k].second) << ")\n";
  p << ")\n)\n)\n";
  out.problem = p.str();
  return out;
}

}  // namespace kaboum::testing
