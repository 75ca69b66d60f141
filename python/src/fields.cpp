// Fields for Python: volumes over numpy arrays (no copy), the readers, the writer and the
// synthetic fields.
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "common.hpp"
#include "isoparam/error.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::python {
namespace {

/// A dense field over a numpy array's buffer, read through its strides (any layout, no
/// copy); `owner` keeps the array alive and is released with the GIL taken, as the field
/// may be dropped by a worker thread.
class ArrayField final : public ScalarField {
 public:
  ArrayField(py::array array, Lattice lattice, VoxelType type, Index3 byte_strides,
             std::string source)
      : lattice_(lattice),
        type_(type),
        data_(static_cast<const unsigned char*>(array.data())),
        stride_(byte_strides),
        source_(std::move(source)),
        owner_(new py::object(std::move(array)), [](py::object* o) {
          py::gil_scoped_acquire gil;
          delete o;
        }) {
    lattice_.validate(source_);
    range_ = scan();
  }

  const Lattice& lattice() const override { return lattice_; }
  std::optional<ValueRange> range() const override { return range_; }
  std::string describe() const override {
    return source_ + " " + std::string(to_string(type_)) + " " + std::to_string(lattice_.dims[0]) +
           "x" + std::to_string(lattice_.dims[1]) + "x" + std::to_string(lattice_.dims[2]);
  }
  VoxelType type() const { return type_; }

  void sample(const Box& box, std::span<float> out) const override {
    switch (type_) {
      case VoxelType::UInt8:
        return sample_as<std::uint8_t>(box, out);
      case VoxelType::Int16:
        return sample_as<std::int16_t>(box, out);
      case VoxelType::UInt16:
        return sample_as<std::uint16_t>(box, out);
      case VoxelType::Float32:
        return sample_as<float>(box, out);
    }
  }

  /// The native values as an isoparam::Volume (a copy, for the writers).
  Volume to_volume() const {
    auto copy = [&](auto tag) {
      using T = decltype(tag);
      std::vector<T> v(static_cast<std::size_t>(lattice_.points()));
      std::size_t n = 0;
      for (std::int64_t k = 0; k < lattice_.dims[2]; ++k)
        for (std::int64_t j = 0; j < lattice_.dims[1]; ++j)
          for (std::int64_t i = 0; i < lattice_.dims[0]; ++i) v[n++] = at<T>(i, j, k);
      return Volume(lattice_, Volume::Storage(std::move(v)), source_);
    };
    switch (type_) {
      case VoxelType::UInt8:
        return copy(std::uint8_t{});
      case VoxelType::Int16:
        return copy(std::int16_t{});
      case VoxelType::UInt16:
        return copy(std::uint16_t{});
      case VoxelType::Float32:
        break;
    }
    return copy(float{});
  }

 private:
  template <class T>
  T at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    T v;
    std::memcpy(&v, data_ + i * stride_[0] + j * stride_[1] + k * stride_[2], sizeof(T));
    return v;
  }

  template <class T>
  void sample_as(const Box& box, std::span<float> out) const {
    std::size_t n = 0;
    const std::int64_t nx = box.size(0);
    for (std::int64_t k = box.lo[2]; k < box.hi[2]; ++k)
      for (std::int64_t j = box.lo[1]; j < box.hi[1]; ++j) {
        const unsigned char* row = data_ + box.lo[0] * stride_[0] + j * stride_[1] + k * stride_[2];
        if (stride_[0] == static_cast<std::int64_t>(sizeof(T))) {
          const T* r = reinterpret_cast<const T*>(row);
          for (std::int64_t i = 0; i < nx; ++i) out[n++] = static_cast<float>(r[i]);
        } else {
          for (std::int64_t i = 0; i < nx; ++i) {
            T v;
            std::memcpy(&v, row + i * stride_[0], sizeof(T));
            out[n++] = static_cast<float>(v);
          }
        }
      }
  }

  /// Min and max of n values in their own type (loops the compiler vectorizes); returns
  /// the position of the first non-finite value (float), or -1.
  template <class T>
  static std::int64_t scan_row(const T* v, std::int64_t n, double& lo, double& hi) {
    if constexpr (std::is_floating_point_v<T>) {
      unsigned finite = 1;  // |v| <= max is false for NaN and +-inf
      for (std::int64_t i = 0; i < n; ++i)
        finite &= static_cast<unsigned>(std::fabs(v[i]) <= std::numeric_limits<T>::max());
      if (!finite)
        for (std::int64_t i = 0; i < n; ++i)
          if (!std::isfinite(v[i])) return i;
    }
    T a = v[0], b = v[0];
    for (std::int64_t i = 1; i < n; ++i) {
      a = std::min(a, v[i]);
      b = std::max(b, v[i]);
    }
    lo = std::min(lo, static_cast<double>(a));
    hi = std::max(hi, static_cast<double>(b));
    return -1;
  }

