// write_ply_distributed: every rank writes its part of the binary PLY at its offsets
// (MPI-IO); the file holds the bytes write_ply writes for the gathered surface, for any
// rank count (the test runs under mpiexec -n 1..4) and any buffer size; a failure on any
// rank throws the same IoError on every rank and leaves an older file as it was.
#include <gtest/gtest.h>
#include <mpi.h>
#include <signal.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iterator>
#include <string>

#include "isoparam/distributed.hpp"
#include "world.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

namespace fs = std::filesystem;

using test::rank_of;
using test::ranks_of;

// A folder of this rank count's own (ctest runs the rank counts side by side), made empty
// by rank 0.
fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::path(ISOPARAM_TEST_TMP) / (name + "_" + std::to_string(ranks_of()) + "_ranks");
  if (rank_of() == 0) {
    fs::remove_all(d);
    fs::create_directories(d);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return d;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool has_partial(const fs::path& d) {
  for (const auto& e : fs::directory_iterator(d))
    if (e.path().filename().string().find(".partial-") != std::string::npos) return true;
  return false;
}

std::string io_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong type: ") + e.what();
  }
  return "no exception";
}

// The part written in place against the gathered surface written by write_ply on rank 0.
void expect_same_bytes(const ScalarField& field, const FlattenOptions& o, const fs::path& d) {
  DistributedMesh part;
  const FlattenResult kept = flatten_distributed(MPI_COMM_WORLD, field, o, nullptr, 0, &part);
  const FlattenResult gathered = flatten_distributed(MPI_COMM_WORLD, field, o);
  EXPECT_TRUE(kept.surface.mesh.positions.empty());  // nothing gathered
  if (rank_of() == 0) {
    MeshWriteOptions w;
    w.tags = gathered.surface.tags;
    w.uv = gathered.uv;
    write_ply(gathered.surface.mesh, (d / "gathered.ply").string(), w);
    EXPECT_EQ(part.global_vertices, gathered.surface.mesh.num_vertices());
    EXPECT_EQ(part.global_triangles, gathered.surface.mesh.num_triangles());
    EXPECT_EQ(kept.quality.flipped, gathered.quality.flipped);
    EXPECT_EQ(kept.topology.components[kept.component].area,
              gathered.topology.components[gathered.component].area);
  }
  for (std::size_t buffer : {std::size_t{16} << 20, std::size_t{1000}, std::size_t{1}}) {
    DistributedWriteOptions wo;
    wo.buffer_bytes = buffer;  // 1: one record per collective round
    const fs::path out = d / ("in_place_" + std::to_string(buffer) + ".ply");
    write_ply_distributed(MPI_COMM_WORLD, part, out.string(), wo);
    MPI_Barrier(MPI_COMM_WORLD);
    if (rank_of() == 0) {
      const std::string a = bytes_of(out), b = bytes_of(d / "gathered.ply");
      EXPECT_GT(a.size(), 1000u);
      EXPECT_TRUE(a == b) << "buffer " << buffer << ": " << a.size() << " bytes against "
                          << b.size();
      EXPECT_FALSE(has_partial(d));
    }
  }
}

TEST(DistributedWrite, InPlacePlyIsTheGatheredWritersBytes) {
  const fs::path d = fresh_dir("mpi_write_mold");
  const auto f = synthetic::mold(20, 60, 80);
  FlattenOptions o;
  o.iso = synthetic::mold_iso;
  o.mc.brick = 8;
  o.param.tolerance = 1e-11;
  expect_same_bytes(*f, o, d);
}

