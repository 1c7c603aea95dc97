// features.context_vfh_pcl — the reference: thesis Algorithm 3 computed the thesis's way,
// with pcl::VFHEstimation once per (QPoint, OPoint) pair. The scene's search tree is built
// once and handed to every estimator, so this is a fair baseline for the fast stage.
#include <pcl/common/centroid.h>
#include <pcl/features/vfh.h>

#include "../common/context.hpp"
#include "../common/parallel.hpp"
#include "../common/sizes.hpp"
#include "../resample/provenance.hpp"
#include "ctx3d/plugin.hpp"

using namespace ctx3d;

namespace {

class ContextVfhPcl : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("features.context_vfh_pcl",
                "Reference context features: [h, theta, VFH(blob, viewpoint = OPoint)] with one pcl::VFHEstimation per "
                "(QPoint, OPoint) pair. Slow; for checking features.context_vfh and for benchmarks.");
    context::declare(s);
    s.with_version("2");  // 2: samples carry their provenance
    return s;
  }

  void run(Context& ctx) override {
    auto in = context::read_inputs(ctx);
    auto p = context::read_params(ctx);
    auto ix = context::build_index(in);
    const auto& L = p.layout;
    std::size_t nq = in.keypoints->index.size();
    struct Part {
      std::vector<float> x;
      std::vector<uint32_t> cand;
      context::Counters c;
    };
    std::vector<Part> parts(nq);
    context::PointFpfh fpfh;  // block fpfh: the blobs' points' signatures (the fast stage's code)
    if (L.fpfh) {
      std::vector<char> wanted(in.scene->cloud->size(), 0);
      std::vector<context::Counters> unused(nq);
      std::vector<std::vector<int>> blobs(nq);
      parallel_for(ctx, nq, [&](std::size_t k) { blobs[k] = context::blob(in, ix, p, k, unused[k]); });
      for (auto& b : blobs)
        for (int i : b) wanted[i] = 1;
      fpfh = context::point_fpfh(in, wanted, p.fpfh_radius, ctx.threads());
    }
    parallel_for(ctx, nq, [&](std::size_t k) {
      auto& part = parts[k];
      auto b = context::blob(in, ix, p, k, part.c);
      if (static_cast<int>(b.size()) < p.min_blob_points) { ++part.c.small_blobs; return; }
      auto ops = context::opoints(in, ix, p, k);
      if (ops.empty()) { ++part.c.no_opoints; return; }
      ++part.c.blobs;
      float h, theta;
      context::head(in, b, h, theta);
      pcl::IndicesPtr indices(new pcl::Indices(b));
      pcl::VFHEstimation<pcl::PointXYZRGBL, pcl::Normal, pcl::VFHSignature308> vfh;
      vfh.setInputCloud(in.scene->cloud);
      vfh.setInputNormals(in.normals->normals);
      vfh.setSearchMethod(ix.scene_tree);
      vfh.setIndices(indices);
      Eigen::Vector4f centroid;
      if (L.offset) pcl::compute3DCentroid(*in.scene->cloud, b, centroid);
      pcl::PointCloud<pcl::VFHSignature308> out;
      float blob_fpfh[context::kFpfhBins];
      if (L.fpfh) context::blob_fpfh(fpfh, b, blob_fpfh);
      for (int j : ops) {
        const auto& v = in.candidates->points[j];
        vfh.setViewPoint(v[0], v[1], v[2]);
        vfh.compute(out);
        std::size_t row = part.x.size();
        part.x.resize(row + L.dim, 0.f);
        float* r = part.x.data() + row;
        if (L.height) r[L.o_height] = h;
        if (L.orientation) r[L.o_orient] = theta;
        if (L.shape) std::copy(out[0].histogram, out[0].histogram + 180, r + L.o_shape);
        if (L.viewpoint) std::copy(out[0].histogram + 180, out[0].histogram + 308, r + L.o_vp);
        if (L.offset)
          for (int d = 0; d < 3; ++d) r[L.o_offset + d] = v[d] - centroid[d];
        if (L.fpfh) std::copy(blob_fpfh, blob_fpfh + context::kFpfhBins, r + L.o_fpfh);
        part.cand.push_back(static_cast<uint32_t>(j));
      }
    });
    auto s = std::make_shared<Samples>();
    s->dim = L.dim;
    s->blocks = L.blocks;
    s->scene_ids = {in.scene->id};
    provenance::add_context_vfh(s->provenance, *in.scene, *in.normals, "features.context_vfh_pcl",
                                ctx.get(sizes::kObjectSize), p.blob_radius, p.search_radius, L.blocks,
                                  L.fpfh ? p.fpfh_radius : 0);
    context::Counters total;
    for (std::size_t k = 0; k < nq; ++k) {
      total.add(parts[k].c);
      s->x.insert(s->x.end(), parts[k].x.begin(), parts[k].x.end());
      for (auto j : parts[k].cand)
        context::provenance(*s, in.candidates->label.empty() ? 0 : in.candidates->label[j], 0, static_cast<uint32_t>(k), j);
      std::vector<float>().swap(parts[k].x);
    }
    total.report(ctx);
    ctx.metric("samples", static_cast<double>(s->rows()));
    ctx.out(context::kSamples, s);
  }
};

}  // namespace

CTX3D_PLUGIN("context_vfh_pcl", "1.0", ContextVfhPcl)
