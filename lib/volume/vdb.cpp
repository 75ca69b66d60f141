// OpenVDB FloatGrid reader and writer. All OpenVDB includes stay in this file.
//
// Decisions:
// - The field's values are the grid's values everywhere (active or not: inactive voxels
//   and tiles of a level set hold +-background, and those are the field's values there).
// - Lattice: the active voxel bounding box grown by one voxel on every side, so that a
//   surface closes against the background; lattice index (0,0,0) is grid coordinate
//   bbox.min - 1. A grid with no active voxel is rejected.
// - Transforms: linear, axis-aligned, positive scale (uniform or per axis) plus
//   translation; the scale gives the spacing, the world position of the lattice's first
//   index the origin. Rotations, shears, mirrors, frustums are rejected.
// - The file's structure is checked before OpenVDB reads it (detail/vdb_check.hpp): its
//   reader trusts the sizes stored in the file.
// - Every stored value (voxels of the leaves, tiles, background) must be finite; range()
//   is their min and max, background included.
// - sample() and may_cross() read through a per-call accessor: concurrent calls are safe,
//   and the grid is never densified. may_cross() visits only the tree nodes that overlap
//   the box: a node-sized tile or an absent node contributes one value.
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/points/StreamCompression.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <new>
#include <sstream>
#include <string>

#include "isoparam/atomic_file.hpp"
#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"
#include "detail/io_util.hpp"
#include "detail/vdb_check.hpp"

namespace isoparam {
namespace {

using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::FloatGrid;
using openvdb::FloatTree;
using Leaf = FloatTree::LeafNodeType;
using Node1 = FloatTree::RootNodeType::ChildNodeType::ChildNodeType;  // parent of leaves
using ConstAccessor = openvdb::tree::ValueAccessor<const FloatTree, /*IsSafe=*/false>;

void init_openvdb() {
  static const bool done = [] {
    openvdb::initialize();
    return true;
  }();
  (void)done;
}

std::string coord_text(const Coord& c) {
  return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " + std::to_string(c.z()) +
         ")";
}

struct Stats {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  std::size_t bad_leaf = std::numeric_limits<std::size_t>::max();  // first leaf with NaN/inf
};

/// Min/max of every stored value; throws on the first (in leaf order) non-finite one.
ValueRange scan_values(const FloatGrid& grid, const std::string& path) {
  const FloatTree& tree = grid.tree();
  const auto bad = [&](const Coord& c, float v, const char* where) {
    throw InvalidInput(path + ": grid '" + grid.getName() + "' " + where + " at " + coord_text(c) +
                       " is " + (std::isnan(v) ? "NaN" : "infinite") +
                       "; replace non-finite values (e.g. with the background) first");
  };
  const float bg = tree.background();
  if (!std::isfinite(bg)) bad(Coord(0), bg, "background");

  openvdb::tree::LeafManager<const FloatTree> leaves(tree);
  const std::size_t nleaf = leaves.leafCount();
  Stats s = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, nleaf, 64), Stats{},
      [&](const tbb::blocked_range<std::size_t>& r, Stats m) {
        for (std::size_t q = r.begin(); q < r.end(); ++q) {
          const Leaf& leaf = leaves.leaf(q);
          for (openvdb::Index o = 0; o < Leaf::SIZE; ++o) {
            const float v = leaf.getValue(o);
            if (!std::isfinite(v)) {
              m.bad_leaf = std::min(m.bad_leaf, q);
              break;
            }
            m.lo = std::min(m.lo, static_cast<double>(v));
            m.hi = std::max(m.hi, static_cast<double>(v));
          }
        }
        return m;
      },
      [](Stats a, const Stats& b) {
        a.lo = std::min(a.lo, b.lo);
        a.hi = std::max(a.hi, b.hi);
        a.bad_leaf = std::min(a.bad_leaf, b.bad_leaf);
        return a;
      });
  if (s.bad_leaf < nleaf) {
    const Leaf& leaf = leaves.leaf(s.bad_leaf);
    for (openvdb::Index o = 0; o < Leaf::SIZE; ++o)
      if (!std::isfinite(leaf.getValue(o)))
        bad(leaf.offsetToGlobalCoord(o), leaf.getValue(o), "voxel");
  }
  // Tiles (values stored above the leaf level).
  FloatTree::ValueAllCIter it = tree.cbeginValueAll();
  it.setMaxDepth(FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
  for (; it; ++it) {
    const float v = *it;
    if (!std::isfinite(v)) bad(it.getCoord(), v, "tile");
    s.lo = std::min(s.lo, static_cast<double>(v));
    s.hi = std::max(s.hi, static_cast<double>(v));
  }
  s.lo = std::min(s.lo, static_cast<double>(bg));
  s.hi = std::max(s.hi, static_cast<double>(bg));
  return {s.lo, s.hi};
}

class VdbField final : public ScalarField {
 public:
  VdbField(FloatGrid::ConstPtr grid, const Lattice& lattice, const Coord& offset, ValueRange range,
           std::string description)
      : grid_(std::move(grid)),
        lattice_(lattice),
        offset_(offset),
        range_(range),
        description_(std::move(description)) {}

