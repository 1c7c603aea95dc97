// Serialisation of the shared artifact types. Each save() starts with a tag and a
// version so a stale cache entry or a foreign file is refused, never misread.
#include "ctx3d/artifacts.hpp"

#include <cmath>
#include <sstream>

namespace ctx3d {

using namespace io;

Mat4 identity4() {
  Mat4 m{};
  m[0] = m[5] = m[10] = m[15] = 1.f;
  return m;
}

namespace {
template <class K, class V>
void put_map(std::ostream& o, const std::map<K, V>& m) {
  put<uint64_t>(o, m.size());
  for (auto& kv : m) {
    if constexpr (std::is_same<K, std::string>::value) put_str(o, kv.first); else put(o, kv.first);
    put_str(o, kv.second);
  }
}
template <class K>
std::map<K, std::string> get_map(std::istream& i) {
  std::map<K, std::string> m;
  auto n = get<uint64_t>(i);
  for (uint64_t k = 0; k < n; ++k) {
    K key;
    if constexpr (std::is_same<K, std::string>::value) key = get_str(i); else key = get<K>(i);
    m[key] = get_str(i);
  }
  return m;
}
struct PackedPoint {
  float x, y, z;
  uint32_t rgba, label;
};
std::vector<PackedPoint> pack(const Cloud& c) {
  std::vector<PackedPoint> pts(c.size());
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const auto& p = c[k];
    pts[k] = {p.x, p.y, p.z, p.rgba, p.label};
  }
  return pts;
}
void unpack(const std::vector<PackedPoint>& pts, Cloud& c) {
  c.resize(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) {
    auto& p = c[k];
    p.x = pts[k].x; p.y = pts[k].y; p.z = pts[k].z;
    p.rgba = pts[k].rgba;
    p.label = pts[k].label;
  }
  c.is_dense = false;
}
}  // namespace

// ---- Scene ---------------------------------------------------------------------------
void Scene::save(std::ostream& o) const {
  put_tag(o, kType, 2);
  put_str(o, id);
  put_str(o, source);
  put_str(o, room_type);
  put(o, pose);
  put<uint8_t>(o, world_frame);
  put(o, sensor_origin);
  put_map(o, classes);
  put_map(o, info);
  put<uint32_t>(o, cloud->width);
  put<uint32_t>(o, cloud->height);
  put_vec(o, pack(*cloud));
  put_vec(o, instance);
  put_vec(o, pack(*removed));
  put_vec(o, removed_instance);
}
std::shared_ptr<Scene> Scene::load(std::istream& i) {
  if (expect_tag(i, kType) != 2) throw Error("saved scene of an older format");
  auto s = std::make_shared<Scene>();
  s->id = get_str(i);
  s->source = get_str(i);
  s->room_type = get_str(i);
  s->pose = get<Mat4>(i);
  s->world_frame = get<uint8_t>(i) != 0;
  s->sensor_origin = get<std::array<float, 3>>(i);
  s->classes = get_map<uint32_t>(i);
  s->info = get_map<std::string>(i);
  auto w = get<uint32_t>(i), h = get<uint32_t>(i);
  unpack(get_vec<PackedPoint>(i), *s->cloud);
  if (static_cast<std::size_t>(w) * h == s->cloud->size()) {
    s->cloud->width = w;
    s->cloud->height = h;
  }
  s->instance = get_vec<uint32_t>(i);
  unpack(get_vec<PackedPoint>(i), *s->removed);
  s->removed_instance = get_vec<uint32_t>(i);
  if (!s->instance.empty() && s->instance.size() != s->cloud->size()) throw Error("corrupt scene (instance ids)");
  if (!s->removed_instance.empty() && s->removed_instance.size() != s->removed->size())
    throw Error("corrupt scene (removed instance ids)");
  return s;
}
std::string Scene::summary() const {
  std::ostringstream ss;
  ss << "scene '" << id << "': " << cloud->size() << " points";
  if (!room_type.empty()) ss << ", room type " << room_type;
  if (world_frame) ss << ", world frame";
  if (!removed->empty()) ss << ", " << removed->size() << " points removed";
  return ss.str();
}
std::vector<uint32_t> Scene::labels_of(const std::string& name) const {
  std::vector<uint32_t> out;
  for (auto& kv : classes)
    if (kv.second == name) out.push_back(kv.first);
  return out;
}

