// ctx3d — the shared artifact types that travel between stages.
//
// Each type has a stable port-type name (kType), a binary save() and a static load(),
// and is implemented once, in the types library libctx3d_types (plugins/types/), so its
// vtable never lives in a stage plugin. The kernel does not know these types: the library's
// manifest (CTX3D_TYPES_LIBRARY in manifest.cpp) registers them when a plugin linking it
// loads, as a plugin's own types are (docs/architecture.md, "Port types").
// Plain arrays (std::array) hold poses: fixed-size Eigen members would tie the layout
// to the alignment flags each library was built with.
#pragma once

#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "ctx3d/data.hpp"

namespace ctx3d {

using Cloud = pcl::PointCloud<pcl::PointXYZRGBL>;
using Mat4 = std::array<float, 16>;  // row-major 4x4
CTX3D_API Mat4 identity4();

// Every library that includes this header depends on libctx3d_types (DT_NEEDED), even one
// that only names the types (kType) and calls none of their code: the linker's --as-needed
// would drop it otherwise, and without it loaded the kernel does not know the types its
// specs name. One pointer per translation unit, kept by `used`.
namespace {
[[maybe_unused]] __attribute__((used)) const void* const kTypesLibraryAnchor = reinterpret_cast<const void*>(&identity4);
}  // namespace

// One scanned place: points with per-point class labels (0 = none).
struct CTX3D_API Scene : Data {
  static constexpr const char* kType = "scene";
  std::string id;                        // unique within a run (the map key)
  std::string source;                    // file it came from
  std::string room_type;                 // place category, "" when unknown
  Cloud::Ptr cloud{new Cloud};
  Mat4 pose = identity4();               // current frame -> sensor frame it was read in
  bool world_frame = false;              // z up, floor at z = 0, metres
  std::array<float, 3> sensor_origin{{0, 0, 0}};  // sensor position in the current frame
  std::map<uint32_t, std::string> classes;        // label id -> class name
  std::map<std::string, std::string> info;        // free-form provenance (pose source, ...)
  // Per-point object instance ids (0 = none), index-aligned with cloud, when the scan has
  // them (a dataset's instance field); empty otherwise. A stage that drops or reorders
  // points must filter it too or clear it.
  std::vector<uint32_t> instance;
  // Points taken out of the scan (scene.remove_objects), with their labels and instances:
  // no stage that looks at the scene sees them, but they still define where the object
  // was, so candidates near them are the positives (the thesis's "context without the
  // object"). Kept in the same frame as cloud.
  Cloud::Ptr removed{new Cloud};
  std::vector<uint32_t> removed_instance;  // index-aligned with removed, or empty

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Scene> load(std::istream& in);
  // Label ids whose class name equals name (mOSD objects share one name).
  std::vector<uint32_t> labels_of(const std::string& name) const;
};

// Per-point surface normals, index-aligned with a Scene's cloud.
struct CTX3D_API Normals : Data {
  static constexpr const char* kType = "normals";
  std::string scene_id;
  pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
  std::size_t invalid = 0;  // points whose normal could not be estimated (NaN kept here only)
  float radius = 0;         // neighbourhood radius they were estimated with, metres (0: unknown)

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Normals> load(std::istream& in);
};

// Candidate object positions (the thesis's TFP cloud), optionally labelled.
struct CTX3D_API Candidates : Data {
  static constexpr const char* kType = "candidates";
  std::string scene_id;
  std::vector<std::array<float, 3>> points;
  std::vector<int8_t> label;  // +1 positive, -1 negative, empty when unlabelled
  float step = 0;             // lattice step, metres

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Candidates> load(std::istream& in);
};

// A named slice of the feature vector ("height", "vfh_shape", ...).
struct FeatureBlock {
  std::string name;
  uint32_t offset = 0;
  uint32_t width = 0;
};

// Feature matrix (row-major, rows x dim) with labels and provenance per row.
struct CTX3D_API Samples : Data {
  static constexpr const char* kType = "samples";
  uint32_t dim = 0;
  FloatBuffer x;                     // rows * dim, not zeroed on resize
  std::vector<int8_t> y;             // +1 / -1, 0 when unknown
  std::vector<uint32_t> scene;       // index into scene_ids
  std::vector<uint32_t> qpoint;      // QPoint index within its scene
  std::vector<uint32_t> candidate;   // OPoint (candidate) index within its scene
  std::vector<FeatureBlock> blocks;
  std::vector<std::string> scene_ids;
  // How the rows were made (spacing, normal radius, object size, feature stage, ...), so a
  // model can record its preprocessing and prediction can refuse samples made otherwise.
  std::map<std::string, std::string> provenance;

  std::size_t rows() const { return dim ? x.size() / dim : 0; }
  const float* row(std::size_t i) const { return x.data() + i * dim; }
  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Samples> load(std::istream& in);
};

// A trained model: an opaque, self-describing payload owned by the stage that made it.
struct CTX3D_API Model : Data {
  static constexpr const char* kType = "model";
  std::string format;   // e.g. "ctx3d-svm/1"
  std::string payload;  // bytes in that format
  std::map<std::string, std::string> meta;

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Model> load(std::istream& in);
};

// Per-candidate probabilities of being the context of one object class.
struct CTX3D_API Probabilities : Data {
  static constexpr const char* kType = "probabilities";
  std::string scene_id;
  std::string object_class;
  std::vector<float> p;        // one per candidate
  std::vector<int8_t> label;   // copied from the candidates when known
  // 1 where at least one sample reached the candidate (its p is a prediction), 0 where
  // none did (p is a fill value); empty when unknown (every candidate counts as reached).
  std::vector<uint8_t> reached;

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Probabilities> load(std::istream& in);
};

// Keypoints (QPoints): indices into a Scene's cloud, with their positions.
struct CTX3D_API Keypoints : Data {
  static constexpr const char* kType = "keypoints";
  std::string scene_id;
  std::vector<uint32_t> index;                  // into the scene's cloud
  std::vector<std::array<float, 3>> points;     // their positions (same order)
  float leaf = 0;                               // voxel leaf used, metres

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Keypoints> load(std::istream& in);
};

// A small table of text cells (results, curves); written as CSV.
struct CTX3D_API Table : Data {
  static constexpr const char* kType = "table";
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Table> load(std::istream& in);
  std::string to_csv() const;
};

// Named numbers (E(5%), AUROC, ...), in insertion order.
struct CTX3D_API Metrics : Data {
  static constexpr const char* kType = "metrics";
  std::vector<std::pair<std::string, double>> values;

  void set(const std::string& k, double v);
  double at(const std::string& k) const;  // throws when missing
  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Metrics> load(std::istream& in);
};

// One number; the smallest type, used by examples and the kernel's tests.
struct CTX3D_API Scalar : Data {
  static constexpr const char* kType = "scalar";
  double value = 0;
  Scalar() = default;
  explicit Scalar(double v) : value(v) {}

  const char* type_name() const override { return kType; }
  void save(std::ostream& out) const override;
  std::string summary() const override;
  static std::shared_ptr<Scalar> load(std::istream& in);
};

}  // namespace ctx3d
