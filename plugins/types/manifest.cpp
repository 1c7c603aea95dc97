// The types library's manifest: the port types every point-cloud stage shares. The kernel
// finds it in any plugin that links libctx3d_types and registers these names and loaders,
// so the kernel itself knows no port type (it knows graphs, not point clouds).
#include "ctx3d/artifacts.hpp"
#include "ctx3d/plugin.hpp"

CTX3D_TYPES_LIBRARY("types", "1.0",
                    (ctx3d::Scene, ctx3d::Normals, ctx3d::Candidates, ctx3d::Samples, ctx3d::Model, ctx3d::Probabilities,
                     ctx3d::Table, ctx3d::Metrics, ctx3d::Scalar, ctx3d::Keypoints))