  /// Min and max over all voxels, and the first non-finite voxel (in x-fastest order), in
  /// memory order whatever the layout (rows along the axis of the smallest stride, in
  /// parallel over the axis of the largest); min, max and the smallest bad index do not
  /// depend on how the work is split.
  ValueRange scan() const {
    struct Acc {
      double lo = std::numeric_limits<double>::infinity();
      double hi = -std::numeric_limits<double>::infinity();
      std::int64_t bad = std::numeric_limits<std::int64_t>::max();  // linear index
    };
    std::array<int, 3> ax{0, 1, 2};
    std::stable_sort(ax.begin(), ax.end(), [&](int p, int q) {
      return std::abs(stride_[static_cast<std::size_t>(p)]) <
             std::abs(stride_[static_cast<std::size_t>(q)]);
    });
    const auto dim = [&](int a) { return lattice_.dims[static_cast<std::size_t>(a)]; };
    const auto str = [&](int a) { return stride_[static_cast<std::size_t>(a)]; };
    auto run = [&](auto tag) {
      using T = decltype(tag);
      return tbb::parallel_reduce(
          tbb::blocked_range<std::int64_t>(0, dim(ax[2])), Acc{},
          [&](const tbb::blocked_range<std::int64_t>& r, Acc acc) {
            const std::int64_t n = dim(ax[0]);
            std::vector<T> buf(static_cast<std::size_t>(n));
            for (std::int64_t c = r.begin(); c < r.end(); ++c)
              for (std::int64_t b = 0; b < dim(ax[1]); ++b) {
                const unsigned char* p = data_ + b * str(ax[1]) + c * str(ax[2]);
                const T* v = buf.data();
                if (str(ax[0]) == static_cast<std::int64_t>(sizeof(T)) &&
                    reinterpret_cast<std::uintptr_t>(p) % alignof(T) == 0) {
                  v = reinterpret_cast<const T*>(p);
                } else {
                  for (std::int64_t i = 0; i < n; ++i)
                    std::memcpy(&buf[static_cast<std::size_t>(i)], p + i * str(ax[0]), sizeof(T));
                }
                const std::int64_t first = scan_row<T>(v, n, acc.lo, acc.hi);
                if (first >= 0) {
                  Index3 idx{};
                  idx[static_cast<std::size_t>(ax[0])] = first;
                  idx[static_cast<std::size_t>(ax[1])] = b;
                  idx[static_cast<std::size_t>(ax[2])] = c;
                  acc.bad = std::min(acc.bad, lattice_.linear(idx[0], idx[1], idx[2]));
                }
              }
            return acc;
          },
          [](Acc x, const Acc& y) {
            return Acc{std::min(x.lo, y.lo), std::max(x.hi, y.hi), std::min(x.bad, y.bad)};
          });
    };
    Acc acc;
    switch (type_) {
      case VoxelType::UInt8:
        acc = run(std::uint8_t{});
        break;
      case VoxelType::Int16:
        acc = run(std::int16_t{});
        break;
      case VoxelType::UInt16:
        acc = run(std::uint16_t{});
        break;
      case VoxelType::Float32:
        acc = run(float{});
        break;
    }
    if (acc.bad != std::numeric_limits<std::int64_t>::max()) {
      const std::int64_t i = acc.bad % lattice_.dims[0];
      const std::int64_t j = (acc.bad / lattice_.dims[0]) % lattice_.dims[1];
      const std::int64_t k = acc.bad / (lattice_.dims[0] * lattice_.dims[1]);
      throw InvalidInput(source_ + ": voxel (x, y, z) = (" + std::to_string(i) + ", " +
                         std::to_string(j) + ", " + std::to_string(k) +
                         ") is NaN or infinite; replace it (numpy.nan_to_num) or mask it first");
    }
    return {acc.lo, acc.hi};
  }

  Lattice lattice_;
  VoxelType type_;
  const unsigned char* data_;
  Index3 stride_;
  std::string source_;
  ValueRange range_{};
  std::shared_ptr<py::object> owner_;
};

