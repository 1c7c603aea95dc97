// The knowledge-base arithmetic of place.kb, header-only so tests/test_place.cpp checks it
// on hand-made rooms and tables (docs/stages.md#place-kb):
//  * counts -> w = p(place | object) with add-alpha smoothing, and the likelihood
//    q = p(object present | place) (for place.score method=presence_nb);
//  * the three sources: annotated rooms, the SUN RGB-D lift table, the NYU40 presence
//    tables (nyu40_presence_by_scene_type.csv, nyu40_frame_classes.csv);
//  * pairs (thesis eq. 4.2): p(place | O_a and O_b present) from co-occurrence per room or
//    frame, and their mutual information with the place (pairs=auto);
//  * the merge of several sources.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../common/csv.hpp"
#include "../common/label_map.hpp"
#include "ctx3d/artifacts.hpp"

namespace ctx3d::placekb {

// One object's (or pair's) row of the knowledge base: per place, w = p(place | object)
// and q = p(object present | place) (q empty when the source cannot give it).
struct Row {
  std::map<std::string, double> w, q;
  double total = 0;  // rooms/frames (or Bayes mass) behind it; 0: the source has never seen it
};

// One room or frame: its place and the classes present in it.
struct Observation {
  std::string place;
  std::set<std::string> present;
};

// What one source knows, every name already in ctx3d's vocabulary (label_map, place_map).
struct Source {
  std::string name;                  // rooms, sunrgbd, nyu40
  std::string where;                 // file or description, for messages
  std::string dataset;               // label_map dataset of its raw names ("" for rooms)
  std::set<std::string> places;      // after place_map and `places`
  std::map<std::string, Row> rows;   // object -> row, for every class it has seen in those places
  std::set<std::string> vocabulary;  // every class name it has (seen or not)
  std::set<std::string> unseen;      // in the vocabulary but in none of the kept places
  // Per room/frame presence, for pairs; empty when the source has none (sunrgbd).
  std::vector<Observation> obs;
  std::map<std::string, double> per_place;  // rooms/frames per place (counting sources)
  std::vector<std::string> notes;           // renamings, merged types (for the log)
  bool knows(const std::string& c) const { return rows.count(c) > 0; }
  bool has_pairs() const { return !obs.empty(); }
};

// Counts n_P of rooms/frames of place P with the object, N_P of rooms/frames of P.
// Likelihood, add-alpha smoothed: q_P = (n_P + α) / (N_P + 2α). Weight over the J places:
//  * Smoothing::Counts (rooms): w_P = (n_P + α) / (Σ n + α·J);
//  * Smoothing::Bayes (nyu40):  w_P ∝ q_P · p(P), p(P) = N_P / Σ N — Bayes with the smoothed
//    likelihood, so a place seen in 2 frames does not get the pseudo-count of one seen in 200.
// With α = 0 both are n_P / Σ n.
enum class Smoothing { Counts, Bayes };
inline Row from_counts(const std::map<std::string, double>& n, const std::map<std::string, double>& per_place, double alpha,
                       Smoothing how = Smoothing::Counts) {
  Row r;
  for (auto& [p, N] : per_place) r.total += n.count(p) ? n.at(p) : 0.0;
  double J = static_cast<double>(per_place.size()), den = r.total + alpha * J, z = 0;
  for (auto& [p, N] : per_place) {
    double k = n.count(p) ? n.at(p) : 0.0;
    r.q[p] = N + 2 * alpha > 0 ? (k + alpha) / (N + 2 * alpha) : 0.5;
    r.w[p] = how == Smoothing::Bayes ? r.q[p] * N : den > 0 ? (k + alpha) / den : 1.0 / J;
    z += r.w[p];
  }
  if (how == Smoothing::Bayes)
    for (auto& [p, w] : r.w) w = z > 0 ? w / z : 1.0 / J;
  return r;
}

// The place of a dataset's room type: place_map's row, else folded with '_' for blanks
// ("Living room" -> living_room); without a map the name as it is.
inline std::string map_place(const LabelMap* m, const std::string& dataset, const std::string& type) {
  if (!m || m->empty()) return type;
  auto to = m->lookup(dataset, type);
  if (!to.empty()) return to;
  auto f = LabelMap::fold(type);
  std::replace(f.begin(), f.end(), ' ', '_');
  return f;
}
// A dataset's class name in ctx3d's vocabulary: label_map's row, else folded; without a
// map the name as it is.
inline std::string map_class(const LabelMap* m, const std::string& dataset, const std::string& name) {
  if (!m || m->empty()) return name;
  auto to = m->lookup(dataset, name);
  return to.empty() ? LabelMap::fold(name) : to;
}

// Rows of a counting source from its observations: n(c, P) = rooms/frames of P with c.
inline void rows_from_obs(Source& s, double alpha, const std::set<std::string>* only = nullptr) {
  auto how = s.name == "nyu40" ? Smoothing::Bayes : Smoothing::Counts;
  std::map<std::string, std::map<std::string, double>> n;
  for (auto& o : s.obs)
    for (auto& c : o.present)
      if (!only || only->count(c)) n[c][o.place] += 1;
  for (auto& [c, row] : n) s.rows[c] = from_counts(row, s.per_place, alpha, how);
}

// ---- rooms ---------------------------------------------------------------------------
// Annotated rooms: a class is present with at least min_points labelled points (per label
// id) in the cloud. `keep`: places to keep (empty: all).
inline Source rooms_source(const std::vector<std::shared_ptr<const Scene>>& scenes, std::size_t min_points,
                           const std::set<std::string>& keep, double alpha) {
  Source s;
  s.name = "rooms";
  s.where = std::to_string(scenes.size()) + " annotated rooms";
  for (auto& sc : scenes) {
    if (sc->room_type.empty()) throw Error("scene '" + sc->id + "' has no room type: place.kb needs annotated rooms");
    if (!keep.empty() && !keep.count(sc->room_type)) continue;
    Observation o;
    o.place = sc->room_type;
    std::map<uint32_t, std::size_t> count;
    for (auto& p : sc->cloud->points) ++count[p.label];
    for (auto& [label, name] : sc->classes) {
      if (label == 0) continue;
      s.vocabulary.insert(name);
      if (count[label] >= min_points) o.present.insert(name);
    }
    s.places.insert(o.place);
    s.per_place[o.place] += 1;
    s.obs.push_back(std::move(o));
  }
  rows_from_obs(s, alpha);
  for (auto& c : s.vocabulary)
    if (!s.knows(c)) s.unseen.insert(c);
  return s;
}

// ---- SUN RGB-D -----------------------------------------------------------------------
// p(type | class present) ∝ freq_in_type(class, type) · count(type), the counts from
// scene_labels.csv; types merged by place_map add up (Σ freq·count over the types of a
// place); q = Σ freq·count / Σ count. No smoothing (the table holds frequencies).
inline Source sunrgbd_source(const std::string& dir, const LabelMap* classes, const LabelMap* place_map,
                             const std::set<std::string>& keep, std::vector<std::string>* read = nullptr) {
  auto lift_path = dir + "/scene_type_class_lift.csv", labels_path = dir + "/scene_labels.csv";
  if (read) read->push_back(lift_path), read->push_back(labels_path);
  auto lift = csv::read(lift_path);
  int c_class = lift.column("class"), c_type = lift.column("scene_type"), c_freq = lift.column("freq_in_type");
  std::map<std::string, std::map<std::string, double>> freq;  // raw class -> raw type -> p(class | type)
  std::set<std::string> types;
  for (std::size_t r = 0; r < lift.rows.size(); ++r) {
    freq[lift.rows[r][c_class]][lift.rows[r][c_type]] = csv::number(lift, r, c_freq);
    types.insert(lift.rows[r][c_type]);
  }
  auto labels = csv::read(labels_path);
  int c_st = labels.column("scene_type");
  std::map<std::string, double> count;
  for (auto& row : labels.rows) count[row[c_st]] += 1;
  Source s;
  s.name = "sunrgbd";
  s.where = lift_path;
  s.dataset = "sunrgbd";
  std::map<std::string, std::string> place_of;
  for (auto& t : types) {
    auto p = map_place(place_map, "sunrgbd", t);
    if (p != t) s.notes.push_back("scene type " + t + " -> " + p);
    if (!keep.empty() && !keep.count(p)) continue;
    place_of[t] = p;
    s.places.insert(p);
    s.per_place[p] += count[t];
  }
  // ctx3d name -> its raw names (a map may send two onto one: the larger frequency is a
  // lower bound of the union's, the table cannot give more).
  std::map<std::string, std::vector<std::string>> raw_of;
  for (auto& [c, row] : freq) raw_of[map_class(classes, "sunrgbd", c)].push_back(c);
  for (auto& [name, raws] : raw_of) {
    s.vocabulary.insert(name);
    if (raws.size() > 1 || raws[0] != name) {
      std::string from;
      for (auto& r : raws) from += (from.empty() ? "" : "+") + r;
      s.notes.push_back("class " + from + " -> " + name + (raws.size() > 1 ? " (larger frequency per type)" : ""));
    }
    std::map<std::string, double> num, fsum;  // place -> Σ freq·count
    for (auto& [t, p] : place_of) {
      double f = 0;
      for (auto& r : raws)
        if (freq[r].count(t)) f = std::max(f, freq[r].at(t));
      num[p] += f * count[t];
    }
    Row row;
    for (auto& [p, v] : num) row.total += v;
    if (row.total <= 0) {
      s.unseen.insert(name);
      continue;
    }
    for (auto& [p, v] : num) {
      row.w[p] = v / row.total;
      row.q[p] = s.per_place[p] > 0 ? v / s.per_place[p] : 0.0;
    }
    s.rows[name] = row;
  }
  return s;
}

// ---- NYU40 ---------------------------------------------------------------------------
// nyu40_presence_by_scene_type.csv (scene_type, frames, class_id, class, frames_with_class)
// gives n(c, type) = frames of the type with the class; Bayes with p(type) = frames(type) /
// Σ frames: p(type | c) ∝ p(c | type) p(type), p(c | type) = (n + α) / (frames + 2α)
// (from_counts, Smoothing::Bayes; α = 0: n(c, type) / Σ_type n(c, type)).
// nyu40_frame_classes.csv (frame, scene_type, class_ids) gives the per-frame presence for
// pairs and for ctx3d classes that several NYU40 classes map onto (bookshelf and shelves
// are both "shelf": a frame has a shelf when it has either); it must agree with the
// presence table (checked). Types merged by place_map add up.
inline Source nyu40_source(const std::string& dir, const LabelMap* classes, const LabelMap* place_map,
                           const std::set<std::string>& keep, double alpha, std::vector<std::string>* read = nullptr) {
  auto presence_path = dir + "/nyu40_presence_by_scene_type.csv", frames_path = dir + "/nyu40_frame_classes.csv";
  if (read) read->push_back(presence_path);
  auto pres = csv::read(presence_path);
  int c_type = pres.column("scene_type"), c_frames = pres.column("frames"), c_id = pres.column("class_id"),
      c_class = pres.column("class"), c_with = pres.column("frames_with_class");
  std::map<std::string, double> frames;                      // raw type -> frames
  std::map<std::string, std::map<std::string, double>> with;  // raw type -> id -> frames with it
  std::map<std::string, std::string> raw_name;               // id -> NYU40 name
  for (std::size_t r = 0; r < pres.rows.size(); ++r) {
    auto& row = pres.rows[r];
    double f = csv::number(pres, r, c_frames);
    if (frames.count(row[c_type]) && frames[row[c_type]] != f)
      throw Error(presence_path + ":" + std::to_string(pres.lines[r]) + ": scene type '" + row[c_type] + "' has two frame counts");
    frames[row[c_type]] = f;
    with[row[c_type]][row[c_id]] = csv::number(pres, r, c_with);
    raw_name[row[c_id]] = row[c_class];
  }
  Source s;
  s.name = "nyu40";
  s.where = presence_path;
  s.dataset = "nyu40";
  std::map<std::string, std::string> place_of;  // raw type -> place (kept ones)
  for (auto& [t, f] : frames) {
    auto p = map_place(place_map, "nyu40", t);
    if (p != t) s.notes.push_back("scene type " + t + " -> " + p);
    if (!keep.empty() && !keep.count(p)) continue;
    place_of[t] = p;
    s.places.insert(p);
    s.per_place[p] += f;
  }
  std::map<std::string, std::string> name_of;                 // id -> ctx3d name
  std::map<std::string, std::vector<std::string>> ids_of;     // ctx3d name -> ids
  for (auto& [id, n] : raw_name) {
    auto m = map_class(classes, "nyu40", n);
    name_of[id] = m;
    ids_of[m].push_back(id);
    s.vocabulary.insert(m);
  }
  for (auto& [m, ids] : ids_of)
    if (ids.size() > 1 || raw_name[ids[0]] != m) {
      std::string from;
      for (auto& id : ids) from += (from.empty() ? "" : "+") + raw_name[id];
      s.notes.push_back("class " + from + " -> " + m + (ids.size() > 1 ? " (present when any is)" : ""));
    }
  // Per frame (optional file): the observations, checked against the presence table.
  if (std::filesystem::exists(frames_path)) {
    if (read) read->push_back(frames_path);
    auto fr = csv::read(frames_path);
    int f_type = fr.column("scene_type"), f_ids = fr.column("class_ids");
    std::map<std::string, double> nf;
    std::map<std::string, std::map<std::string, double>> nw;
    for (std::size_t r = 0; r < fr.rows.size(); ++r) {
      auto& row = fr.rows[r];
      nf[row[f_type]] += 1;
      std::istringstream ids(row[f_ids]);
      Observation o;
      std::string id;
      std::set<std::string> seen;
      while (ids >> id) {
        if (!name_of.count(id))
          throw Error(frames_path + ":" + std::to_string(fr.lines[r]) + ": class id '" + id + "' is not in " + presence_path);
        if (seen.insert(id).second) nw[row[f_type]][id] += 1;
        o.present.insert(name_of[id]);
      }
      if (!place_of.count(row[f_type])) continue;
      o.place = place_of[row[f_type]];
      s.obs.push_back(std::move(o));
    }
    for (auto& [t, f] : frames) {
      bool ok = nf[t] == f;
      for (auto& [id, k] : with[t]) ok = ok && (nw[t].count(id) ? nw[t][id] : 0.0) == k;
      if (!ok)
        throw Error(frames_path + " and " + presence_path + " disagree on scene type '" + t +
                    "' (frames or frames per class): they must come from the same frames");
    }
  }
  // Singles: the presence table; names several ids map onto from the frames.
  std::set<std::string> unions;
  for (auto& [m, ids] : ids_of) {
    if (ids.size() > 1) {
      unions.insert(m);
      continue;
    }
    std::map<std::string, double> n;
    for (auto& [t, p] : place_of) n[p] += with[t].count(ids[0]) ? with[t][ids[0]] : 0.0;
    Row row = from_counts(n, s.per_place, alpha, Smoothing::Bayes);
    if (row.total > 0) s.rows[m] = row;
    else s.unseen.insert(m);
  }
  if (!unions.empty()) {
    if (s.obs.empty() && !s.places.empty())
      throw Error(frames_path + ": needed for classes that several NYU40 classes map onto (" + *unions.begin() + ")");
    rows_from_obs(s, alpha, &unions);
    for (auto& m : unions)
      if (!s.knows(m)) s.unseen.insert(m);
  }
  return s;
}

// ---- pairs ---------------------------------------------------------------------------
// p(place | a and b both present): counts of rooms/frames with both, smoothed as the
// source's singles.
// total 0: they never occur together (in the kept places).
inline Row pair_row(const Source& s, const std::string& a, const std::string& b, double alpha) {
  std::map<std::string, double> n;
  for (auto& o : s.obs)
    if (o.present.count(a) && o.present.count(b)) n[o.place] += 1;
  return from_counts(n, s.per_place, alpha, s.name == "nyu40" ? Smoothing::Bayes : Smoothing::Counts);
}

// Mutual information (bits) between X = [a and b both present] and the place, over the
// source's rooms/frames: I = Σ_x Σ_P p(x, P) log2(p(x, P) / (p(x) p(P))).
inline double pair_information(const Source& s, const std::string& a, const std::string& b) {
  std::map<std::string, double> both, all;
  double n = 0, n1 = 0;
  for (auto& o : s.obs) {
    bool x = o.present.count(a) && o.present.count(b);
    all[o.place] += 1;
    n += 1;
    if (x) both[o.place] += 1, n1 += 1;
  }
  if (n == 0 || n1 == 0 || n1 == n) return 0;
  double I = 0;
  for (auto& [p, np] : all) {
    double k1 = both.count(p) ? both[p] : 0.0, k0 = np - k1;
    if (k1 > 0) I += k1 / n * std::log2(k1 * n / (n1 * np));
    if (k0 > 0) I += k0 / n * std::log2(k0 * n / ((n - n1) * np));
  }
  return std::max(0.0, I);
}

// ---- merging -------------------------------------------------------------------------
// Several sources' rows of one object: per place, the mean of w over the sources that have
// that place (a source without kitchens says nothing about kitchens), renormalised to sum
// 1; q likewise averaged, not renormalised.
inline Row merge_rows(const std::vector<const Row*>& rows) {
  if (rows.size() == 1) return *rows[0];
  Row out;
  std::map<std::string, std::pair<double, int>> w, q;
  for (auto* r : rows) {
    out.total += r->total;
    for (auto& [p, v] : r->w) w[p].first += v, w[p].second += 1;
    for (auto& [p, v] : r->q) q[p].first += v, q[p].second += 1;
  }
  double z = 0;
  for (auto& [p, v] : w) z += v.first / v.second;
  for (auto& [p, v] : w) out.w[p] = z > 0 ? v.first / v.second / z : 1.0 / static_cast<double>(w.size());
  for (auto& [p, v] : q) out.q[p] = v.first / v.second;
  return out;
}

}  // namespace ctx3d::placekb