  const Lattice& lattice() const override { return lattice_; }
  std::optional<ValueRange> range() const override { return range_; }
  std::string describe() const override { return description_; }

  void sample(const Box& box, std::span<float> out) const override {
    ConstAccessor acc(grid_->tree());
    std::size_t o = 0;
    const int x0 = offset_.x() + static_cast<int>(box.lo[0]);
    const int x1 = offset_.x() + static_cast<int>(box.hi[0]);
    for (std::int64_t k = box.lo[2]; k < box.hi[2]; ++k) {
      const int z = offset_.z() + static_cast<int>(k);
      for (std::int64_t j = box.lo[1]; j < box.hi[1]; ++j) {
        const int y = offset_.y() + static_cast<int>(j);
        // x runs split at leaf boundaries: one probe per leaf, a fill per tile.
        for (int x = x0; x < x1;) {
          const int end =
              std::min(x1, (x & ~static_cast<int>(Leaf::DIM - 1)) + static_cast<int>(Leaf::DIM));
          const Coord c(x, y, z);
          if (const Leaf* leaf = acc.probeConstLeaf(c)) {
            openvdb::Index off = Leaf::coordToOffset(c);
            for (int xx = x; xx < end; ++xx, off += Leaf::DIM * Leaf::DIM)
              out[o++] = leaf->getValue(off);
          } else {
            const float v = acc.getValue(c);
            for (int xx = x; xx < end; ++xx) out[o++] = v;
          }
          x = end;
        }
      }
    }
  }

  bool may_cross(const Box& box, double tau) const override {
    const Box b = box.intersect(lattice_.box());
    if (b.empty()) return false;
    const Coord lo(offset_.x() + static_cast<int>(b.lo[0]), offset_.y() + static_cast<int>(b.lo[1]),
                   offset_.z() + static_cast<int>(b.lo[2]));
    const Coord hi(offset_.x() + static_cast<int>(b.hi[0]) - 1,
                   offset_.y() + static_cast<int>(b.hi[1]) - 1,
                   offset_.z() + static_cast<int>(b.hi[2]) - 1);
    const CoordBBox bb(lo, hi);
    ConstAccessor acc(grid_->tree());
    bool above = false, below = false;
    const auto note = [&](float v) {
      (static_cast<double>(v) > tau ? above : below) = true;
      return above && below;
    };
    constexpr int D1 = static_cast<int>(Node1::DIM);
    constexpr int DL = static_cast<int>(Leaf::DIM);
    for (int z1 = lo.z() & ~(D1 - 1); z1 <= hi.z(); z1 += D1)
      for (int y1 = lo.y() & ~(D1 - 1); y1 <= hi.y(); y1 += D1)
        for (int x1 = lo.x() & ~(D1 - 1); x1 <= hi.x(); x1 += D1) {
          const Coord c1(x1, y1, z1);
          const Node1* n1 = acc.probeConstNode<Node1>(c1);
          if (!n1) {  // a tile above this level, or background: one value
            if (note(acc.getValue(c1))) return true;
            continue;
          }
          CoordBBox b1(c1, c1.offsetBy(D1 - 1));
          b1.intersect(bb);
          for (int zl = b1.min().z() & ~(DL - 1); zl <= b1.max().z(); zl += DL)
            for (int yl = b1.min().y() & ~(DL - 1); yl <= b1.max().y(); yl += DL)
              for (int xl = b1.min().x() & ~(DL - 1); xl <= b1.max().x(); xl += DL) {
                const Coord cl(xl, yl, zl);
                const openvdb::Index slot = Node1::coordToOffset(cl);
                if (!n1->isChildMaskOn(slot)) {  // a tile: one value
                  if (note(n1->getTable()[slot].getValue())) return true;
                  continue;
                }
                const Leaf* leaf = n1->getTable()[slot].getChild();
                CoordBBox bl(cl, cl.offsetBy(DL - 1));
                bl.intersect(b1);
                for (int z = bl.min().z(); z <= bl.max().z(); ++z)
                  for (int y = bl.min().y(); y <= bl.max().y(); ++y)
                    for (int x = bl.min().x(); x <= bl.max().x(); ++x)
                      if (note(leaf->getValue(Coord(x, y, z)))) return true;
              }
        }
    return false;
  }

