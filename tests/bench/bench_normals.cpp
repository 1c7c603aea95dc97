// Normals throughput (points/s) on a real scan at 1 and 2 threads, as the normals stage runs it.
#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include "../helpers.hpp"
#include "ctx3d/artifacts.hpp"

namespace {
ctx3d::Cloud::ConstPtr scan() {
  static ctx3d::Cloud::ConstPtr cloud = [] {
    TempDir t;
    auto g = run_graph(t, "<graph><node id=\"read\" stage=\"scene.read\"><param name=\"path\" value=\"" +
                              shared_data("nyu/nyu_0009.pcd") + "\"/></node></graph>");
    if (!g.res.ok) throw std::runtime_error(g.res.error);
    return ctx3d::Cloud::ConstPtr(g.get<ctx3d::Scene>("read", "scenes")->cloud);
  }();
  return cloud;
}
}  // namespace

static void BM_NormalsRadius(benchmark::State& st) {
  auto cloud = scan();
  for (auto _ : st) {
    pcl::NormalEstimationOMP<pcl::PointXYZRGBL, pcl::Normal> ne(static_cast<unsigned>(st.range(0)));
    ne.setInputCloud(cloud);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZRGBL>::Ptr(new pcl::search::KdTree<pcl::PointXYZRGBL>));
    ne.setRadiusSearch(0.03);
    pcl::PointCloud<pcl::Normal> out;
    ne.compute(out);
    benchmark::DoNotOptimize(out.size());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations() * cloud->size()));
  st.counters["threads"] = static_cast<double>(st.range(0));
}
BENCHMARK(BM_NormalsRadius)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

BENCHMARK_MAIN();