// ---- Normals -------------------------------------------------------------------------
void Normals::save(std::ostream& o) const {
  put_tag(o, kType, 2);
  put_str(o, scene_id);
  put<uint64_t>(o, invalid);
  put(o, radius);
  std::vector<std::array<float, 4>> v(normals->size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    const auto& n = (*normals)[k];
    v[k] = {{n.normal_x, n.normal_y, n.normal_z, n.curvature}};
  }
  put_vec(o, v);
}
std::shared_ptr<Normals> Normals::load(std::istream& i) {
  auto version = expect_tag(i, kType);
  auto n = std::make_shared<Normals>();
  n->scene_id = get_str(i);
  n->invalid = get<uint64_t>(i);
  if (version >= 2) n->radius = get<float>(i);
  auto v = get_vec<std::array<float, 4>>(i);
  n->normals->resize(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    auto& p = (*n->normals)[k];
    p.normal_x = v[k][0]; p.normal_y = v[k][1]; p.normal_z = v[k][2]; p.curvature = v[k][3];
  }
  return n;
}
std::string Normals::summary() const {
  return std::to_string(normals->size()) + " normals, " + std::to_string(invalid) + " invalid";
}

// ---- Candidates ----------------------------------------------------------------------
void Candidates::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put_str(o, scene_id);
  put(o, step);
  put_vec(o, points);
  put_vec(o, label);
}
std::shared_ptr<Candidates> Candidates::load(std::istream& i) {
  expect_tag(i, kType);
  auto c = std::make_shared<Candidates>();
  c->scene_id = get_str(i);
  c->step = get<float>(i);
  c->points = get_vec<std::array<float, 3>>(i);
  c->label = get_vec<int8_t>(i);
  return c;
}
std::string Candidates::summary() const {
  std::size_t pos = 0;
  for (auto l : label) pos += l > 0;
  return std::to_string(points.size()) + " candidates" + (label.empty() ? "" : ", " + std::to_string(pos) + " positive");
}

// ---- Keypoints -----------------------------------------------------------------------
void Keypoints::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put_str(o, scene_id);
  put(o, leaf);
  put_vec(o, index);
  put_vec(o, points);
}
std::shared_ptr<Keypoints> Keypoints::load(std::istream& i) {
  expect_tag(i, kType);
  auto k = std::make_shared<Keypoints>();
  k->scene_id = get_str(i);
  k->leaf = get<float>(i);
  k->index = get_vec<uint32_t>(i);
  k->points = get_vec<std::array<float, 3>>(i);
  return k;
}
std::string Keypoints::summary() const { return std::to_string(index.size()) + " keypoints"; }

// ---- Samples -------------------------------------------------------------------------
void Samples::save(std::ostream& o) const {
  put_tag(o, kType, 2);
  put(o, dim);
  put_vec(o, x);
  put_vec(o, y);
  put_vec(o, scene);
  put_vec(o, qpoint);
  put_vec(o, candidate);
  put<uint64_t>(o, blocks.size());
  for (auto& b : blocks) {
    put_str(o, b.name);
    put(o, b.offset);
    put(o, b.width);
  }
  put<uint64_t>(o, scene_ids.size());
  for (auto& s : scene_ids) put_str(o, s);
  put<uint64_t>(o, provenance.size());
  for (auto& kv : provenance) {
    put_str(o, kv.first);
    put_str(o, kv.second);
  }
}
std::shared_ptr<Samples> Samples::load(std::istream& i) {
  auto version = expect_tag(i, kType);
  auto s = std::make_shared<Samples>();
  s->dim = get<uint32_t>(i);
  s->x = get_vec<float, BufferAllocator<float>>(i);
  s->y = get_vec<int8_t>(i);
  s->scene = get_vec<uint32_t>(i);
  s->qpoint = get_vec<uint32_t>(i);
  s->candidate = get_vec<uint32_t>(i);
  auto nb = get<uint64_t>(i);
  for (uint64_t k = 0; k < nb; ++k) {
    FeatureBlock b;
    b.name = get_str(i);
    b.offset = get<uint32_t>(i);
    b.width = get<uint32_t>(i);
    s->blocks.push_back(b);
  }
  auto ns = get<uint64_t>(i);
  for (uint64_t k = 0; k < ns; ++k) s->scene_ids.push_back(get_str(i));
  if (version >= 2) {
    auto np = get<uint64_t>(i);
    if (np > 4096) throw Error("corrupt samples (provenance size)");
    for (uint64_t k = 0; k < np; ++k) {
      auto key = get_str(i);
      s->provenance[key] = get_str(i);
    }
  }
  return s;
}
std::string Samples::summary() const {
  std::size_t pos = 0;
  for (auto l : y) pos += l > 0;
  return std::to_string(rows()) + " samples x " + std::to_string(dim) + " features, " + std::to_string(pos) + " positive";
}

