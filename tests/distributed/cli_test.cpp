// `mpiexec -n R isoparam flatten --distributed` (run by the ctest fixtures distributed.cli_flatten_ranks_R
// just before this test, which runs in one process): its PLY holds the one-process
// flatten's vertices, tags and triangles in its order and uv within 1e-8 of the unit disk's
// size; its report has the distributed section and the one-process counts.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "isoparam/flatten.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

TEST(DistributedCli, FlattenUnderMpirunMatchesOneProcess) {
  const auto field = synthetic::mold(20, 60, 80);
  FlattenOptions o;
  o.iso = synthetic::mold_iso;
  o.param.tolerance = 1e-11;
  o.mc.brick = 8;  // as --brick 8: the vertex order is the one-process order for that brick
  const FlattenResult one = flatten(*field, o);
  for (int r : {1, 2, 3}) {  // 1: mpirun -n 1 --distributed
    const std::string base = std::string(ISOPARAM_TEST_TMP) + "/mpi_cli_" + std::to_string(r);
    ASSERT_TRUE(std::filesystem::exists(base + ".ply")) << base << ".ply (made by the fixture)";
    const MeshWithUv m = read_mesh(base + ".ply");
    ASSERT_EQ(m.tags, one.surface.tags) << r << " ranks";
    ASSERT_EQ(m.mesh.triangles, one.surface.mesh.triangles);
    EXPECT_EQ(m.mesh.positions, one.surface.mesh.positions);
    ASSERT_EQ(m.uv.size(), one.uv.size());
    double worst = 0.0;
    for (std::size_t v = 0; v < m.uv.size(); ++v)
      worst = std::max(worst, std::hypot(m.uv[v][0] - one.uv[v][0], m.uv[v][1] - one.uv[v][1]));
    EXPECT_LE(worst / 2.0, 1e-8) << r << " ranks";
    std::ifstream in(base + ".json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["distributed"]["ranks"].get<int>(), r);
    ASSERT_EQ(j["distributed"]["per_rank"].size(), static_cast<std::size_t>(r));
    std::uint64_t unknowns = 0;
    for (const auto& p : j["distributed"]["per_rank"]) unknowns += p["unknowns"].get<std::uint64_t>();
    EXPECT_EQ(unknowns, one.unknowns);
    EXPECT_EQ(j["mesh"]["unknowns"].get<std::uint64_t>(), one.unknowns);
    EXPECT_EQ(j["topology"]["euler"].get<std::int64_t>(), 1);
    EXPECT_EQ(j["solve"]["status"].get<std::string>(), "converged");
    EXPECT_EQ(j["solve"]["solver"].get<std::string>(), "boomeramg-gmres");
    EXPECT_TRUE(j["extraction"]["ambiguous_faces"].is_null());  // not counted across ranks
  }
}

}  // namespace
}  // namespace isoparam