TEST(DistributedWrite, InPlacePlyOfAChosenComponent) {
  // A bowl of the sphere cut by the crop, and a ball below it: component 0 is the bowl,
  // renumbered on every rank (the ball's vertices gone).
  Lattice l;
  l.dims = {32, 32, 24};
  const ProceduralField f(
      l,
      [](double i, double j, double k) {
        const double a = 9.0 - std::sqrt((i - 14) * (i - 14) + (j - 16) * (j - 16) + (k - 12) * (k - 12));
        const double c = 2.5 - std::sqrt((i - 26) * (i - 26) + (j - 5) * (j - 5) + (k - 4) * (k - 4));
        return std::max(a, c);
      },
      "a bowl and a ball", std::nullopt, 1.0);
  FlattenOptions o;
  o.iso = 0.0;
  o.crop = Box{{0, 0, 0}, {32, 32, 13}};
  o.mc.brick = 3;
  o.component = 0;
  expect_same_bytes(f, o, fresh_dir("mpi_write_component"));
}

TEST(DistributedWrite, AMissingFolderIsAnIoErrorOnEveryRank) {
  const fs::path d = fresh_dir("mpi_write_missing");
  const auto f = synthetic::example1(16);
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  o.mc.brick = 2;
  DistributedMesh part;
  flatten_distributed(MPI_COMM_WORLD, *f, o, nullptr, 0, &part);
  const std::string out = (d / "no_such_folder" / "out.ply").string();
  const std::string m = io_error_of([&] { write_ply_distributed(MPI_COMM_WORLD, part, out); });
  EXPECT_NE(m.find("cannot create '" + out + "'"), std::string::npos) << m;
  EXPECT_NE(m.find("check that its folder exists"), std::string::npos) << m;
}

// A write that fails on one rank after the temporary exists: the last rank's file size is
// capped below its offsets (RLIMIT_FSIZE; SIGXFSZ ignored, so its pwrite returns EFBIG),
// the others write their parts. Every rank gets the same IoError naming the last rank, the
// older file stays as it was, no temporary is left.
TEST(DistributedWrite, AFailedWriteLeavesTheOlderFileOnEveryRank) {
  const fs::path d = fresh_dir("mpi_write_fails");
  const auto f = synthetic::mold(20, 60, 80);
  FlattenOptions o;
  o.iso = synthetic::mold_iso;
  o.mc.brick = 8;
  DistributedMesh part;
  flatten_distributed(MPI_COMM_WORLD, *f, o, nullptr, 0, &part);
  const fs::path out = d / "out.ply";
  const std::string older = "an older file that must survive\n";
  if (rank_of() == 0) std::ofstream(out, std::ios::binary) << older;
  MPI_Barrier(MPI_COMM_WORLD);
  rlimit before{};
  getrlimit(RLIMIT_FSIZE, &before);
  rlimit capped = before;
  capped.rlim_cur = 4096;  // the whole file is over 100 KB
  struct sigaction ignore {}, old_action {};
  ignore.sa_handler = SIG_IGN;
  const int last = ranks_of() - 1;
  if (rank_of() == last) {
    sigaction(SIGXFSZ, &ignore, &old_action);
    setrlimit(RLIMIT_FSIZE, &capped);
  }
  const std::string m =
      io_error_of([&] { write_ply_distributed(MPI_COMM_WORLD, part, out.string()); });
  if (rank_of() == last) {
    setrlimit(RLIMIT_FSIZE, &before);
    sigaction(SIGXFSZ, &old_action, nullptr);
  }
  EXPECT_NE(m.find("cannot write '" + out.string() + "': rank " + std::to_string(last) + ": "),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("left as it was"), std::string::npos) << m;
  // The same message on every rank.
  int len = static_cast<int>(m.size()), lo = 0, hi = 0;
  MPI_Allreduce(&len, &lo, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(&len, &hi, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_EQ(lo, hi);
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank_of() == 0) {
    EXPECT_EQ(bytes_of(out), older);
    EXPECT_FALSE(has_partial(d));
  }
  // Without the cap the same part replaces it.
  write_ply_distributed(MPI_COMM_WORLD, part, out.string());
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank_of() == 0) {
    EXPECT_EQ(read_mesh(out.string()).mesh.num_vertices(), part.global_vertices);
    EXPECT_FALSE(has_partial(d));
  }
}

}  // namespace
}  // namespace isoparam