 private:
  FloatGrid::ConstPtr grid_;
  Lattice lattice_;
  Coord offset_;
  ValueRange range_;
  std::string description_;
};

/// Axis-aligned positive scale + translation, or throws.
openvdb::Vec3d check_transform(const openvdb::math::Transform& xf, const std::string& where) {
  const auto map = xf.baseMap();
  if (!map || !map->isLinear())
    throw InvalidInput(where + " has a non-linear (" + (map ? map->type() : std::string("no")) +
                       ") transform; only axis-aligned scale + translation is supported");
  const openvdb::Mat4d m = map->getAffineMap()->getMat4();
  openvdb::Vec3d s;
  for (int r = 0; r < 3; ++r) {
    s[r] = m(r, r);
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(m(r, c))) throw InvalidInput(where + " has a non-finite transform");
      if (r != c && std::abs(m(r, c)) > 1e-9 * std::abs(m(r, r)))
        throw InvalidInput(where + " has a rotated or sheared transform (" + map->type() +
                           "); only axis-aligned scale + translation is supported: resample "
                           "the grid (e.g. with openvdb's resampleToMatch)");
    }
    if (!(s[r] > 0.0))
      throw InvalidInput(where + " has a mirrored or degenerate transform (scale " +
                         std::to_string(s[r]) + " along axis " + std::to_string(r) +
                         "); only positive scales are supported");
  }
  return s;
}

