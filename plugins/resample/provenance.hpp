// How samples were made (Samples::provenance) and how a model records it (Model::meta
// "pre.<key>"): the feature stages fill it, samples.balance and svm.train merge it over
// scenes, svm.predict refuses samples made otherwise than the model's training samples.
// Header-only, standard library and the artifact types only (the SVM plugins include it
// and must not link PCL's libraries). It lives beside scene.resample, which started it.
//
// Keys (every value is text):
//   spacing            the scene's target spacing (scene.resample), "keep" when none
//   spacing_measured   median nearest-neighbour distance after resampling (informational:
//                      merged as the median over scenes; prediction warns past 3x)
//   normal_radius      Normals::radius, "unknown" when not recorded (k neighbours)
//   object_size        d, which sets every derived length
//   descriptor         what the columns mean (context_vfh, geometry)
//   feature_stage      the stage that made them (informational: features.context_vfh and
//                      features.context_vfh_pcl make identical samples)
//   feature_blocks     name:width,... in column order
//   + stage-specific lengths and bins (blob_radius, search_radius, vfh_bins, ...)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <locale>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ctx3d/artifacts.hpp"
#include "ctx3d/data.hpp"

namespace ctx3d::provenance {

using Map = std::map<std::string, std::string>;

// Six significant digits, C locale: 0.03f and 0.03 both print "0.03".
inline std::string num(double v) {
  std::ostringstream o;
  o.imbue(std::locale::classic());
  o.precision(6);
  o << v;
  return o.str();
}

inline std::string blocks_text(const std::vector<FeatureBlock>& blocks) {
  std::string s;
  for (auto& b : blocks) s += (s.empty() ? "" : ",") + b.name + ":" + std::to_string(b.width);
  return s;
}

// The keys that may differ between otherwise comparable samples.
// prior.*: the training set's class balance (samples.balance), not a preprocessing setting.
inline bool informational(const std::string& key) {
  return key == "spacing_measured" || key == "feature_stage" || key.rfind("prior.", 0) == 0;
}

// The scene- and normals-level entries every feature stage records.
inline void add_preprocessing(Map& p, const Scene& scene, const Normals& normals) {
  auto sp = scene.info.find("spacing");
  p["spacing"] = sp == scene.info.end() || sp->second.empty() ? "keep" : sp->second;
  auto sm = scene.info.find("spacing_measured");
  if (sm != scene.info.end() && !sm->second.empty()) p["spacing_measured"] = sm->second;
  p["normal_radius"] = normals.radius > 0 ? num(normals.radius) : "unknown";
}

// What every feature stage records about itself.
inline void add_features(Map& p, const std::string& descriptor, const std::string& stage, double object_size,
                         const std::vector<FeatureBlock>& blocks) {
  p["object_size"] = num(object_size);
  p["descriptor"] = descriptor;
  p["feature_stage"] = stage;
  p["feature_blocks"] = blocks_text(blocks);
}

// The two context-feature stages (features.context_vfh, features.context_vfh_pcl) record
// the same entries but feature_stage: their samples are identical.
inline void add_context_vfh(Map& p, const Scene& scene, const Normals& normals, const std::string& stage, double object_size,
                            double blob_radius, double search_radius, const std::vector<FeatureBlock>& blocks,
                            double fpfh_radius = 0 /* the fpfh block's, when it has one */) {
  add_preprocessing(p, scene, normals);
  add_features(p, "context_vfh", stage, object_size, blocks);
  p["blob_radius"] = num(blob_radius);
  p["search_radius"] = num(search_radius);
  if (fpfh_radius > 0) p["fpfh_radius"] = num(fpfh_radius);
  p["vfh_bins"] = "shape:4x45,viewpoint:128";  // PCL's VFHSignature308, normalised to 100
}

inline double to_number(const std::string& s, bool& ok) {
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  ok = end != s.c_str() && *end == 0 && std::isfinite(v);
  return v;
}

// The provenance of many items (scenes, or gathered sample sets) as one: every key but the
// informational ones must have one value in every item, else an Error naming each key with
// its differing values and a scene that has each. spacing_measured becomes the median.
// Items without any provenance (samples made before it was recorded) are skipped; `skipped`
// counts them.
inline Map merge(const std::vector<std::pair<std::string, const Map*>>& items, std::size_t* skipped = nullptr) {
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> values;  // key -> (value, first item)
  std::vector<double> measured;
  if (skipped) *skipped = static_cast<std::size_t>(std::count_if(items.begin(), items.end(), [](auto& it) { return it.second->empty(); }));
  std::vector<std::string> all_keys;
  for (auto& it : items)
    for (auto& kv : *it.second)
      if (!values.count(kv.first)) {
        values[kv.first];
        all_keys.push_back(kv.first);
      }
  Map out;
  std::string diffs;
  for (auto& key : all_keys) {
    auto& vs = values[key];
    for (auto& it : items) {
      if (it.second->empty()) continue;
      auto f = it.second->find(key);
      std::string v = f == it.second->end() ? "(not recorded)" : f->second;
      if (key == "spacing_measured") {
        bool ok = false;
        double d = to_number(v, ok);
        if (ok) measured.push_back(d);
        continue;
      }
      if (std::none_of(vs.begin(), vs.end(), [&](auto& x) { return x.first == v; })) vs.push_back({v, it.first});
    }
    if (key == "spacing_measured") continue;
    if (vs.size() == 1) {
      out[key] = vs[0].first;
    } else if (!informational(key)) {
      std::string d = key + " ";
      for (std::size_t k = 0; k < vs.size(); ++k)
        d += (k ? " vs " : "") + vs[k].first + " ('" + vs[k].second + "')";
      diffs += (diffs.empty() ? "" : "; ") + d;
    } else {
      std::string joined;
      for (auto& v : vs) joined += (joined.empty() ? "" : ",") + v.first;
      out[key] = joined;
    }
  }
  if (!measured.empty()) {
    std::sort(measured.begin(), measured.end());
    out["spacing_measured"] = num(measured[measured.size() / 2]);
  }
  if (!diffs.empty())
    throw Error("the samples were made with different preprocessing: " + diffs +
                " (every scene must go through the same preprocessing)");
  return out;
}

// A model's recorded preprocessing ("pre.<key>" in Model::meta).
inline Map from_meta(const std::map<std::string, std::string>& meta) {
  Map p;
  for (auto& kv : meta)
    if (kv.first.rfind("pre.", 0) == 0) p[kv.first.substr(4)] = kv.second;
  return p;
}

// The differences between a model's preprocessing and the samples': "" when they agree on
// every key both record. `missing` lists the keys only one side records.
inline std::string mismatch(const Map& model, const Map& samples, std::string* missing = nullptr) {
  std::string out, miss;
  // The settings a user chooses first, then the rest (derived lengths, bins) by name.
  std::vector<std::pair<std::string, std::string>> ordered;
  for (const char* k : {"object_size", "spacing", "normal_radius", "descriptor", "feature_blocks"})
    if (model.count(k)) ordered.emplace_back(k, model.at(k));
  for (auto& kv : model)
    if (std::none_of(ordered.begin(), ordered.end(), [&](auto& o) { return o.first == kv.first; })) ordered.push_back(kv);
  for (auto& kv : ordered) {
    if (informational(kv.first)) continue;
    auto f = samples.find(kv.first);
    if (f == samples.end()) {
      miss += (miss.empty() ? "" : ", ") + kv.first;
      continue;
    }
    if (f->second == kv.second) continue;
    if (out.empty()) out = "the model was trained with " + kv.first + " " + kv.second + ", these samples were made with " + f->second;
    else out += "; " + kv.first + " " + kv.second + " vs " + f->second;
  }
  for (auto& kv : samples)
    if (!informational(kv.first) && !model.count(kv.first)) miss += (miss.empty() ? "" : ", ") + kv.first;
  if (missing) *missing = miss;
  return out;
}

}  // namespace ctx3d::provenance