// ---- Model ---------------------------------------------------------------------------
void Model::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put_str(o, format);
  put_str(o, payload);
  put_map(o, meta);
}
std::shared_ptr<Model> Model::load(std::istream& i) {
  expect_tag(i, kType);
  auto m = std::make_shared<Model>();
  m->format = get_str(i);
  m->payload = get_str(i);
  m->meta = get_map<std::string>(i);
  return m;
}
std::string Model::summary() const { return "model " + format + ", " + std::to_string(payload.size()) + " bytes"; }

// ---- Probabilities -------------------------------------------------------------------
void Probabilities::save(std::ostream& o) const {
  put_tag(o, kType, 2);
  put_str(o, scene_id);
  put_str(o, object_class);
  put_vec(o, p);
  put_vec(o, label);
  put_vec(o, reached);
}
std::shared_ptr<Probabilities> Probabilities::load(std::istream& i) {
  if (expect_tag(i, kType) != 2) throw Error("saved probabilities of an older format");
  auto r = std::make_shared<Probabilities>();
  r->scene_id = get_str(i);
  r->object_class = get_str(i);
  r->p = get_vec<float>(i);
  r->label = get_vec<int8_t>(i);
  r->reached = get_vec<uint8_t>(i);
  return r;
}
std::string Probabilities::summary() const {
  return std::to_string(p.size()) + " probabilities of '" + object_class + "' context";
}

// ---- Table ---------------------------------------------------------------------------
void Table::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put<uint64_t>(o, columns.size());
  for (auto& c : columns) put_str(o, c);
  put<uint64_t>(o, rows.size());
  for (auto& r : rows) {
    put<uint64_t>(o, r.size());
    for (auto& c : r) put_str(o, c);
  }
}
std::shared_ptr<Table> Table::load(std::istream& i) {
  expect_tag(i, kType);
  auto t = std::make_shared<Table>();
  auto nc = get<uint64_t>(i);
  for (uint64_t k = 0; k < nc; ++k) t->columns.push_back(get_str(i));
  auto nr = get<uint64_t>(i);
  for (uint64_t k = 0; k < nr; ++k) {
    std::vector<std::string> r;
    auto n = get<uint64_t>(i);
    for (uint64_t j = 0; j < n; ++j) r.push_back(get_str(i));
    t->rows.push_back(std::move(r));
  }
  return t;
}
std::string Table::summary() const {
  return "table " + std::to_string(rows.size()) + " x " + std::to_string(columns.size());
}
std::string Table::to_csv() const {
  auto cell = [](const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  std::string out;
  for (std::size_t k = 0; k < columns.size(); ++k) out += (k ? "," : "") + cell(columns[k]);
  out += "\n";
  for (auto& r : rows) {
    for (std::size_t k = 0; k < r.size(); ++k) out += (k ? "," : "") + cell(r[k]);
    out += "\n";
  }
  return out;
}

// ---- Metrics -------------------------------------------------------------------------
void Metrics::set(const std::string& k, double v) {
  for (auto& kv : values)
    if (kv.first == k) {
      kv.second = v;
      return;
    }
  values.emplace_back(k, v);
}
double Metrics::at(const std::string& k) const {
  for (auto& kv : values)
    if (kv.first == k) return kv.second;
  throw Error("no metric '" + k + "'");
}
void Metrics::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put<uint64_t>(o, values.size());
  for (auto& kv : values) {
    put_str(o, kv.first);
    put(o, kv.second);
  }
}
std::shared_ptr<Metrics> Metrics::load(std::istream& i) {
  expect_tag(i, kType);
  auto m = std::make_shared<Metrics>();
  auto n = get<uint64_t>(i);
  for (uint64_t k = 0; k < n; ++k) {
    auto key = get_str(i);
    m->values.emplace_back(key, get<double>(i));
  }
  return m;
}
std::string Metrics::summary() const {
  std::ostringstream ss;
  for (std::size_t k = 0; k < values.size() && k < 6; ++k) ss << (k ? ", " : "") << values[k].first << "=" << values[k].second;
  return ss.str();
}

// ---- Scalar --------------------------------------------------------------------------
void Scalar::save(std::ostream& o) const {
  put_tag(o, kType, 1);
  put(o, value);
}
std::shared_ptr<Scalar> Scalar::load(std::istream& i) {
  expect_tag(i, kType);
  return std::make_shared<Scalar>(get<double>(i));
}
std::string Scalar::summary() const {
  std::ostringstream ss;
  ss.precision(17);
  ss << value;
  return ss.str();
}

}  // namespace ctx3d