/// Decodes a blosc chunk with OpenVDB's own decoder (the one its reader will use).
bool decode_blosc(const unsigned char* chunk, std::size_t n, std::span<unsigned char> out) {
  try {
    // bloscDecompress needs room for blosc's overhead past the decoded bytes; the caller's
    // buffer has it.
    openvdb::compression::bloscDecompress(reinterpret_cast<char*>(out.data()), out.size(),
                                          out.size() + 16, reinterpret_cast<const char*>(chunk));
    (void)n;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

std::unique_ptr<ScalarField> read_vdb_impl(const std::string& path, const std::string& name) {
  // Check the file's structure first: OpenVDB trusts the sizes stored in it.
  std::string chosen;
  {
    const detail::vdb::MappedBytes bytes(path);
    chosen = detail::vdb::check_file(bytes.data(), bytes.size(), path, name, decode_blosc);
  }
  openvdb::io::File file(path);
  file.open(/*delayLoad=*/false);
  openvdb::GridBase::Ptr base = file.readGrid(chosen);
  file.close();
  FloatGrid::Ptr grid = openvdb::gridPtrCast<FloatGrid>(base);
  const std::string where = path + ": grid '" + chosen + "'";
  if (!grid)
    throw InvalidInput(where + " is a " + (base ? base->type() : std::string("unknown")) +
                       " grid; only FloatGrid is supported");
  const openvdb::Vec3d spacing = check_transform(grid->transform(), where);
  const CoordBBox bbox = grid->evalActiveVoxelBoundingBox();
  if (bbox.empty()) throw InvalidInput(where + " has no active voxels; nothing to extract");
  const ValueRange range = scan_values(*grid, path);

  const Coord offset = bbox.min().offsetBy(-1);
  const auto ext = [&](int a) {
    return static_cast<std::int64_t>(bbox.max()[a]) - bbox.min()[a] + 1 + 2;
  };
  if (static_cast<std::int64_t>(bbox.max().x()) + 1 > std::numeric_limits<int>::max() ||
      static_cast<std::int64_t>(bbox.max().y()) + 1 > std::numeric_limits<int>::max() ||
      static_cast<std::int64_t>(bbox.max().z()) + 1 > std::numeric_limits<int>::max() ||
      static_cast<std::int64_t>(bbox.min().x()) - 1 < std::numeric_limits<int>::min() ||
      static_cast<std::int64_t>(bbox.min().y()) - 1 < std::numeric_limits<int>::min() ||
      static_cast<std::int64_t>(bbox.min().z()) - 1 < std::numeric_limits<int>::min())
    throw InvalidInput(where + ": active voxels reach the edge of the index space");
  Lattice lat;
  lat.dims = {ext(0), ext(1), ext(2)};
  lat.spacing = {spacing[0], spacing[1], spacing[2]};
  const openvdb::Vec3d o = grid->transform().indexToWorld(offset);
  lat.origin = {o[0], o[1], o[2]};
  lat.validate(where, std::int64_t{1} << 62);  // sparse: the lattice is never materialized

  std::ostringstream d;
  d << "vdb " << path << " grid '" << chosen << "' " << detail::dims_text(lat.dims) << " ("
    << grid->activeVoxelCount() << " active voxels)";
  return std::make_unique<VdbField>(grid, lat, offset, range, d.str());
}

}  // namespace

std::unique_ptr<ScalarField> read_vdb(const std::string& path, const std::string& grid) {
  init_openvdb();
  { detail::InputFile check(path); }  // IoError if missing or unreadable
  try {
    return read_vdb_impl(path, grid);
  } catch (const InvalidInput&) {
    throw;
  } catch (const IoError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw InvalidInput(path +
                       ": out of memory while reading (corrupt sizes in the file, or a "
                       "grid too large for this machine)");
  } catch (const openvdb::Exception& e) {
    throw InvalidInput(path + ": cannot read the VDB file: " + e.what());
  } catch (const std::exception& e) {
    throw InvalidInput(path +
                       ": cannot read the VDB file (corrupt or not a VDB file): " + e.what());
  }
}

void write_vdb(const ScalarField& field, const std::string& path, double background,
               const std::string& grid_name) {
  init_openvdb();
  const Lattice& lat = field.lattice();
  if (!std::isfinite(background) ||
      std::abs(background) > static_cast<double>(std::numeric_limits<float>::max()))
    throw InvalidInput(path + ": background " + std::to_string(background) +
                       " must be a finite float");
  for (int a = 0; a < 3; ++a)
    if (lat.dims[static_cast<std::size_t>(a)] >= std::numeric_limits<int>::max())
      throw InvalidInput(path + ": dims " + detail::dims_text(lat.dims) +
                         " do not fit OpenVDB's 32-bit index space");
  const auto bg = static_cast<float>(background);
  FloatGrid::Ptr grid = FloatGrid::create(bg);
  grid->setName(grid_name);
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  const openvdb::Vec3d s(lat.spacing[0], lat.spacing[1], lat.spacing[2]);
  const openvdb::Vec3d o(lat.origin[0], lat.origin[1], lat.origin[2]);
  openvdb::math::MapBase::Ptr map;
  if (s[0] == s[1] && s[1] == s[2]) {
    map = std::make_shared<openvdb::math::UniformScaleTranslateMap>(s[0], o);
  } else {
    map = std::make_shared<openvdb::math::ScaleTranslateMap>(s, o);
  }
  grid->setTransform(std::make_shared<openvdb::math::Transform>(map));

  // Leaf-aligned bricks: sample, then set the non-background voxels active.
  auto acc = grid->getAccessor();
  constexpr std::int64_t kBrick = 64;  // a multiple of the leaf size
  std::vector<float> buf;
  for_each_brick(lat.box(), kBrick, [&](const Box& b) {
    buf.resize(static_cast<std::size_t>(b.count()));
    field.sample(b, buf);
    std::size_t q = 0;
    for (std::int64_t k = b.lo[2]; k < b.hi[2]; ++k)
      for (std::int64_t j = b.lo[1]; j < b.hi[1]; ++j)
        for (std::int64_t i = b.lo[0]; i < b.hi[0]; ++i, ++q) {
          const float v = buf[q];
          if (!std::isfinite(v))
            throw InvalidInput(path + ": value at (" + std::to_string(i) + ", " +
                               std::to_string(j) + ", " + std::to_string(k) + ") is not finite");
          if (v != bg)
            acc.setValueOn(Coord(static_cast<int>(i), static_cast<int>(j), static_cast<int>(k)), v);
        }
  });
  openvdb::tools::prune(grid->tree());

  AtomicFile out(path);  // OpenVDB writes the temporary by name; renamed when complete
  out.close_file();
  try {
    openvdb::io::File file(out.temp_path());
    file.write(openvdb::GridCPtrVec{grid});
    file.close();
  } catch (const std::exception& e) {
    throw IoError(path + ": cannot write the VDB file: " + e.what());
  }
  out.commit();
}

}  // namespace isoparam