Vec3 vec3(const py::object& o, const char* what) {
  std::vector<double> v;
  try {
    v = o.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw InvalidInput(std::string(what) + " must be three numbers (x, y, z)");
  }
  if (v.size() != 3)
    throw InvalidInput(std::string(what) + " must be three numbers (x, y, z), got " +
                       std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

PyVolume make_volume(py::array a, const py::object& spacing, const py::object& origin,
                     const std::string& axes, const std::string& name) {
  VoxelType type;
  const py::dtype dt = a.dtype();
  if (!dt.attr("isnative").cast<bool>())
    throw InvalidInput("Volume: the array is big-endian (" + dt.attr("str").cast<std::string>() +
                       "); convert it with a.astype(a.dtype.newbyteorder('='))");
  if (dt.is(py::dtype::of<std::uint8_t>()) || dt.kind() == 'b')
    type = VoxelType::UInt8;
  else if (dt.is(py::dtype::of<std::int16_t>()))
    type = VoxelType::Int16;
  else if (dt.is(py::dtype::of<std::uint16_t>()))
    type = VoxelType::UInt16;
  else if (dt.is(py::dtype::of<float>()))
    type = VoxelType::Float32;
  else
    throw InvalidInput("Volume: dtype " + dt.attr("name").cast<std::string>() +
                       " is not supported: use uint8, int16, uint16 or float32 (e.g. "
                       "a.astype(numpy.float32)); the array is read in place, not converted");
  if (a.ndim() != 3)
    throw InvalidInput("Volume: the array must have 3 dimensions (a[z, y, x]), got " +
                       std::to_string(a.ndim()));
  if (axes != "zyx" && axes != "xyz")
    throw InvalidInput(
        "Volume: axes must be 'zyx' (a[z, y, x], the default) or 'xyz' (a[x, y, z]), got '" + axes +
        "'");
  const int ax = axes == "zyx" ? 2 : 0;  // the numpy axis that is lattice x
  Lattice lat;
  Index3 strides{};
  for (int d = 0; d < 3; ++d) {
    const int np_axis = ax == 2 ? 2 - d : d;
    lat.dims[static_cast<std::size_t>(d)] = a.shape(np_axis);
    strides[static_cast<std::size_t>(d)] = a.strides(np_axis);
  }
  lat.spacing = vec3(spacing, "spacing");
  lat.origin = vec3(origin, "origin");
  if (lat.points() == 0) throw InvalidInput("Volume: the array is empty");
  PyVolume v;
  {
    py::array keep = a;
    py::gil_scoped_release release;
    v.field = std::make_shared<ArrayField>(std::move(keep), lat, type, strides, name);
  }
  v.array = a;
  return v;
}

/// A dense isoparam::Volume's voxels as a read-only numpy array a[z, y, x] sharing them.
py::object volume_array(const std::shared_ptr<const ScalarField>& f) {
  const auto* vol = dynamic_cast<const Volume*>(f.get());
  if (!vol) return py::none();
  const Index3& d = vol->lattice().dims;
  return vol->visit([&](auto span) -> py::object {
    using T = std::remove_const_t<typename decltype(span)::element_type>;
    return shared_array<T>(f, span.data(), {d[2], d[1], d[0]});
  });
}

PyField wrap(std::unique_ptr<ScalarField> f) {
  PyField p;
  p.field = std::move(f);
  return p;
}

py::object wrap_read(std::unique_ptr<ScalarField> f) {
  std::shared_ptr<const ScalarField> s(std::move(f));
  if (dynamic_cast<const Volume*>(s.get())) {
    PyVolume v;
    v.field = s;
    v.array = volume_array(s);
    return py::cast(std::move(v));
  }
  PyField p;
  p.field = s;
  return py::cast(std::move(p));
}

py::tuple tuple3(const auto& a) { return py::make_tuple(a[0], a[1], a[2]); }

}  // namespace

void bind_fields(py::module_& m) {
  py::class_<PyField>(
      m, "Field",
      "A scalar field F[i, j, k] on a lattice: world = origin + spacing * (i, j, k). "
      "Immutable and safe to share between threads.")
      .def_property_readonly(
          "dims", [](const PyField& f) { return tuple3(f.field->lattice().dims); },
          "Lattice points along (x, y, z).")
      .def_property_readonly(
          "shape",
          [](const PyField& f) {
            const Index3& d = f.field->lattice().dims;
            return py::make_tuple(d[2], d[1], d[0]);
          },
          "The numpy shape of the field's values, (nz, ny, nx): a[z, y, x].")
      .def_property_readonly(
          "spacing", [](const PyField& f) { return tuple3(f.field->lattice().spacing); },
          "World spacing along (x, y, z).")
      .def_property_readonly(
          "origin", [](const PyField& f) { return tuple3(f.field->lattice().origin); },
          "World position of lattice point (0, 0, 0).")
      .def_property_readonly(
          "range",
          [](const PyField& f) -> py::object {
            const auto r = f.field->range();
            if (!r) return py::none();
            return py::make_tuple(r->min, r->max);
          },
          "(min, max) of the values if known without a pass over them, else None.")
      .def(
          "describe", [](const PyField& f) { return f.field->describe(); },
          "A short description, as in the reports' input.description.")
      .def(
          "sample",
          [](const PyField& f, const py::object& crop) {
            const Box whole = f.field->lattice().box();
            const Box box = crop.is_none() ? whole : crop_box(crop);
            if (box.empty() || !(whole.intersect(box) == box))
              throw InvalidInput("sample: box " + box.to_string() + " is not inside the lattice " +
                                 f.field->lattice().box().to_string());
            std::vector<float> out(static_cast<std::size_t>(box.count()));
            {
              py::gil_scoped_release release;
              f.field->sample(box, out);
            }
            return owned_array(std::move(out), {box.size(2), box.size(1), box.size(0)});
          },
          py::arg("crop") = py::none(),
          "The values of the box (default: the whole lattice) as float32, a[z, y, x].")
      .def("__repr__",
           [](const PyField& f) { return "<isoparam.Field " + f.field->describe() + ">"; });

  py::class_<PyVolume, PyField>(
      m, "Volume",
      "A dense volume in its native voxel type (uint8, int16, uint16, float32).\n\n"
      "Volume(a, spacing=(1, 1, 1), origin=(0, 0, 0), axes='zyx', name='array'): a is a 3-D\n"
      "numpy array indexed a[z, y, x] (axes='zyx', the default: shape (nz, ny, nx), as\n"
      "SimpleITK's GetArrayFromImage gives) or a[x, y, z] (axes='xyz': shape (nx, ny, nz), as\n"
      "nibabel gives). spacing and origin are always (x, y, z). The array is not copied, in any\n"
      "memory layout (C or Fortran order, slices, negative strides): the Volume reads it through\n"
      "its strides and keeps it alive; fastest when x varies fastest in memory (C order with\n"
      "axes='zyx', Fortran order with axes='xyz'). Do not modify the array while the Volume is\n"
      "in use (its range is computed once). NaN or infinite voxels raise InvalidInput.")
      .def(py::init([](py::array a, const py::object& spacing, const py::object& origin,
                       const std::string& axes, const std::string& name) {
             return make_volume(std::move(a), spacing, origin, axes, name);
           }),
           py::arg("a"), py::kw_only(), py::arg("spacing") = py::make_tuple(1.0, 1.0, 1.0),
           py::arg("origin") = py::make_tuple(0.0, 0.0, 0.0), py::arg("axes") = "zyx",
           py::arg("name") = "array")
      .def_property_readonly(
          "array", [](const PyVolume& v) { return v.array; },
          "The voxels as a numpy array, without a copy: the array given (as given), or for a "
          "volume "
          "read from a file a read-only a[z, y, x] over the library's buffer.")
      .def_property_readonly(
          "dtype",
          [](const PyVolume& v) -> std::string {
            if (const auto* a = dynamic_cast<const ArrayField*>(v.field.get()))
              return std::string(to_string(a->type()));
            return std::string(to_string(static_cast<const Volume&>(*v.field).type()));
          },
          "The voxel type: 'uint8', 'int16', 'uint16' or 'float32'.")
      .def("__repr__",
           [](const PyVolume& v) { return "<isoparam.Volume " + v.field->describe() + ">"; });

  m.def(
      "read_field",
      [](const std::string& path) {
        return wrap_read(Call(py::none()).run([&] { return read_field(path); }));
      },
      py::arg("path"),
      "Reads a volume by extension: .nrrd/.nhdr, .nii/.nii.gz (Volume) or .vdb (a sparse Field). "
      "Raises IoError when the file cannot be read, InvalidInput for bad content.");
  m.def(
      "read_raw",
      [](const std::string& path, const py::object& dims, const std::string& dtype, bool big_endian,
         const py::object& spacing, const py::object& origin, std::uint64_t header_bytes) {
        RawSpec spec = parse_raw_spec("1x1x1:" + dtype);
        const Vec3 d = vec3(dims, "dims");
        for (int a = 0; a < 3; ++a)
          spec.dims[static_cast<std::size_t>(a)] =
              static_cast<std::int64_t>(d[static_cast<std::size_t>(a)]);
        spec.big_endian = big_endian;
        spec.spacing = vec3(spacing, "spacing");
        spec.origin = vec3(origin, "origin");
        spec.header_bytes = header_bytes;
        return wrap_read(Call(py::none()).run([&] {
          return std::unique_ptr<ScalarField>(new Volume(read_raw(path, spec)));
        }));
      },
      py::arg("path"), py::arg("dims"), py::arg("dtype"), py::kw_only(),
      py::arg("big_endian") = false, py::arg("spacing") = py::make_tuple(1.0, 1.0, 1.0),
      py::arg("origin") = py::make_tuple(0.0, 0.0, 0.0), py::arg("header_bytes") = 0,
      "Reads raw voxels: dims (nx, ny, nz), x fastest, dtype 'uint8', 'int16', 'uint16' or "
      "'float32'.");
  m.def(
      "read_vdb",
      [](const std::string& path, const std::string& grid) {
        return wrap_read(Call(py::none()).run([&] { return read_vdb(path, grid); }));
      },
      py::arg("path"), py::arg("grid") = "",
      "Reads an OpenVDB FloatGrid (the first, or the one named) as a sparse Field.");
  m.def(
      "write_nrrd",
      [](const PyField& f, const std::string& path, bool gzip, bool detached) {
        NrrdWriteOptions o;
        o.gzip = gzip;
        o.detached = detached;
        Call(py::none()).run([&] {
          if (const auto* v = dynamic_cast<const Volume*>(f.field.get())) {
            write_nrrd(*v, path, o);
          } else if (const auto* a = dynamic_cast<const ArrayField*>(f.field.get())) {
            write_nrrd(a->to_volume(), path, o);
          } else {
            write_nrrd(materialize(*f.field), path, o);
          }
          return 0;
        });
      },
      py::arg("field"), py::arg("path"), py::kw_only(), py::arg("gzip") = true,
      py::arg("detached") = false,
      "Writes a NRRD (native voxel type; procedural and sparse fields as float32) that reads back "
      "to the same lattice; written to a temporary file and renamed.");

  m.def(
      "write_vdb",
      [](const PyField& f, const std::string& path, double background, const std::string& grid) {
        Call(py::none()).run([&] {
          write_vdb(*f.field, path, background, grid);
          return 0;
        });
      },
      py::arg("field"), py::arg("path"), py::kw_only(), py::arg("background"),
      py::arg("grid") = "density",
      "Writes an OpenVDB float grid of the field (points equal to `background` stay inactive).");

  py::module_ s = m.def_submodule("synthetic",
                                  "The library's synthetic fields (procedural, never materialized; "
                                  "unit spacing, zero origin, inside positive, isovalue 0).");
  s.def(
      "example1", [](std::int64_t n) { return wrap(synthetic::example1(n)); }, py::arg("n") = 32,
      "The paper's Example 1: one disk at iso 0, n^3 (n >= 16 for the disk).");
  s.def(
      "mold",
      [](std::int64_t nx, std::int64_t ny, std::int64_t nz) {
        return wrap(synthetic::mold(nx, ny, nz));
      },
      py::arg("nx") = 30, py::arg("ny") = 150, py::arg("nz") = 200,
      "A mold-like relief: one disk at iso 0.");
  s.def(
      "sphere", [](std::int64_t n, double r) { return wrap(synthetic::sphere(n, r)); },
      py::arg("n"), py::arg("r"),
      "Sphere of radius r (lattice units), centred in n^3: closed, chi 2.");
  s.def(
      "torus",
      [](std::int64_t n, double big, double small) {
        return wrap(synthetic::torus(n, big, small));
      },
      py::arg("n"), py::arg("R"), py::arg("r"), "Torus, radii R > r, axis z: closed, genus 1.");
  s.def(
      "double_torus", [](std::int64_t n) { return wrap(synthetic::double_torus(n)); }, py::arg("n"),
      "Two fused tori (genus 2), n >= 24.");
  s.def(
      "gyroid", [](std::int64_t n, double periods) { return wrap(synthetic::gyroid(n, periods)); },
      py::arg("n"), py::arg("periods") = 2.0,
      "Gyroid with `periods` periods per side (high genus, open).");
  s.attr("example1_iso") = synthetic::example1_iso;
  s.attr("mold_iso") = synthetic::mold_iso;
  s.attr("sphere_iso") = synthetic::sphere_iso;
  s.attr("torus_iso") = synthetic::torus_iso;
  s.attr("double_torus_iso") = synthetic::double_torus_iso;
  s.attr("gyroid_iso") = synthetic::gyroid_iso;
}

}  // namespace isoparam::python
